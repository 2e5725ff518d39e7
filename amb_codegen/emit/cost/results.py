"""What the cost model answers: the cycles of each path of each mode, or why it cannot.

:class:`IsrCost` holds a :class:`ModeCost` per mode, each with a :class:`PathCost` per path of
:data:`amb_codegen.emit.cost.PATHS`; :class:`CostError` is raised for C it cannot price.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass


class CostError(ValueError):
    """The C cannot be priced (a loop bound that is not a constant, an unknown construct)."""


@dataclass(frozen=True)
class PathCost:
    """One path of one mode: the operations, their cycles, and the cycles per part of the ISR
    (each call the ISR and amb_step make, callees included; ``isr``: entry and exit)."""

    ops: Counter[str]
    cycles: int
    parts: tuple[tuple[str, int], ...]


@dataclass(frozen=True)
class ModeCost:
    """The whole control ISR's worst case in one mode, per path (:data:`PATHS`)."""

    mode: str
    paths: dict[str, PathCost]

    @property
    def worst(self) -> int:
        """The most cycles of any path."""
        return max(p.cycles for p in self.paths.values())


@dataclass(frozen=True)
class IsrCost:
    """The costs of every mode, the ISR's name, every function it reaches, the library
    helpers it calls."""

    isr: str
    modes: tuple[ModeCost, ...]
    reachable: tuple[str, ...]
    helpers: tuple[str, ...]

    @property
    def worst(self) -> int:
        """The most cycles of any mode and path."""
        return max(m.worst for m in self.modes)
