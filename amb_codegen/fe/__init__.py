"""Bending modes from a finite-element rotor: the configuration's ``[[bending]]`` entries.

:mod:`.freefree` takes a free-free rotor's FE matrices as plain arrays and returns its rigid
properties and bending modes; :mod:`.entries` reads the modes at the AMB planes and writes the
TOML; :mod:`.source` gets the arrays of a rotor saved by ROSS through :mod:`.ross_rotor`, run
in a child process (the only module that imports ROSS, the optional extra ``[ross]``; nothing
imports it). ``amb-codegen bending`` wires them.
"""

from __future__ import annotations

from amb_codegen.fe.entries import (
    DEFAULT_DAMPING,
    PLANE_KEYS,
    Conversion,
    Planes,
    compare,
    convert,
    describe,
    toml_text,
)
from amb_codegen.fe.freefree import FreeFree, Mode, ModelError, Plane, Rigid, modes, plane, rigid
from amb_codegen.fe.source import MissingExtra, read_ross

__all__ = [
    "DEFAULT_DAMPING",
    "PLANE_KEYS",
    "Conversion",
    "FreeFree",
    "MissingExtra",
    "Mode",
    "ModelError",
    "Plane",
    "Planes",
    "Rigid",
    "compare",
    "convert",
    "describe",
    "modes",
    "plane",
    "read_ross",
    "rigid",
    "toml_text",
]
