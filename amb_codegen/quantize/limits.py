"""The declared ranges in raw counts, the law's fixed-point format and the proven bounds.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion:
:func:`declared_limits` turns the configuration's ranges into raw limits (:class:`Limits`), and
every int32/int64 quantity the C stores or sums is given a :class:`Bound` that quantization
checks; the law's own bounds come from its terms (:func:`law_bounds`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from amb_codegen.config import Config
from amb_codegen.errors import ConfigError
from amb_codegen.fixed import (
    ACC_SUM_MAX,
    INT32_MAX,
    SUM_MAX,
    UINT16_MAX,
    raw_limit,
    transfer_shift,
)
from amb_codegen.interface import CUR_PER_A, OMEGA_PER_RAD_S, POS_PER_M
from amb_codegen.law.term import BoundContext
from amb_codegen.quantize.detector import Detector, detector
from amb_codegen.quantize.protection import Protection, protection

if TYPE_CHECKING:
    from amb_codegen.law.description import ModeLaw


@dataclass(frozen=True)
class Limits:
    """Declared ranges in raw counts and the law's fixed-point format.

    ``pos_max``, ``cur_max``, ``omega_max`` clamp the inputs; ``iref_max`` saturates the
    references [uA]; ``s_max`` clamps the integrators (uA with ``frac_bits`` fraction bits);
    ``detector`` holds the fault detector's constants (:mod:`.detector`); ``divider`` the
    scheduler;
    ``transfer_shift`` n sets the switchover transfer's decay ``x -= rshr(x, n)`` per period
    (time constant ~ Ts 2^n), ``transfer_max`` [uA] its clamp; ``protection`` the trips'
    constants (:mod:`.protection`).
    """

    pos_max: int
    cur_max: int
    omega_max: int
    iref_max: int
    frac_bits: int
    s_max: int
    detector: Detector
    divider: int
    transfer_shift: int
    transfer_max: int
    protection: Protection


@dataclass(frozen=True)
class Bound:
    """One proven bound: the largest magnitude ``value`` a quantity can take, and its limit.

    ``key`` names the configuration key that sets ``value`` when the configuration alone does
    (:func:`range_bounds`, checked when the configuration is loaded).
    """

    what: str
    value: int
    limit: int
    key: str = ""
    #: For a ``key``'s bound linear in its value: the counts of ``value`` per unit of the key
    #: (0: not linear), and that unit, so that a refusal can name the key's largest value.
    per_unit: float = 0.0
    unit: str = ""

    @property
    def ok(self) -> bool:
        """``value <= limit``."""
        return self.value <= self.limit

    @property
    def most(self) -> str:
        """``"speed.max at most 2147483.647 rad/s"``: the key's largest value the bound admits
        (empty when it is not linear in the key)."""
        if not self.key or self.per_unit <= 0.0:
            return ""
        return f"{self.key} at most {self.limit / self.per_unit:.10g} {self.unit}".rstrip()


def integrator_format(integrator_max: float, name: str) -> tuple[int, int]:
    """``(s_max_ua, frac)``: the integrator clamp in uA and the most fraction bits it allows.

    The integrators hold uA with ``frac`` fraction bits in an int32, so ``s_max_ua << frac``
    must fit :data:`INT32_MAX`.

    Raises
    ------
    ConfigError
        ``limits.integrator_max`` is below one uA or does not fit an int32 in uA.
    """
    s_max_ua = raw_limit(integrator_max, CUR_PER_A)
    if s_max_ua < 1:
        raise ConfigError(name, "limits.integrator_max", f"is below one uA, got {integrator_max:g}")
    frac = math.floor(math.log2(INT32_MAX / s_max_ua))
    if frac < 0:
        raise ConfigError(
            name,
            "limits.integrator_max",
            f"must fit an int32 in uA (<= {INT32_MAX / CUR_PER_A:g} A), got {integrator_max:g}",
        )
    return s_max_ua, frac


def declared_limits(cfg: Config) -> Limits:
    """The declared ranges of ``cfg`` in raw counts and the law's fixed-point format.

    Raises
    ------
    ConfigError
        ``limits.integrator_max`` has no int32 format (:func:`integrator_format`).
    """
    lim, f = cfg.limits, cfg.fault
    s_max_ua, frac = integrator_format(lim.integrator_max, cfg.source)
    pos_max = raw_limit(lim.sensor_range, POS_PER_M)
    return Limits(
        pos_max=pos_max,
        cur_max=raw_limit(lim.current_sensor_range, CUR_PER_A),
        omega_max=raw_limit(cfg.speed_max, OMEGA_PER_RAD_S),
        iref_max=raw_limit(lim.current_max, CUR_PER_A),
        frac_bits=frac,
        s_max=s_max_ua << frac,
        detector=detector(cfg),
        divider=cfg.schedule.update_divider,
        transfer_shift=transfer_shift(f.transfer_time, cfg.Ts),
        transfer_max=2 * raw_limit(lim.current_max, CUR_PER_A),
        protection=protection(cfg, pos_max),
    )


def range_bounds(lim: Limits) -> tuple[Bound, ...]:
    """The bounds that the declared ranges alone set (no gain involved), each with its key."""
    return (
        Bound("pos range [nm]", lim.pos_max, INT32_MAX, "limits.sensor_range", POS_PER_M, "m"),
        Bound(
            "|pos_k - pos_k-1| [nm]",
            2 * lim.pos_max,
            INT32_MAX,
            "limits.sensor_range",
            2 * POS_PER_M,
            "m",
        ),
        # the lift-off's error y - r, |r| <= 2 pos_max (the ramp's reciprocal rounds up),
        # narrowed to int32 before its clamp,
        # and the landing's y - target - r (|target| <= pos_max)
        Bound(
            "lift-off |y - r| [nm]",
            4 * lim.pos_max,
            INT32_MAX,
            "limits.sensor_range",
            4 * POS_PER_M,
            "m",
        ),
        # the trips' squared radius, and the low-pass's q - v with its rounding (int32)
        Bound(
            "trip |x|^2 + |y|^2 + rounding",
            lim.protection.q_max(lim.pos_max) + (1 << lim.protection.vib_shift),
            INT32_MAX,
            "limits.sensor_range",
        ),
        Bound(
            "cur range [uA]",
            lim.cur_max,
            INT32_MAX,
            "limits.current_sensor_range",
            CUR_PER_A,
            "A",
        ),
        Bound("|cur - i_ref| [uA]", lim.cur_max + lim.iref_max, INT32_MAX, "limits.current_max"),
        Bound(
            "omega range [mrad/s]", lim.omega_max, INT32_MAX, "speed.max", OMEGA_PER_RAD_S, "rad/s"
        ),
        # below INT32_MAX: the C's 32-bit clamps take the negated limit (no INT32_MIN)
        Bound("integrator range (Q)", lim.s_max, INT32_MAX - 1, "limits.integrator_max"),
        Bound("transfer clamp [uA]", lim.transfer_max, INT32_MAX - 1, "limits.current_max"),
        Bound(
            "amp_fault periods", lim.detector.amp_periods, UINT16_MAX - 1, "fault.amp_fault_periods"
        ),
        Bound(
            "CUSUM + residual [uA]",
            lim.detector.limit + lim.cur_max + lim.iref_max,
            INT32_MAX,
            "fault.false_alarm_probability",
        ),
    )


def law_bounds(name: str, law: ModeLaw, c: BoundContext) -> list[Bound]:
    """The accumulator's bound (the sum of every term's) and each term's own bounds."""
    parts = [t.acc_bound(law, c) for t in law.terms]
    summed = [p for t, p in zip(law.terms, parts, strict=True) if t.summed]
    # the summed terms' products in one int64 sum, rounded into uA and narrowed to +-SUM_MAX
    dot = sum(summed)
    total = SUM_MAX + sum(p for t, p in zip(law.terms, parts, strict=True) if not t.summed)
    dot_what = " + ".join(t.symbol for t in law.terms if t.summed)
    what = " + ".join(["sum", *(t.symbol for t in law.terms if t.symbol and not t.summed)])
    out = [Bound(f"{name}: |{what}| (int32)", total, INT32_MAX)]
    if summed:
        out.append(Bound(f"{name}: |{dot_what}| products' sum (int64)", dot, ACC_SUM_MAX))
    for term, part in zip(law.terms, parts, strict=True):
        others = total - (0 if term.summed else part)
        out += [Bound(f"{name}: {w}", v, lim) for w, v, lim in term.own_bounds(law, c, others)]
    return out
