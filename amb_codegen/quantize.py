"""Quantization stage: the one module that turns physical numbers into the C's integers.

It chooses every Q format from proven bounds, rounds the gain tables and the scheduler's
thresholds, and holds the integer primitives (:func:`asr`, :func:`rshr`, :func:`sat`) that the
C helpers in ``amb_fixed.h`` implement and :mod:`amb_codegen.intmodel` reuses.

Signals (raw units of :mod:`amb_codegen.capi`): positions in nm, currents in uA, speed in
mrad/s, all ``int32_t``. A gain ``G`` [A/m] becomes ``round(G * CUR_PER_A / POS_PER_M * 2^q)``
(output counts per input count, ``q`` fraction bits); the derivative table holds ``D / Ts`` so the
C multiplies the plain difference ``y_k - y_{k-1}``. Products and sums are ``int64_t``; each
block's sum is shifted right (rounding) by ``q - F`` into the law's format, uA with ``F``
fraction bits, which is also the integrators' format. The bounds in :class:`Bound` are computed
from the integer tables themselves and every one is checked here: a configuration whose numbers
do not fit is rejected with the bound that fails.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

from .capi import CUR_PER_A, MODE_OF_DESIGN, OMEGA_PER_RAD_S, POS_PER_M
from .config import Config
from .design import Design, ModeSchedule
from .errors import ConfigError, DesignRejected
from .schedule import Scheduler

Array = NDArray[np.float64]

UINT16_MAX = 2**16 - 1
INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1

#: Largest fraction-bit count of a gain: a shift of up to 62 stays defined for int64.
Q_CAP = 56
#: Bound of each int64 dot product (and so of each term of the law's sum): three such terms
#: plus the rounding halves stay below 2^62, so negating the sum cannot overflow either.
ACC_TERM_MAX = 2**60
#: Bound of every int64 sum of terms (law output, switchover transfer, integrator update).
ACC_SUM_MAX = 2**62
#: Fraction bits of the interpolation weight t in [0, 1].
T_BITS = 16
#: Conversion of a gain in A/m to output counts per input count (uA per nm).
GAIN_PER_A_M = Fraction(CUR_PER_A, POS_PER_M)


# ---------------------------------------------------------------------------------------------
# Integer primitives (the C: amb_fixed.h)
# ---------------------------------------------------------------------------------------------
def asr(x: int, n: int) -> int:
    """Arithmetic right shift (floor division by 2^n), as ``amb_asr64`` on gcc and cl2000."""
    return x >> n


def rshr(x: int, n: int) -> int:
    """Right shift rounding half up: ``asr(x + 2^(n-1), n)``; ``n = 0`` is the identity."""
    return x if n == 0 else (x + (1 << (n - 1))) >> n


def sat(x: int, lim: int) -> int:
    """``x`` saturated to ``[-lim, lim]``."""
    return lim if x > lim else -lim if x < -lim else x


def round_half_up(x: float | Fraction) -> int:
    """Float -> int rounding used for every table entry: nearest, halves away from -inf."""
    return math.floor(Fraction(x) + Fraction(1, 2))


def raw_limit(value: float, per_unit: int) -> int:
    """A declared range in raw counts: ``floor(value * per_unit)``, never wider than declared."""
    return math.floor(Fraction(value) * per_unit)


def describe_raw(raw: int, per_unit: int, unit: str) -> str:
    """Physical value of ``raw`` counts (``per_unit`` counts per ``unit``), for a C comment."""
    return f"{raw / per_unit:.9g} {unit}"


# ---------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class QFormat:
    """Format of one gain block (P, D/Ts or I of one mode).

    Attributes
    ----------
    name : str
        ``"normal.P"`` etc.
    frac_bits : int
        ``q``: an entry is ``round(g * 2^q)`` with ``g`` in output counts per input count.
    shift : int
        ``q - F``: the rounding right shift from the block's int64 sum to the law's format.
    lsb : float
        Physical value of one count in ``unit``.
    unit : str
        ``"A/m"`` for P and I, ``"A s/m"`` for D (the table holds D/Ts).
    max_raw : int
        Largest ``|entry|``.
    rel_error : float
        Largest ``|dequantized - designed|`` over the block, relative to its largest entry.
    """

    name: str
    frac_bits: int
    shift: int
    lsb: float
    unit: str
    max_raw: int
    rel_error: float

    def describe(self, raw: int) -> str:
        """Physical value of ``raw`` and the format, for a C comment."""
        return f"{raw * self.lsb:.9g} {self.unit}, Q{self.frac_bits}"


@dataclass(frozen=True)
class ModeTable:
    """Integer gain sets of one mode: one flat set per table speed.

    A set is ``[P (rows x 4), D/Ts (rows x 4), I (rows x n_int)]``, row-major; row ``r`` drives
    ``i_ref[actuators[r]]``; integrator column ``c`` acts on ``-pos[int_sensors[c]]``.
    """

    name: str
    code: int
    actuators: tuple[int, ...]
    int_sensors: tuple[int, ...]
    p: QFormat
    d: QFormat
    i: QFormat
    sets: tuple[tuple[int, ...], ...]

    @property
    def rows(self) -> int:
        """Driven currents."""
        return len(self.actuators)

    @property
    def n_int(self) -> int:
        """Integrator inputs per row."""
        return len(self.int_sensors)

    @property
    def off_d(self) -> int:
        """Offset of D/Ts in a set."""
        return 4 * self.rows

    @property
    def off_i(self) -> int:
        """Offset of I in a set."""
        return 8 * self.rows

    @property
    def stride(self) -> int:
        """int32 entries per set."""
        return self.rows * (8 + self.n_int)


@dataclass(frozen=True)
class Limits:
    """Declared ranges in raw counts and the law's fixed-point format.

    ``pos_max``, ``cur_max``, ``omega_max`` clamp the inputs; ``iref_max`` saturates the
    references [uA]; ``s_max`` clamps the integrators (uA with ``frac_bits`` fraction bits);
    ``threshold`` [uA] and ``periods`` drive the residual detector; ``divider`` the scheduler;
    ``transfer_shift`` n sets the switchover transfer's decay ``x -= rshr(x, n)`` per period
    (time constant ~ Ts 2^n), ``transfer_max`` [uA] its clamp.
    """

    pos_max: int
    cur_max: int
    omega_max: int
    iref_max: int
    frac_bits: int
    s_max: int
    threshold: int
    periods: int
    divider: int
    transfer_shift: int
    transfer_max: int


@dataclass(frozen=True)
class SchedTables:
    """The scheduler in integers (speeds in mrad/s), exactly :class:`schedule.Scheduler`.

    ``nearest``: index ``j`` is kept while ``hold_lo[j] <= w <= hold_hi[j]``, otherwise the new
    index is the number of ``mid`` entries below ``w`` (``mid[j]`` is the largest speed whose
    nearest index is ``j``; the last one is the top speed). ``interpolate``: the position on
    the grid is ``x = rshr(w * recip, recip_shift)`` with :data:`T_BITS` fraction bits.
    """

    method: str
    points: int
    mid: tuple[int, ...]
    hold_lo: tuple[int, ...]
    hold_hi: tuple[int, ...]
    recip: int
    recip_shift: int

    @property
    def search_steps(self) -> int:
        """Iterations of the binary search over ``mid`` (worst case)."""
        return max(1, math.ceil(math.log2(self.points)))

    @property
    def words(self) -> int:
        """16-bit words of the threshold tables."""
        return 2 * (len(self.mid) + len(self.hold_lo) + len(self.hold_hi))


@dataclass(frozen=True)
class Bound:
    """One proven bound: the largest magnitude ``value`` a quantity can take, and its limit."""

    what: str
    value: int
    limit: int

    @property
    def ok(self) -> bool:
        """``value <= limit``."""
        return self.value <= self.limit


@dataclass(frozen=True)
class Affine:
    """``y = (x * gain[k] + offset[k]) >> shift`` (floor) per channel ``k``, in int64.

    The integer form of ``y = round(x * slope[k] + intercept[k])`` for integer ``x`` with
    ``|x| <= x_max``; ``shift`` is chosen for the most precision with ``|gain| < 2^30``.
    """

    gain: tuple[int, ...]
    offset: tuple[int, ...]
    shift: int

    def apply(self, k: int, x: int) -> int:
        """Channel ``k`` of ``x``, as the C computes it."""
        return asr(x * self.gain[k] + self.offset[k], self.shift)


@dataclass(frozen=True)
class BoardConsts:
    """The firmware shell's numbers (``amb_board.h``), from ``[board]`` and ``sampling.Ts``.

    ``pos`` and ``cur`` map a 12-bit ADC code to nm and uA; ``ref`` maps a reference [uA] to the
    compare count of the reference PWM (then clamped to ``[0, ref_tbprd]``). ``adc_tbprd``: the
    ePWM1 period (up count) that starts the ADC every Ts; ``ref_tbprd``: the reference PWM's
    period (up-down count); ``speed_brr``: SCI-B's baud register; ``speed_timeout``: periods.
    """

    pos: Affine
    cur: Affine
    ref: Affine
    adc_tbprd: int
    ref_tbprd: int
    ref_amps_per_count: float
    ref_frequency: float
    speed_brr: int
    speed_baud: float
    speed_timeout: int


@dataclass(frozen=True)
class Quantized:
    """Everything the C needs, as integers, plus the formats and bounds behind them."""

    speeds: Array
    Ts: float
    limits: Limits
    sched: SchedTables
    modes: dict[str, ModeTable]
    bounds: tuple[Bound, ...]
    board: BoardConsts

    @property
    def gain_words(self) -> int:
        """16-bit words of the gain tables (an int32 is 2 words)."""
        return sum(2 * len(t.sets) * t.stride for t in self.modes.values())

    @property
    def table_words(self) -> int:
        """16-bit words of all const tables (gains and scheduler thresholds)."""
        return self.gain_words + self.sched.words


# ---------------------------------------------------------------------------------------------
# Formats
# ---------------------------------------------------------------------------------------------
def frac_bits(gains: Array, in_max: int) -> int:
    """Most fraction bits for a block of gains (output counts per input count).

    ``gains`` has shape (speeds, rows, columns). The result keeps every entry within int32 and
    every row's dot product with inputs up to ``in_max`` within :data:`ACC_TERM_MAX`.
    """
    m = float(np.max(np.abs(gains)))
    if m == 0.0:
        return Q_CAP
    q = min(Q_CAP, math.floor(math.log2(INT32_MAX / m)))
    while q > -Q_CAP:
        ints = _to_ints(gains, q)
        if _max_abs(ints) <= INT32_MAX and _l1(ints) * in_max <= ACC_TERM_MAX:
            return q
        q -= 1
    raise DesignRejected("a gain block does not fit any fixed-point format")


def _to_ints(gains: Array, q: int) -> list[list[list[int]]]:
    return [[[round_half_up(float(g) * 2.0**q) for g in row] for row in s] for s in gains]


def _l1(ints: list[list[list[int]]]) -> int:
    """Largest l1 norm of a row over the block."""
    return max(sum(abs(v) for v in row) for s in ints for row in s)


def _max_abs(ints: list[list[list[int]]]) -> int:
    return max(abs(v) for s in ints for row in s for v in row)


def _limits(cfg: Config) -> Limits:
    lim, f = cfg.limits, cfg.fault
    s_max_ua = raw_limit(lim.integrator_max, CUR_PER_A)
    if s_max_ua < 1:
        raise DesignRejected("limits.integrator_max is below one uA")
    frac = math.floor(math.log2(INT32_MAX / s_max_ua))
    if frac < 0:
        raise DesignRejected("limits.integrator_max does not fit an int32 in uA")
    return Limits(
        pos_max=raw_limit(lim.sensor_range, POS_PER_M),
        cur_max=raw_limit(lim.current_sensor_range, CUR_PER_A),
        omega_max=raw_limit(cfg.speed_max, OMEGA_PER_RAD_S),
        iref_max=raw_limit(lim.current_max, CUR_PER_A),
        frac_bits=frac,
        s_max=s_max_ua << frac,
        threshold=raw_limit(f.residual_threshold, CUR_PER_A),
        periods=f.residual_periods,
        divider=cfg.schedule.update_divider,
        transfer_shift=transfer_shift(f.transfer_time, cfg.Ts),
        transfer_max=2 * raw_limit(lim.current_max, CUR_PER_A),
    )


#: Largest decay shift of the switchover transfer (time constant 2^15 periods).
TRANSFER_SHIFT_MAX = 15


def transfer_shift(tau: float, Ts: float) -> int:
    """Shift n whose per-period decay ``x -= x / 2^n`` has time constant nearest ``tau``.

    The decay factor is ``1 - 2^-n`` per period, a time constant of about ``Ts 2^n``; ``tau``
    at or below one period gives n = 0 (the transfer acts in the switch period only).
    """
    if tau <= Ts:
        return 0
    return min(TRANSFER_SHIFT_MAX, round(math.log2(tau / Ts)))


def decay(x: int, n: int) -> int:
    """One period of the transfer's decay: ``x - rshr(x, n)``, and exactly 0 once |x| < 2^n."""
    return 0 if -(1 << n) < x < (1 << n) else x - rshr(x, n)


def _mode_table(
    ms: ModeSchedule, Ts: float, lim: Limits, frac: int
) -> tuple[ModeTable, tuple[Bound, ...]]:
    if not np.all(np.isfinite(ms.P)) or not ms.ok.all():
        raise DesignRejected(f"{ms.name}: the schedule has no gains at some speed")
    g = float(GAIN_PER_A_M)
    blocks = {"P": ms.P * g, "D": ms.D * (g / Ts), "I": ms.I * g}
    in_max = {"P": lim.pos_max, "D": 2 * lim.pos_max, "I": lim.pos_max}
    units = {"P": ("A/m", 1.0 / g), "D": ("A s/m", Ts / g), "I": ("A/m", 1.0 / g)}
    fmts: dict[str, QFormat] = {}
    ints: dict[str, list[list[list[int]]]] = {}
    bounds: list[Bound] = []
    for key, gains in blocks.items():
        q = frac_bits(gains, in_max[key])
        if q < frac:
            raise DesignRejected(
                f"{ms.name}: the {key} gains need fewer fraction bits ({q}) than the "
                f"integrators ({frac}); lower limits.integrator_max"
            )
        ints[key] = _to_ints(gains, q)
        arr = np.asarray(ints[key], dtype=float) / 2.0**q
        peak = float(np.max(np.abs(gains)))
        err = float(np.max(np.abs(arr - gains))) / peak if peak > 0.0 else 0.0
        unit, per_gain = units[key]
        flat_max = _max_abs(ints[key])
        fmts[key] = QFormat(f"{ms.name}.{key}", q, q - frac, per_gain / 2.0**q, unit, flat_max, err)
        dot = _l1(ints[key]) * in_max[key]
        bounds.append(Bound(f"{ms.name}.{key}: |entry|", flat_max, INT32_MAX))
        bounds.append(Bound(f"{ms.name}.{key}: |dot product| (int64)", dot, ACC_TERM_MAX))
    sets = tuple(
        tuple(v for key in ("P", "D", "I") for row in ints[key][k] for v in row)
        for k in range(ms.speeds.size)
    )
    term_p = _term(ints["P"], lim.pos_max, fmts["P"].shift)
    term_d = _term(ints["D"], 2 * lim.pos_max, fmts["D"].shift)
    one = 1 << frac
    # the fault modes' accumulator also carries the switchover transfer x * 2^frac
    transfer = lim.transfer_max * one
    bounds.append(
        Bound(
            f"{ms.name}: |P + D + s + x| (int64)",
            term_p + term_d + lim.s_max + transfer,
            ACC_SUM_MAX,
        )
    )
    bounds.append(
        Bound(
            f"{ms.name}: |transfer before its clamp| (int64)",
            lim.iref_max + ((term_p + term_d + lim.s_max) >> frac) + 1,
            ACC_SUM_MAX,
        )
    )
    term_i = _term(ints["I"], lim.pos_max, fmts["I"].shift)
    bounds.append(Bound(f"{ms.name}: |s + ds| (int64)", lim.s_max + term_i, ACC_SUM_MAX))
    table = ModeTable(
        name=ms.name,
        code=MODE_OF_DESIGN[ms.name],
        actuators=ms.mode.actuators,
        int_sensors=ms.mode.integrator_sensors,
        p=fmts["P"],
        d=fmts["D"],
        i=fmts["I"],
        sets=sets,
    )
    return table, tuple(bounds)


def _term(ints: list[list[list[int]]], in_max: int, shift: int) -> int:
    """Bound of ``|rshr(dot, shift)|`` for the block."""
    return rshr(_l1(ints) * in_max, shift) + 1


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
    if cfg.schedule.method == "interpolate":
        per_x = Fraction(1) / (Fraction(OMEGA_PER_RAD_S) * Fraction(sc.spacing))
        e = 0
        while round_half_up(per_x * 2 ** (T_BITS + e + 1)) <= INT32_MAX and e < 62:
            e += 1
        while omega_max * round_half_up(per_x * 2 ** (T_BITS + e)) > ACC_SUM_MAX:
            e -= 1
        recip = round_half_up(per_x * 2 ** (T_BITS + e))
        return SchedTables("interpolate", n, (), (), (), recip, e)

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
    return SchedTables("nearest", n, mid, tuple(lo), tuple(hi), 0, 0)


# ---------------------------------------------------------------------------------------------
# The board: ADC calibration, reference PWM, ePWM and SCI periods (the firmware shell)
# ---------------------------------------------------------------------------------------------
#: SYSCLKOUT of the F28335: 30 MHz crystal, PLLCR = 10, DIVSEL = /2 (C28X.md; SPRUFB0).
SYSCLK_HZ = 150_000_000
#: LSPCLK with LOSPCP = 2 (SYSCLKOUT / 4), the clock of SCI-B.
LSPCLK_HZ = SYSCLK_HZ // 4
#: Codes of the 12-bit ADC.
ADC_CODES = 4096
#: Largest ePWM TBPRD (16 bit) and the coarsest reference PWM accepted (counts per period).
TBPRD_MAX = 65535
REF_TBPRD_MIN = 50
#: Largest relative error of the SCI baud rate (a UART frame tolerates about 4 %).
BAUD_ERROR_MAX = 0.02


def affine(
    slope: tuple[float, ...], intercept: tuple[float, ...], x_max: int, shift_max: int = 40
) -> Affine:
    """:class:`Affine` form of ``round(x * slope + intercept)`` with |gain| < 2^30."""
    peak = max(abs(Fraction(v)) for v in slope)
    shift = shift_max
    while shift > 0 and round_half_up(peak * 2**shift) >= 2**30:
        shift -= 1
    gain = tuple(round_half_up(Fraction(v) * 2**shift) for v in slope)
    offset = tuple(round_half_up((Fraction(b) + Fraction(1, 2)) * 2**shift) for b in intercept)
    # |x * gain + offset| < 2^62 and the result fits int32 (checked by the caller's bounds)
    assert all(abs(x_max * g) + abs(o) < ACC_SUM_MAX for g, o in zip(gain, offset, strict=True))
    return Affine(gain, offset, shift)


def _affine_max(a: Affine, x_lo: int, x_hi: int) -> int:
    """Largest ``|a.apply(k, x)|`` over every channel and ``x`` in ``[x_lo, x_hi]``."""
    return max(abs(a.apply(k, x)) for k in range(len(a.gain)) for x in (x_lo, x_hi))


def board(cfg: Config) -> BoardConsts:
    """The shell's numbers for ``cfg``.

    Raises
    ------
    ConfigError
        ``sampling.Ts`` is not a whole number of SYSCLKOUT periods that one ePWM period can
        hold, or a ``[board]`` rate cannot be produced from the F28335's clocks.
    """
    b, name = cfg.board, cfg.source
    ticks = Fraction(cfg.Ts) * SYSCLK_HZ
    if abs(ticks - round(ticks)) > Fraction(1, 1000) or not 2 <= round(ticks) <= TBPRD_MAX + 1:
        raise ConfigError(
            name,
            "sampling.Ts",
            f"must be a whole number of 150 MHz ePWM clocks up to {TBPRD_MAX + 1} "
            f"(the firmware's ADC trigger), got {cfg.Ts:g} s = {float(ticks):g} clocks",
        )
    ref_tbprd = round(SYSCLK_HZ / (2.0 * b.reference_pwm_frequency))
    if not REF_TBPRD_MIN <= ref_tbprd <= TBPRD_MAX:
        raise ConfigError(
            name, "board.reference_pwm_frequency", f"gives TBPRD {ref_tbprd} (needs 50..65535)"
        )
    brr = round(LSPCLK_HZ / (8.0 * b.speed_baud)) - 1
    baud = LSPCLK_HZ / (8.0 * (brr + 1)) if brr >= 1 else 0.0
    if brr < 1 or brr > TBPRD_MAX or abs(baud / b.speed_baud - 1.0) > BAUD_ERROR_MAX:
        raise ConfigError(
            name,
            "board.speed_baud",
            f"{b.speed_baud} baud cannot be made from LSPCLK = 37.5 MHz within 2 %",
        )
    timeout = math.ceil(b.speed_timeout / cfg.Ts - 1e-9)
    if timeout > UINT16_MAX - 1:
        raise ConfigError(name, "board.speed_timeout", f"is {timeout} periods (> 65534)")
    pos_per = [Fraction(g) * POS_PER_M for g in b.position_gain]
    cur_per = [Fraction(g) * CUR_PER_A for g in b.current_gain]
    pos = affine(
        tuple(float(g) for g in pos_per),
        tuple(float(-z * g) for z, g in zip(b.position_zero, pos_per, strict=True)),
        ADC_CODES - 1,
    )
    cur = affine(
        tuple(float(g) for g in cur_per),
        tuple(float(-z * g) for z, g in zip(b.current_zero, cur_per, strict=True)),
        ADC_CODES - 1,
    )
    counts_per_ua = ref_tbprd / (2.0 * b.reference_full_scale * CUR_PER_A)
    ref = affine((counts_per_ua,), (ref_tbprd / 2.0,), INT32_MAX)
    for what, a in (("board.position_gain", pos), ("board.current_gain", cur)):
        if _affine_max(a, 0, ADC_CODES - 1) > INT32_MAX:
            raise ConfigError(name, what, "the converted ADC range does not fit an int32")
    return BoardConsts(
        pos=pos,
        cur=cur,
        ref=ref,
        adc_tbprd=round(ticks) - 1,
        ref_tbprd=ref_tbprd,
        ref_amps_per_count=2.0 * b.reference_full_scale / ref_tbprd,
        ref_frequency=SYSCLK_HZ / (2.0 * ref_tbprd),
        speed_brr=brr,
        speed_baud=baud,
        speed_timeout=timeout,
    )


def board_refs(bc: BoardConsts, i_ref: tuple[int, ...]) -> tuple[int, ...]:
    """The reference PWM's compare counts for ``i_ref`` [uA], as the shell computes them."""
    return tuple(min(max(bc.ref.apply(0, i), 0), bc.ref_tbprd) for i in i_ref)


# ---------------------------------------------------------------------------------------------
# The stage
# ---------------------------------------------------------------------------------------------
def quantize(cfg: Config, des: Design) -> Quantized:
    """Quantize the design of ``cfg``: formats, integer tables, scheduler, proven bounds.

    Raises
    ------
    DesignRejected
        A gain or range that no format can hold, or a bound that cannot be proven.
    ConfigError
        The board's rates cannot be made from the F28335's clocks (:func:`board`).
    """
    lim = _limits(cfg)
    bounds = [
        Bound("pos range [nm]", lim.pos_max, INT32_MAX),
        Bound("|pos_k - pos_k-1| [nm]", 2 * lim.pos_max, INT32_MAX),
        Bound("cur range [uA]", lim.cur_max, INT32_MAX),
        Bound("|cur - i_ref| [uA]", lim.cur_max + lim.iref_max, INT32_MAX),
        Bound("omega range [mrad/s]", lim.omega_max, INT32_MAX),
        Bound("integrator range (Q)", lim.s_max, INT32_MAX),
        Bound("residual periods", lim.periods, UINT16_MAX - 1),
    ]
    frac = lim.frac_bits
    modes: dict[str, ModeTable] = {}
    for name, ms in des.modes.items():
        modes[name], proven = _mode_table(ms, cfg.Ts, lim, frac)
        bounds.extend(proven)
    speeds = next(iter(des.modes.values())).speeds
    sched = sched_tables(cfg, speeds, lim.omega_max)
    if sched.method == "interpolate":
        bounds.append(Bound("w * recip (int64)", lim.omega_max * sched.recip, ACC_SUM_MAX))
        bounds.append(Bound("grid position x (int32)", (speeds.size - 1) << T_BITS, INT32_MAX))
    failed = [b for b in bounds if not b.ok]
    if failed:
        f = failed[0]
        raise DesignRejected(f"fixed point: {f.what} can reach {f.value} > {f.limit}")
    return Quantized(speeds, cfg.Ts, lim, sched, modes, tuple(bounds), board(cfg))


def dequantize(table: ModeTable, ms: ModeSchedule, Ts: float) -> ModeSchedule:
    """The gains the integer ``table`` implements, as a :class:`ModeSchedule` in SI units.

    ``K`` and ``ok`` are taken from ``ms`` (the design); P, D, I are read back from the
    integers, so :func:`verify.verify_mode` judges the quantized controller.
    """
    sets = np.asarray(table.sets, dtype=float)
    r, ni = table.rows, table.n_int
    P = sets[:, : 4 * r].reshape(-1, r, 4) * table.p.lsb
    D = sets[:, 4 * r : 8 * r].reshape(-1, r, 4) * table.d.lsb
    I = sets[:, 8 * r :].reshape(-1, r, ni) * table.i.lsb
    return ModeSchedule(mode=ms.mode, speeds=ms.speeds, K=ms.K, P=P, D=D, I=I, ok=ms.ok)
