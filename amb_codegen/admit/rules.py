"""The checks that involve several keys or the target, run on every admitted configuration.

Each :class:`Rule` names the key it reports, describes its condition (for the generated
documentation) and checks a built :class:`~amb_codegen.config.sections.Config`, raising
:class:`~amb_codegen.errors.ConfigError`. The target's limits are computed by their owners in
:mod:`amb_codegen.quantize` (clocks and periods, integer formats, table memory): the rules call
the same functions the quantizer does, so every command refuses, before any design, what
``build`` would refuse.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from amb_codegen import fixed as arith
from amb_codegen import quantize
from amb_codegen.config.sections import Config
from amb_codegen.errors import ConfigError
from amb_codegen.interface import CUR_PER_A, OMEGA_PER_RAD_S
from amb_codegen.quantize import bending, board, clocks, limits

#: Relative slack of :func:`_within_adc`: a range written in decimal for the ADC's exact span
#: (e.g. 614.4e-6 m for 2048 x 3e-7 m) may differ from the float product by rounding.
ADC_SPAN_SLACK = 1e-12


@dataclass(frozen=True)
class Rule:
    """One check of the built configuration.

    Attributes
    ----------
    key : str
        The dotted key it reports (and documents); empty for a check of several keys that
        the documented rules already imply.
    text : str
        The condition in words, for the configuration reference (empty: undocumented).
    check : callable
        ``Config -> None``; raises :class:`ConfigError` naming ``key``.
    """

    key: str
    text: str
    check: Callable[[Config], None]


def _call(fn: Callable[..., object], *args: object) -> None:
    """Run one of the quantizer's computations for the :class:`ConfigError` it raises."""
    fn(*args)


def _differ(key: str, other: str, why: str) -> Callable[[Config], None]:
    def check(cfg: Config) -> None:
        values = {
            "bearing.A.position": cfg.bearing_a.position,
            "bearing.B.position": cfg.bearing_b.position,
            "sensor.A.position": cfg.sensor_a,
            "sensor.B.position": cfg.sensor_b,
        }
        if values[key] == values[other]:
            raise ConfigError(cfg.source, key, f"must differ from {other} ({why})")

    return check


#: The bending filter's frequency keys (``[bending_filter]``), each below the Nyquist frequency.
BENDING_HZ_KEYS = ("lowpass_hz", "numerator_hz", "denominator_hz", "prewarp_hz")


def _bending_nyquist(key: str) -> Callable[[Config], None]:
    def check(cfg: Config) -> None:
        value, nyquist = getattr(cfg.bending_filter, key), 0.5 / cfg.Ts
        f = max(value) if isinstance(value, tuple) else value
        if f >= nyquist:
            raise ConfigError(
                cfg.source,
                f"bending_filter.{key}",
                f"must be below the Nyquist frequency 1 / (2 sampling.Ts) = {nyquist:g} Hz, "
                f"got {f:g}",
            )

    return check


def _full_scale(cfg: Config) -> None:
    full_scale, current_max = cfg.board.reference_full_scale, cfg.limits.current_max
    if full_scale < current_max:
        raise ConfigError(
            cfg.source,
            "board.reference_full_scale",
            f"must be >= limits.current_max ({current_max:g} A), got {full_scale:g}: the PWM "
            "could not express a saturated reference",
        )


def _within_adc(key: str, adc: str) -> Callable[[Config], None]:
    """``limits.<key>`` must not exceed what the ``[board]`` ADC channels ``adc`` can read."""

    def check(cfg: Config) -> None:
        b = cfg.board
        gain, zero = (
            (b.position_gain, b.position_zero)
            if adc == "position"
            else (b.current_gain, b.current_zero)
        )
        span = board.adc_span(gain, zero)
        value = getattr(cfg.limits, key)
        if value > span * (1.0 + ADC_SPAN_SLACK):
            raise ConfigError(
                cfg.source,
                f"limits.{key}",
                f"must be <= {span:.6g}, the widest |{adc}| the ADC reads with "
                f"board.{adc}_gain and board.{adc}_zero, got {value:g}",
            )

    return check


def _ranges(*keys: str) -> Callable[[Config], None]:
    """The quantizer's range bounds of ``keys`` (all of them if none is given)."""

    def check(cfg: Config) -> None:
        for b in limits.range_bounds(limits.declared_limits(cfg)):
            if not b.ok and (not keys or b.key in keys):
                raise ConfigError(
                    cfg.source,
                    b.key,
                    f"{b.what} would reach {b.value}, more than its integer's {b.limit}"
                    + (f" ({b.most})" if b.most else ""),
                )

    return check


def _initial_offset(cfg: Config) -> None:
    f = cfg.fault
    # the offset is on every sensor, x and y: the rotor starts sqrt(2) times it off centre
    limit = f.touchdown_clearance / (2 * math.sqrt(2))
    if f.initial_offset >= limit:
        raise ConfigError(
            cfg.source,
            "fault.initial_offset",
            f"must be below {limit:.4g} m: on x and y at once the rotor starts sqrt(2) times it "
            f"off centre, which must stay below half of fault.touchdown_clearance "
            f"({f.touchdown_clearance / 2:g} m, the limit every check holds the rotor to), "
            f"got {f.initial_offset:g}",
        )


#: The fastest open-loop rigid-body instability a sampled loop is asked to hold, as its growth
#: exponent per sampling period (e^0.5 = 1.65 per period): a loop at Ts acts at least twice per
#: e-folding of the rotor's fall into a bearing.
INSTABILITY_PER_PERIOD_MAX = 0.5


def _instability(cfg: Config) -> None:
    """The rigid rotor between its two negative stiffnesses (x and y planes): M q'' = K q with
    q = (translation, tilt); the fastest root sqrt(max eig(M^-1 K)) times Ts."""
    r, a, b = cfg.rotor, cfg.bearing_a, cfg.bearing_b
    worst, key = 0.0, "rotor.mass"
    for d in range(2):
        ka, kb = a.kx[d], b.kx[d]
        k = np.array(
            [
                [ka + kb, ka * a.position + kb * b.position],
                [ka * a.position + kb * b.position, ka * a.position**2 + kb * b.position**2],
            ]
        )
        with np.errstate(all="ignore"):
            lam = np.linalg.eigvals(np.diag([1.0 / r.mass, 1.0 / r.Ie]) @ k)
        # the unstable roots only (a positive eigenvalue: the rotor falls away)
        rate = float(np.sqrt(max(0.0, *lam.real))) if np.all(np.isfinite(lam)) else math.inf
        if rate > worst:
            # named by the inertia of the motion that dominates: translation or tilt
            trans = (ka + kb) / r.mass
            tilt = (ka * a.position**2 + kb * b.position**2) / r.Ie
            worst, key = rate, ("rotor.mass" if trans >= tilt else "rotor.Ie")
    if not worst * cfg.Ts < INSTABILITY_PER_PERIOD_MAX:
        raise ConfigError(
            cfg.source,
            key,
            f"the rotor falls into its bearings at {worst:.4g} rad/s (open loop, from "
            "rotor.mass, rotor.Ie and bearing.*.kx), "
            f"{worst * cfg.Ts:.3g} per sampling period: a loop at sampling.Ts = "
            f"{cfg.Ts:g} s holds at most {INSTABILITY_PER_PERIOD_MAX:g} per period; "
            f"got {key} = {r.mass if key == 'rotor.mass' else r.Ie:g}",
        )


#: The most one current LSB of the controller (1 uA) may move a bearing's equilibrium [m]: a
#: force factor beyond it leaves the rotor's position to the rounding of the references.
LSB_SHIFT_MAX = 1e-6


def _force_factor(field: str, key: str) -> Callable[[Config], None]:
    """k_i x 1 uA / min k_x <= :data:`LSB_SHIFT_MAX` for one bearing."""

    def check(cfg: Config) -> None:
        b = getattr(cfg, field)
        if min(b.kx) <= 0.0:
            return  # no negative stiffness in a direction: no equilibrium the step moves
        shift = b.ki / CUR_PER_A / min(b.kx)
        if not shift <= LSB_SHIFT_MAX:
            raise ConfigError(
                cfg.source,
                key,
                f"one current step of the controller (1 uA) would move the bearing's "
                f"equilibrium by {shift:.3g} m (k_i / k_x), more than {LSB_SHIFT_MAX:g} m; "
                f"got {b.ki:g}",
            )

    return check


def _grade(cfg: Config) -> None:
    u = cfg.unbalance
    if u.grade > 0.0 and u.eccentricity > 0.0:
        raise ConfigError(
            cfg.source,
            "unbalance.grade",
            f"a grade ({u.grade:g} m/s) sets the eccentricity: set unbalance.eccentricity to 0, "
            f"got {u.eccentricity:g}",
        )


def _rejection_band(cfg: Config) -> None:
    r = cfg.unbalance_rejection
    lo, hi = r.band
    # against speed.max only when the notch runs: a lower speed.max builds with the section off
    if r.enabled and hi > cfg.speed_max:
        raise ConfigError(
            cfg.source,
            "unbalance_rejection.band",
            f"must end at or below speed.max ({cfg.speed_max:g} rad/s), got [{lo:g}, {hi:g}]",
        )
    if lo - r.fade <= 0.0:
        raise ConfigError(
            cfg.source,
            "unbalance_rejection.band",
            f"must start above unbalance_rejection.fade ({r.fade:g} rad/s: the fade-in starts "
            f"at band[0] - fade > 0), got [{lo:g}, {hi:g}]",
        )


def _memory(cfg: Config) -> None:
    s = cfg.schedule
    words = quantize.table_words(s.points, s.method)
    if words > quantize.TABLE_WORDS_MAX:
        raise ConfigError(
            cfg.source,
            "schedule.points",
            f"the tables may need up to {words} 16-bit words (every entry stored at every "
            f"speed, before the compression that needs the design), more than the "
            f"{quantize.TABLE_WORDS_MAX} budget: at most {quantize.points_max(s.method)} points "
            f'with method "{s.method}", got {s.points}',
        )
    least = quantize.memory.least_words(cfg)
    if least > quantize.TABLE_WORDS_MAX:  # with the notch: its table and the thresholds
        raise ConfigError(
            cfg.source,
            "schedule.points",
            f"with unbalance_rejection.enabled the notch's table needs "
            f"{quantize.memory.notch_words(cfg)} 16-bit words and the thresholds "
            f"{least - quantize.memory.notch_words(cfg)} before the gains, more than the "
            f"{quantize.TABLE_WORDS_MAX} budget: fewer points (got {s.points}) or the section "
            "off",
        )


_CLOCK_MHZ = clocks.SYSCLK_HZ / 1e6

#: Every rule, in the order they are checked.
RULES: tuple[Rule, ...] = (
    Rule(
        "bearing.B.position",
        "!= bearing.A.position",
        _differ("bearing.B.position", "bearing.A.position", "a = b"),
    ),
    Rule(
        "sensor.B.position",
        "!= sensor.A.position, else C is singular",
        _differ("sensor.B.position", "sensor.A.position", "c = d: C is singular"),
    ),
    Rule("board.reference_full_scale", ">= limits.current_max", _full_scale),
    Rule(
        "sampling.Ts",
        f"a whole number of {_CLOCK_MHZ:g} MHz clocks, 2 ... {clocks.TBPRD_MAX + 1} of them "
        "with one ePWM period starting the ADC",
        lambda cfg: _call(clocks.sample_clocks, cfg.Ts, cfg.source),
    ),
    *(
        Rule(f"bending_filter.{k}", "< 1 / (2 sampling.Ts) (Nyquist)", _bending_nyquist(k))
        for k in BENDING_HZ_KEYS
    ),
    Rule(
        "bending_filter.lowpass_hz",
        "with the other [bending_filter] keys: the enabled filter's coefficients and proven "
        "bounds fit int32 / int64",
        lambda cfg: _call(bending.configured_term, cfg),
    ),
    Rule(
        "board.reference_pwm_frequency",
        f"TBPRD = {_CLOCK_MHZ:g} MHz / (2 f) in {clocks.REF_TBPRD_MIN} ... {clocks.TBPRD_MAX}",
        lambda cfg: _call(clocks.reference_tbprd, cfg.board.reference_pwm_frequency, cfg.source),
    ),
    Rule(
        "board.speed_baud",
        f"made from LSPCLK {clocks.LSPCLK_HZ / 1e6:g} MHz within {clocks.BAUD_ERROR_MAX * 100:g} %",
        lambda cfg: _call(clocks.speed_brr, cfg.board.speed_baud, cfg.source),
    ),
    Rule(
        "board.speed_timeout",
        f"at most {arith.UINT16_MAX - 1} periods",
        lambda cfg: _call(clocks.timeout_periods, cfg.board.speed_timeout, cfg.Ts, cfg.source),
    ),
    Rule(
        "board.ready_timeout",
        "at most 2^31 periods",
        lambda cfg: _call(clocks.ready_periods, cfg.board.ready_timeout, cfg.Ts, cfg.source),
    ),
    # before the rate test, which needs speed.max in range
    Rule(
        "speed.max",
        f"<= {arith.INT32_MAX // OMEGA_PER_RAD_S}, an int32 in mrad/s",
        _ranges("speed.max"),
    ),
    Rule(
        "speed.validity.rate_max",
        "covers speed.max within 2^31 periods (the firmware's rate test)",
        lambda cfg: _call(board.speed_check, cfg),
    ),
    Rule(
        "limits.sensor_range",
        "<= the widest |position| the ADC reads with board.position_gain and board.position_zero",
        _within_adc("sensor_range", "position"),
    ),
    Rule(
        "limits.current_sensor_range",
        "<= the widest |current| the ADC reads with board.current_gain and board.current_zero",
        _within_adc("current_sensor_range", "current"),
    ),
    Rule(
        "limits.integrator_max",
        f"1 uA ... {arith.INT32_MAX / CUR_PER_A:g} A, an int32 in uA",
        lambda cfg: _call(limits.integrator_format, cfg.limits.integrator_max, cfg.source),
    ),
    Rule(
        "limits.current_max",
        f"current_sensor_range + current_max <= {arith.INT32_MAX / CUR_PER_A:g} A, an int32 in uA",
        _ranges("limits.current_max"),
    ),
    # the other range bounds follow from the rules above; checked all the same
    Rule("", "", _ranges()),
    Rule("fault.initial_offset", "< fault.touchdown_clearance / (2 sqrt 2)", _initial_offset),
    *(
        Rule(
            f"bearing.{n}.ki",
            f"with bearing.{n}.kx: 1 uA moves its equilibrium by at most {LSB_SHIFT_MAX:g} m",
            _force_factor(f, f"bearing.{n}.ki"),
        )
        for n, f in (("A", "bearing_a"), ("B", "bearing_b"))
    ),
    Rule(
        "rotor.mass",
        "with rotor.Ie and bearing.*.kx: the open-loop instability below "
        f"{INSTABILITY_PER_PERIOD_MAX:g} / sampling.Ts",
        _instability,
    ),
    Rule("unbalance.grade", "> 0 only with unbalance.eccentricity = 0", _grade),
    Rule(
        "unbalance_rejection.band",
        "band[1] <= speed.max and band[0] - unbalance_rejection.fade > 0",
        _rejection_band,
    ),
    Rule(
        "schedule.points",
        f"the tables fit {quantize.TABLE_WORDS_MAX} 16-bit words: at most "
        f'{quantize.points_max("nearest")} ("nearest") or '
        f'{quantize.points_max("interpolate")} ("interpolate"); with '
        "unbalance_rejection.enabled also the notch's table (3 modes x (1 + the points from "
        "band[0] - fade - one spacing on) x 32 int32) beside the gains (checked at build)",
        _memory,
    ),
    Rule(
        "board.reference_pwm_frequency",
        "its carrier period divides sampling.Ts (the carrier restarts every sample period)",
        lambda cfg: clocks.carrier_fits(cfg.Ts, cfg.board.reference_pwm_frequency, cfg.source),
    ),
)


def conditions(dotted: str) -> tuple[str, ...]:
    """The documented conditions of the rules that report key ``dotted``."""
    return tuple(r.text for r in RULES if r.key == dotted and r.text)


def check(cfg: Config) -> None:
    """Run every rule on ``cfg``; raise the first :class:`ConfigError`."""
    for rule in RULES:
        rule.check(cfg)


def accepts(cfg: Config) -> bool:
    """Whether every rule accepts ``cfg`` (a remedy must be a configuration the tool takes)."""
    try:
        check(cfg)
    except ConfigError:
        return False
    return True
