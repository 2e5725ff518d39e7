"""``manifest.json``: the C interface as data, so that any host program can drive the library.

Fields in declaration order with C type, count, scale and unit (:mod:`amb_codegen.interface`),
the mode codes and flag bits, and the build's formats and sizes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

from amb_codegen import __version__, interface
from amb_codegen.config import Config
from amb_codegen.emit.shell import FIRMWARE
from amb_codegen.interface import LAW_MODES
from amb_codegen.law.bending import BendingFilter
from amb_codegen.law.description import ModeLaw
from amb_codegen.law.terms import FilteredDifference
from amb_codegen.quantize import Quantized


def _field_json(f: interface.Field) -> dict[str, Any]:
    d: dict[str, Any] = {"name": f.name, "ctype": f.ctype, "count": f.count, "doc": f.doc}
    if f.scale is not None:
        d.update(scale=f.scale, offset=0, unit=f.unit)
    return d


def law_json(cfg: Config, law: ModeLaw) -> dict[str, Any]:
    """The derivative in force in ``law`` (the cutoff the coefficient implements), the
    amplifier the verified loop holds and the bending filter (its parameters per mode and
    formats; ``manifest.json`` and ``design --json``: ``law``)."""
    term = next(t for t in law.terms if t.block == "D")
    d: dict[str, Any] = {
        "kind": type(term).__name__,
        "cutoff_hz_configured": cfg.law.derivative_cutoff_hz,
        "cutoff_chosen_by_tool": cfg.law.derivative_cutoff_hz == 0.0,
    }
    if isinstance(term, FilteredDifference):
        d.update(
            cutoff_hz=term.cutoff_hz(cfg.Ts),
            coef=term.coef,
            coef_bits=term.coef_bits,
            state_frac_bits=term.frac_bits,
        )
    out: dict[str, Any] = {"derivative": d, "amplifier_bandwidth_hz": cfg.amplifier.bandwidth_hz}
    bend = next((t for t in law.terms if isinstance(t, BendingFilter)), None)
    out["bending_filter"] = {"enabled": bend is not None}
    if bend is not None:
        out["bending_filter"].update(
            coef_bits=bend.coef_bits,
            frac_bits=bend.frac_bits,
            modes={
                m.name: asdict(bend.for_mode(m.code).params)
                for m in sorted(LAW_MODES.values(), key=lambda m: m.code)
            },
        )
    return out


def manifest(cfg: Config, qz: Quantized, sources: Sequence[str]) -> dict[str, Any]:
    """``manifest.json`` (the C interface, README "C API") plus the build's formats and sizes.

    Parameters
    ----------
    cfg : Config
        The configuration (digest, Ts).
    qz : Quantized
        The tables and formats the C holds.
    sources : sequence of str
        The controller's portable C sources.
    """
    lim = qz.limits
    return {
        "api_version": interface.API_VERSION,
        "tool_version": __version__,
        "config_sha256": cfg.digest,
        "sources": list(sources),
        "include_dirs": ["."],
        "firmware": {
            "files": sorted(FIRMWARE),
            "board_header": "amb_board.h",
            "needs": "TI's cl2000 and C2000Ware (the Makefile beside it)",
        },
        "header": "amb_controller.h",
        "structs": {
            "amb_input_t": [_field_json(f) for f in interface.INPUT_FIELDS],
            "amb_output_t": [_field_json(f) for f in interface.OUTPUT_FIELDS],
        },
        "modes": dict(interface.MODE_CODES),
        "flags": {f.name: f.mask for f in interface.FLAGS},
        "commands": {c.name: c.mask for c in interface.COMMANDS},
        "flag_docs": {f.name: f.doc for f in interface.FLAGS},
        "Ts": cfg.Ts,
        "law": law_json(cfg, next(iter(qz.modes.values())).law),
        "schedule": {
            "method": qz.sched.method,
            "points": qz.sched.points,
            "update_divider": lim.divider,
            "speeds_rad_s": [float(w) for w in qz.speeds],
            "speed_hold_periods": qz.sched.hold_periods,
            # per law mode: the fallback set's table index while speed_ok is 0 (None: not
            # chosen by the build pipeline, so not verified)
            "fallback_index": {
                t.name: (qz.sched.fallback[t.code] if t.code < len(qz.sched.fallback) else None)
                for t in sorted(qz.modes.values(), key=lambda t: t.code)
            },
        },
        "fixed_point": {
            # the law's accumulator is in whole uA; the integrators keep fraction bits
            "law_frac_bits": 0,
            "integrator_frac_bits": lim.frac_bits,
            "gains": {
                f.name: {
                    "frac_bits": f.frac_bits,
                    "shift": f.shift,
                    "lsb": f.lsb,
                    "unit": f.unit,
                    "max_raw": f.max_raw,
                    "rel_error": f.rel_error,
                }
                for t in qz.modes.values()
                for f in t.formats
            },
        },
        "limits_raw": {
            "pos_max": lim.pos_max,
            "cur_max": lim.cur_max,
            "omega_max": lim.omega_max,
            "iref_max": lim.iref_max,
            "integrator_max": lim.s_max,
            "det_alpha": lim.detector.alpha_q,
            "det_slew": lim.detector.slew,
            "det_allowance": lim.detector.allowance,
            "det_limit": lim.detector.limit,
            "det_clip": lim.detector.clip,
            "amp_fault_periods": lim.detector.amp_periods,
            "transfer_shift": lim.transfer_shift,
            "transfer_max": lim.transfer_max,
        },
        "table_words": qz.table_words,
    }
