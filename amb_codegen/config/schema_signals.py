"""The signal chain's sections of the schema: the F28335 board (converters, reference PWM,
speed link), the law's derivative filter, the current amplifiers and the noise.
"""

from __future__ import annotations

from amb_codegen.config.checks import boolean, four, integer, number, per_mode
from amb_codegen.config.keys import NONNEGATIVE, POSITIVE, Key, Section
from amb_codegen.config.sections import (
    AmplifierConfig,
    BendingFilterConfig,
    BoardConfig,
    LawConfig,
    NoiseConfig,
)
from amb_codegen.interface import CURRENTS, SENSORS

__all__ = ["SIGNALS"]

#: A frequency of the bending filter, per mode (below Nyquist:
#: :data:`amb_codegen.admit.rules.RULES`).
_FILTER_HZ = per_mode(lambda x: 1.0 <= x <= 1e6, "in [1, 1e6]")
#: A damping ratio of a pole pair of the bending filter, per mode (> 0: a stable filter).
_DAMPING = per_mode(lambda x: 0.0 < x <= 10.0, "in (0, 10]")
#: A damping ratio of the lead-lag's zeros, per mode (0: zeros on the imaginary axis, a notch).
_ZERO_DAMPING = per_mode(lambda x: 0.0 <= x <= 10.0, "in [0, 10]")
#: The default filter per mode (normal, fault_A, fault_B; eq. 23's f_f, D, f_n, D_n, f_d,
#: D_d): see the README's bending filter section for the figures it was chosen by (the
#: default rotor's 840 Hz mode, the rigid margins, the noise). The lead-lag is the identity
#: (f_n = f_d, D_n = D_d) and the fault modes have no low-pass: the identity (their modal
#: phase is already in the stable area at standstill, and a low-pass's lag costs fault_A its
#: margins at a tolerance corner near its critical speed).
LOWPASS_HZ, LOWPASS_D = [600.0, 0.0, 0.0], [0.1, 0.5, 0.5]
NUM_HZ, NUM_D = [1000.0, 1000.0, 1000.0], [1.0, 1.0, 1.0]
DEN_HZ, DEN_D = [1000.0, 1000.0, 1000.0], [1.0, 1.0, 1.0]

_ADC_ZERO = four(lambda x: 0.0 <= x <= 4095.0, "in [0, 4095]")


#: The signal chain's sections: the board, the law's derivative, the amplifiers, the noise; in
#: the file's order.
SIGNALS: dict[str, Section] = {
    "board": Section(
        "board",
        BoardConfig,
        "the F28335 board, for the firmware shell (amb_board.h); list order "
        f"{', '.join(SENSORS)} / {', '.join(CURRENTS)}",
        {
            # +-500 um over the 0..3 V input: 1 mm / 4096 counts, 0 m at mid-scale
            "position_gain": Key(
                four(lambda x: x != 0.0 and abs(x) <= 1e-4, "non-zero, |gain| <= 1e-4"),
                "m/count",
                "position ADC scale (ADCINA0..A3); negative for an inverted sensor",
                [1e-3 / 4096] * 4,
            ),
            "position_zero": Key(
                _ADC_ZERO, "count", "ADC count (may be fractional) at position 0", [2048.0] * 4
            ),
            # +-8 A over the 0..3 V input: 16 A / 4096 counts
            "current_gain": Key(
                four(lambda x: x != 0.0 and abs(x) <= 0.1, "non-zero, |gain| <= 0.1"),
                "A/count",
                "amplifier current monitor scale (ADCINB0..B3)",
                [16.0 / 4096] * 4,
            ),
            "current_zero": Key(_ADC_ZERO, "count", "ADC count at 0 A", [2048.0] * 4),
            "reference_full_scale": Key(
                POSITIVE,
                "A",
                "current reference PWM (ePWM2A/2B/3A/3B): 50 % duty is 0 A, 0 % / 100 % are "
                "-/+ this current",
                5.0,
            ),
            "reference_pwm_frequency": Key(
                number(lambda x: 10e3 <= x <= 1e6, "in [10e3, 1e6]"),
                "Hz",
                "carrier of the reference PWM (up-down count)",
                50e3,
            ),
            "speed_baud": Key(
                integer(1200, 2_000_000),
                "baud",
                "SCI-B baud rate of the speed frames from the motor controller",
                115200,
            ),
            "speed_timeout": Key(
                number(lambda x: 0.0 < x <= 5.0, "in (0, 5]"),
                "s",
                "a speed older than this is flagged stale (held)",
                0.1,
            ),
            "ready_timeout": Key(
                number(lambda x: 0.0 < x <= 60.0, "in (0, 60]"),
                "s",
                "after start-up the shell waits this long for both amplifiers to report ready, "
                "then stays off (amplifiers disabled, references at 0 A)",
                2.0,
            ),
            # 3: one late period (a rare dearer path) only delays the references by one more
            # period, which the loop tolerates; three in a row means the ISR no longer fits Ts.
            # At most 10: the board's heartbeat monostable must hold through N - 1 late periods
            # (T >= (N + 2) Ts), and it bounds how long a hung step drives frozen references.
            "overrun_limit": Key(
                integer(1, 10),
                "periods",
                "consecutive control periods whose ISR ends after the next ADC start (overruns) "
                "after which the shell drops the amplifier enable, writes 0 A and latches FAULT "
                "until a reset",
                3,
            ),
        },
    ),
    "law": Section(
        "law",
        LawConfig,
        "the law's derivative: a first-order low-pass on each sensor's backward difference",
        {
            "derivative_cutoff_hz": Key(
                number(lambda x: x == 0.0 or 1.0 <= x <= 1e6, "0 or in [1, 1e6]"),
                "Hz",
                "cutoff of the derivative's low-pass (at or beyond Nyquist: the raw difference); "
                "0: the tool chooses the highest that meets noise.reference_rms_max and keeps "
                "the ISO 14839-3 zone",
                0.0,
            ),
        },
    ),
    "bending_filter": Section(
        "bending_filter",
        BendingFilterConfig,
        "the 2014 paper's bending filter (eq. 23) on each sensor signal before the law: a "
        "second-order low-pass times a second-order lead-lag",
        {
            "enabled": Key(
                boolean(),
                "",
                "the law reads the filtered positions (false: the raw ones, no filter)",
                False,
            ),
            "lowpass_hz": Key(
                per_mode(lambda x: x == 0.0 or 1.0 <= x <= 1e6, "0 or in [1, 1e6]"),
                "Hz",
                "f_f: natural frequency of the low-pass (0: no low-pass)",
                LOWPASS_HZ,
            ),
            "lowpass_damping": Key(_DAMPING, "", "D: damping ratio of the low-pass", LOWPASS_D),
            "numerator_hz": Key(
                _FILTER_HZ, "Hz", "f_n: natural frequency of the lead-lag's numerator", NUM_HZ
            ),
            "numerator_damping": Key(
                _ZERO_DAMPING, "", "D_n: damping ratio of the lead-lag's numerator", NUM_D
            ),
            "denominator_hz": Key(
                _FILTER_HZ, "Hz", "f_d: natural frequency of the lead-lag's denominator", DEN_HZ
            ),
            "denominator_damping": Key(
                _DAMPING, "", "D_d: damping ratio of the lead-lag's denominator", DEN_D
            ),
            "prewarp_hz": Key(
                number(lambda x: 1.0 <= x <= 1e6, "in [1, 1e6]"),
                "Hz",
                "the discrete filter (Tustin) matches eq. 23 exactly at this frequency (the "
                "default rotor's first bending mode)",
                840.0,
            ),
        },
    ),
    "amplifier": Section(
        "amplifier",
        AmplifierConfig,
        "the current amplifiers in the verified loop",
        {
            "bandwidth_hz": Key(
                NONNEGATIVE,
                "Hz",
                "bandwidth of each coil's current loop, a first-order lag (0: ideal amplifier)",
                1500.0,
            ),
            "slew_rate": Key(
                number(lambda x: 0.0 <= x <= 1e6, "in [0, 1e6]"),
                "A/s",
                "slowest current slew rate a healthy amplifier guarantees; the fault detector "
                "expects a coil current between the linear lag and this rate limit (0: none)",
                5000.0,
            ),
        },
    ),
    "noise": Section(
        "noise",
        NoiseConfig,
        "white noise for the noise propagation through the implemented loop",
        {
            "sensor_rms": Key(NONNEGATIVE, "m", "rms noise of each position sensor", 1e-6),
            "current_rms": Key(
                NONNEGATIVE,
                "A",
                "rms noise of the current each coil carries around what its amplifier delivers",
                0.02,
            ),
            "reference_rms_max": Key(
                POSITIVE,
                "A",
                "target rms noise of a current reference at these noises: the chosen "
                "derivative cutoff is the highest that meets it on the eq. 47 design; a mode "
                "over it (the tolerance search's gains) is stated, not refused (refused: a "
                "reference noise reaching half of limits.current_max)",
                0.5,
            ),
        },
    ),
}
