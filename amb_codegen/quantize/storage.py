"""How a mode's gain tables are stored: only what varies with the speed.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. Every entry
of a mode's gain set (:attr:`amb_codegen.law.description.ModeLaw.stride` of them) is decided
from its rounded values at the table speeds into one storage class:

* ``zero``: 0 at every table speed (the law's structure: the design couples the planes only
  through the gyroscopic terms). It is not stored and its product is not written in the C.
* ``const``: the same value at every table speed: stored once, in the mode's constant array.
* ``affine``: ``c0 + rshr(c1 x, T_BITS + k)`` at the grid position ``x`` (table index with
  :data:`~amb_codegen.fixed.T_BITS` fraction bits), within
  :data:`AFFINE_TOLERANCE_LSB` of the rounded gain at every table speed: two int32.
* ``table``: one value per table speed.

The *gain set* the scheduler fills and the law reads (``g``) holds the varying entries, the
tabulated ones first, then the affine ones. :meth:`Storage.gain_set` is the set the C computes
at a grid position, :meth:`Storage.expand` the full set of the law's layout, with its zeros and
constants, that the integer model and the verification read.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amb_codegen.fixed import INT32_MAX, T_BITS, WORDS_PER_ENTRY, round_half_up, rshr

ZERO, CONST, AFFINE, TABLE = "zero", "const", "affine", "table"
#: The storage classes, in the order the summary lists them.
KINDS = (ZERO, CONST, AFFINE, TABLE)
#: An entry is stored affine only if its value at every table speed is within one quantization
#: step (1 LSB of its format) of its rounded designed gain; the quantized gains are then
#: verified with the values the affine form gives.
AFFINE_TOLERANCE_LSB = 1
#: Most fraction bits of an affine slope (per grid interval).
AFFINE_BITS_MAX = 30


@dataclass(frozen=True)
class Storage:
    """The compressed gain tables of one mode.

    Attributes
    ----------
    kinds : tuple of str
        Storage class of every entry of the full set (law layout).
    slots : tuple of int
        Index of every entry in its store: the constant array (``const``), the gain set
        (``table``: ``0 ... n_table - 1``; ``affine``: ``n_table ...``), unused for ``zero``.
    consts : tuple of int
        The constant entries.
    table : tuple of tuple of int
        Per table speed, the tabulated entries.
    affine : tuple of (int, int)
        ``(c0, c1)`` of every affine entry.
    affine_shift : int
        ``k``: the slopes' fraction bits (one for the mode).
    """

    kinds: tuple[str, ...]
    slots: tuple[int, ...]
    consts: tuple[int, ...]
    table: tuple[tuple[int, ...], ...]
    affine: tuple[tuple[int, int], ...]
    affine_shift: int

    @property
    def points(self) -> int:
        """Table speeds."""
        return len(self.table)

    @property
    def n_table(self) -> int:
        """Tabulated entries per table speed."""
        return len(self.table[0]) if self.table else 0

    @property
    def set_size(self) -> int:
        """int32 entries of the gain set (tabulated, then affine)."""
        return self.n_table + len(self.affine)

    @property
    def words(self) -> int:
        """16-bit words of the mode's const arrays."""
        n = len(self.consts) + 2 * len(self.affine) + self.points * self.n_table
        return WORDS_PER_ENTRY * n

    def count(self, kind: str) -> int:
        """Entries of the full set stored as ``kind``."""
        return sum(1 for k in self.kinds if k == kind)

    def text(self) -> str:
        """The storage in a few words: ``"48 entries: 16 zero, 24 const, 8 affine, 0 table
        (x 32 speeds)"``."""
        counts = ", ".join(f"{self.count(k)} {k}" for k in KINDS)
        return f"{len(self.kinds)} entries: {counts} (x {self.points} speeds)"

    def affine_value(self, e: int, x: int) -> int:
        """Affine entry ``e`` (index into :attr:`affine`) at grid position ``x``."""
        c0, c1 = self.affine[e]
        return c0 + rshr(c1 * x, T_BITS + self.affine_shift)

    def gain_set(self, j: int, t: int = 0) -> list[int]:
        """The gain set at grid position ``x = j 2^T_BITS + t``, as the scheduler computes it.

        ``t = 0`` (``nearest``): the tabulated row ``j``; otherwise (``interpolate``, ``j`` at
        most ``points - 2``) ``a + rshr((b - a) t, T_BITS)`` of the rows ``j`` and ``j + 1``.
        """
        g0 = self.table[j] if self.table else ()
        if t == 0 or not self.table:
            tab = list(g0)
        else:
            g1 = self.table[j + 1]
            tab = [a + rshr((b - a) * t, T_BITS) for a, b in zip(g0, g1, strict=True)]
        x = (j << T_BITS) + t
        return tab + [self.affine_value(e, x) for e in range(len(self.affine))]

    def expand(self, g: Sequence[int]) -> list[int]:
        """The full set of the law's layout for gain set ``g``."""
        out = []
        for kind, slot in zip(self.kinds, self.slots, strict=True):
            if kind == ZERO:
                out.append(0)
            elif kind == CONST:
                out.append(self.consts[slot])
            else:
                out.append(g[slot])
        return out

    def value_sets(self) -> tuple[tuple[int, ...], ...]:
        """The full set at every table speed, as the C computes it."""
        return tuple(tuple(self.expand(self.gain_set(j))) for j in range(self.points))


def _slope_bits(slopes: Sequence[float]) -> int:
    """Most fraction bits with which every slope's coefficient fits int32."""
    m = max((abs(s) for s in slopes), default=0.0)
    k = AFFINE_BITS_MAX
    while k > 0 and round_half_up(m * 2.0**k) > INT32_MAX:
        k -= 1
    return k


def _affine(values: Sequence[int], k: int) -> tuple[int, int] | None:
    """``(c0, c1)`` within :data:`AFFINE_TOLERANCE_LSB` of ``values`` at every table speed."""
    j = np.arange(len(values), dtype=float)
    v = np.asarray(values, dtype=float)
    slope, icpt = np.polyfit(j, v, 1)
    c1 = round_half_up(float(slope) * 2.0**k)
    if abs(c1) > INT32_MAX:
        return None
    best: tuple[int, tuple[int, int]] | None = None
    for c0 in (round_half_up(float(icpt)) + d for d in (-1, 0, 1)):
        if abs(c0) > INT32_MAX:
            continue
        err = max(
            abs(c0 + rshr(c1 * (i << T_BITS), T_BITS + k) - int(x)) for i, x in enumerate(values)
        )
        if best is None or err < best[0]:
            best = (err, (c0, c1))
    if best is None or best[0] > AFFINE_TOLERANCE_LSB:
        return None
    return best[1]


def compress(sets: Sequence[Sequence[int]], allow_affine: bool = True) -> Storage:
    """The storage of a mode's rounded gain sets (one per table speed, the law's layout).

    An entry that is neither zero nor constant is stored affine when ``allow_affine``, the
    table has more than two speeds and an affine form holds it within
    :data:`AFFINE_TOLERANCE_LSB`; otherwise it is tabulated. Every value of the result fits
    int32 (the affine candidates that would not are tabulated).
    """
    cols = [tuple(int(s[e]) for s in sets) for e in range(len(sets[0]))]
    n = len(sets)
    kinds: list[str] = []
    for col in cols:
        if all(v == 0 for v in col):
            kinds.append(ZERO)
        elif all(v == col[0] for v in col):
            kinds.append(CONST)
        else:
            kinds.append(AFFINE if allow_affine and n > 2 else TABLE)
    varying = [e for e, kind in enumerate(kinds) if kind == AFFINE]
    slopes = [float(np.polyfit(np.arange(n, dtype=float), cols[e], 1)[0]) for e in varying]
    k = _slope_bits(slopes) if varying else 0
    coefs: dict[int, tuple[int, int]] = {}
    for e in varying:
        c = _affine(cols[e], k)
        if c is None:
            kinds[e] = TABLE
            continue
        c0, c1 = c
        x_max = (n - 1) << T_BITS
        top = c0 + rshr(c1 * x_max, T_BITS + k)
        if max(abs(c0), abs(top)) > INT32_MAX:
            kinds[e] = TABLE
            continue
        coefs[e] = c
    tab = [e for e, kind in enumerate(kinds) if kind == TABLE]
    aff = [e for e, kind in enumerate(kinds) if kind == AFFINE]
    consts = [e for e, kind in enumerate(kinds) if kind == CONST]
    slots = [0] * len(kinds)
    for i, e in enumerate(consts):
        slots[e] = i
    for i, e in enumerate(tab):
        slots[e] = i
    for i, e in enumerate(aff):
        slots[e] = len(tab) + i
    return Storage(
        kinds=tuple(kinds),
        slots=tuple(slots),
        consts=tuple(cols[e][0] for e in consts),
        table=tuple(tuple(cols[e][j] for e in tab) for j in range(n)),
        affine=tuple(coefs[e] for e in aff),
        affine_shift=k if aff else 0,
    )
