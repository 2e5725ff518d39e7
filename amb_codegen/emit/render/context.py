"""The one dictionary every template renders from, assembled from each file's context."""

from __future__ import annotations

from typing import Any

from amb_codegen.config import Config
from amb_codegen.emit.render import law, scheduler, tables
from amb_codegen.emit.render.api import api
from amb_codegen.emit.render.constants import constants
from amb_codegen.emit.render.fault import fault_context
from amb_codegen.emit.shell import board_context
from amb_codegen.fixed import T_BITS
from amb_codegen.quantize import Quantized


def context(cfg: Config, qz: Quantized) -> dict[str, Any]:
    """The one dictionary every template renders from."""
    speeds = [float(w) for w in qz.speeds]
    modes = sorted(qz.modes.values(), key=lambda t: t.code)
    mode_tables = [{**tables.mode_tables(t, speeds), **law.mode_law(t)} for t in modes]
    return {
        **api(cfg),
        "constants": constants(qz),
        "mode_count": len(qz.modes),
        # the law modes' codes are 0 to this
        "law_code_last": len(qz.modes) - 1,
        "tables": mode_tables,
        # the modes amb_resume returns to NORMAL from (entered by a switch)
        "resume_tables": [t for t in mode_tables if t["entered_by_switch"]],
        "state_vars": law.state_vars(qz),
        "state_loops": law.state_loops(qz),
        "period_fragments": law.period_fragments(qz),
        **law.signals(qz),
        "sched_arrays": scheduler.sched_arrays(qz),
        "sched_fallback": scheduler.sched_fallback(qz),
        "interpolate": qz.sched.method == "interpolate",
        "sched_grid": scheduler.grid_read(qz),
        **scheduler.sched_buffers(qz),
        "t_bits": T_BITS,
        "sched_doc": (
            "interpolate: the gains are linear in the speed between two table points"
            if qz.sched.method == "interpolate"
            else f"nearest with hysteresis {cfg.schedule.hysteresis:g} of the grid spacing"
        ),
        **fault_context(),
        "board": board_context(cfg, qz.board),
    }
