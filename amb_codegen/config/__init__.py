"""Configuration stage: TOML text -> validated, frozen :class:`Config`.

Every key, its type, its default and its check live in :data:`SCHEMA`; nothing is computed
before the whole file has been validated. Errors are :class:`~amb_codegen.errors.ConfigError`
naming the file and the dotted key.

The package is split by job: :mod:`.sections` (the frozen dataclasses and ``Config.digest``),
:mod:`.checks` (the check factories), :mod:`.schema` (:data:`SCHEMA`) and :mod:`.load` (TOML
reading, validation, cross-checks, building the dataclasses). Import from here.
"""

from __future__ import annotations

from ..errors import ConfigError
from .checks import Check
from .load import default_text, load, parse
from .schema import SCHEMA
from .sections import (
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
