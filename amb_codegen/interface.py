"""The generated C's interface: structure fields, their scalings, modes and flag bits.

The one description of ``amb_controller.h``'s types and of every list the stages share:
sensors, coils, bearings, modes, flag bits and the API version. The templates, the
``manifest.json`` writer and the integer model (:mod:`amb_codegen.host.intmodel`) all read it, so a
field, a scale or a flag exists in exactly one place. Conversions between physical values and
raw integers live in :mod:`amb_codegen.quantize`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

#: Value of ``AMB_API_VERSION`` in ``amb_controller.h``; a firmware shell checks it.
API_VERSION = 1

#: Raw counts per SI unit of the scaled fields: positions in nm, currents in uA, speed in
#: mrad/s. Integers, so that every conversion in :mod:`quantize` can be exact.
POS_PER_M = 10**9
CUR_PER_A = 10**6
OMEGA_PER_RAD_S = 10**3


@dataclass(frozen=True)
class Field:
    """One structure member as ``manifest.json`` lists it.

    ``per_unit`` is the number of raw counts per SI unit (``scale = 1 / per_unit``); 0 marks a
    raw integer field (mode, flags, amp_fault) without a physical scale.
    """

    name: str
    ctype: str
    count: int
    per_unit: int
    unit: str
    doc: str

    @property
    def scale(self) -> float | None:
        """Physical value of one count, or None for a raw field."""
        return 1.0 / self.per_unit if self.per_unit else None


INPUT_FIELDS: tuple[Field, ...] = (
    Field("pos", "int32_t", 4, POS_PER_M, "m", "sensor positions x_seA, x_seB, y_seA, y_seB [nm]"),
    Field(
        "cur", "int32_t", 4, CUR_PER_A, "A", "measured coil currents i_xA, i_xB, i_yA, i_yB [uA]"
    ),
    Field("omega", "int32_t", 1, OMEGA_PER_RAD_S, "rad/s", "rotor speed [mrad/s]"),
    Field("amp_fault", "uint16_t", 1, 0, "", "bit 0: amplifier A reports a fault, bit 1: B"),
    Field(
        "speed_ok",
        "uint16_t",
        1,
        0,
        "",
        "nonzero: omega is fresh and plausible; 0: stale or invalid, not to be trusted",
    ),
    Field("command", "uint16_t", 1, 0, "", "AMB_CMD_* bits; 0: nothing asked"),
)

OUTPUT_FIELDS: tuple[Field, ...] = (
    Field("i_ref", "int32_t", 4, CUR_PER_A, "A", "current references i_xA, i_xB, i_yA, i_yB [uA]"),
    Field("mode", "uint16_t", 1, 0, "", "AMB_MODE_*"),
    Field("flags", "uint16_t", 1, 0, "", "AMB_FLAG_* bits of this period"),
)

#: Names of the four entries of ``pos`` (sensors) and of ``cur`` / ``i_ref`` (coils), in order
#: (the 2020 paper's ``y = [x_seA, x_seB, y_seA, y_seB]`` and ``i = [i_xA, i_xB, i_yA, i_yB]``).
SENSORS: tuple[str, ...] = ("x_seA", "x_seB", "y_seA", "y_seB")
CURRENTS: tuple[str, ...] = ("i_xA", "i_xB", "i_yA", "i_yB")


@dataclass(frozen=True)
class Bearing:
    """One radial bearing: its coils, its sensors and its bit in ``amp_fault`` and the modes.

    Attributes
    ----------
    name : str
        ``"A"`` or ``"B"``.
    coils : tuple of int
        Indices into ``cur`` / ``i_ref`` of its x and y coil.
    sensors : tuple of int
        Indices into ``pos`` of its x and y sensor (the sensor next to it).
    bit : int
        Its bit in ``amp_fault`` and in the mode code (the mask of dead bearings).
    """

    name: str
    coils: tuple[int, int]
    sensors: tuple[int, int]
    bit: int


BEARINGS: tuple[Bearing, ...] = (Bearing("A", (0, 2), (0, 2), 1), Bearing("B", (1, 3), (1, 3), 2))

#: Bearing by name.
BEARING: dict[str, Bearing] = {b.name: b for b in BEARINGS}


@dataclass(frozen=True)
class Mode:
    """One operating mode of ``amb_step``; its code is the mask of its dead bearings.

    Attributes
    ----------
    macro : str
        ``NORMAL``, ``FAULT_A``, ``FAULT_B`` or ``OFF`` (``AMB_MODE_<macro>`` in the C).
    code : int
        ``AMB_MODE_*`` value: bit 0 actuator A dead, bit 1 B.
    name : str
        Name in the design, its JSON and the configuration (``normal``, ``fault_A``,
        ``fault_B``; ``off`` has no law).
    doc : str
        One line for the C header and the manifest.
    """

    macro: str
    code: int
    name: str
    doc: str

    @cached_property
    def dead(self) -> tuple[Bearing, ...]:
        """The defective bearings."""
        return tuple(b for b in BEARINGS if self.code & b.bit)

    @cached_property
    def working_bearings(self) -> tuple[Bearing, ...]:
        """The bearings that still act."""
        return tuple(b for b in BEARINGS if not self.code & b.bit)

    @cached_property
    def working(self) -> str:
        """Names of the working bearings: ``"AB"``, ``"B"``, ``"A"`` or ``""``."""
        return "".join(b.name for b in self.working_bearings)

    @cached_property
    def actuators(self) -> tuple[int, ...]:
        """Indices into ``i`` of the driven currents, ascending (x before y of one bearing)."""
        return tuple(sorted(c for b in self.working_bearings for c in b.coils))

    @cached_property
    def integrator_sensors(self) -> tuple[int, ...]:
        """Indices into ``y`` of the signals the integral action acts on: the working bearings'
        own sensors (2020 paper, eq. 39)."""
        return tuple(sorted(s for b in self.working_bearings for s in b.sensors))

    @property
    def has_law(self) -> bool:
        """False for OFF (every reference 0)."""
        return bool(self.working_bearings)

    @property
    def entered_by_switch(self) -> bool:
        """A fault mode: entered from NORMAL by the switchover, never at ``amb_init``."""
        return bool(self.dead) and self.has_law

    @property
    def switched_into(self) -> bool:
        """Entered by a switch whose first references equal the last ones (a fading transfer
        term): a fault mode from NORMAL, NORMAL from a recovery (``AMB_CMD_CLEAR_FAULT``).
        Every mode with a law."""
        return self.has_law


MODES: tuple[Mode, ...] = (
    Mode("NORMAL", 0, "normal", "both actuators work"),
    Mode("FAULT_A", 1, "fault_A", "actuator A defective: bearing B alone (i_xB, i_yB)"),
    Mode("FAULT_B", 2, "fault_B", "actuator B defective: bearing A alone (i_xA, i_yA)"),
    Mode("OFF", 3, "off", "both defective: every reference 0"),
)

#: Mode code by macro name (``manifest.json``'s ``modes``).
MODE_CODES: dict[str, int] = {m.macro: m.code for m in MODES}
#: Mode by code.
MODE_BY_CODE: dict[int, Mode] = {m.code: m for m in MODES}
#: The modes that have a control law (designed, tabulated), by design name, in code order.
LAW_MODES: dict[str, Mode] = {m.name: m for m in MODES if m.has_law}
#: The OFF mode's code.
OFF = MODE_CODES["OFF"]


@dataclass(frozen=True)
class Flag:
    """One bit of ``amb_output_t.flags``."""

    name: str
    mask: int
    doc: str


FLAGS: tuple[Flag, ...] = (
    Flag("SPEED_RANGE", 0x0001, "omega was outside [0, speed.max] and was clamped"),
    Flag(
        "SENSOR_RANGE",
        0x0002,
        "a position was outside +-limits.sensor_range and was clamped (or a value of the "
        "bending filter reached its saturation)",
    ),
    Flag(
        "CURRENT_RANGE",
        0x0004,
        "a measured current was outside +-limits.current_sensor_range and was clamped",
    ),
    Flag("OUTPUT_SAT", 0x0008, "a current reference was saturated at +-limits.current_max"),
    Flag(
        "INTEGRATOR_CLAMP",
        0x0010,
        "anti-windup acted: an integrator was clamped at +-limits.integrator_max or held "
        "because its output is saturated",
    ),
    Flag(
        "FAULT_A_DETECTED",
        0x0020,
        "actuator A is declared defective (latched until amb_init or a recovery by "
        "AMB_CMD_CLEAR_FAULT)",
    ),
    Flag(
        "FAULT_B_DETECTED",
        0x0040,
        "actuator B is declared defective (latched until amb_init or a recovery by "
        "AMB_CMD_CLEAR_FAULT)",
    ),
    Flag(
        "RESIDUAL_A",
        0x0080,
        "the detector holds evidence against a coil of A this period (its current-residual "
        "CUSUM is above 0: accumulating towards a declaration)",
    ),
    Flag("RESIDUAL_B", 0x0100, "the same for a coil of B"),
    # start-up and protection: the ramps and the trips
    Flag(
        "LIFTING",
        0x0200,
        "the lift-off's ramp is in force: the reference runs from the rest position measured "
        "at amb_init (or at AMB_CMD_CLEAR_FAULT in OFF) to the centre",
    ),
    Flag(
        "LANDING",
        0x0400,
        "a landing is in force (AMB_CMD_LAND or a trip): the reference runs to the rest "
        "position of the last lift-off and holds there, then OFF",
    ),
    Flag(
        "TRIP_POSITION",
        0x0800,
        "position trip (latched until a lift-off): the radius at a sensor stayed beyond "
        "fault.trip_fraction of fault.touchdown_clearance for fault.trip_periods periods",
    ),
    Flag(
        "TRIP_VIBRATION",
        0x1000,
        "vibration trip (latched until a lift-off): a sensor plane's low-passed squared orbit "
        "radius exceeded (fault.vibration_level fault.touchdown_clearance)^2",
    ),
    # speed validity (amb_input_t.speed_ok): bits from the top down, apart from the others
    Flag(
        "SPEED_INVALID",
        0x4000,
        "speed_ok is 0 this period: omega is ignored and the last valid speed is held "
        "(speed.validity.hold_time)",
    ),
    Flag(
        "SPEED_FALLBACK",
        0x8000,
        "the mode's fallback gain set, verified over the whole speed range, is in force: the "
        "speed has been invalid longer than the hold time, or no valid speed since amb_init",
    ),
)

FLAG_MASK: dict[str, int] = {f.name: f.mask for f in FLAGS}

#: Groups of flags the firmware tests at once (``AMB_FLAG_<name>`` in the C, the bits' OR):
#: the trips, each of which starts a landing and a snapshot of the shell's event log.
FLAG_GROUPS: dict[str, tuple[str, ...]] = {"TRIPS": ("TRIP_POSITION", "TRIP_VIBRATION")}


@dataclass(frozen=True)
class Command:
    """One bit of ``amb_input_t.command`` (``AMB_CMD_<name>`` in the C)."""

    name: str
    mask: int
    doc: str


COMMANDS: tuple[Command, ...] = (
    Command(
        "CLEAR_FAULT",
        0x0001,
        "leave a fault mode, or OFF, for NORMAL once the amplifiers report no fault: from "
        "FAULT_A/FAULT_B after the repaired coils carried a probe current, from OFF by a "
        "ramped lift-off",
    ),
    Command(
        "LAND",
        0x0002,
        "lower the rotor onto the retainer bearing with a ramped reference (to the rest "
        "position measured at the last lift-off, over fault.landing_time), then OFF",
    ),
)

COMMAND_MASK: dict[str, int] = {c.name: c.mask for c in COMMANDS}
