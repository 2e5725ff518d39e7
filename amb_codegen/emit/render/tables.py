"""The context of ``amb_tables.c`` and ``amb_tables.h``: each mode's gain tables.

Of a mode's full gain set only what varies with the speed is tabulated
(:mod:`amb_codegen.quantize.storage`): its constant entries form one array, its tabulated
entries one row per table speed, its affine entries (c0, c1) pairs. :func:`gain_expr` names an
entry as the law's C reads it.
"""

from __future__ import annotations

from typing import Any

from amb_codegen.emit.render.names import c_ident, c_macro, entry
from amb_codegen.interface import CURRENTS
from amb_codegen.quantize import ModeTable
from amb_codegen.quantize.storage import AFFINE, CONST, TABLE, ZERO


def mode_tables(t: ModeTable, speeds: list[float]) -> dict[str, Any]:
    """Mode ``t``'s names and gain tables (its arrays, their descriptor and comments) at the
    table ``speeds``."""
    rows = [CURRENTS[a] for a in t.actuators]
    law, st = t.law, t.storage
    cname = "amb_gains_" + c_ident(t.name)
    # each entry's meaning, in set order: (format, row, column label), from the law's blocks
    where = [
        (t.format(str(b.block)), r, b.column_label(col))
        for b in law.blocks
        for r in range(law.rows)
        for col in law.column_names(str(b.block))
    ]

    def described(v: int, e: int, what: str = "") -> dict[str, str]:
        fmt, r, col = where[e]
        return entry(v, f"{fmt.name.split('.')[1]}[{rows[r]}][{col}]{what} {fmt.describe(v)}")

    def of_kind(kind: str) -> list[int]:
        return sorted((e for e, k in enumerate(st.kinds) if k == kind), key=lambda e: st.slots[e])

    arrays = []
    consts = of_kind(CONST)
    if consts:
        entries = [described(st.consts[st.slots[e]], e) for e in consts]
        arrays.append(_array(cname + "_const", "entries constant over the speed", [("", entries)]))
    tab = of_kind(TABLE)
    if tab:
        groups = [
            (f"set {k}: {speeds[k]:.6g} rad/s", [described(row[st.slots[e]], e) for e in tab])
            for k, row in enumerate(st.table)
        ]
        doc = f"{st.points} rows of the {len(tab)} tabulated entries"
        arrays.append(_array(cname, doc, groups))
    aff = of_kind(AFFINE)
    if aff:
        spacing = speeds[1] - speeds[0]
        entries = []
        for e in aff:
            fmt = where[e][0]
            c0, c1 = st.affine[st.slots[e] - st.n_table]
            slope = c1 / 2.0**st.affine_shift * fmt.lsb / spacing
            entries.append(described(c0, e, f" c0 at {speeds[0]:.6g} rad/s:"))
            entries.append(entry(c1, f"c1: {slope:.9g} {fmt.unit} per rad/s"))
        doc = f"affine entries (c0, c1): c0 + rshr(c1 x, AMB_T_BITS + {st.affine_shift})"
        arrays.append(_array(cname + "_affine", doc, [("", entries)]))
    return {
        "cname": cname,
        "doc": f"{t.name} (rows {', '.join(rows)}): {st.text()}, {t.words} words",
        "formats": [
            f"{f.name}: Q{f.frac_bits} (shift {f.shift}), |max| {f.max_raw}, "
            f"1 LSB = {f.lsb:.6g} {f.unit}"
            for f in t.formats
        ],
        "arrays": arrays,
        "table_ptr": cname if tab else "0",
        "affine_ptr": cname + "_affine" if aff else "0",
        "n_table": st.n_table,
        "n_affine": len(st.affine),
        "affine_shift": st.affine_shift,
        "mode_macro": c_macro(t.name, "AMB_MODE_"),
        "ident": c_ident(t.name),
    }


def _array(cname: str, doc: str, groups: list[tuple[str, list[dict[str, str]]]]) -> dict[str, Any]:
    """One const int32 array of a mode's gain tables: name, size, comment, entries by group."""
    size = sum(len(entries) for _, entries in groups)
    return {
        "cname": cname,
        "size": str(size),
        "doc": doc,
        "groups": [{"title": title, "entries": entries} for title, entries in groups],
    }


def gain_expr(t: ModeTable, e: int) -> str | None:
    """The C expression of entry ``e`` of ``t``'s full set in its mode's law: the gain set's
    ``g[slot]``, the constant array's element, or None for a zero (its product is not written).
    """
    kind, slot = t.storage.kinds[e], t.storage.slots[e]
    if kind == ZERO:
        return None
    if kind == CONST:
        return f"amb_gains_{c_ident(t.name)}_const[{slot}]"
    return f"g[{slot}]"
