"""The generated C's interface: structure fields, their scalings, modes and flag bits.

The one description of ``amb_controller.h``'s types (CONTRACT section 3). The templates, the
``manifest.json`` writer and the integer model (:mod:`amb_codegen.law.intmodel`) all read it, so a
field, a scale or a flag exists in exactly one place. Conversions between physical values and
raw integers live in :mod:`amb_codegen.quantize`.
"""

from __future__ import annotations

from dataclasses import dataclass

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
)

OUTPUT_FIELDS: tuple[Field, ...] = (
    Field("i_ref", "int32_t", 4, CUR_PER_A, "A", "current references i_xA, i_xB, i_yA, i_yB [uA]"),
    Field("mode", "uint16_t", 1, 0, "", "AMB_MODE_*"),
    Field("flags", "uint16_t", 1, 0, "", "AMB_FLAG_* bits of this period"),
)

#: Names of the four entries of ``pos`` (sensors) and of ``cur`` / ``i_ref`` (coils), in order.
SENSORS: tuple[str, ...] = ("x_seA", "x_seB", "y_seA", "y_seB")
CURRENTS: tuple[str, ...] = ("i_xA", "i_xB", "i_yA", "i_yB")

#: Mode codes (CONTRACT section 3). The code of a mode equals its mask of dead bearings
#: (bit 0 A, bit 1 B), which the C uses.
MODES: dict[str, int] = {"NORMAL": 0, "FAULT_A": 1, "FAULT_B": 2, "OFF": 3}

#: Design mode name -> mode code.
MODE_OF_DESIGN: dict[str, int] = {"normal": 0, "fault_A": 1, "fault_B": 2}

#: Indices into ``i = [i_xA, i_xB, i_yA, i_yB]`` of each bearing's coils, bit of its fault.
BEARINGS: tuple[tuple[str, tuple[int, int], int], ...] = (("A", (0, 2), 1), ("B", (1, 3), 2))


@dataclass(frozen=True)
class Flag:
    """One bit of ``amb_output_t.flags``."""

    name: str
    mask: int
    doc: str


FLAGS: tuple[Flag, ...] = (
    Flag("SPEED_RANGE", 0x0001, "omega was outside [0, speed.max] and was clamped"),
    Flag("SENSOR_RANGE", 0x0002, "a position was outside +-limits.sensor_range and was clamped"),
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
    Flag("FAULT_A_DETECTED", 0x0020, "actuator A is declared defective (latched until amb_init)"),
    Flag("FAULT_B_DETECTED", 0x0040, "actuator B is declared defective (latched until amb_init)"),
    Flag(
        "RESIDUAL_A",
        0x0080,
        "a coil of A deviates from its reference by more than fault.residual_threshold this "
        "period (the detector is counting)",
    ),
    Flag("RESIDUAL_B", 0x0100, "the same for a coil of B"),
)

FLAG_MASK: dict[str, int] = {f.name: f.mask for f in FLAGS}
