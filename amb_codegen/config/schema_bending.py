"""The keys of one ``[[bending]]`` entry: a bending mode of the rotor (its x and y copies).

``[[bending]]`` is a TOML array of tables, empty by default (a rigid rotor); every entry is
validated against :data:`BENDING` like a section (one-line error naming the file and
``bending[k].key``, ``k`` counted from 1; unknown keys refused) and becomes a
:class:`~amb_codegen.config.sections.BendingMode`.
"""

from __future__ import annotations

from amb_codegen.config.checks import number, vector
from amb_codegen.config.keys import POSITIVE, Key

__all__ = ["BENDING", "BENDING_HELP"]

#: The help line of the array (README, the reference).
BENDING_HELP = "bending modes of the rotor, one entry per mode (x and y copies); empty: rigid"

#: The keys of one entry, in the order of :class:`~amb_codegen.config.sections.BendingMode`.
BENDING: dict[str, Key] = {
    "frequency_hz": Key(
        POSITIVE, "Hz", "natural frequency at standstill (free-free, no bearing)", None, 840.0
    ),
    "damping": Key(
        number(lambda x: 0.0 <= x < 1.0, "in [0, 1)"),
        "",
        "modal (structural) damping ratio",
        0.002,
    ),
    "modal_mass": Key(POSITIVE, "kg", "modal mass the shape values are normalised to", None, 4.5),
    "actuator": Key(
        vector(2, lambda x: True, "finite"),
        "",
        "mode shape at the actuator planes A, B",
        None,
        [1.0027, -1.1051],
    ),
    "sensor": Key(
        vector(2, lambda x: True, "finite"),
        "",
        "mode shape at the sensor planes A, B",
        None,
        [1.7339, -1.2140],
    ),
    "gyroscopic": Key(
        number(lambda x: x >= 0.0, ">= 0"),
        "kg",
        "modal gyroscopic coefficient g: g Omega J q' couples the x and y copies (splits the "
        "forward and backward whirl)",
        0.0,
    ),
}
