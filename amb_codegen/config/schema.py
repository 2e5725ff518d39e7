"""The configuration schema: every key declared once.

Each :class:`Key` holds the key's kind and range (a :class:`~amb_codegen.config.checks.Check`:
validation, conversion, type, range text), unit, default and one line of help. From
:data:`SCHEMA` the loader validates and builds the frozen dataclasses
(:mod:`amb_codegen.config.load`), ``amb-codegen init`` writes the commented default file
(:mod:`amb_codegen.config.text`) and the README's configuration reference is generated
(:mod:`amb_codegen.admit.reference`). The rules that involve several keys or the target are
:data:`amb_codegen.admit.rules.RULES`.

The TOML sections are the dotted names (``bearing.A``, ``design.fault``, ...).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from amb_codegen.config.checks import Check, choice, four, integer, kx, number, vector
from amb_codegen.config.sections import (
    AmplifierConfig,
    Bearing,
    BoardConfig,
    FaultConfig,
    FaultDesign,
    LawConfig,
    LimitsConfig,
    LoadConfig,
    NoiseConfig,
    NormalDesign,
    Rotor,
    ScheduleConfig,
    SpeedValidity,
    ToleranceConfig,
    UnbalanceConfig,
    VerifyConfig,
)
from amb_codegen.interface import CURRENTS, SENSORS


@dataclass(frozen=True)
class Key:
    """One configuration key.

    Attributes
    ----------
    check : Check
        Kind, range, conversion and type of the value.
    unit : str
        SI unit ("" for a dimensionless value).
    help : str
        One line: what the key does.
    default : object
        The value of an omitted key; ``None`` makes the key required (the physical data).
    example : object
        For a required key: the value the default configuration gives it (``None`` otherwise).
    """

    check: Check
    unit: str
    help: str
    default: Any = None
    example: Any = None

    @property
    def required(self) -> bool:
        """The key has no default and must be given."""
        return self.default is None

    @property
    def value(self) -> Any:
        """The value of the default configuration: the default, or the example if required."""
        return self.example if self.required else self.default


@dataclass(frozen=True)
class Section:
    """One TOML table and the :class:`~amb_codegen.config.sections.Config` field it fills.

    ``cls`` is the frozen dataclass built from the keys (keyword per key); with ``cls`` None the
    section has one key whose value is the field itself (``sampling.Ts`` -> ``Config.Ts``), or,
    when ``more`` names them, further keys whose values are further ``Config`` fields.
    """

    field: str
    cls: Callable[..., Any] | None
    help: str
    keys: dict[str, Key]
    more: tuple[str, ...] = ()

    @property
    def fields(self) -> tuple[str, ...]:
        """The ``Config`` fields this section fills, in order (one per key when ``cls`` is None)."""
        return (self.field,) if self.cls is not None else (self.field, *self.more)


_POS = number(lambda x: x > 0.0, "> 0")
_NONNEG = number(lambda x: x >= 0.0, ">= 0")
_ANY = number()
#: Physical ranges of the rigid rotor, wide enough for any AMB rotor (the largest, in turbines
#: and flywheels, weigh a few tonnes and span a few metres) and narrow enough that a value
#: beyond is a typo or a unit error, not a rotor: mass [kg], moments of inertia [kg m^2],
#: axial positions from the COG [m], force/current factor [N/A].
MASS_MAX = 1e4
INERTIA_MAX = 1e4
POSITION_MAX = 10.0
KI_MAX = 1e5
_MASS = number(lambda x: 0.0 < x <= MASS_MAX, f"in (0, {MASS_MAX:g}]")
_INERTIA = number(lambda x: 0.0 < x <= INERTIA_MAX, f"in (0, {INERTIA_MAX:g}]")
_POSITION = number(lambda x: abs(x) <= POSITION_MAX, f"in [-{POSITION_MAX:g}, {POSITION_MAX:g}]")
_KI = number(lambda x: 0.0 < x <= KI_MAX, f"in (0, {KI_MAX:g}]")
#: Largest fine-grid factor of the verification: its loops' arrays grow linearly with it (the
#: default's build at 100 peaks at about 5 GB and 1.5 min; at 1000 it runs out of memory).
GRID_FACTOR_MAX = 100
#: A relative parameter error: at most half the value, so that every corner stays physical.
_TOL = number(lambda x: 0.0 <= x < 0.5, "in [0, 0.5)")
_TOL2 = vector(2, lambda x: 0.0 <= x < 0.5, "in [0, 0.5)")
_ADC_ZERO = four(lambda x: 0.0 <= x <= 4095.0, "in [0, 4095]")


def _bearing(field: str, name: str, where: float, ki: float, kx_: Any) -> Section:
    return Section(
        field,
        Bearing,
        f"radial actuator {name}",
        {
            "position": Key(
                _POSITION, "m", f"axial position of actuator {name} from the COG", None, where
            ),
            "ki": Key(_KI, "N/A", f"force/current factor k_i{name}", None, ki),
            "kx": Key(
                kx,
                "N/m",
                f"negative stiffness k_x{name}, isotropic or per direction",
                None,
                kx_,
            ),
        },
    )


#: The header of the default configuration file.
HEADER = """\
amb-codegen configuration: the radial system of a 5-DOF AMB rotor (a turbomolecular pump).
Physical data: Hutterer, Wimmer, Schroedl, IEEE/ASME Trans. Mechatronics 2020, Table I,
with bearing A's negative stiffness 20 % higher in x than in y (anisotropic, paper Sec. VI-B).
Units are SI throughout. Positions are axial coordinates measured from the rotor's centre of
gravity (COG). Every key outside [rotor], [bearing.*], [sensor.*], [speed] and [sampling]
may be omitted: its default is shown here."""

#: section -> its keys, in the order of the file and of :class:`Config`'s fields.
SCHEMA: dict[str, Section] = {
    "rotor": Section(
        "rotor",
        Rotor,
        "rigid-rotor inertia",
        {
            "mass": Key(_MASS, "kg", "rotor mass m", None, 4.5),
            "Ip": Key(_INERTIA, "kg m^2", "polar moment of inertia", None, 0.008780),
            "Ie": Key(_INERTIA, "kg m^2", "equatorial moment of inertia", None, 0.023900),
        },
    ),
    "bearing.A": _bearing("bearing_a", "A", -0.099, 26.0, [36600.0, 30500.0]),
    "bearing.B": _bearing("bearing_b", "B", -0.02, 50.0, 67000.0),
    "sensor.A": Section(
        "sensor_a",
        None,
        "",
        {
            "position": Key(
                _POSITION, "m", "c: axial position of sensor A from the COG", None, -0.119
            )
        },
    ),
    "sensor.B": Section(
        "sensor_b",
        None,
        "",
        {
            "position": Key(
                _POSITION, "m", "d: axial position of sensor B from the COG", None, 0.0024
            )
        },
    ),
    "speed": Section(
        "speed_max",
        None,
        "",
        {
            "max": Key(
                _POS, "rad/s", "top of the speed range (1047.2 = 10 000 r/min)", None, 1047.2
            ),
        },
    ),
    "speed.validity": Section(
        "speed_validity",
        SpeedValidity,
        "while amb_input_t.speed_ok is 0: hold the last valid speed, then a fallback gain set "
        "verified over the whole speed range",
        {
            "hold_time": Key(
                number(lambda x: 0.0 <= x <= 10.0, "in [0, 10]"),
                "s",
                "the last valid speed is kept this long after speed_ok goes 0 (the held gains "
                "are verified for the speed drifting at speed.validity.rate_max meanwhile)",
                0.1,
            ),
            # a pump's run-up or coast-down takes minutes: 1047 rad/s in 2 min is 9 rad/s^2
            "rate_max": Key(
                number(lambda x: 0.0 < x <= 1e5, "in (0, 1e5]"),
                "rad/s^2",
                "largest |dOmega/dt| of the machine (run-up, coast-down): the firmware rejects a "
                "speed frame further from the last valid one (speed_ok 0)",
                100.0,
            ),
        },
    ),
    "sampling": Section(
        "Ts",
        None,
        "",
        {"Ts": Key(_POS, "s", "controller period (100e-6 = 10 kHz)", None, 100e-6)},
    ),
    "schedule": Section(
        "schedule",
        ScheduleConfig,
        "the gain tables and the scheduler",
        {
            "points": Key(
                integer(2, 4096),
                "",
                "speeds per gain table, evenly spaced over 0 ... speed.max",
                32,
            ),
            "method": Key(
                choice("nearest", "interpolate"),
                "",
                "nearest table speed (with hysteresis) or linear interpolation",
                "nearest",
            ),
            "hysteresis": Key(
                number(lambda x: 0.0 <= x < 0.5, "in [0, 0.5)"),
                "",
                "nearest: half-width of the hold band around each midpoint, fraction of the "
                "grid spacing",
                0.25,
            ),
            "update_divider": Key(
                integer(1, 1000), "periods", "the scheduler refreshes the gains every N periods", 10
            ),
        },
    ),
    "design.fault": Section(
        "fault_design",
        FaultDesign,
        "LQR of the underactuated fault modes, paper eqs. 37-44 and 47",
        {
            "q": Key(
                vector(10, lambda x: x >= 0.0, ">= 0", sized=False),
                "",
                "Q diagonal: beta, x_s, alpha, y_s, their rates, z_I1, z_I2 (paper eq. 47)",
                [1000.0] * 4 + [1.0] * 4 + [0.001] * 2,
            ),
            "r": Key(
                vector(2, lambda x: x > 0.0, "> 0"),
                "",
                "R diagonal: the working bearing's i_x, i_y",
                [0.1, 0.1],
            ),
            "radius": Key(
                number(lambda x: 0.0 < x <= 1.0, "in (0, 1]"),
                "",
                "r of eqs. 41-42: closed-loop poles inside |z| < r",
                0.9998,
            ),
            "integral_weight_factor": Key(
                vector(2, lambda x: x > 0.0, "> 0"),
                "",
                "per fault mode (fault_A, fault_B): factor on q's z_I weights (1 is eq. 47); "
                "faster integrators hold a static radial load closer to the centre (fault_B: "
                "3e4 holds 1 N at 115 um instead of 202 um) at the price of reference noise",
                [1.0, 1.0],
            ),
        },
    ),
    "design.normal": Section(
        "normal_design",
        NormalDesign,
        "per-axis LQR on the decoupled plant M x'' = v (paper Sec. III)",
        {
            "natural_frequency_hz": Key(
                _POS, "Hz", "rigid-body closed-loop natural frequency per axis", 100.0
            ),
            "integral_frequency_hz": Key(_NONNEG, "Hz", "corner of the integral action", 2.0),
            "c_att": Key(
                number(lambda x: 0.0 <= x <= 1.0, "in [0, 1]"),
                "",
                "gyroscopic compensation factor C_att (2014 paper, eq. 6)",
                0.9,
            ),
        },
    ),
    "verify": Section(
        "verify",
        VerifyConfig,
        "margins the implemented closed loop must meet on the fine speed grid",
        {
            "grid_factor": Key(
                integer(10, GRID_FACTOR_MAX),
                "",
                "fine-grid points per table interval (memory and time grow with it: about 5 GB "
                "and 1.5 min at 100)",
                10,
            ),
            "decay_rate_min": Key(
                _NONNEG, "1/s", "slowest admissible closed-loop decay rate -ln|z|/Ts", 1.0
            ),
            "damping_min": Key(
                number(lambda x: 0.0 <= x < 1.0, "in [0, 1)"),
                "",
                "least admissible damping ratio of an oscillatory pole",
                0.02,
            ),
            "delay_periods": Key(
                integer(0, 1),
                "periods",
                "computation delay of the firmware: references act this many periods after the "
                "sample (0 is always checked too)",
                1,
            ),
        },
    ),
    "tolerance": Section(
        "tolerance",
        ToleranceConfig,
        "relative parameter errors: the loop is verified, and the fault modes designed, at "
        "every corner of this box",
        {
            "mass": Key(_TOL, "", "relative error of rotor.mass", 0.1),
            "Ie": Key(_TOL, "", "relative error of rotor.Ie", 0.1),
            "Ip": Key(
                _TOL,
                "",
                "relative error of rotor.Ip (0 by default: measure it, e.g. from the nutation "
                "frequency; every nonzero tolerance doubles the corners)",
                0.0,
            ),
            "ki": Key(_TOL2, "", "relative error of bearing.A.ki, bearing.B.ki", [0.1, 0.1]),
            "kx": Key(
                _TOL2,
                "",
                "relative error of bearing.A.kx, bearing.B.kx (both directions of a bearing "
                "alike: its anisotropy ratio is kept)",
                [0.2, 0.2],
            ),
        },
    ),
    "limits": Section(
        "limits",
        LimitsConfig,
        "declared signal ranges: inputs are clamped to them, outputs saturated at them",
        {
            "current_max": Key(_POS, "A", "saturation of every coil current reference", 4.0),
            "sensor_range": Key(
                _POS,
                "m",
                "|position| input range; beyond it the input is clamped and flagged",
                500e-6,
            ),
            "current_sensor_range": Key(
                _POS, "A", "|measured current| input range, clamped and flagged beyond", 8.0
            ),
            "integrator_max": Key(_POS, "A", "clamp of every integrator output (anti-windup)", 2.0),
        },
    ),
    "fault": Section(
        "fault",
        FaultConfig,
        "fault detection by qualified amplifier flag and current-residual CUSUM; touchdown "
        "geometry and the operating envelope of the touchdown budget",
        {
            "residual_allowance": Key(
                _POS,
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
                _POS, "m", "radial clearance of the touchdown (safety) bearings", 250e-6
            ),
            "initial_offset": Key(
                _POS,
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
        },
    ),
    "load": Section(
        "load",
        LoadConfig,
        "constant radial load at the COG (0: the vertical machine of the papers; the rotor's "
        "weight m g for a horizontal one); every mode must hold it inside half the clearance",
        {
            "force": Key(_NONNEG, "N", "magnitude of the constant radial force at the COG", 0.0),
            "direction_deg": Key(_ANY, "deg", "its direction, from x towards y", 0.0),
        },
    ),
    "unbalance": Section(
        "unbalance",
        UnbalanceConfig,
        "residual unbalance: every mode's synchronous orbit must stay inside half the "
        "clearance and its synchronous current below limits.current_max",
        {
            "eccentricity": Key(
                _NONNEG, "m", "static unbalance: COG distance from the axis of rotation", 2e-6
            ),
            "couple": Key(
                _NONNEG,
                "rad",
                "couple unbalance: principal axis tilt from the rotation axis",
                20e-6,
            ),
            "grade": Key(
                _NONNEG,
                "m/s",
                "ISO 21940-11 balance grade G (2.5e-3 = G 2.5); > 0 sets the eccentricity to "
                "G / speed.max (then unbalance.eccentricity must be 0)",
                0.0,
            ),
        },
    ),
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
                _POS,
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
    "amplifier": Section(
        "amplifier",
        AmplifierConfig,
        "the current amplifiers in the verified loop",
        {
            "bandwidth_hz": Key(
                _NONNEG,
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
            "sensor_rms": Key(_NONNEG, "m", "rms noise of each position sensor", 1e-6),
            "current_rms": Key(
                _NONNEG,
                "A",
                "rms noise of the current each coil carries around what its amplifier delivers",
                0.02,
            ),
            "reference_rms_max": Key(
                _POS,
                "A",
                "largest admissible rms noise of a current reference at these noises (the "
                "target of the chosen derivative cutoff)",
                0.5,
            ),
        },
    ),
}
