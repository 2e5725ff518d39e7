"""Function activations priced once: what every walk of one program and placement shares.

A function's activation costs the same whenever it is entered with the same known arguments,
from the same memory, under the same pins of the functions its walk enters (and records the
same parts when it reaches the same part owners). The 16 walks of
:func:`~amb_codegen.emit.cost.paths.isr_costs` enter most functions many times so (the fixed
arithmetic helpers with constant arguments in every row, the law of a mode on every path);
:class:`Memo` prices each such activation once and hands out its result again.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass

from amb_codegen.emit.cost.facts import Facts
from amb_codegen.emit.cost.memory import Memory
from amb_codegen.emit.cost.values import Value
from amb_codegen.emit.csyntax import Function, Program
from amb_codegen.emit.placement import Placement

#: What an activation's cost depends on in a walk: the pins of the functions it reaches and
#: the part owners among them.
Context = tuple[tuple[tuple[tuple[str, str], int], ...], tuple[str, ...]]
#: What an activation's cost depends on: the function, its known arguments, whether its code
#: runs from flash, and its :data:`Context`.
Key = tuple[
    str,
    frozenset[tuple[str, Value]],
    bool,
    tuple[tuple[tuple[str, str], int], ...],
    tuple[str, ...],
]


@dataclass(frozen=True)
class Activation:
    """One priced activation: its operations and return value, and what its walk recorded
    (the parts of the part owners it reaches, the run-time library helpers it calls)."""

    ops: Counter[str]
    ret: Value
    parts: Counter[str]
    helpers: frozenset[str]


class Memo:
    """The shared state of every walk of ``prog`` placed by ``place``: the program's
    :class:`~amb_codegen.emit.cost.facts.Facts`, its
    :class:`~amb_codegen.emit.cost.memory.Memory` and the activations priced so far."""

    def __init__(self, prog: Program, place: Placement):
        self.prog = prog
        self.place = place
        self.facts = Facts(prog)
        self.memory = Memory(self.facts, place)
        self._done: dict[Key, Activation] = {}
        self._contexts: dict[
            tuple[str, tuple[str, ...], int], tuple[Mapping[tuple[str, str], int], Context]
        ] = {}

    def key(
        self,
        f: Function,
        values: Mapping[str, Value],
        flash: bool,
        pins: Mapping[tuple[str, str], int],
        owners: tuple[str, ...],
    ) -> Key:
        """The key of an activation of ``f`` with the known argument ``values`` in a walk with
        ``pins`` and part ``owners``."""
        return (f.name, frozenset(values.items()), flash, *self._context(f, pins, owners))

    def _context(
        self, f: Function, pins: Mapping[tuple[str, str], int], owners: tuple[str, ...]
    ) -> Context:
        """The :data:`Context` of an activation of ``f``: the pins and part owners of the
        functions its walk may enter (once per function and walk: the walk's ``pins`` are kept
        with it, so that their id is not reused)."""
        at = (f.name, owners, id(pins))
        hit = self._contexts.get(at)
        if hit is None or hit[0] is not pins:
            reach = self.facts.reach(f.name)
            context = (
                tuple(sorted((k, v) for k, v in pins.items() if k[0] in reach)),
                tuple(o for o in owners if o in reach),
            )
            hit = self._contexts[at] = (pins, context)
        return hit[1]

    def get(self, key: Key) -> Activation | None:
        """The activation priced under ``key``, if any."""
        return self._done.get(key)

    def put(self, key: Key, done: Activation) -> None:
        """Remember ``done`` under ``key``."""
        self._done[key] = done
