"""Render stage: quantized controller -> the output folder's files (C sources, manifest.json).

Templates hold layout only: every number arrives here as a finished C literal with its
physical value in a comment (computed by :mod:`amb_codegen.quantize`). The output is a pure
function of the configuration: sorted, without timestamps or paths, so two builds are byte for
byte identical.
"""

from __future__ import annotations

import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

import jinja2

from amb_codegen import __version__, interface
from amb_codegen.config import Config
from amb_codegen.emit.manifest import manifest
from amb_codegen.emit.shell import FIRMWARE, board_context, firmware_dir
from amb_codegen.fixed import (
    INT32_MAX,
    INT32_MIN,
    SUM_BITS,
    SUM_MAX,
    T_BITS,
    describe_raw,
)
from amb_codegen.interface import CURRENTS, SENSORS
from amb_codegen.law import scheduler
from amb_codegen.law.description import state_vars
from amb_codegen.law.term import Term
from amb_codegen.quantize import ModeTable, Quantized
from amb_codegen.quantize.detector import ALPHA_BITS
from amb_codegen.quantize.recovery import recovery
from amb_codegen.quantize.storage import AFFINE, CONST, TABLE, ZERO

#: (template, output file, one-line purpose), in the order they are rendered.
TEMPLATES: tuple[tuple[str, str, str], ...] = (
    ("amb_controller.h.j2", "amb_controller.h", "the controller's API (the one header to include)"),
    ("amb_config.h.j2", "amb_config.h", "declared ranges, formats and scheduler constants"),
    ("amb_fixed.h.j2", "amb_fixed.h", "fixed-point helpers: the one arithmetic shift, saturation"),
    ("amb_tables.h.j2", "amb_tables.h", "gain-table and mode-descriptor declarations"),
    ("amb_tables.c.j2", "amb_tables.c", "the gain tables and scheduler thresholds (const)"),
    ("amb_scheduler.h.j2", "amb_scheduler.h", "gain-scheduler interface"),
    ("amb_scheduler.c.j2", "amb_scheduler.c", "gain scheduler: sub-rate update into a shadow set"),
    ("amb_fault.h.j2", "amb_fault.h", "fault-detector interface"),
    ("amb_fault.c.j2", "amb_fault.c", "fault detector: amplifier flags and current residuals"),
    ("amb_controller.c.j2", "amb_controller.c", "amb_init/amb_step: inputs, switchover, law"),
    ("amb_board.h.j2", "amb_board.h", "board calibration of the firmware shell (ADC, PWM, SCI)"),
)

#: The controller's portable sources (``sources`` of manifest.json: C99, no other files).
SOURCES: tuple[str, ...] = tuple(sorted(out for _, out, _ in TEMPLATES if out.endswith(".c")))


_C_RESERVED = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while".split()
)


# ---------------------------------------------------------------------------------------------
# Naming policy
# ---------------------------------------------------------------------------------------------
def c_ident(name: str) -> str:
    """A lower-case C identifier for ``name`` (``fault_A`` -> ``fault_a``)."""
    ident = re.sub(r"[^0-9a-zA-Z_]", "_", name).lower()
    if not ident or ident[0].isdigit() or ident in _C_RESERVED:
        ident = "amb_" + ident
    return ident


def c_macro(name: str, prefix: str = "") -> str:
    """An upper-case macro name ``prefix + NAME`` (``OUTPUT_SAT`` -> ``AMB_FLAG_OUTPUT_SAT``)."""
    return prefix + re.sub(r"[^0-9A-Z_]", "_", name.upper())


def _template_dir() -> Path:
    """``templates/`` of a source checkout (or editable install), else the installed package."""
    repo = Path(__file__).resolve().parents[2] / "templates"
    if (repo / TEMPLATES[0][0]).is_file():
        return repo
    # installed: amb_codegen.templates is a namespace package; locate it through a template
    first = resources.files("amb_codegen.templates").joinpath(TEMPLATES[0][0])
    return Path(str(first)).parent


def environment() -> jinja2.Environment:
    """The Jinja environment: strict undefined, block trimming, the naming filters."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(_template_dir())),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["c_ident"] = c_ident
    env.filters["c_macro"] = c_macro
    return env


# ---------------------------------------------------------------------------------------------
# Context: everything the templates print, ready-made
# ---------------------------------------------------------------------------------------------
def _i32(v: int) -> str:
    return f"INT32_C({v})"


def _entry(v: int, comment: str) -> dict[str, str]:
    return {"literal": str(v), "comment": comment}


def _mode_table(t: ModeTable, speeds: list[float]) -> dict[str, Any]:
    rows = [CURRENTS[a] for a in t.actuators]
    ints = [SENSORS[s] for s in t.law.mode.integrator_sensors]
    law, st = t.law, t.storage
    cname = "amb_gains_" + c_ident(t.name)
    # each entry's meaning, in set order: (format, row, column label), from the law's blocks
    where = [
        (t.format(str(b.block)), r, b.column_label(col))
        for b in law.blocks
        for r in range(law.rows)
        for col in law.column_names(str(b.block))
    ]

    def entry(v: int, e: int, what: str = "") -> dict[str, str]:
        fmt, r, col = where[e]
        return _entry(v, f"{fmt.name.split('.')[1]}[{rows[r]}][{col}]{what} {fmt.describe(v)}")

    def of_kind(kind: str) -> list[int]:
        return sorted((e for e, k in enumerate(st.kinds) if k == kind), key=lambda e: st.slots[e])

    arrays = []
    consts = of_kind(CONST)
    if consts:
        entries = [entry(st.consts[st.slots[e]], e) for e in consts]
        arrays.append(_array(cname + "_const", "entries constant over the speed", [("", entries)]))
    tab = of_kind(TABLE)
    if tab:
        groups = [
            (f"set {k}: {speeds[k]:.6g} rad/s", [entry(row[st.slots[e]], e) for e in tab])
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
            entries.append(entry(c0, e, f" c0 at {speeds[0]:.6g} rad/s:"))
            entries.append(_entry(c1, f"c1: {slope:.9g} {fmt.unit} per rad/s"))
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
        "entered_by_switch": interface.MODE_BY_CODE[t.code].entered_by_switch,
        "switched_into": interface.MODE_BY_CODE[t.code].switched_into,
        "rows_doc": f"drives {', '.join(rows)}; integrators on {', '.join(ints)}",
        "stride": t.stride,
        # a switch into the mode moves integrators (a row that is not its coil's index); the
        # in-place remap needs the rows in ascending coil order
        "remaps": _remaps(t),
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


def _term_context(t: ModeTable, term: Term, r: int) -> dict[str, Any]:
    """What one term's fragment prints for row ``r``: its indices, its block's shift and the
    products of its row (gain expression, input index), the zero entries left out."""
    ctx = {"fragment": term.fragment, **term.row_context(t.law, r)}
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


def _period_fragments(qz: Quantized) -> list[str]:
    """The fragments of every term of every mode, once each, in first-use order (their
    per-period ``prepare``/``commit`` parts run whatever the mode)."""
    seen: dict[str, None] = {}
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        for term in t.law.terms:
            seen.setdefault(term.fragment, None)
    return list(seen)


def _signals(qz: Quantized) -> dict[str, Any]:
    """The per-period signals the law functions take: ``y`` and the terms' own (``dy``)."""
    own: dict[str, None] = {}
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        for term in t.law.terms:
            for s in term.signals:
                own.setdefault(s, None)
    names = ["y", *own]
    return {
        "signals": list(own),
        "signal_params": ", ".join(f"const int32_t {s}[4]" for s in names),
        "signal_args": ", ".join(names),
        # the law's arguments with the P and I terms' input yl (the lift-off's error)
        "lift_args": ", ".join(["yl", *own]),
        # the terms' own signals as amb_inputs writes them (each followed by ", ")
        "signal_params_own": "".join(f"int32_t {s}[4], " for s in own),
        "signal_args_own": "".join(f"{s}, " for s in own),
    }


def _state_loops(qz: Quantized) -> list[dict[str, Any]]:
    """``amb_init``'s clearing loops: the state arrays grouped by length, first use first."""
    laws = [t.law for t in sorted(qz.modes.values(), key=lambda t: t.code)]
    groups: dict[int, list[str]] = {}
    for v in state_vars(laws):
        groups.setdefault(v.count, []).append(v.name)
    return [{"count": n, "names": names} for n, names in groups.items()]


def _state_vars(qz: Quantized) -> list[dict[str, str]]:
    laws = [t.law for t in sorted(qz.modes.values(), key=lambda t: t.code)]
    return [
        {"name": v.name, "decl": f"{v.name}[{v.count}]", "doc": v.doc} for v in state_vars(laws)
    ]


def _sched_arrays(qz: Quantized) -> list[dict[str, Any]]:
    sc = qz.sched
    if sc.method != "nearest":
        return []
    omega = (interface.OMEGA_PER_RAD_S, "rad/s")
    arrays = (
        ("amb_sched_mid", sc.mid, "nearest: largest speed [mrad/s] whose nearest index is j"),
        ("amb_sched_hold_lo", sc.hold_lo, "hysteresis: smallest speed holding index j"),
        ("amb_sched_hold_hi", sc.hold_hi, "hysteresis: largest speed holding index j"),
    )
    return [
        {
            "cname": name,
            "size": str(len(vals)),
            "doc": doc,
            "entries": [
                _entry(v, f"j = {j}: {describe_raw(v, *omega)}") for j, v in enumerate(vals)
            ],
        }
        for name, vals, doc in arrays
    ]


# -- the scheduler's buffers and chunked fill (amb_scheduler.c/.h) ----------------------------
def _sched_buffers(qz: Quantized) -> dict[str, Any]:
    """``sched_buf``: the entries of each scheduler buffer; ``sched_chunks``: per law mode
    (by code) the tabulated and affine entries of an interpolated set computed per period and
    the periods its fill takes; ``sched_diff32``: every step between neighbouring rows of
    every table fits int32 (the interpolation then takes one product per entry)."""
    tabs = sorted(qz.modes.values(), key=lambda t: t.code)
    sizes = [(t.storage.n_table, len(t.storage.affine)) for t in tabs]
    div = qz.limits.divider
    method = qz.sched.method
    steps = (
        b - a
        for t in tabs
        for r0, r1 in zip(t.storage.table, t.storage.table[1:], strict=False)
        for a, b in zip(r0, r1, strict=True)
    )
    return {
        "sched_diff32": all(INT32_MIN <= d <= INT32_MAX for d in steps),
        "sched_buf": scheduler.shadow_entries(qz.sched.method, sizes),
        "sched_chunks": [
            {
                "code": t.code,
                "table": scheduler.chunk_entries(nt, div, method) if fill else 0,
                "affine": scheduler.chunk_entries(na, div, method) if fill else 0,
                "periods": scheduler.fill_periods(nt, na, div, method) if fill else 0,
                **_sched_chunk_consts(t, div, method),
            }
            for t, (nt, na) in zip(tabs, sizes, strict=True)
            for fill in [scheduler.computed(method, nt, na)]
        ],
        **_sched_fallback_area(qz),
    }


def _sched_chunk_consts(t: ModeTable, div: int, method: str) -> dict[str, Any]:
    """The constants of mode ``t``'s part of ``amb_sched_chunk`` (one ``case`` per mode whose
    sets are computed): its entries of each kind, where the last part of each starts
    (``*_last``: ``n - chunk``) and whether a part's start must be clipped to it (the chunk
    does not divide the entries), the affine shift and its rounding term."""
    st = t.storage
    nt, na = st.n_table, len(st.affine)
    ct, ca = scheduler.chunk_entries(nt, div, method), scheduler.chunk_entries(na, div, method)
    periods = scheduler.fill_periods(nt, na, div, method)
    sh = T_BITS + st.affine_shift
    return {
        "n_table": nt,
        "n_affine": na,
        "table_last": nt - ct,
        "table_clip": ct > 0 and (periods - 1) * ct > nt - ct,
        "affine_last": na - ca,
        "affine_clip": ca > 0 and (periods - 1) * ca > na - ca,
        "shift": sh,
        "half": f"INT64_C({1 << (sh - 1)})",
    }


def _sched_fallback_area(qz: Quantized) -> dict[str, Any]:
    """``sched_fb``: the int32 entries of the scheduler's area of computed fallback sets;
    ``sched_fb_at``: per law mode (by code) where its set starts there;
    ``sched_fb_modes``: the modes whose fallback set is computed (by ``amb_sched_init``), each
    with its code, table index and start; ``sched_init_set``: the normal mode's fallback set
    (amb_sched_init puts it in force); ``sched_divider``: schedule.update_divider;
    ``sched_split``: the nearest index found in the period after the sample."""
    tabs = sorted(qz.modes.values(), key=lambda t: t.code)
    sizes = [(t.storage.n_table, len(t.storage.affine)) for t in tabs]
    at, total = scheduler.fallback_offsets(sizes)
    # the set amb_sched_init puts in force: the normal mode's fallback set (amb_init's mode)
    normal = interface.MODE_CODES["NORMAL"]
    nt, na = sizes[normal]
    first_set = (
        f"&s->fb[{at[normal]}u]"
        if scheduler.fallback_computed(nt, na)
        else f"&amb_gain_tables[{normal}u].table[{qz.sched.fallback_index(normal) * nt}u]"
    )
    return {
        "sched_init_set": first_set,
        "sched_fb": total,
        "sched_fb_at": list(at),
        "sched_fb_modes": [
            {"code": t.code, "name": t.name, "index": qz.sched.fallback_index(t.code), "at": a}
            for t, (nt, na), a in zip(tabs, sizes, at, strict=True)
            if scheduler.fallback_computed(nt, na)
        ],
        "sched_divider": qz.limits.divider,
        "sched_split": scheduler.split(qz.sched.method, qz.limits.divider),
    }


def _detector_constants(qz: Quantized) -> list[tuple[str, str, str]]:
    """The fault detector's constants (:mod:`amb_codegen.quantize.detector`)."""
    d = qz.limits.detector
    cur = (interface.CUR_PER_A, "A")
    return [
        (
            "AMB_DET_ALPHA",
            _i32(d.alpha_q),
            f"amplifier lag step 1 - exp(-2 pi f_a Ts) = {d.alpha:.6g}: amplifier.bandwidth_hz "
            f"[Q{ALPHA_BITS}]",
        ),
        ("AMB_DET_ALPHA_BITS", f"{ALPHA_BITS}u", "fraction bits of AMB_DET_ALPHA"),
        (
            "AMB_DET_SLEW",
            _i32(d.slew),
            describe_raw(d.slew, *cur) + " per period: amplifier.slew_rate * Ts [uA]",
        ),
        (
            "AMB_DET_ALLOWANCE",
            _i32(d.allowance),
            describe_raw(d.allowance, *cur) + ": CUSUM allowance, fault.residual_allowance [uA]",
        ),
        (
            "AMB_DET_LIMIT",
            _i32(d.limit),
            describe_raw(d.limit, *cur)
            + f" periods: CUSUM threshold, false alarm <= {d.false_alarm_bound:.2g} in "
            "fault.false_alarm_periods [uA]",
        ),
        (
            "AMB_DET_CLIP",
            _i32(d.clip),
            describe_raw(d.clip, *cur)
            + ": largest residual a period counts, so that the CUSUM needs "
            "fault.residual_min_periods periods [uA]",
        ),
        (
            "AMB_AMP_FAULT_PERIODS",
            f"{d.amp_periods}u",
            "consecutive amp_fault periods that count: fault.amp_fault_periods",
        ),
    ]


def _sched_fallback(qz: Quantized) -> list[dict[str, str]]:
    """Each law mode's fallback table index (by mode code) and where it comes from."""
    out = []
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        k = qz.sched.fallback_index(t.code)
        why = (
            "verified over the whole speed range"
            if t.code < len(qz.sched.fallback)
            else "not chosen by the build pipeline: unverified"
        )
        out.append(
            {
                "literal": f"{k}u",
                "doc": f"{t.name}: the set of {float(qz.speeds[k]):.1f} rad/s, {why}",
            }
        )
    return out


def _constants(qz: Quantized) -> list[dict[str, str]]:
    lim, sc = qz.limits, qz.sched
    f = lim.frac_bits
    cur = (interface.CUR_PER_A, "A")
    out = [
        (
            "AMB_POS_MAX",
            _i32(lim.pos_max),
            describe_raw(lim.pos_max, interface.POS_PER_M, "m") + ": limits.sensor_range [nm]",
        ),
        (
            "AMB_CUR_MAX",
            _i32(lim.cur_max),
            describe_raw(lim.cur_max, *cur) + ": limits.current_sensor_range [uA]",
        ),
        (
            "AMB_OMEGA_MAX",
            _i32(lim.omega_max),
            describe_raw(lim.omega_max, interface.OMEGA_PER_RAD_S, "rad/s")
            + ": speed.max [mrad/s]",
        ),
        (
            "AMB_IREF_MAX",
            _i32(lim.iref_max),
            describe_raw(lim.iref_max, *cur) + ": limits.current_max [uA]",
        ),
        ("AMB_FRAC_BITS", f"{f}u", "integrator format: uA with this many fraction bits"),
        ("AMB_SUM_BITS", f"{SUM_BITS}u", "a row's rounded sum of products is narrowed to 2^this"),
        ("AMB_SUM_ONE", f"INT64_C({1 << SUM_BITS})", f"2^{SUM_BITS}"),
        (
            "AMB_SUM_MAX",
            f"INT32_C({SUM_MAX})",
            f"{SUM_MAX / 1e6:.6g} A: a row's sum of products' clamp [uA]",
        ),
        (
            "AMB_S_MAX",
            _i32(lim.s_max),
            describe_raw(lim.s_max, interface.CUR_PER_A << f, "A")
            + f": limits.integrator_max [uA, Q{f}]",
        ),
        *_detector_constants(qz),
        (
            "AMB_TRANSFER_SHIFT",
            f"{lim.transfer_shift}u",
            f"switchover transfer decay 2^-n per period: time constant ~"
            f"{(1 << lim.transfer_shift) * qz.Ts * 1e3:.3g} ms (fault.transfer_time)",
        ),
        (
            "AMB_TRANSFER_MIN",
            _i32(1 << lim.transfer_shift),
            "a transfer below this magnitude [uA] is set to 0",
        ),
        (
            "AMB_TRANSFER_MAX",
            _i32(lim.transfer_max),
            describe_raw(lim.transfer_max, *cur) + ": transfer clamp, 2 limits.current_max [uA]",
        ),
        ("AMB_SCHED_DIVIDER", f"{lim.divider}u", "schedule.update_divider [periods]"),
        ("AMB_SCHED_POINTS", f"{sc.points}u", "schedule.points"),
        (
            "AMB_SPEED_HOLD",
            f"{sc.hold_periods}UL",
            f"periods the last valid speed is held: speed.validity.hold_time "
            f"{sc.hold_periods * qz.Ts * 1e3:.6g} ms",
        ),
    ]
    out += [
        ("AMB_T_BITS", f"{T_BITS}u", "fraction bits of the grid position and weight"),
        ("AMB_T_ONE", _i32(1 << T_BITS), "one grid interval"),
        (
            "AMB_MAX_STRIDE",
            f"{max(1, *(t.storage.set_size for t in qz.modes.values()))}u",
            "largest gain set [int32] (at least 1)",
        ),
    ]
    out += [
        (
            "AMB_SCHED_RECIP",
            f"INT64_C({sc.recip})",
            f"grid points per mrad/s, Q{T_BITS + sc.recip_shift}",
        ),
        ("AMB_SCHED_RECIP_SHIFT", f"{sc.recip_shift}u", "shift of w * AMB_SCHED_RECIP"),
    ]
    if sc.method == "interpolate":
        out.append(("AMB_SCHED_LAST_J", _i32(sc.points - 2), "last lower index of an interval"))
    out += _recovery_constants(qz)
    seen: dict[str, None] = {}
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        for term in t.law.terms:
            for c in term.constants():
                if c[0] not in seen:
                    seen[c[0]] = None
                    out.append(c)
    return [{"name": n, "literal": lit, "doc": doc} for n, lit, doc in out]


def _recovery_constants(qz: Quantized) -> list[tuple[str, str, str]]:
    """The recovery's constants (:mod:`amb_codegen.quantize.recovery`)."""
    rc = recovery(qz.limits, qz.Ts)
    cur = (interface.CUR_PER_A, "A")
    ms = 1e3 * qz.Ts
    return [
        ("AMB_PROBE_CURRENT", _i32(rc.probe), describe_raw(rc.probe, *cur) + ": recovery probe"),
        (
            "AMB_PROBE_FOLLOW",
            _i32(rc.follow),
            describe_raw(rc.follow, *cur) + ": a probed coil carrying less does not follow",
        ),
        ("AMB_PROBE_ON", f"{rc.probe_on}u", f"probe on [periods] ({rc.probe_on * ms:g} ms)"),
        ("AMB_PROBE_CHECK", f"{rc.probe_check}u", "the last periods of the probe checked"),
        (
            "AMB_PROBE_TOTAL",
            f"{rc.probe_total}u",
            f"probe and release [periods] ({rc.probe_total * ms:g} ms)",
        ),
        (
            "AMB_LIFT_PERIODS",
            f"{rc.lift_periods}u",
            f"lift-off ramp [periods] ({rc.lift_periods * qz.Ts:g} s)",
        ),
        (
            "AMB_LIFT_RECIP",
            f"UINT32_C({rc.lift_recip})",
            "2^AMB_LIFT_SHIFT / AMB_LIFT_PERIODS, rounded",
        ),
        ("AMB_LIFT_SHIFT", f"{rc.lift_shift}u", "fraction bits of AMB_LIFT_RECIP"),
        ("AMB_LIFT_FRAC", f"{rc.lift_frac}u", "fraction bits of the lift-off's ramp"),
        ("AMB_LIFT_ONE", f"INT32_C({1 << rc.lift_frac})", "1 nm in the lift-off's ramp"),
        (
            "AMB_LIFT_STEP_SHIFT",
            f"{rc.lift_shift - rc.lift_frac}u",
            "shift of y0 AMB_LIFT_RECIP to the ramp's step per period",
        ),
    ]


def _fields(fields: tuple[interface.Field, ...]) -> list[dict[str, str]]:
    return [
        {
            "ctype": f.ctype,
            "name": f.name,
            "dims": f"[{f.count}]" if f.count > 1 else "",
            "doc": f.doc + (f", scale {f.scale:g} {f.unit}" if f.scale is not None else ""),
        }
        for f in fields
    ]


def context(cfg: Config, qz: Quantized) -> dict[str, Any]:
    """The one dictionary every template renders from."""
    speeds = [float(w) for w in qz.speeds]
    return {
        "tool_version": __version__,
        "api_version": f"{interface.API_VERSION}u",
        "digest": cfg.digest,
        "generation": f"0x{cfg.digest[:8]}UL",
        "Ts_text": f"{cfg.Ts * 1e6:g} us",
        "modes": [
            {"name": m.macro, "literal": f"{m.code}u", "doc": m.doc} for m in interface.MODES
        ],
        "flags": [
            {"name": f.name, "literal": f"0x{f.mask:04X}u", "doc": f.doc} for f in interface.FLAGS
        ],
        "commands": [
            {"name": c.name, "literal": f"0x{c.mask:04X}u", "doc": c.doc}
            for c in interface.COMMANDS
        ],
        "inputs": _fields(interface.INPUT_FIELDS),
        "outputs": _fields(interface.OUTPUT_FIELDS),
        "constants": _constants(qz),
        "mode_count": len(qz.modes),
        "tables": [_mode_table(t, speeds) for t in sorted(qz.modes.values(), key=lambda t: t.code)],
        "state_vars": _state_vars(qz),
        "state_loops": _state_loops(qz),
        "period_fragments": _period_fragments(qz),
        **_signals(qz),
        "sched_arrays": _sched_arrays(qz),
        "sched_fallback": _sched_fallback(qz),
        "interpolate": qz.sched.method == "interpolate",
        **_sched_buffers(qz),
        "t_bits": T_BITS,
        "sched_doc": (
            "interpolate: the gains are linear in the speed between two table points"
            if qz.sched.method == "interpolate"
            else f"nearest with hysteresis {cfg.schedule.hysteresis:g} of the grid spacing"
        ),
        "bearings": [
            {"name": b.name, "coils": list(b.coils), "bit": b.bit, "flag": "RESIDUAL_" + b.name}
            for b in interface.BEARINGS
        ],
        "board": board_context(cfg, qz.board),
    }


# ---------------------------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------------------------
def render(cfg: Config, qz: Quantized) -> dict[str, bytes]:
    """Every file of the output folder: relative name -> content."""
    env = environment()
    ctx = context(cfg, qz)
    files: dict[str, bytes] = {}
    for template, out, purpose in TEMPLATES:
        text = env.get_template(template).render(ctx, file=out, purpose=purpose)
        files[out] = text.encode("utf-8")
    doc = json.dumps(manifest(cfg, qz, SOURCES), indent=2, sort_keys=True, allow_nan=False) + "\n"
    files["manifest.json"] = doc.encode("utf-8")
    shell = firmware_dir()
    for name in FIRMWARE:
        files[name] = (shell / name).read_bytes()
    return files
