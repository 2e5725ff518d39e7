"""The schema's vocabulary: a :class:`Key`, a :class:`Section` of keys, the common value kinds.

The sections themselves are declared by group (:mod:`.schema_machine`, :mod:`.schema_design`,
:mod:`.schema_envelope`, :mod:`.schema_signals`) and assembled, in the file's order, into
:data:`amb_codegen.config.schema.SCHEMA`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from amb_codegen.config.checks import Check, number

__all__ = ["ANY_NUMBER", "NONNEGATIVE", "POSITIVE", "Key", "Section"]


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


#: A number > 0.
POSITIVE = number(lambda x: x > 0.0, "> 0")
#: A number >= 0.
NONNEGATIVE = number(lambda x: x >= 0.0, ">= 0")
#: Any finite number.
ANY_NUMBER = number()
