"""Quantization stage: Q formats from proven bounds and the integer gain tables.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion (the package
docstring describes the number formats). This module chooses every gain block's Q format,
rounds the gain tables, proves the fixed-point bounds (:class:`Bound`) and rejects a
configuration whose numbers do not fit; :func:`quantize` is the stage, :func:`dequantize` reads
the integer tables back as SI gains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design, ModeSchedule
from amb_codegen.errors import DesignRejected
from amb_codegen.fixed import (
    ACC_SUM_MAX,
    ACC_TERM_MAX,
    GAIN_PER_A_M,
    INT32_MAX,
    Q_CAP,
    T_BITS,
    round_half_up,
)
from amb_codegen.law.term import BoundContext
from amb_codegen.quantize.board import BoardConsts, board
from amb_codegen.quantize.filter import configured
from amb_codegen.quantize.limits import (
    Bound,
    Limits,
    declared_limits,
    law_bounds,
    range_bounds,
)
from amb_codegen.quantize.recovery import recovery
from amb_codegen.quantize.storage import Storage, compress
from amb_codegen.quantize.thresholds import SchedTables, sched_tables

if TYPE_CHECKING:
    from amb_codegen.law.description import ModeLaw

Array = NDArray[np.float64]


# ---------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class QFormat:
    """Format of one gain block (P, D/Ts or I of one mode).

    Attributes
    ----------
    name : str
        ``"normal.P"`` etc.
    frac_bits : int
        ``q``: an entry is ``round(g * 2^q)`` with ``g`` in output counts per input count.
    shift : int
        The rounding right shift from the block's int64 sum to its target format: ``q`` into
        whole uA for P and D (their products are summed and rounded once per row), ``q - F``
        into the integrators' format for I.
    lsb : float
        Physical value of one count in ``unit``.
    unit : str
        The block's :data:`~amb_codegen.law.term.GAIN_UNITS` entry (D: ``"A s/m"``, although
        the table holds D/Ts).
    max_raw : int
        Largest ``|entry|``.
    rel_error : float
        Largest ``|dequantized - designed|`` over the block, relative to its largest entry.
    """

    name: str
    frac_bits: int
    shift: int
    lsb: float
    unit: str
    max_raw: int
    rel_error: float

    def describe(self, raw: int) -> str:
        """Physical value of ``raw`` and the format, for a C comment."""
        return f"{raw * self.lsb:.9g} {self.unit}, Q{self.frac_bits}"


@dataclass(frozen=True)
class ModeTable:
    """Integer gain sets of one mode: one flat set per table speed, and how they are stored.

    A set holds the gain blocks of ``law`` (:attr:`ModeLaw.blocks`: P (rows x 4), D/Ts
    (rows x 4), I (rows x integrator inputs)), each row-major; row ``r`` drives
    ``i_ref[actuators[r]]``; integrator column ``c`` acts on
    ``-pos[law.mode.integrator_sensors[c]]``. ``sets`` are the values the C computes at the
    table speeds from the compressed ``storage`` (:mod:`amb_codegen.quantize.storage`);
    ``rounded`` are the designed gains rounded to their formats, which ``sets`` equal within
    :data:`~amb_codegen.quantize.storage.AFFINE_TOLERANCE_LSB`.
    """

    name: str
    code: int
    law: ModeLaw
    formats: tuple[QFormat, ...]
    sets: tuple[tuple[int, ...], ...]
    storage: Storage
    rounded: tuple[tuple[int, ...], ...]

    def format(self, block: str) -> QFormat:
        """The Q format of gain block ``block``."""
        return next(
            f for t, f in zip(self.law.blocks, self.formats, strict=True) if t.block == block
        )

    def int_blocks(self) -> dict[str, list[list[list[int]]]]:
        """Each gain block's entries, speeds x rows x columns (read from :attr:`sets`)."""
        return _block_ints(self.law, self.sets)

    @cached_property
    def shifts(self) -> dict[str, int]:
        """Rounding shift of each block's sum: into uA (P, D), into the integrators' format
        (I)."""
        return {str(t.block): f.shift for t, f in zip(self.law.blocks, self.formats, strict=True)}

    @cached_property
    def sum_shift(self) -> int:
        """Rounding shift of the row's one sum of the summed blocks' products (P, D) into uA:
        those blocks share their Q format."""
        shifts = {f.shift for t, f in zip(self.law.blocks, self.formats, strict=True) if t.summed}
        assert len(shifts) == 1, shifts
        return shifts.pop()

    @property
    def p(self) -> QFormat:
        """Format of P."""
        return self.format("P")

    @property
    def d(self) -> QFormat:
        """Format of D/Ts."""
        return self.format("D")

    @property
    def i(self) -> QFormat:
        """Format of I."""
        return self.format("I")

    @property
    def actuators(self) -> tuple[int, ...]:
        """Indices into ``i_ref`` of the rows."""
        return self.law.mode.actuators

    @property
    def rows(self) -> int:
        """Driven currents."""
        return self.law.rows

    @property
    def stride(self) -> int:
        """int32 entries of the full set (the law's layout)."""
        return self.law.stride

    @property
    def words(self) -> int:
        """16-bit words of the mode's const gain arrays (the compressed storage)."""
        return self.storage.words


@runtime_checkable
class TableTerm(Protocol):
    """A law term that owns a const table of its own (:class:`~amb_codegen.quantize
    .notch_term.IntNotch`)."""

    @property
    def words(self) -> int:
        """The table's 16-bit words."""


@dataclass(frozen=True)
class Quantized:
    """Everything the C needs, as integers, plus the formats and bounds behind them."""

    speeds: Array
    Ts: float
    limits: Limits
    sched: SchedTables
    modes: dict[str, ModeTable]
    bounds: tuple[Bound, ...]
    board: BoardConsts

    @property
    def gain_words(self) -> int:
        """16-bit words of the gain tables, counted from the compressed storage."""
        return sum(t.words for t in self.modes.values())

    @property
    def notch_words(self) -> int:
        """16-bit words of the tables of the laws' terms that own one (the notch's
        ``amb_nf_t``, one table for every mode: counted once), 0 without such a term."""
        terms = {id(t): t for m in self.modes.values() for t in m.law.terms}
        return sum(t.words for t in terms.values() if isinstance(t, TableTerm))

    @property
    def table_words(self) -> int:
        """16-bit words of all const tables (gains, scheduler thresholds, the notch's).

        Without the notch at most :func:`amb_codegen.quantize.memory.table_words` of the
        configuration (the tables without compression), which is checked against the budget
        when the configuration is loaded; with it the build checks this figure
        (:func:`amb_codegen.quantize.memory.refusal`).
        """
        return self.gain_words + self.sched.words + self.notch_words


# ---------------------------------------------------------------------------------------------
# Formats
# ---------------------------------------------------------------------------------------------
def frac_bits(gains: Array, in_max: int) -> int:
    """Most fraction bits for a block of gains (output counts per input count).

    ``gains`` has shape (speeds, rows, columns). The result keeps every entry within int32 and
    every row's dot product with inputs up to ``in_max`` within :data:`ACC_TERM_MAX`.
    """
    m = float(np.max(np.abs(gains)))
    if m == 0.0:
        return Q_CAP
    q = min(Q_CAP, math.floor(math.log2(INT32_MAX / m)))
    while q > -Q_CAP:
        ints = _to_ints(gains, q)
        if _max_abs(ints) <= INT32_MAX and _l1(ints) * in_max <= ACC_TERM_MAX:
            return q
        q -= 1
    raise DesignRejected("a gain block does not fit any fixed-point format")


def _to_ints(gains: Array, q: int) -> list[list[list[int]]]:
    return [[[round_half_up(float(g) * 2.0**q) for g in row] for row in s] for s in gains]


def _l1(ints: list[list[list[int]]]) -> int:
    """Largest l1 norm of a row over the block."""
    return max(sum(abs(v) for v in row) for s in ints for row in s)


def _max_abs(ints: list[list[list[int]]]) -> int:
    return max(abs(v) for s in ints for row in s for v in row)


def _mode_table(
    ms: ModeSchedule, law: ModeLaw, Ts: float, lim: Limits, frac: int
) -> tuple[ModeTable, tuple[Bound, ...]]:
    if not np.all(np.isfinite(ms.P)) or not ms.ok.all():
        raise DesignRejected(f"{ms.name}: the schedule has no gains at some speed")
    g = float(GAIN_PER_A_M)
    qs: dict[str, int] = {}
    designed: dict[str, Array] = {}
    ints: dict[str, list[list[list[int]]]] = {}
    for term in law.blocks:
        key = str(term.block)
        designed[key] = getattr(ms, key) * (g * term.table_scale(Ts))
        q = frac_bits(designed[key], term.input_factor() * lim.pos_max)
        if q < term.target_frac(frac):
            raise DesignRejected(
                f"{ms.name}: the {key} gains need fewer fraction bits ({q}) than the "
                f"integrators ({frac}); lower limits.integrator_max"
            )
        qs[key] = q
    # the summed blocks (P, D) share one format: the row rounds their products' sum once
    summed = [str(t.block) for t in law.blocks if t.summed]
    if summed:
        q_sum = min(qs[k] for k in summed)
        if q_sum < 0:
            raise DesignRejected(f"{ms.name}: the P and D gains do not fit a common format")
        qs.update(dict.fromkeys(summed, q_sum))
    for term in law.blocks:
        key = str(term.block)
        ints[key] = _to_ints(designed[key], qs[key])
    rounded = _flat_sets(law, ints, ms.speeds.size)
    # the compressed form's values differ from the rounded ones by at most one LSB; should that
    # break a bound, the mode is stored without affine entries (exactly the rounded values)
    for allow_affine in (True, False):
        storage = compress(rounded, allow_affine)
        table, bounds = _checked_table(ms, law, Ts, lim, frac, qs, designed, storage, rounded)
        if all(b.ok for b in bounds):
            break
    return table, bounds


def _flat_sets(
    law: ModeLaw, ints: dict[str, list[list[list[int]]]], points: int
) -> tuple[tuple[int, ...], ...]:
    """Per table speed, the blocks' entries in the law's layout."""
    return tuple(
        tuple(v for t in law.blocks for row in ints[str(t.block)][k] for v in row)
        for k in range(points)
    )


def _block_ints(
    law: ModeLaw, sets: tuple[tuple[int, ...], ...]
) -> dict[str, list[list[list[int]]]]:
    """Each block's entries, speeds x rows x columns, read from full sets."""
    out: dict[str, list[list[list[int]]]] = {}
    for term in law.blocks:
        b = str(term.block)
        w, o = law.width(b), law.offset(b)
        out[b] = [[list(s[o + r * w : o + (r + 1) * w]) for r in range(law.rows)] for s in sets]
    return out


def _checked_table(
    ms: ModeSchedule,
    law: ModeLaw,
    Ts: float,
    lim: Limits,
    frac: int,
    qs: dict[str, int],
    designed: dict[str, Array],
    storage: Storage,
    rounded: tuple[tuple[int, ...], ...],
) -> tuple[ModeTable, tuple[Bound, ...]]:
    """The mode's table in ``storage`` and the bounds of the values it gives."""
    g = float(GAIN_PER_A_M)
    sets = storage.value_sets()
    ints = _block_ints(law, sets)
    fmts: dict[str, QFormat] = {}
    bounds: list[Bound] = []
    for term in law.blocks:
        key = str(term.block)
        q, gains = qs[key], designed[key]
        in_max = term.input_factor() * lim.pos_max
        arr = np.asarray(ints[key], dtype=float) / 2.0**q
        peak = float(np.max(np.abs(gains)))
        err = float(np.max(np.abs(arr - gains))) / peak if peak > 0.0 else 0.0
        per_gain = 1.0 / (g * term.table_scale(Ts))
        flat_max = _max_abs(ints[key])
        fmts[key] = QFormat(
            f"{ms.name}.{key}",
            q,
            q - term.target_frac(frac),
            per_gain / 2.0**q,
            term.unit,
            flat_max,
            err,
        )
        dot = _l1(ints[key]) * in_max
        bounds.append(Bound(f"{ms.name}.{key}: |entry|", flat_max, INT32_MAX))
        bounds.append(Bound(f"{ms.name}.{key}: |dot product| (int64)", dot, ACC_TERM_MAX))
    bounds.extend(_affine_bounds(ms.name, storage))
    shifts = {k: f.shift for k, f in fmts.items()}
    bounds.extend(law_bounds(ms.name, law, BoundContext(ints, shifts, lim)))
    table = ModeTable(
        name=ms.name,
        code=ms.mode.code,
        law=law,
        formats=tuple(fmts[str(t.block)] for t in law.blocks),
        sets=sets,
        storage=storage,
        rounded=rounded,
    )
    return table, tuple(bounds)


def _affine_bounds(name: str, st: Storage) -> tuple[Bound, ...]:
    """The affine entries' arithmetic at every grid position ``0 <= x <= (points - 1) 2^T``:
    the product ``c1 x`` (int64) and its rounded shift (int32); the value itself lies between
    its values at the ends, which the entries' bound covers."""
    if not st.affine:
        return ()
    x_max = (st.points - 1) << T_BITS
    c1 = max(abs(c[1]) for c in st.affine)
    shifted = (c1 * x_max + (1 << (T_BITS + st.affine_shift - 1))) >> (T_BITS + st.affine_shift)
    return (
        Bound(f"{name}: |c1 x| of the affine entries (int64)", c1 * x_max, ACC_SUM_MAX),
        Bound(f"{name}: |rshr(c1 x)| of the affine entries (int32)", shifted, INT32_MAX),
    )


# ---------------------------------------------------------------------------------------------
# The stage
# ---------------------------------------------------------------------------------------------
def quantize(cfg: Config, des: Design) -> Quantized:
    """Quantize the design of ``cfg``: formats, integer tables, scheduler, proven bounds.

    Raises
    ------
    DesignRejected
        A gain or range that no format can hold, or a bound that cannot be proven.
    ConfigError
        The board's rates cannot be made from the F28335's clocks (:func:`board`), or
        ``limits.integrator_max`` has no int32 format (:func:`integrator_format`).
    """
    lim = declared_limits(cfg)
    bounds = list(range_bounds(lim))
    frac = lim.frac_bits
    modes: dict[str, ModeTable] = {}
    for name, ms in des.modes.items():
        law = configured(cfg, ms.mode)
        modes[name], proven = _mode_table(ms, law, cfg.Ts, lim, frac)
        bounds.extend(proven)
    speeds = next(iter(des.modes.values())).speeds
    sched = sched_tables(cfg, speeds, lim.omega_max)
    # both methods form the grid position w * recip (nearest: the first guess of the index)
    bounds.append(Bound("w * recip (int64)", lim.omega_max * sched.recip, ACC_SUM_MAX))
    # the lift-off's incremental ramp and the rounding of its reference (int32)
    rc = recovery(lim, cfg.Ts)
    bounds.append(
        Bound("lift-off ramp |y0 2^f| + steps (int32)", rc.ramp_max(lim.pos_max), INT32_MAX)
    )
    # both methods evaluate the affine entries at the grid position x
    bounds.append(Bound("grid position x (int32)", (speeds.size - 1) << T_BITS, INT32_MAX))
    failed = [b for b in bounds if not b.ok]
    if failed:
        f = failed[0]
        raise DesignRejected(f"fixed point: {f.what} can reach {f.value} > {f.limit}")
    return Quantized(speeds, cfg.Ts, lim, sched, modes, tuple(bounds), board(cfg))


def dequantize(table: ModeTable, ms: ModeSchedule) -> ModeSchedule:
    """The gains the integer ``table`` implements, as a :class:`ModeSchedule` in SI units.

    ``K`` and ``ok`` are taken from ``ms`` (the design); every gain block is read back from
    the integers (one LSB of a block is its designed unit), so :func:`verify.verify_mode`
    judges the quantized controller.
    """
    sets = np.asarray(table.sets, dtype=float)
    law, r = table.law, table.rows
    blocks = {
        str(t.block): sets[:, law.offset(str(t.block)) : law.offset(str(t.block)) + r * w].reshape(
            -1, r, w
        )
        * table.format(str(t.block)).lsb
        for t in law.blocks
        for w in (law.width(str(t.block)),)
    }
    return ModeSchedule(
        mode=ms.mode, speeds=ms.speeds, K=ms.K, ok=ms.ok, weights=ms.weights, **blocks
    )
