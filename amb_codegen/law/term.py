"""One element of the law of ``amb_step`` (:class:`Term`) and what its views share.

A term is an additive contribution to every row's accumulator, or (:attr:`Term.series`) a
series element on the four sensor signals that the additive terms then read (a prefilter: the
bending filter, :mod:`.bending`); :mod:`.terms` defines the firmware's additive terms and
:mod:`.description` puts them together per mode (:class:`ModeLaw`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from amb_codegen.law.description import ModeLaw

Array = NDArray[np.float64]

#: Units of the sensor-coordinate gain blocks. ``I`` is per period: the integrator adds ``I e``
#: once every ``Ts`` (``s_{k+1} = s_k + I e_k``), so ``I / Ts`` is the gain in A/(m s).
GAIN_UNITS: dict[str, str] = {"P": "A/m", "D": "A s/m", "I": "A/m per period"}
#: A linear block ``(A, B, C, D)`` batched over L loops: shapes (L, n, n), (L, n, 4), (L, nu, n),
#: (L, nu, 4).
Linear = tuple[Array, Array, Array, Array]


class IntLimits(Protocol):
    """The fixed-point constants the integer view needs (:class:`amb_codegen.quantize.Limits`)."""

    @property
    def frac_bits(self) -> int:
        """Fraction bits of the integrators' format."""

    @property
    def s_max(self) -> int:
        """Integrator clamp."""

    @property
    def transfer_shift(self) -> int:
        """Decay shift of the transfer."""

    @property
    def transfer_max(self) -> int:
        """Transfer clamp."""

    @property
    def pos_max(self) -> int:
        """Position range [nm]."""

    @property
    def iref_max(self) -> int:
        """Reference saturation [uA]."""


#: The integer gain blocks of one mode: block -> speeds x rows x columns.
IntBlocks = Mapping[str, Sequence[Sequence[Sequence[int]]]]


@dataclass(frozen=True)
class BoundContext:
    """What the terms' proven bounds are computed from (quantization: the integer gain blocks,
    each block's rounding shift, the limits)."""

    ints: IntBlocks
    shifts: Mapping[str, int]
    lim: IntLimits

    def raw_dot_bound(self, block: str, in_max: int) -> int:
        """Bound of ``|dot|`` (int64) of ``block``'s rows with inputs up to ``in_max``."""
        return max(sum(abs(v) for v in row) for s in self.ints[block] for row in s) * in_max

    def dot_bound(self, block: str, in_max: int) -> int:
        """Bound of ``|rshr(dot, shift)|`` of ``block``'s rows with inputs up to ``in_max``."""
        dot = self.raw_dot_bound(block, in_max)
        return ((dot + (1 << self.shifts[block]) // 2) >> self.shifts[block]) + 1


#: One proven bound: what, the largest value, its limit.
BoundSpec = tuple[str, int, int]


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
    this row, ``shifts`` each block's rounding shift (into uA; I into the integrators' format),
    ``sig`` the period's signals (``y`` clamped positions, ``dy`` their difference), ``state``
    the controller's state arrays by :class:`StateVar` name.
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
    #: The per-period signals it computes from ``y`` (``dy``), four entries each.
    signals: ClassVar[tuple[str, ...]] = ()
    #: Its block's dot product joins the row's one int64 sum of products, which the row rounds
    #: once into whole uA (P and D: :meth:`int_dot`); otherwise the term adds to the int32
    #: accumulator itself (:meth:`int_contribution`).
    summed: ClassVar[bool] = False
    #: The C array its block multiplies (``y``, ``dy``, ``amb_st.df``).
    c_input: ClassVar[str] = "y"
    #: The state arrays it owns.
    state: ClassVar[tuple[StateVar, ...]] = ()
    #: A series element on the sensor signals (a prefilter) instead of an additive one: its
    #: linear view maps the four positions to the four signals every additive term reads
    #: (:func:`amb_codegen.law.statespace.controller` composes it in series), its integer view
    #: is :meth:`int_filter`, its C the fragment's ``filter`` macro.
    series: ClassVar[bool] = False

    # -- gain block -----------------------------------------------------------------------
    @property
    def unit(self) -> str:
        """Unit of the designed gain block (:data:`GAIN_UNITS`)."""
        return GAIN_UNITS[self.block] if self.block is not None else ""

    def columns(self, law: ModeLaw) -> tuple[int, ...]:
        """Indices into ``y`` that the block multiplies (one table entry each per row)."""
        return ()

    def column_label(self, sensor: str) -> str:
        """How a table comment names the input of one column (the sensor's name)."""
        return sensor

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

    def target_frac(self, frac: int) -> int:
        """Fraction bits of the format the block's dot product is rounded into: whole uA for
        a summed block, the integrators' ``frac`` otherwise."""
        return 0 if self.summed else frac

    # -- integer view ---------------------------------------------------------------------
    def int_dot(self, c: RowEval) -> int:
        """A summed term's dot product (int64, in its block's Q format); 0 otherwise."""
        return 0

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

    # -- proven bounds (quantization) -----------------------------------------------------
    #: The term's symbol in the accumulator's bound (``|P + D + s + x|``).
    symbol: ClassVar[str] = ""
    #: The term in the law's formula (``P y``), with its state update if it has one.
    formula: ClassVar[str] = ""
    update: ClassVar[str] = ""

    def acc_bound(self, law: ModeLaw, c: BoundContext) -> int:
        """Largest ``|contribution|``: a summed term's to the row's int64 sum of products (its
        dot product, inputs up to :meth:`input_factor` times the position range), any other
        term's to the int32 accumulator [uA]."""
        if self.block is None:
            return 0
        return c.raw_dot_bound(self.block, self.input_factor() * c.lim.pos_max)

    def own_bounds(self, law: ModeLaw, c: BoundContext, acc_others: int) -> tuple[BoundSpec, ...]:
        """Further bounds of the term's own arithmetic (``acc_others``: the bound of the
        int32 accumulator without this term's contribution [uA])."""
        return ()

    def int_prepare(
        self, state: dict[str, list[int]], sig: dict[str, list[int]], first: bool
    ) -> None:
        """Once per period before the law, whatever the mode: add the term's signals to
        ``sig`` (which holds ``y``, the clamped positions) and update the term's history (the
        law reads only the signals)."""

    def int_filter(
        self,
        state: dict[str, list[int]],
        sig: dict[str, list[int]],
        first: bool,
        mode: int = 0,
        omega: int = 0,
        speed_ok: int = 1,
        idx: int = 0,
    ) -> bool:
        """A series term: once per period, before every :meth:`int_prepare`, replace
        ``sig["y"]`` (in place) by the filtered positions (``mode``: the mode in force at the
        period's start; ``omega`` the clamped speed [mrad/s], ``speed_ok`` its validity,
        ``idx`` the scheduler's table index of the last sample); whether a value saturated."""
        return False

    def constants(self) -> tuple[tuple[str, str, str], ...]:
        """The term's ``amb_config.h`` constants: name, C literal, comment (ready-made)."""
        return ()

    # -- C --------------------------------------------------------------------------------
    def row_context(self, law: ModeLaw, r: int) -> dict[str, Any]:
        """What the fragment prints for row ``r`` (indices, ready-made; the render stage adds
        the block's rounding ``shift`` and the row's ``products``: gain expression and input
        index of every stored entry, :func:`amb_codegen.emit.render.gain_expr`)."""
        return {}
