"""The context of ``amb_controller.c``: each mode's law function and the period's signals.

Each law mode's rows (:func:`mode_law`) carry the fragments of its terms (the
``_term_*.j2`` macros) with their indices and products, the zero entries left out, and the
row's one rounded sum of products; the per-period parts of every term run whatever the mode
(:func:`period_fragments`, :func:`signals`), and ``amb_init`` clears the terms' state
(:func:`state_vars`, :func:`state_loops`).
"""

from __future__ import annotations

from typing import Any

from amb_codegen import interface
from amb_codegen.emit.render.tables import gain_expr
from amb_codegen.interface import CURRENTS, SENSORS
from amb_codegen.law.bending import BendingFilter
from amb_codegen.law.description import state_vars as law_state_vars
from amb_codegen.law.term import Term
from amb_codegen.quantize import ModeTable, Quantized
from amb_codegen.quantize.notch_term import STRIDE, IntNotch


def mode_law(t: ModeTable) -> dict[str, Any]:
    """Mode ``t``'s law function: its rows, each with its terms' fragments and its sum."""
    rows = [CURRENTS[a] for a in t.actuators]
    ints = [SENSORS[s] for s in t.law.mode.integrator_sensors]
    return {
        "entered_by_switch": interface.MODE_BY_CODE[t.code].entered_by_switch,
        "switched_into": interface.MODE_BY_CODE[t.code].switched_into,
        "rows_doc": f"drives {', '.join(rows)}; integrators on {', '.join(ints)}",
        "stride": t.stride,
        # a switch into the mode moves integrators (a row that is not its coil's index); the
        # in-place remap needs the rows in ascending coil order
        "remaps": _remaps(t),
        # each term once (its locals and its finish, whatever the rows)
        "terms": [{"fragment": term.fragment} for term in t.law.terms],
        "law_rows": [
            {
                "index": r,
                "out": a,
                "doc": f"row {r}: {rows[r]}",
                "terms": [_term_context(t, term, r) for term in t.law.terms],
                **_sum_context(t, r),
            }
            for r, a in enumerate(t.actuators)
        ],
    }


def _term_context(t: ModeTable, term: Term, r: int) -> dict[str, Any]:
    """What one term's fragment prints for row ``r``: its indices, its block's shift and the
    products of its row (gain expression, input index), the zero entries left out."""
    ctx = {
        "fragment": term.fragment,
        # the row drives another coil than its index: a switch into the mode moves its state
        "moved": r != t.actuators[r],
        **term.row_context(t.law, r),
    }
    if term.block is not None:
        block = str(term.block)
        ctx["shift"] = t.format(block).shift
        base = t.law.offset(block, r)
        ctx["products"] = [
            {"g": g, "v": f"{term.c_input}[{col}]"}
            for k, col in enumerate(term.columns(t.law))
            for g in (gain_expr(t, base + k),)
            if g is not None
        ]
    return ctx


def _remaps(t: ModeTable) -> bool:
    """Whether a switch into ``t``'s mode moves an integrator to another index (in place:
    the rows ascend in coil order, so no row reads an integrator another has moved)."""
    acts = list(t.actuators)
    if acts != sorted(acts):
        raise ValueError(f"{t.name}: the rows must drive the coils in ascending order")
    return any(r != a for r, a in enumerate(acts))


def _sum_context(t: ModeTable, r: int) -> dict[str, Any]:
    """Row ``r``'s one int64 sum: the products of every summed term (P, D), its rounding shift
    into uA and its comment."""
    summed = [term for term in t.law.terms if term.summed]
    products = [p for term in summed for p in _term_context(t, term, r)["products"]]
    return {
        "sum_products": products,
        "sum_shift": t.sum_shift,
        "sum_doc": " + ".join(term.formula for term in summed),
    }


def period_fragments(qz: Quantized) -> list[str]:
    """The fragments of every term of every mode, once each, in first-use order (their
    per-period ``prepare``/``commit`` parts run whatever the mode)."""
    seen: dict[str, None] = {}
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        for term in t.law.terms:
            seen.setdefault(term.fragment, None)
    return list(seen)


def signals(qz: Quantized) -> dict[str, Any]:
    """The per-period signals the law functions take: ``y`` and the terms' own (``dy``)."""
    own: dict[str, None] = {}
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        for term in t.law.terms:
            for s in term.signals:
                own.setdefault(s, None)
    names = ["y", *own]
    laws = [t.law for t in sorted(qz.modes.values(), key=lambda t: t.code)]
    pre = [term for law in laws for term in law.terms if isinstance(term, BendingFilter)]
    modes = sorted(interface.MODES, key=lambda m: m.code)  # the rows are indexed by the code
    assert [m.code for m in modes] == list(range(len(modes)))
    rows = pre[0].table_rows([(m.code, m.macro) for m in modes]) if pre else []
    notch = [term for law in laws for term in law.terms if isinstance(term, IntNotch)]
    law_modes = [m for m in modes if m.has_law]
    tables = notch[0].table_rows([(m.code, m.macro) for m in law_modes]) if notch else []
    reads = notch[0].position_rows([(m.code, m.macro) for m in law_modes]) if notch else []
    force = bool(notch) and notch[0].f.objective == "force"
    return {
        # the notch runs first on y in place, with its gains of the mode in force at the
        # scheduler's index (amb_nf_t: mode, point, row); its input per channel y or e
        # (amb_nf_pos, displacement rejection) or e (force rejection)
        "notch": bool(notch),
        # its gains linear in the speed between two table points (amb_sched_grid's), else
        # those of the scheduler's index
        "notch_interpolates": bool(notch) and notch[0].interpolates,
        "notch_modes": len(tables),
        "notch_points": int(notch[0].re[0].shape[0]) if notch else 0,
        "notch_tables": tables,
        "notch_channels": list(range(4)),
        "notch_rows": [{"index": i, "re": i * STRIDE, "im": i * STRIDE + 4} for i in range(4)],
        "notch_sign": "-" if force else "+",
        "notch_reads": [] if force else reads,
        "notch_x": "ne" if force else "nx",
        "notch_input": "the law's input ne" if force else "nx: y or ne per amb_nf_pos",
        # a series term (the bending filter) filters y in place first (its amb_bend), with
        # its coefficient set of the mode in force (amb_bf_coef, a row per mode)
        "prefilter": bool(pre),
        "bend_modes": len(rows),
        "bend_rows": [
            {**r, "coefs": ", ".join(r["values"]), "sep": "," if k + 1 < len(rows) else ""}  # type: ignore[arg-type]
            for k, r in enumerate(rows)
        ],
        "signals": list(own),
        "signal_params": ", ".join(f"const int32_t {s}[4]" for s in names),
        "signal_args": ", ".join(names),
        # the law's arguments with the P and I terms' input yl (the lift-off's error)
        "lift_args": ", ".join(["yl", *own]),
        # the terms' own signals after amb_signals' y (each preceded by ", ")
        "prepare_params": "".join(f", int32_t {s}[4]" for s in own),
        "prepare_args": "".join(f", {s}" for s in own),
    }


def state_loops(qz: Quantized) -> list[dict[str, Any]]:
    """``amb_init``'s clearing loops: the state arrays grouped by length, first use first."""
    laws = [t.law for t in sorted(qz.modes.values(), key=lambda t: t.code)]
    groups: dict[int, list[str]] = {}
    for v in law_state_vars(laws):
        groups.setdefault(v.count, []).append(v.name)
    return [{"count": n, "names": names} for n, names in groups.items()]


def state_vars(qz: Quantized) -> list[dict[str, str]]:
    laws = [t.law for t in sorted(qz.modes.values(), key=lambda t: t.code)]
    return [
        {"name": v.name, "decl": f"{v.name}[{v.count}]", "doc": v.doc} for v in law_state_vars(laws)
    ]
