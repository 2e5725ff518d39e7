"""Configuration stage: TOML text -> validated, frozen :class:`Config`.

Every key is declared once, in :data:`SCHEMA` (kind, range, unit, default, help); the loader's
validation and conversion, ``amb-codegen init``'s commented file and the README's reference
are derived from it. The rules that involve several keys or the target are the admission's,
one floor up (:mod:`amb_codegen.admit`, which loads through this package). Errors are
:class:`~amb_codegen.errors.ConfigError` naming the file and the dotted key.

The package is split by job: :mod:`.sections` (the frozen dataclasses and ``Config.digest``),
:mod:`.checks` (value kinds), :mod:`.schema` (:data:`SCHEMA`, assembled from the groups of
sections :mod:`.schema_machine`, :mod:`.schema_design`, :mod:`.schema_envelope` and
:mod:`.schema_signals` in the vocabulary of :mod:`.keys`), :mod:`.load` (TOML reading,
validation, building the dataclasses) and :mod:`.text` (the default file).
Import from here.
"""

from __future__ import annotations

from amb_codegen.config.checks import Check
from amb_codegen.config.keys import Key, Section
from amb_codegen.config.load import load, parse
from amb_codegen.config.schema import SCHEMA
from amb_codegen.config.sections import (
    DEFAULT_NAME,
    Bearing,
    BendingMode,
    BoardConfig,
    Config,
    FaultConfig,
    FaultDesign,
    LimitsConfig,
    NormalDesign,
    Rotor,
    ScheduleConfig,
    SpeedValidity,
    ToleranceConfig,
    UnbalanceRejectionConfig,
    VerifyConfig,
)
from amb_codegen.config.text import default_text
from amb_codegen.errors import ConfigError

__all__ = [
    "DEFAULT_NAME",
    "SCHEMA",
    "Bearing",
    "BendingMode",
    "BoardConfig",
    "Check",
    "Config",
    "ConfigError",
    "FaultConfig",
    "FaultDesign",
    "Key",
    "LimitsConfig",
    "NormalDesign",
    "Rotor",
    "ScheduleConfig",
    "Section",
    "SpeedValidity",
    "ToleranceConfig",
    "UnbalanceRejectionConfig",
    "VerifyConfig",
    "default_text",
    "load",
    "parse",
]
