"""The operating envelope's sections of the schema: the declared signal limits, the fault
detection and the touchdown budget, the constant radial load and the residual unbalance.
"""

from __future__ import annotations

from amb_codegen.config.checks import boolean, choice, integer, interval, number
from amb_codegen.config.keys import ANY_NUMBER, NONNEGATIVE, POSITIVE, Key, Section
from amb_codegen.config.sections import (
    FaultConfig,
    LimitsConfig,
    LoadConfig,
    UnbalanceConfig,
    UnbalanceRejectionConfig,
)

__all__ = ["ENVELOPE"]

#: The operating envelope's sections: the signal limits, fault detection and touchdown, the
#: loads; in the file's order.
ENVELOPE: dict[str, Section] = {
    "limits": Section(
        "limits",
        LimitsConfig,
        "declared signal ranges: inputs are clamped to them, outputs saturated at them",
        {
            "current_max": Key(POSITIVE, "A", "saturation of every coil current reference", 4.0),
            "sensor_range": Key(
                POSITIVE,
                "m",
                "|position| input range; beyond it the input is clamped and flagged",
                500e-6,
            ),
            "current_sensor_range": Key(
                POSITIVE, "A", "|measured current| input range, clamped and flagged beyond", 8.0
            ),
            "integrator_max": Key(
                POSITIVE, "A", "clamp of every integrator output (anti-windup)", 2.0
            ),
        },
    ),
    "fault": Section(
        "fault",
        FaultConfig,
        "fault detection by qualified amplifier flag and current-residual CUSUM; touchdown "
        "geometry and the operating envelope of the touchdown budget",
        {
            "residual_allowance": Key(
                POSITIVE,
                "A",
                "CUSUM allowance of the current-residual detector: each period adds a coil's "
                "distance from its expected-current band minus this to the coil's evidence "
                "(above the current noise, noise.current_rms, and the amplifier model's error)",
                0.1,
            ),
            "residual_min_periods": Key(
                integer(1, 1000),
                "periods",
                "fewest periods in which the CUSUM can reach its threshold: a period's residual "
                "counts at most threshold / N above the allowance, so no single corrupted "
                "current sample declares a fault",
                3,
            ),
            "false_alarm_periods": Key(
                integer(1, 10**12),
                "periods",
                "healthy periods over which the detector may raise no false alarm, with "
                "probability fault.false_alarm_probability",
                1_000_000,
            ),
            "false_alarm_probability": Key(
                number(lambda x: 0.0 < x < 1.0, "in (0, 1)"),
                "",
                "largest probability of any false declaration in fault.false_alarm_periods "
                "healthy periods (white Gaussian current noise of noise.current_rms)",
                1e-3,
            ),
            "amp_fault_periods": Key(
                integer(1, 1000),
                "periods",
                "consecutive periods an amp_fault bit must be set before it counts (a shorter "
                "glitch is ignored); the default 3 switches within 0.5 ms",
                3,
            ),
            "touchdown_clearance": Key(
                POSITIVE, "m", "radial clearance of the touchdown (safety) bearings", 250e-6
            ),
            "initial_offset": Key(
                POSITIVE,
                "m",
                "rotor deviation (at rest, on every sensor) when a coil dies: the touchdown "
                "budget's operating envelope",
                10e-6,
            ),
            "transfer_time": Key(
                number(lambda x: 0.0 <= x <= 1.0, "in [0, 1]"),
                "s",
                "switchover: time constant (rounded to Ts 2^n) of the fading difference between "
                "the working bearing's old and new references",
                1e-3,
            ),
            # protection: the trips and the landing (AMB_CMD_LAND)
            "trip_fraction": Key(
                number(lambda x: 0.5 < x < 1.0, "in (0.5, 1)"),
                "",
                "position trip: the rotor's radius at a sensor beyond this share of "
                "fault.touchdown_clearance for fault.trip_periods periods lands it (2/3 of the "
                "gap as industrial practice; above the half clearance every verified case keeps "
                "to)",
                2.0 / 3.0,
            ),
            "trip_periods": Key(
                integer(1, 1000),
                "periods",
                "consecutive periods beyond the position trip's radius that trip (a shorter "
                "excursion, a noise spike, does not)",
                5,
            ),
            "vibration_level": Key(
                number(lambda x: 0.5 <= x < 1.0, "in [0.5, 1)"),
                "",
                "synchronous-vibration trip: the low-passed squared orbit radius at a sensor "
                "plane above (this share of fault.touchdown_clearance)^2 lands the rotor "
                "(0.5: ISO 14839-2's zone C/D boundary, the half clearance the unbalance "
                "verification keeps every orbit in)",
                0.5,
            ),
            "vibration_time": Key(
                number(lambda x: 0.0 < x <= 1.0, "in (0, 1]"),
                "s",
                "time constant of the vibration trip's low-pass (rounded to Ts 2^n)",
                0.05,
            ),
            "landing_time": Key(
                number(lambda x: 0.0 < x <= 5.0, "in (0, 5]"),
                "s",
                "landing (AMB_CMD_LAND or a trip): the reference's ramp from where the rotor "
                "is to its rest position measured at the last lift-off",
                0.25,
            ),
        },
    ),
    "load": Section(
        "load",
        LoadConfig,
        "constant radial load at the COG (0: the vertical machine of the papers; the rotor's "
        "weight m g for a horizontal one); every mode must hold it inside half the clearance",
        {
            "force": Key(
                NONNEGATIVE, "N", "magnitude of the constant radial force at the COG", 0.0
            ),
            "direction_deg": Key(ANY_NUMBER, "deg", "its direction, from x towards y", 0.0),
        },
    ),
    "unbalance": Section(
        "unbalance",
        UnbalanceConfig,
        "residual unbalance: every mode's synchronous orbit must stay inside half the "
        "clearance and its synchronous current below limits.current_max",
        {
            "eccentricity": Key(
                NONNEGATIVE, "m", "static unbalance: COG distance from the axis of rotation", 2e-6
            ),
            "couple": Key(
                NONNEGATIVE,
                "rad",
                "couple unbalance: principal axis tilt from the rotation axis",
                20e-6,
            ),
            "grade": Key(
                NONNEGATIVE,
                "m/s",
                "ISO 21940-11 balance grade G (2.5e-3 = G 2.5); > 0 sets the eccentricity to "
                "G / speed.max (then unbalance.eccentricity must be 0)",
                0.0,
            ),
        },
    ),
    "unbalance_rejection": Section(
        "unbalance_rejection",
        UnbalanceRejectionConfig,
        "unbalance rejection: a speed-scheduled generalized notch (Herzog et al. 1996) on the "
        "four sensor signals in every mode (off by default)",
        {
            "enabled": Key(
                boolean(), "", "run the notch (false: the law as without this section)", False
            ),
            "objective": Key(
                choice("force", "displacement"),
                "",
                '"force": the synchronous current -> 0 (the rotor turns about its principal '
                'axis); "displacement": the synchronous orbit at the sensors -> 0',
                "force",
            ),
            "band": Key(
                interval(lambda x: 0.0 < x <= 1e5, "in (0, 1e5]"),
                "rad/s",
                "speeds of full rejection (within speed.max; faded in/out outside it)",
                [300.0, 1047.2],
            ),
            "fade": Key(
                number(lambda x: 1.0 <= x <= 1e4, "in [1, 1e4]"),
                "rad/s",
                "width of the bumpless fade below and above the band (band[0] - fade > 0)",
                50.0,
            ),
            "epsilon": Key(
                number(lambda x: 0.1 <= x <= 1000.0, "in [0.1, 1000]"),
                "1/s",
                "convergence rate: the notch poles sit at -epsilon/2 (20: 10 % in 0.23 s)",
                20.0,
            ),
        },
    ),
}
