"""The configuration schema: every key declared once.

Each :class:`Key` holds the key's kind and range (a :class:`~amb_codegen.config.checks.Check`:
validation, conversion, type, range text), unit, default and one line of help. From
:data:`SCHEMA` the loader validates and builds the frozen dataclasses
(:mod:`amb_codegen.config.load`), ``amb-codegen init`` writes the commented default file
(:mod:`amb_codegen.config.text`) and the README's configuration reference is generated
(:mod:`amb_codegen.admit.reference`). The rules that involve several keys or the target are
:data:`amb_codegen.admit.rules.RULES`.

The TOML sections are the dotted names (``bearing.A``, ``design.fault``, ...). They are
declared by group: the machine (:mod:`.schema_machine`), the design and its verification
(:mod:`.schema_design`), the operating envelope (:mod:`.schema_envelope`) and the signal chain
(:mod:`.schema_signals`), with the vocabulary (:class:`Key`, :class:`Section`) in :mod:`.keys`.
"""

from __future__ import annotations

from amb_codegen.config.keys import Key, Section
from amb_codegen.config.schema_design import DESIGN, GRID_FACTOR_MAX
from amb_codegen.config.schema_envelope import ENVELOPE
from amb_codegen.config.schema_machine import (
    INERTIA_MAX,
    KI_MAX,
    MACHINE,
    MASS_MAX,
    POSITION_MAX,
)
from amb_codegen.config.schema_signals import SIGNALS

__all__ = [
    "GRID_FACTOR_MAX",
    "HEADER",
    "INERTIA_MAX",
    "KI_MAX",
    "MASS_MAX",
    "POSITION_MAX",
    "SCHEMA",
    "Key",
    "Section",
]

#: The header of the default configuration file.
HEADER = """\
amb-codegen configuration: the radial system of a 5-DOF AMB rotor (a turbomolecular pump).
Physical data: Hutterer, Wimmer, Schroedl, IEEE/ASME Trans. Mechatronics 2020, Table I,
with bearing A's negative stiffness 20 % higher in x than in y (anisotropic, paper Sec. VI-B).
Units are SI throughout. Positions are axial coordinates measured from the rotor's centre of
gravity (COG). Every key outside [rotor], [bearing.*], [sensor.*], [speed] and [sampling]
may be omitted: its default is shown here."""

#: section -> its keys, in the order of the file and of :class:`Config`'s fields.
SCHEMA: dict[str, Section] = {**MACHINE, **DESIGN, **ENVELOPE, **SIGNALS}
