"""Configuration stage: TOML text -> validated, frozen :class:`Config`.

Every key, its type, its default and its check live in :data:`SCHEMA`; nothing is computed
before the whole file has been validated. Errors are :class:`~amb_codegen.errors.ConfigError`
naming the file and the dotted key.

The package is split by job: :mod:`.sections` (the frozen dataclasses and ``Config.digest``),
:mod:`.checks` (the check factories), :mod:`.schema` (:data:`SCHEMA`) and :mod:`.load` (TOML
reading, validation, cross-checks, building the dataclasses). Import from here.
"""

from __future__ import annotations

from amb_codegen.config.checks import Check
from amb_codegen.config.load import default_text, load, parse
from amb_codegen.config.schema import SCHEMA
from amb_codegen.config.sections import (
    DEFAULT_NAME,
    Bearing,
    BoardConfig,
    Config,
    FaultConfig,
    FaultDesign,
    LimitsConfig,
    NormalDesign,
    Rotor,
    ScheduleConfig,
    VerifyConfig,
)
from amb_codegen.errors import ConfigError

__all__ = [
    "DEFAULT_NAME",
    "SCHEMA",
    "Bearing",
    "BoardConfig",
    "Check",
    "Config",
    "ConfigError",
    "FaultConfig",
    "FaultDesign",
    "LimitsConfig",
    "NormalDesign",
    "Rotor",
    "ScheduleConfig",
    "VerifyConfig",
    "default_text",
    "load",
    "parse",
]
