"""The firmware shell's numbers: ADC calibration, reference PWM, ePWM and SCI periods.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. From
``[board]`` and ``sampling.Ts`` it computes :class:`BoardConsts` (rendered into
``amb_board.h`` by :mod:`amb_codegen.emit.shell`): the integer :class:`Affine` maps from ADC
codes to nm and uA and from a reference [uA] to a PWM compare count, and the
F28335's clock dividers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from amb_codegen.config import Config
from amb_codegen.errors import ConfigError
from amb_codegen.fixed import ACC_SUM_MAX, INT32_MAX, UINT16_MAX, asr, round_half_up
from amb_codegen.interface import CUR_PER_A, OMEGA_PER_RAD_S, POS_PER_M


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
class Affine32:
    """``y = (x * gain[k] + offset[k]) >> shift[k]`` (floor) per channel ``k``, all in int32.

    The exact 32-bit form of an ADC channel's :class:`Affine` (:func:`exact32`): equal to it
    for every 12-bit code, and no intermediate of the C expression leaves int32.
    """

    gain: tuple[int, ...]
    offset: tuple[int, ...]
    shift: tuple[int, ...]

    def apply(self, k: int, x: int) -> int:
        """Channel ``k`` of ``x``, as the C computes it."""
        return asr(x * self.gain[k] + self.offset[k], self.shift[k])


@dataclass(frozen=True)
class Ref32:
    """``c = (((i * gain) >> 32) + add) >> shift``: the reference conversion with one 32x32
    product whose high word is the result (QMPYL, SPRU430) and 32-bit arithmetic after it,
    before the clamp to ``[0, TBPRD]`` (:func:`ref32`)."""

    gain: int
    add: int
    shift: int

    def apply(self, i: int) -> int:
        """The compare count before the clamp, as the C computes it."""
        return asr(asr(i * self.gain, 32) + self.add, self.shift)


@dataclass(frozen=True)
class BoardConsts:
    """The firmware shell's numbers (``amb_board.h``), from ``[board]`` and ``sampling.Ts``.

    ``pos`` and ``cur`` map a 12-bit ADC code to nm and uA; ``ref`` maps a reference [uA] to the
    compare count of the reference PWM (then clamped to ``[0, ref_tbprd]``). ``adc_tbprd``: the
    ePWM1 period (up count) that starts the ADC every Ts; ``ref_tbprd``: the reference PWM's
    period (up-down count); ``speed_brr``: SCI-B's baud register; ``speed_timeout``: periods.
    The speed link's validity (:class:`SpeedCheck`) and ``ready_timeout`` [periods], the
    start-up wait for the amplifiers, are the shell's too. ``pos32``, ``cur32`` and
    ``ref32`` are the exact 32-bit forms the shell computes instead (:func:`exact32`,
    :func:`ref32`); ``None`` where none exists, and the shell keeps the int64 form.
    ``status_periods``: periods between two status frames on the speed link's transmitter.
    """

    pos: Affine
    cur: Affine
    ref: Affine
    pos32: Affine32 | None
    cur32: Affine32 | None
    ref32: Ref32 | None
    adc_tbprd: int
    ref_tbprd: int
    ref_amps_per_count: float
    ref_frequency: float
    speed_brr: int
    speed_baud: float
    speed_timeout: int
    speed_check: SpeedCheck
    ready_timeout: int
    status_periods: int


@dataclass(frozen=True)
class SpeedCheck:
    """The shell's plausibility and rate test of a speed frame (``amb_speed.c``), in integers.

    A frame ``w`` [mrad/s] is plausible in ``[0, omega_max]``; ``n`` periods after the last
    accepted frame ``w0`` it is accepted when ``|w - w0| <= (n * rate_q16 >> 16) + 1`` (the
    rate limit in mrad/s per period, Q16, and one count of the frame's resolution), and
    always once ``n >= rate_full`` (the allowance then covers the whole range).
    """

    omega_max: int
    rate_q16: int
    rate_full: int

    def allowed(self, n: int) -> int | None:
        """The largest accepted ``|w - w0|`` ``n`` periods after ``w0``; None: any."""
        return None if n >= self.rate_full else ((n * self.rate_q16) >> 16) + 1


#: SYSCLKOUT of the F28335: 30 MHz crystal, PLLCR = 10, DIVSEL = /2 (SPRUFB0, system control).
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
#: Time between two status frames the shell sends on SCI-B's transmitter [s] (amb_speed.h):
#: 10 a second, a 15-byte frame takes 1.3 ms at 115200 baud.
STATUS_INTERVAL = 0.1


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


def exact32(a: Affine, k: int) -> tuple[int, int, int] | None:
    """The exact 32-bit form ``(gain, offset, shift)`` of channel ``k`` of ``a`` on 12-bit codes.

    Returns ``(g, o, s)`` with ``(x * g + o) >> s == a.apply(k, x)`` for every code
    ``x = 0 ... ADC_CODES - 1``, the smallest ``s`` that has one, or ``None``.

    Range proof of the C (``(int32_t)code * g + o``, then an arithmetic shift by ``s``):
    ``x * g`` and ``x * g + o`` are linear in ``x``, so over ``0 <= x <= 4095`` their
    magnitudes are largest at ``x = 0`` or ``x = 4095``; both ends are checked to be at most
    ``INT32_MAX``, so neither the product nor the sum leaves int32 for any code. Exactness:
    ``floor((x * g + o) / 2^s) = y_x`` holds exactly when
    ``y_x 2^s - x g <= o <= y_x 2^s + 2^s - 1 - x g``; ``o`` is taken from the intersection
    of these intervals over all 4096 codes (empty: no form with this ``g`` and ``s``), the
    candidates ``g`` being the two integers next to ``a.gain[k] / 2^(a.shift - s)``.
    """
    x = np.arange(ADC_CODES, dtype=np.int64)
    # |x * gain| < 2^42 and |offset| < 2^62 - 2^42 (affine's assertion): no int64 overflow
    y = (x * a.gain[k] + a.offset[k]) >> a.shift
    x_max = ADC_CODES - 1
    for s in range(31):
        base = Fraction(a.gain[k], 2**a.shift) * 2**s
        for g in sorted({math.floor(base), math.ceil(base)}, key=lambda v: abs(v - base)):
            if abs(x_max * g) > INT32_MAX:
                continue
            lo = int(np.max(y * 2**s - x * g))
            hi = int(np.min(y * 2**s + (2**s - 1) - x * g))
            if lo > hi:
                continue
            near = round_half_up(Fraction(a.offset[k], 2**a.shift) * 2**s)
            o = min(max(near, lo), hi)
            if max(abs(o), abs(x_max * g + o)) > INT32_MAX:
                continue
            assert np.array_equal((x * g + o) >> s, y)
            return g, o, s
    return None


def affine32(a: Affine) -> Affine32 | None:
    """:class:`Affine32` of every channel of ``a`` (:func:`exact32`); ``None`` if one has none."""
    forms = [exact32(a, k) for k in range(len(a.gain))]
    if any(f is None for f in forms):
        return None
    g, o, s = zip(*[f for f in forms if f is not None], strict=True)
    return Affine32(tuple(g), tuple(o), tuple(s))


def ref32(a: Affine) -> Ref32 | None:
    """The reference conversion ``a`` (one channel) as :class:`Ref32`, or ``None``.

    Exact for every int32 ``i`` when ``a.shift >= 32`` and ``2^32`` divides ``a.offset``:
    with ``i * G = q 2^32 + r`` (``q = (i * G) >> 32``, ``0 <= r < 2^32``) and
    ``O = A 2^32``, ``i * G + O = (q + A) 2^32 + r``, and for the integer ``N = q + A``
    ``floor((N 2^32 + r) / 2^S) = floor(N / 2^(S - 32))`` because ``r / 2^32 < 1``. So
    ``(i * G + O) >> S == ((q + A) >> (S - 32))``. Ranges: ``|G| < 2^30`` (:func:`affine`)
    gives ``|q| <= 2^31 2^30 / 2^32 = 2^29``, and ``|A| < 2^29`` is checked, so ``q + A`` is
    an int32; the int64 form's result is then an int32 too (no saturation happens).
    ``affine`` makes ``O = (TBPRD + 1) 2^(S - 1)``, so both hold whenever ``S >= 33``, i.e.
    for every reference PWM with fewer than 1/8 counts per uA.
    """
    g, o, s = a.gain[0], a.offset[0], a.shift
    if s < 32 or o % 2**32 != 0 or abs(o >> 32) >= 2**29 or abs(g) >= 2**30:
        return None
    return Ref32(gain=g, add=o >> 32, shift=s - 32)


def _affine_max(a: Affine, x_lo: int, x_hi: int) -> int:
    """Largest ``|a.apply(k, x)|`` over every channel and ``x`` in ``[x_lo, x_hi]``."""
    return max(abs(a.apply(k, x)) for k in range(len(a.gain)) for x in (x_lo, x_hi))


def sample_clocks(Ts: float, name: str) -> int:
    """SYSCLKOUT periods in one sampling period ``Ts``: the ePWM1 period that starts the ADC.

    Raises
    ------
    ConfigError
        ``sampling.Ts`` is not a whole number of clocks, or more than one ePWM period holds.
    """
    ticks = Fraction(Ts) * SYSCLK_HZ
    if abs(ticks - round(ticks)) > Fraction(1, 1000) or not 2 <= round(ticks) <= TBPRD_MAX + 1:
        raise ConfigError(
            name,
            "sampling.Ts",
            f"must be a whole number of 150 MHz ePWM clocks up to {TBPRD_MAX + 1} "
            f"(the firmware's ADC trigger), got {Ts:.10g} s = {float(ticks):.10g} clocks",
        )
    return round(ticks)


def carrier_fits(Ts: float, frequency: float, name: str) -> None:
    """Check that the sample period holds a whole number of reference-PWM carrier periods:
    ePWM1's sync at every period restarts ePWM2/3 (amb_hal.c), so a carrier cut short would
    move the duty that means 0 A and the period in which a new reference loads.

    Raises
    ------
    ConfigError
        ``board.reference_pwm_frequency``'s period (2 TBPRD clocks) does not divide the sample
        period.
    """
    clocks, carrier = sample_clocks(Ts, name), 2 * reference_tbprd(frequency, name)
    if clocks % carrier:
        raise ConfigError(
            name,
            "board.reference_pwm_frequency",
            f"its carrier period ({carrier} clocks, {carrier / SYSCLK_HZ * 1e6:g} us) must "
            f"divide the sample period (sampling.Ts = {Ts:g} s, {clocks} clocks): ePWM1's sync "
            "restarts the carrier every period",
        )


def reference_tbprd(frequency: float, name: str) -> int:
    """TBPRD of the up-down counted reference PWM for carrier ``frequency`` [Hz].

    Raises
    ------
    ConfigError
        ``board.reference_pwm_frequency`` gives a period outside ``REF_TBPRD_MIN..TBPRD_MAX``.
    """
    ref_tbprd = round(SYSCLK_HZ / (2.0 * frequency))
    if not REF_TBPRD_MIN <= ref_tbprd <= TBPRD_MAX:
        raise ConfigError(
            name,
            "board.reference_pwm_frequency",
            f"gives TBPRD {ref_tbprd} (needs {REF_TBPRD_MIN}..{TBPRD_MAX})",
        )
    return ref_tbprd


def speed_brr(baud_rate: int, name: str) -> tuple[int, float]:
    """SCI-B's baud register for ``baud_rate`` and the baud rate it actually makes.

    Raises
    ------
    ConfigError
        ``board.speed_baud`` cannot be made from LSPCLK within :data:`BAUD_ERROR_MAX`.
    """
    brr = round(LSPCLK_HZ / (8.0 * baud_rate)) - 1
    baud = LSPCLK_HZ / (8.0 * (brr + 1)) if brr >= 1 else 0.0
    if brr < 1 or brr > TBPRD_MAX or abs(baud / baud_rate - 1.0) > BAUD_ERROR_MAX:
        raise ConfigError(
            name,
            "board.speed_baud",
            f"{baud_rate} baud cannot be made from LSPCLK = 37.5 MHz within 2 %",
        )
    return brr, baud


def timeout_periods(timeout: float, Ts: float, name: str) -> int:
    """Sampling periods of the speed timeout (the firmware's uint16 period counter).

    Raises
    ------
    ConfigError
        ``board.speed_timeout`` is more than 65534 periods.
    """
    periods = math.ceil(timeout / Ts - 1e-9)
    if periods > UINT16_MAX - 1:
        raise ConfigError(
            name,
            "board.speed_timeout",
            f"is {periods} periods of sampling.Ts = {Ts:g} s, more than the firmware's 16-bit "
            f"count of 65534: a shorter timeout or a longer sampling.Ts",
        )
    return periods


def speed_check(cfg: Config) -> SpeedCheck:
    """:class:`SpeedCheck` from ``speed.max``, ``speed.validity.rate_max`` and ``sampling.Ts``.

    Raises
    ------
    ConfigError
        ``speed.validity.rate_max`` is below one 2^-16 mrad/s per period, or so small that the
        allowance needs more than 2^31 periods to cover the speed range.
    """
    omega_max = round_half_up(Fraction(cfg.speed_max) * OMEGA_PER_RAD_S)
    q16 = round_half_up(
        Fraction(cfg.speed_validity.rate_max) * Fraction(cfg.Ts) * OMEGA_PER_RAD_S * 2**16
    )
    full = -(-omega_max * 2**16 // q16) if q16 > 0 else 0
    if q16 < 1 or full > 2**31:
        raise ConfigError(
            cfg.source,
            "speed.validity.rate_max",
            f"{cfg.speed_validity.rate_max:g} rad/s^2 is too small for the firmware's rate test "
            "(it needs more than 2^31 periods to cover the speed range)",
        )
    return SpeedCheck(omega_max=omega_max, rate_q16=q16, rate_full=full)


def ready_periods(timeout: float, Ts: float, name: str) -> int:
    """Sampling periods of ``board.ready_timeout`` (the firmware's uint32 period counter).

    Raises
    ------
    ConfigError
        ``board.ready_timeout`` is more than 2^31 periods.
    """
    periods = math.ceil(timeout / Ts - 1e-9)
    if periods > 2**31:
        raise ConfigError(name, "board.ready_timeout", f"is {periods} periods (> 2^31)")
    return periods


def adc_span(gain: tuple[float, ...], zero: tuple[float, ...]) -> float:
    """Widest ``|value|`` the ADC channels read: ``|code - zero[k]| * |gain[k]|`` at its largest.

    Over every channel ``k`` and every code ``0 ... ADC_CODES - 1``; a declared input range
    beyond it can never be reached by the board's inputs.
    """
    return max(max(z, ADC_CODES - 1 - z) * abs(g) for g, z in zip(gain, zero, strict=True))


def board(cfg: Config) -> BoardConsts:
    """The shell's numbers for ``cfg``.

    Raises
    ------
    ConfigError
        ``sampling.Ts`` is not a whole number of SYSCLKOUT periods that one ePWM period can
        hold, or a ``[board]`` rate cannot be produced from the F28335's clocks.
    """
    b, name = cfg.board, cfg.source
    ticks = sample_clocks(cfg.Ts, name)
    ref_tbprd = reference_tbprd(b.reference_pwm_frequency, name)
    brr, baud = speed_brr(b.speed_baud, name)
    timeout = timeout_periods(b.speed_timeout, cfg.Ts, name)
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
        pos32=affine32(pos),
        cur32=affine32(cur),
        ref32=ref32(ref),
        adc_tbprd=ticks - 1,
        ref_tbprd=ref_tbprd,
        ref_amps_per_count=2.0 * b.reference_full_scale / ref_tbprd,
        ref_frequency=SYSCLK_HZ / (2.0 * ref_tbprd),
        speed_brr=brr,
        speed_baud=baud,
        speed_timeout=timeout,
        speed_check=speed_check(cfg),
        ready_timeout=ready_periods(b.ready_timeout, cfg.Ts, name),
        status_periods=max(1, round(STATUS_INTERVAL / cfg.Ts)),
    )


def board_refs(bc: BoardConsts, i_ref: tuple[int, ...]) -> tuple[int, ...]:
    """The reference PWM's compare counts for ``i_ref`` [uA] (the int64 form, which
    :attr:`BoardConsts.ref32` equals), clamped to ``[0, TBPRD]``."""
    return tuple(min(max(bc.ref.apply(0, i), 0), bc.ref_tbprd) for i in i_ref)
