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
  exact arithmetic of the C, which :mod:`amb_codegen.law.intmodel` runs;
* its **operation count** per row (:mod:`amb_codegen.law.cycles`);
* its **C**: one template fragment (``templates/_term_<kind>.j2``) with the macros ``acc``,
  ``after`` and ``switch``, fed by :meth:`Term.row_context`.

Adding an element to the law is one :class:`Term` subclass, one template fragment and its place
in :func:`describe`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import NDArray

from amb_codegen.design import GAIN_UNITS
from amb_codegen.interface import CURRENTS, SENSORS, Mode
from amb_codegen.quantize.arith import decay, rshr, sat

Array = NDArray[np.float64]
#: A linear block ``(A, B, C, D)`` batched over L loops: shapes (L, n, n), (L, n, 4), (L, nu, n),
#: (L, nu, 4).
Linear = tuple[Array, Array, Array, Array]


class IntLimits(Protocol):
    """The fixed-point constants the integer view needs (:class:`amb_codegen.quantize.Limits`)."""

    @property
    def frac_bits(self) -> int:
        """Fraction bits of the law's format."""

    @property
    def s_max(self) -> int:
        """Integrator clamp."""

    @property
    def transfer_shift(self) -> int:
        """Decay shift of the transfer."""

    @property
    def transfer_max(self) -> int:
        """Transfer clamp."""


def ops(**counts: int) -> Counter[str]:
    """An operation count (see :data:`amb_codegen.law.cycles.OP_CYCLES` for the classes)."""
    return Counter(counts)


#: One rounding right shift by a constant (amb_rshr64): add the half, shift.
RSHR_CONST = ops(add64=1, shift64=1)
#: amb_dot4: four widening products and their sum, eight loads.
DOT4 = ops(mul=4, add64=3, move=8)
#: Saturation of one value with its flag (amb_sat64 / amb_clamp32).
CLAMP = ops(select=3, alu=1, move=2)


@dataclass(frozen=True)
class StateVar:
    """One array of the controller's static state that a term owns (``amb_st.<name>``)."""

    name: str
    count: int
    doc: str


@dataclass
class RowEval:
    """The integer view's working set while one row of one period is evaluated.

    ``g`` is the gain set in force, ``offsets`` the index in ``g`` of each block's entries of
    this row, ``shifts`` each block's rounding shift into the law's format, ``sig`` the period's
    signals (``y`` clamped positions, ``dy`` their difference), ``state`` the controller's
    state arrays by :class:`StateVar` name.
    """

    g: Sequence[int]
    offsets: Mapping[str, int]
    shifts: Mapping[str, int]
    sig: Mapping[str, Sequence[int]]
    state: dict[str, list[int]]
    lim: IntLimits
    law: ModeLaw
    row: int
    coil: int


@dataclass(frozen=True)
class Term:
    """One additive element of the law of every row (base class: contributes nothing)."""

    #: Short name (C comments, operation tables).
    kind: ClassVar[str] = ""
    #: The gain block in the table and the attribute of
    #: :class:`amb_codegen.design.ModeSchedule` holding its designed gains; None: no table entry.
    block: ClassVar[str | None] = None
    #: The template fragment that writes this term's C.
    fragment: ClassVar[str] = ""
    #: The state arrays it owns.
    state: ClassVar[tuple[StateVar, ...]] = ()

    # -- gain block -----------------------------------------------------------------------
    @property
    def unit(self) -> str:
        """Unit of the designed gain block (:data:`amb_codegen.design.GAIN_UNITS`)."""
        return GAIN_UNITS[self.block] if self.block is not None else ""

    def columns(self, law: ModeLaw) -> tuple[int, ...]:
        """Indices into ``y`` that the block multiplies (one table entry each per row)."""
        return ()

    def table_scale(self, Ts: float) -> float:
        """Table gain per designed gain (the D block holds ``D / Ts``)."""
        return 1.0

    def input_factor(self) -> int:
        """Largest |input| of the block's dot product in units of the position range."""
        return 1

    # -- linear view ----------------------------------------------------------------------
    def n_states(self, law: ModeLaw) -> int:
        """Dimension of the term's state in the linear view."""
        return 0

    def linear(self, law: ModeLaw, gains: Array | None, Ts: float, loops: int) -> Linear:
        """The term as a linear block over ``loops`` loops (designed gains, SI units)."""
        n, nu = self.n_states(law), law.rows
        return (
            np.zeros((loops, n, n)),
            np.zeros((loops, n, 4)),
            np.zeros((loops, nu, n)),
            np.zeros((loops, nu, 4)),
        )

    # -- integer view ---------------------------------------------------------------------
    def int_acc(self, c: RowEval, acc: int) -> int:
        """The accumulator after this term's contribution (and its state advanced if it
        does not depend on the output)."""
        return acc

    def int_after(self, c: RowEval, hi: bool, lo: bool, flags: Mapping[str, int]) -> int:
        """State update once the output is known (``hi``/``lo``: it saturated); flag bits."""
        return 0

    def int_switch(self, c: RowEval, acc: int, old: Mapping[str, Sequence[int]]) -> int:
        """The switchover into this mode: hand over the state (``old``: the state before
        the switch) and return the first accumulator without the transfer."""
        return self.int_contribution(c, acc)

    def int_contribution(self, c: RowEval, acc: int) -> int:
        """The pure contribution to the accumulator (no state change)."""
        return acc

    def int_prepare(
        self, state: dict[str, list[int]], sig: dict[str, list[int]], first: bool
    ) -> None:
        """Once per period before the law, whatever the mode: add the term's signals to
        ``sig`` (which holds ``y``, the clamped positions)."""

    def int_commit(self, state: dict[str, list[int]], sig: Mapping[str, Sequence[int]]) -> None:
        """Once per period after the law, whatever the mode: update the term's history."""

    # -- operation count ------------------------------------------------------------------
    def row_ops(self, law: ModeLaw) -> Counter[str]:
        """Operations per row and period."""
        return Counter()

    def period_ops(self) -> Counter[str]:
        """Operations of :meth:`int_prepare` and :meth:`int_commit` per period."""
        return Counter()

    def switch_ops(self, law: ModeLaw) -> Counter[str]:
        """Operations per row of the switchover period's handover."""
        return Counter()

    # -- C --------------------------------------------------------------------------------
    def row_context(self, law: ModeLaw, r: int) -> dict[str, Any]:
        """What the fragment prints for row ``r`` (indices, ready-made; the render stage adds
        the block's rounding ``shift``)."""
        return {}


# ---------------------------------------------------------------------------------------------
# The terms of the firmware's law
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Proportional(Term):
    """``P y``: the proportional gain on the four sensor signals [A/m]."""

    kind: ClassVar[str] = "P"
    block: ClassVar[str | None] = "P"
    fragment: ClassVar[str] = "_term_proportional.j2"

    def columns(self, law: ModeLaw) -> tuple[int, ...]:
        return (0, 1, 2, 3)

    def linear(self, law: ModeLaw, gains: Array | None, Ts: float, loops: int) -> Linear:
        A, B, C, D = super().linear(law, gains, Ts, loops)
        assert gains is not None
        return A, B, C, D + gains

    def int_contribution(self, c: RowEval, acc: int) -> int:
        o, y = c.offsets["P"], c.sig["y"]
        g = c.g
        dot = g[o] * y[0] + g[o + 1] * y[1] + g[o + 2] * y[2] + g[o + 3] * y[3]
        return acc + rshr(dot, c.shifts["P"])

    def int_acc(self, c: RowEval, acc: int) -> int:
        return self.int_contribution(c, acc)

    def row_ops(self, law: ModeLaw) -> Counter[str]:
        return DOT4 + RSHR_CONST

    def switch_ops(self, law: ModeLaw) -> Counter[str]:
        return DOT4 + RSHR_CONST

    def row_context(self, law: ModeLaw, r: int) -> dict[str, Any]:
        return {"g": law.offset("P", r)}


@dataclass(frozen=True)
class Difference(Term):
    """``(D/Ts) (y_k - y_k-1)``: the derivative as a backward difference [A s/m].

    Owns the sensor history ``y_prev`` (in the linear view a state of four delays).
    """

    kind: ClassVar[str] = "D"
    block: ClassVar[str | None] = "D"
    fragment: ClassVar[str] = "_term_difference.j2"
    state: ClassVar[tuple[StateVar, ...]] = (
        StateVar("y_prev", 4, "clamped positions of the last period [nm]"),
    )

    def columns(self, law: ModeLaw) -> tuple[int, ...]:
        return (0, 1, 2, 3)

    def table_scale(self, Ts: float) -> float:
        return 1.0 / Ts

    def input_factor(self) -> int:
        return 2

    def n_states(self, law: ModeLaw) -> int:
        return 4

    def linear(self, law: ModeLaw, gains: Array | None, Ts: float, loops: int) -> Linear:
        A, B, C, D = super().linear(law, gains, Ts, loops)
        assert gains is not None
        B[:] = np.eye(4)
        return A, B, C - gains / Ts, D + gains / Ts

    def int_prepare(
        self, state: dict[str, list[int]], sig: dict[str, list[int]], first: bool
    ) -> None:
        y, y_prev = sig["y"], state["y_prev"]
        if first:  # no derivative kick in the first period after amb_init
            y_prev[:] = y
        sig["dy"] = [y[k] - y_prev[k] for k in range(4)]

    def int_commit(self, state: dict[str, list[int]], sig: Mapping[str, Sequence[int]]) -> None:
        state["y_prev"][:] = sig["y"]

    def period_ops(self) -> Counter[str]:
        # per sensor: seed y_prev in the first period (select, load, store), the difference
        # and its store, and the history's store at the end
        return ops(move=4 * 4, select=4, alu=4)

    def int_contribution(self, c: RowEval, acc: int) -> int:
        o, dy = c.offsets["D"], c.sig["dy"]
        g = c.g
        dot = g[o] * dy[0] + g[o + 1] * dy[1] + g[o + 2] * dy[2] + g[o + 3] * dy[3]
        return acc + rshr(dot, c.shifts["D"])

    def int_acc(self, c: RowEval, acc: int) -> int:
        return self.int_contribution(c, acc)

    def row_ops(self, law: ModeLaw) -> Counter[str]:
        return DOT4 + RSHR_CONST + ops(add64=1)

    def switch_ops(self, law: ModeLaw) -> Counter[str]:
        return DOT4 + RSHR_CONST + ops(add64=1)

    def row_context(self, law: ModeLaw, r: int) -> dict[str, Any]:
        return {"g": law.offset("D", r)}


@dataclass(frozen=True)
class Integrator(Term):
    """``s``: the integral action on the mode's integrator sensors, ``s += I (-y_int)`` each
    period after the output (gain before the sum, so a gain change never kicks the output),
    with conditional integration: no step that drives a saturated reference further out.
    ``I`` is the gain per period [A/m per period]."""

    kind: ClassVar[str] = "I"
    block: ClassVar[str | None] = "I"
    fragment: ClassVar[str] = "_term_integrator.j2"
    state: ClassVar[tuple[StateVar, ...]] = (
        StateVar("s", 4, "integrators of the mode's rows [uA, AMB_FRAC_BITS fraction bits]"),
    )

    def columns(self, law: ModeLaw) -> tuple[int, ...]:
        return law.mode.integrator_sensors

    def n_states(self, law: ModeLaw) -> int:
        return law.rows

    def linear(self, law: ModeLaw, gains: Array | None, Ts: float, loops: int) -> Linear:
        A, B, C, D = super().linear(law, gains, Ts, loops)
        assert gains is not None
        E = np.eye(4)[list(law.mode.integrator_sensors)]
        A[:] = np.eye(law.rows)
        B[:] = -(gains @ E)
        C[:] = np.eye(law.rows)
        return A, B, C, D

    def int_contribution(self, c: RowEval, acc: int) -> int:
        return acc + c.state["s"][c.row]

    def int_acc(self, c: RowEval, acc: int) -> int:
        return self.int_contribution(c, acc)

    def int_after(self, c: RowEval, hi: bool, lo: bool, flags: Mapping[str, int]) -> int:
        o, y = c.offsets["I"], c.sig["y"]
        dot = 0
        for k, sensor in enumerate(self.columns(c.law)):
            dot += c.g[o + k] * y[sensor]
        ds = rshr(-dot, c.shifts["I"])
        s = c.state["s"]
        if (hi and ds < 0) or (lo and ds > 0):
            return flags["INTEGRATOR_CLAMP"]
        v = s[c.row] + ds
        s[c.row] = sat(v, c.lim.s_max)
        return flags["INTEGRATOR_CLAMP"] if s[c.row] != v else 0

    def int_switch(self, c: RowEval, acc: int, old: Mapping[str, Sequence[int]]) -> int:
        # each row keeps the integrator of its coil (the static-load estimate)
        c.state["s"][c.row] = old["s"][c.coil]
        return self.int_contribution(c, acc)

    def row_ops(self, law: ModeLaw) -> Counter[str]:
        n = len(law.mode.integrator_sensors)
        idot = ops(mul=n, add64=n - 1, move=2 * n)
        ds = ops(add64=1) + RSHR_CONST + ops(select=4, alu=3) + ops(add64=1) + CLAMP
        return ops(add64=1) + idot + ds + ops(select=2, alu=1, move=2)

    def switch_ops(self, law: ModeLaw) -> Counter[str]:
        return ops(move=4, add64=1)

    def row_context(self, law: ModeLaw, r: int) -> dict[str, Any]:
        base = law.offset("I", r)
        return {
            "index": r,
            "coil": law.mode.actuators[r],
            "products": [{"g": base + k, "y": s} for k, s in enumerate(self.columns(law))],
        }


@dataclass(frozen=True)
class Transfer(Term):
    """``x``: the switchover transfer of a fault mode. At the switch it makes the first
    reference equal the last one (clamped at 2 current_max); it then fades,
    ``x -= x / 2^n`` (rounded) each period and exactly 0 once ``|x| < 2^n``, with the time
    constant ``fault.transfer_time``.

    It is not driven by the sensors and is 0 outside the switch transient, so its linear view
    is empty: the verified loop is the law's steady form.
    """

    kind: ClassVar[str] = "transfer"
    fragment: ClassVar[str] = "_term_transfer.j2"
    state: ClassVar[tuple[StateVar, ...]] = (
        StateVar("x", 4, "switchover transfer of the mode's rows [uA], fading to 0"),
    )

    def int_contribution(self, c: RowEval, acc: int) -> int:
        return acc + (c.state["x"][c.row] << c.lim.frac_bits)

    def int_acc(self, c: RowEval, acc: int) -> int:
        acc = self.int_contribution(c, acc)
        x = c.state["x"]
        x[c.row] = decay(x[c.row], c.lim.transfer_shift)
        return acc

    def int_switch(self, c: RowEval, acc: int, old: Mapping[str, Sequence[int]]) -> int:
        u = rshr(-acc, c.lim.frac_bits)
        c.state["x"][c.row] = sat(u - old["ref"][c.coil], c.lim.transfer_max)
        return acc

    def row_ops(self, law: ModeLaw) -> Counter[str]:
        transfer = ops(shift64=1, add64=1, move=1)
        fade = ops(select=3, alu=1, add64=1, move=2) + RSHR_CONST
        return transfer + fade

    def switch_ops(self, law: ModeLaw) -> Counter[str]:
        return ops(add64=1, select=2) + RSHR_CONST

    def row_context(self, law: ModeLaw, r: int) -> dict[str, Any]:
        return {"index": r, "coil": law.mode.actuators[r]}


# ---------------------------------------------------------------------------------------------
# The law of one mode
# ---------------------------------------------------------------------------------------------
#: Operations of one row's output: negate, rounding shift into uA, saturation with its flag.
OUTPUT_OPS = ops(add64=1) + RSHR_CONST + CLAMP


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

    @property
    def rows(self) -> int:
        """Driven currents."""
        return len(self.mode.actuators)

    @property
    def blocks(self) -> tuple[Term, ...]:
        """The terms with a gain block, in table order."""
        return tuple(t for t in self.terms if t.block is not None)

    def width(self, block: str) -> int:
        """Entries of ``block`` per row."""
        return len(self._term(block).columns(self))

    def offset(self, block: str, r: int = 0) -> int:
        """Index in a gain set of row ``r``'s first entry of ``block`` (blocks row-major, in
        :attr:`blocks` order)."""
        off = 0
        for t in self.blocks:
            if t.block == block:
                return off + r * len(t.columns(self))
            off += self.rows * len(t.columns(self))
        raise KeyError(block)

    @property
    def stride(self) -> int:
        """int32 entries per gain set."""
        return sum(self.rows * len(t.columns(self)) for t in self.blocks)

    def _term(self, block: str) -> Term:
        return next(t for t in self.blocks if t.block == block)

    @property
    def state_vars(self) -> tuple[StateVar, ...]:
        """Every state array of the terms."""
        return tuple(v for t in self.terms for v in t.state)

    def has(self, kind: type[Term]) -> bool:
        """True when the law has a term of type ``kind``."""
        return any(isinstance(t, kind) for t in self.terms)

    def row_names(self) -> tuple[str, ...]:
        """The driven currents' names."""
        return tuple(CURRENTS[a] for a in self.mode.actuators)

    def column_names(self, block: str) -> tuple[str, ...]:
        """The sensors ``block`` multiplies."""
        return tuple(SENSORS[s] for s in self._term(block).columns(self))

    # -- views ----------------------------------------------------------------------------
    def row_ops(self) -> Counter[str]:
        """Operations of one row per period: every term and the output."""
        c = OUTPUT_OPS.copy()
        for t in self.terms:
            c += t.row_ops(self)
        return c

    def switch_ops(self) -> Counter[str]:
        """Operations of one row's handover in the switchover period."""
        c: Counter[str] = Counter()
        for t in self.terms:
            c += t.switch_ops(self)
        return c

    def n_states(self) -> int:
        """Dimension of the controller's state in the linear view."""
        return sum(t.n_states(self) for t in self.terms)


def describe(mode: Mode, terms: Sequence[Term] | None = None) -> ModeLaw:
    """The firmware's law of ``mode``: P, backward-difference D, integrators; a fault mode
    (entered by the switchover) adds the fading transfer.

    ``terms`` replaces the standard terms (tests describe variants of the law this way).
    """
    if terms is None:
        std: list[Term] = [Proportional(), Difference(), Integrator()]
        if mode.entered_by_switch:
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
