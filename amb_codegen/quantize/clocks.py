"""The F28335's clocks and counters for the firmware shell: the ePWM periods of the ADC trigger
and the reference PWM, SCI-B's baud register, the shell's period counts.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. Each function
turns one configured time or rate into the register value or period count the shell uses, or
raises the :class:`~amb_codegen.errors.ConfigError` that names the key when the F28335 cannot
make it (the admission's rules, :mod:`amb_codegen.admit.rules`, run them first).
"""

from __future__ import annotations

import math
from fractions import Fraction

from amb_codegen.errors import ConfigError
from amb_codegen.fixed import UINT16_MAX

__all__ = [
    "BAUD_ERROR_MAX",
    "LSPCLK_HZ",
    "REF_TBPRD_MIN",
    "SYSCLK_HZ",
    "TBPRD_MAX",
    "carrier_fits",
    "ready_periods",
    "reference_tbprd",
    "sample_clocks",
    "speed_brr",
    "timeout_periods",
]

#: SYSCLKOUT of the F28335: 30 MHz crystal, PLLCR = 10, DIVSEL = /2 (SPRUFB0, system control).
SYSCLK_HZ = 150_000_000
#: LSPCLK with LOSPCP = 2 (SYSCLKOUT / 4), the clock of SCI-B.
LSPCLK_HZ = SYSCLK_HZ // 4
#: Largest ePWM TBPRD (16 bit) and the coarsest reference PWM accepted (counts per period).
TBPRD_MAX = 65535
REF_TBPRD_MIN = 50
#: Largest relative error of the SCI baud rate (a UART frame tolerates about 4 %).
BAUD_ERROR_MAX = 0.02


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
