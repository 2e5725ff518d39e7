"""Scheduler thresholds in integers: the rule of :class:`amb_codegen.law.scheduler.Scheduler`
at raw speeds.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. The
thresholds (speeds in mrad/s) are found by bisection on the scheduler's own predicates, so the
C's integer comparisons reproduce the floating-point scheduler exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.errors import DesignRejected
from amb_codegen.fixed import (
    ACC_SUM_MAX,
    INT32_MAX,
    T_BITS,
    WORDS_PER_ENTRY,
    asr,
    round_half_up,
    rshr,
)
from amb_codegen.interface import OMEGA_PER_RAD_S
from amb_codegen.law.scheduler import Scheduler

Array = NDArray[np.float64]

#: The ``nearest`` scheduler's threshold tables, one int32 per table speed each
#: (``interpolate`` computes its position and has none).
THRESHOLD_ARRAYS: tuple[str, ...] = ("mid", "hold_lo", "hold_hi")


@dataclass(frozen=True)
class SchedTables:
    """The scheduler in integers (speeds in mrad/s), exactly
    :class:`amb_codegen.law.scheduler.Scheduler`.

    ``nearest``: index ``j`` is kept while ``hold_lo[j] <= w <= hold_hi[j]``, otherwise the new
    index is the number of ``mid`` entries below ``w`` (``mid[j]`` is the largest speed whose
    nearest index is ``j``; the last one is the top speed), found from the grid position.
    Both methods: the position on the grid is ``x = rshr(w * recip, recip_shift)`` with
    :data:`T_BITS` fraction bits.
    """

    method: str
    points: int
    mid: tuple[int, ...]
    hold_lo: tuple[int, ...]
    hold_hi: tuple[int, ...]
    recip: int
    recip_shift: int
    #: speed validity: periods the last valid speed is held (``speed.validity.hold_time``)
    hold_periods: int = 0
    #: per mode code (the law modes): table index of the fallback set, verified over the
    #: whole speed range by :mod:`amb_codegen.verify.fallback` (empty: not chosen; tables
    #: built outside the build pipeline use index 0, unverified)
    fallback: tuple[int, ...] = ()

    def position(self, w: int) -> int:
        """The grid position ``x = rshr(w recip, recip_shift)`` of the clamped speed ``w``
        [mrad/s] with :data:`T_BITS` fraction bits, ``0 <= x <= (points - 1) 2^T_BITS`` (the
        C's ``amb_sched_nearest`` and ``amb_sched_grid``; ``w recip`` within int64: a proven
        bound)."""
        return rshr(w * self.recip, self.recip_shift)

    def grid_position(self, w: int) -> tuple[int, int]:
        """Lower table index ``j`` (at most ``points - 2``) and weight ``t`` of ``j + 1`` (Q
        :data:`T_BITS`, in ``[0, 2^T_BITS]``) at the clamped speed ``w`` [mrad/s]: the C's
        ``amb_sched_grid``, which the ``interpolate`` scheduler samples and the notch reads
        every period."""
        x = self.position(w)
        j = min(asr(x, T_BITS), self.points - 2)
        return j, min(x - j * (1 << T_BITS), 1 << T_BITS)

    def fallback_index(self, code: int) -> int:
        """Table index of mode ``code``'s fallback set (0 when none has been chosen)."""
        return self.fallback[code] if code < len(self.fallback) else 0

    @property
    def words(self) -> int:
        """16-bit words of the threshold tables."""
        return WORDS_PER_ENTRY * sum(len(getattr(self, a)) for a in THRESHOLD_ARRAYS)


# ---------------------------------------------------------------------------------------------
# Scheduler thresholds
# ---------------------------------------------------------------------------------------------
def omega_phys(raw: int) -> float:
    """Physical speed [rad/s] of a raw speed, the conversion the scheduler tests use too."""
    return raw / OMEGA_PER_RAD_S


def _last_true(pred: Callable[[int], bool], lo: int, hi: int) -> int:
    """Largest ``r`` in ``[lo, hi]`` with ``pred(r)``, for ``pred`` true up to a point."""
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if pred(mid):
            lo = mid
        else:
            hi = mid - 1
    return lo


def _first_true(pred: Callable[[int], bool], lo: int, hi: int) -> int:
    """Smallest ``r`` in ``[lo, hi]`` with ``pred(r)``, for ``pred`` true from a point on."""
    while lo < hi:
        mid = (lo + hi) // 2
        if pred(mid):
            hi = mid
        else:
            lo = mid + 1
    return lo


def sched_tables(cfg: Config, speeds: Array, omega_max: int) -> SchedTables:
    """Integer thresholds equal to :class:`Scheduler`'s rule at every raw speed.

    Each threshold is found by bisection on the scheduler's own predicate evaluated at
    ``omega_phys(raw)``: the predicates are monotone in the speed, so the integer comparisons of
    the C reproduce :meth:`Scheduler.hold` (and :meth:`Scheduler.nearest`) exactly.
    """
    sc = Scheduler(speeds, cfg.schedule.method, cfg.schedule.hysteresis)
    n = speeds.size
    if float(speeds[0]) != 0.0:
        raise DesignRejected("the gain table must start at speed 0")
    # the grid position of both methods (nearest: the first guess of the index)
    per_x = Fraction(1) / (Fraction(OMEGA_PER_RAD_S) * Fraction(sc.spacing))
    e = 0
    while round_half_up(per_x * 2 ** (T_BITS + e + 1)) <= INT32_MAX and e < 62:
        e += 1
    while omega_max * round_half_up(per_x * 2 ** (T_BITS + e)) > ACC_SUM_MAX:
        e -= 1
    recip = round_half_up(per_x * 2 ** (T_BITS + e))
    if cfg.schedule.method == "interpolate":
        return SchedTables("interpolate", n, (), (), (), recip, e, hold_periods(cfg))

    def below(j: int) -> Callable[[int], bool]:
        return lambda r: sc.nearest(omega_phys(r)) <= j

    mids = [_last_true(below(j), 0, omega_max) for j in range(n - 1)]
    mid = (*mids, omega_max)
    lo: list[int] = []
    hi: list[int] = []
    for j in range(n):
        c = min(max(round_half_up(float(speeds[j]) * OMEGA_PER_RAD_S), 0), omega_max)

        def keep(r: int, j: int = j) -> bool:
            return sc.hold(j, omega_phys(r)) == j

        if not keep(c):
            raise DesignRejected(f"scheduler: table speed {j} is not held at its own speed")
        lo.append(_first_true(keep, 0, c))
        hi.append(_last_true(keep, c, omega_max))
    return SchedTables("nearest", n, mid, tuple(lo), tuple(hi), recip, e, hold_periods(cfg))


def hold_periods(cfg: Config) -> int:
    """``speed.validity.hold_time`` in whole periods (rounded half up)."""
    return round_half_up(Fraction(cfg.speed_validity.hold_time) / Fraction(cfg.Ts))
