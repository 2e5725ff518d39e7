"""The context of ``amb_scheduler.c`` and ``amb_scheduler.h``, and the scheduler's arrays of
``amb_tables.c``.

The scheduler's buffers and its fallback area, the chunked fill of a computed set (per mode:
the entries each period computes, where the last part starts, the affine shift), the fallback
index of each mode and, for ``nearest``, the midpoints and hysteresis bands.
"""

from __future__ import annotations

from typing import Any

from amb_codegen import interface
from amb_codegen.emit.render.names import entry
from amb_codegen.fixed import INT32_MAX, INT32_MIN, T_BITS, describe_raw
from amb_codegen.law import scheduler
from amb_codegen.quantize import ModeTable, Quantized
from amb_codegen.quantize.notch_term import IntNotch


def grid_read(qz: Quantized) -> bool:
    """Whether the C forms the grid position of the speed (``amb_sched_grid``): the
    ``interpolate`` scheduler's sample, and an interpolating notch's gains every period
    (:attr:`~amb_codegen.quantize.notch_term.IntNotch.interpolates`)."""
    terms = [term for t in qz.modes.values() for term in t.law.terms]
    notch = any(isinstance(term, IntNotch) and term.interpolates for term in terms)
    return qz.sched.method == "interpolate" or notch


def sched_arrays(qz: Quantized) -> list[dict[str, Any]]:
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
                entry(v, f"j = {j}: {describe_raw(v, *omega)}") for j, v in enumerate(vals)
            ],
        }
        for name, vals, doc in arrays
    ]


def sched_buffers(qz: Quantized) -> dict[str, Any]:
    """``sched_buf``: the entries of each scheduler buffer; ``sched_fills``: per law mode whose
    sets are computed (by code) the tabulated and affine entries of a set computed per period
    and the periods its fill takes; ``sched_diff32``: every step between neighbouring rows of
    every table fits int32 (the interpolation then takes one product per entry);
    ``sched_fill_after``: a fill runs in the periods after its sample's (schedule.update_divider
    > 1); ``sched_split``: the nearest index found in the period after the sample;
    ``sched_unfilled``: the periods of AMB_SCHED_DIVIDER that compute no part of a fill (the
    sample's, and with ``sched_split`` the index's)."""
    tabs = sorted(qz.modes.values(), key=lambda t: t.code)
    sizes = [(t.storage.n_table, len(t.storage.affine)) for t in tabs]
    div = qz.limits.divider
    method = qz.sched.method
    split = scheduler.split(method, div)
    steps = (
        b - a
        for t in tabs
        for r0, r1 in zip(t.storage.table, t.storage.table[1:], strict=False)
        for a, b in zip(r0, r1, strict=True)
    )
    return {
        "sched_diff32": all(INT32_MIN <= d <= INT32_MAX for d in steps),
        "sched_buf": scheduler.shadow_entries(qz.sched.method, sizes),
        "sched_fills": [
            {
                "code": t.code,
                "table": scheduler.chunk_entries(nt, div, method),
                "affine": scheduler.chunk_entries(na, div, method),
                "periods": scheduler.fill_periods(nt, na, div, method),
                **_sched_chunk_consts(t, div, method),
            }
            for t, (nt, na) in zip(tabs, sizes, strict=True)
            for fill in [scheduler.computed(method, nt, na)]
            if fill
        ],
        "sched_fill_after": div > 1,
        "sched_split": split,
        "sched_unfilled": 2 if split else 1,
        **_sched_fallback_area(qz),
    }


def _sched_chunk_consts(t: ModeTable, div: int, method: str) -> dict[str, Any]:
    """The constants of mode ``t``'s part of ``amb_sched_chunk`` (one ``case`` per mode whose
    sets are computed): its entries of each kind, where the last part of each starts
    (``*_last``: ``n - chunk``) and whether a part's start must be clipped to it (the chunk
    does not divide the entries), the affine shift and its rounding term; the index of each
    entry of a part (``table_ks``; ``affine_pairs``: with the indices of its c0 and c1) and
    whether a part is one entry (its start is the period's index)."""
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
        "table_one": ct == 1,
        "table_ks": list(range(ct)),
        "affine_one": ca == 1,
        "affine_pairs": [{"k": k, "c0": 2 * k, "c1": 2 * k + 1} for k in range(ca)],
    }


def _sched_fallback_area(qz: Quantized) -> dict[str, Any]:
    """``sched_fb``: the int32 entries of the scheduler's area of computed fallback sets;
    ``sched_fb_at``: per law mode (by code) where its set starts there;
    ``sched_fb_modes``: the modes whose fallback set is computed (by ``amb_sched_init``), each
    with its code, table index and start; ``sched_init_set``: the normal mode's fallback set
    (amb_sched_init puts it in force)."""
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
    }


def sched_fallback(qz: Quantized) -> list[dict[str, str]]:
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
