"""The law of ``amb_step``, described once per mode: its terms and what each one computes.

A mode's law drives ``rows`` current references (the mode's actuators). For every row ``r`` one
period computes, in the raw units of the C interface (positions nm, currents uA)::

    acc_r = sum over the terms of their contribution     (int64, uA with F fraction bits)
    i_ref[coil_r] = sat(-acc_r / 2^F, current_max)
    then each term advances its state (the integrator by conditional integration)

:class:`ModeLaw` lists the terms of one mode; each :class:`Term` is the one owner of its
element of the law and gives every view of it:

* its gain block in the table (name, the sensors it multiplies, its unit and scale);
* its **linear** view: a state-space block ``xi+ = A xi + B y``, ``c = C xi + D y``, batched over
  loops, from which :mod:`amb_codegen.law.statespace` assembles the controller, the closed
  loop the verification judges and the frequency response the report draws;
* its **integer** view: what it adds to the accumulator and how it updates its state, in the
  exact arithmetic of the C, which :mod:`amb_codegen.host.intmodel` runs;
* its **C**: one template fragment (``templates/_term_<kind>.j2``) with the macros ``acc``,
  ``after`` and ``switch`` of a row, fed by :meth:`Term.row_context`, ``locals`` and
  ``finish`` of a mode's law function (its declarations, its flags tested once), ``prime``
  and ``prepare`` of a sensor (the first period's history, the period's signals) and
  ``helpers`` (its inline functions).

Adding an element to the law is one :class:`Term` subclass, one template fragment and its place
in :func:`describe`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

from amb_codegen.interface import SENSORS, Mode
from amb_codegen.law.term import StateVar, Term
from amb_codegen.law.terms import (
    Difference,
    FilteredDifference,
    Integrator,
    Proportional,
    Transfer,
)

__all__ = [
    "Difference",
    "FilteredDifference",
    "Integrator",
    "ModeLaw",
    "Proportional",
    "Transfer",
    "describe",
    "state_vars",
]


@dataclass(frozen=True)
class ModeLaw:
    """The law of one mode: which currents it drives and the terms every row sums.

    Attributes
    ----------
    mode : Mode
        The mode (its actuators are the rows, its integrator sensors the I block's columns).
    terms : tuple of Term
        The additive elements, in the order the accumulator sums them.
    """

    mode: Mode
    terms: tuple[Term, ...]

    @cached_property
    def rows(self) -> int:
        """Driven currents."""
        return len(self.mode.actuators)

    @cached_property
    def blocks(self) -> tuple[Term, ...]:
        """The terms with a gain block, in table order."""
        return tuple(t for t in self.terms if t.block is not None)

    def width(self, block: str) -> int:
        """Entries of ``block`` per row."""
        return self._layout[block][1]

    def offset(self, block: str, r: int = 0) -> int:
        """Index in a gain set of row ``r``'s first entry of ``block`` (blocks row-major, in
        :attr:`blocks` order)."""
        first, width = self._layout[block]
        return first + r * width

    @cached_property
    def _layout(self) -> dict[str, tuple[int, int]]:
        """Per block: the index of its first entry in a gain set and its entries per row (the
        integer model asks for them every row of every period)."""
        out: dict[str, tuple[int, int]] = {}
        off = 0
        for t in self.blocks:
            width = len(t.columns(self))
            out[str(t.block)] = (off, width)
            off += self.rows * width
        return out

    @property
    def stride(self) -> int:
        """int32 entries per gain set."""
        return sum(self.rows * w for _, w in self._layout.values())

    def _term(self, block: str) -> Term:
        return next(t for t in self.blocks if t.block == block)

    @property
    def state_vars(self) -> tuple[StateVar, ...]:
        """Every state array of the terms."""
        return tuple(v for t in self.terms for v in t.state)

    def column_names(self, block: str) -> tuple[str, ...]:
        """The sensors ``block`` multiplies."""
        return tuple(SENSORS[s] for s in self._term(block).columns(self))

    # -- views ----------------------------------------------------------------------------
    def formula(self) -> str:
        """The law in one line, e.g. ``u = -(P y + D (y_k - y_k-1)/Ts + s), s += I (-y_int)``."""
        acc = " + ".join(t.formula for t in self.terms if t.formula)
        updates = ", ".join(t.update for t in self.terms if t.update)
        return f"u = -({acc})" + (f", {updates}" if updates else "")

    def n_states(self) -> int:
        """Dimension of the controller's state in the linear view."""
        return sum(t.n_states(self) for t in self.terms)


def describe(
    mode: Mode,
    terms: Sequence[Term] | None = None,
    derivative: Term | None = None,
    prefilter: Term | None = None,
) -> ModeLaw:
    """The law of ``mode``: P, the derivative, integrators and the fading transfer of the
    switch into it (a fault mode from NORMAL, NORMAL from a recovery).

    ``derivative`` is the D term (default: the raw backward difference; the firmware's is
    :func:`amb_codegen.quantize.filter.configured`'s). ``prefilter`` is a series term on the
    sensor signals in front of them all (the bending filter, :mod:`.bending`), first.
    ``terms`` replaces the standard terms (tests describe variants of the law this way).
    """
    if terms is None:
        std: list[Term] = [] if prefilter is None else [prefilter]
        std += [Proportional(), derivative or Difference(), Integrator()]
        if mode.switched_into:
            std.append(Transfer())
        terms = std
    return ModeLaw(mode, tuple(terms))


def state_vars(laws: Sequence[ModeLaw]) -> tuple[StateVar, ...]:
    """The union of the laws' state arrays, first occurrence first (``amb_state_t``)."""
    seen: dict[str, StateVar] = {}
    for law in laws:
        for v in law.state_vars:
            seen.setdefault(v.name, v)
    return tuple(seen.values())
