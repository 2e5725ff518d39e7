"""The control ISR's paths, the call graph from it, and :func:`isr_costs`.

:func:`isr_costs` parses the rendered sources (:func:`program`), finds the control ISR
(:func:`isr_name`: the function main.c puts on ``PieVectTable.ADCINT``) and walks it once per
mode and path (:data:`PATHS`, each fixing what :func:`path_pins` says) with a
:class:`~amb_codegen.emit.cost.walker.Walker`: the shell's conversions, HAL calls and
``amb_step`` with every callee.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping

from amb_codegen.emit import csyntax
from amb_codegen.emit.cost.facts import isr_name
from amb_codegen.emit.cost.memo import Memo
from amb_codegen.emit.cost.prices import PRICES, cycles
from amb_codegen.emit.cost.results import IsrCost, ModeCost, PathCost
from amb_codegen.emit.cost.walker import Walker
from amb_codegen.emit.csyntax import Program
from amb_codegen.emit.placement import Placement, placement
from amb_codegen.interface import MODE_CODES

#: The paths of one period the cost is counted for: the scheduler's tick (0: it updates),
#: whether the mode changes in it, and ``recover``: a scheduler update during the recovery
#: (``AMB_CMD_CLEAR_FAULT``: the lift-off's ramp in NORMAL, the probe of the dead bearing in a
#: fault mode; the recovery's state left to the walk, so its dearer branches count).
PATHS: tuple[str, ...] = ("steady", "update", "switch", "recover")


#: ``AMB_STATE_MARK`` of the generated controller: the mark ``amb_init`` leaves in its state.
STATE_MARK = 0x5AA5C33C


def path_pins(mode: str, path: str) -> dict[tuple[str, str], int]:
    """What a path fixes: the detector's verdict ``dead`` (the mode), the mode before (the
    same, or for a switch NORMAL, or FAULT_A for a switch into NORMAL), the scheduler's tick
    (0 for an update, which a switch or a recovery period may coincide with), a primed
    detector whose latched declarations are the mode before, no first period, a valid speed
    (the fallback's gain set is refreshed only in the period it comes or goes, like a mode
    switch), and but for ``recover`` and a switch into NORMAL (a recovery's end) no
    recovery."""
    code = MODE_CODES[mode]
    before = code
    if path == "switch":
        before = MODE_CODES["NORMAL"] if code != MODE_CODES["NORMAL"] else MODE_CODES["FAULT_A"]
    tick = 1 if path == "steady" else 0
    pins = {
        ("amb_step", "dead"): code,
        ("amb_step", "amb_st.mode"): before,
        ("amb_step", "amb_st.first"): 0,
        # no bearing's detector starts afresh (the period after amb_init or a recovery, whose
        # priming of a bearing is cheaper than that bearing's CUSUM and models it replaces)
        ("amb_fault_update", "f->fresh"): 0,
        # the declarations latched before the period: the mode before (amb_recover clears
        # both together)
        ("amb_fault_update", "f->dead"): before,
        ("amb_sched_update", "s->tick"): tick,
        ("amb_sched_update", "first"): 0,
        ("amb_sched_update", "leave"): 1,
        # a valid speed, as in the period before: no fallback coming or going, no resync
        ("amb_sched_update", "speed_ok"): 1,
        ("amb_sched_update", "resync"): 0,
        ("amb_sched_update", "was_fallback"): 0,
        # no period without a valid speed, before this one or in it (the fallback not in force)
        ("amb_sched_validity", "s->stale"): 0,
        ("amb_sched_update", "s->stale"): 0,
        # a state amb_init has written
        ("amb_step", "amb_st.mark"): STATE_MARK,
        # the mode before, as amb_recover reads it (a landing asked in a switch period starts
        # in the next one)
        ("amb_recover", "amb_st.mode"): before,
    }
    if path != "recover":
        # no recovery: no probe in progress, no lift-off running; outside a switch period no
        # command (a switch period's is counted: its landing waits for the next period, a
        # CLEAR_FAULT starts a probe or, into OFF, the lift-off)
        pins |= {
            ("amb_recover", "rc->probe"): 0,
            ("amb_probe_refs", "rc->probe"): 0,
            ("amb_lift_error", "rc->lift"): 0,
        }
        if path != "switch":
            pins[("amb_recover", "ask")] = 0
            pins[("amb_recover", "landing")] = 0
    if path == "switch" and code == MODE_CODES["NORMAL"]:
        # a switch into NORMAL ends a recovery: the detector still has the fault mode before,
        # amb_recover's probe completes in it (its state left to the walk) and returns NORMAL
        del pins[("amb_step", "dead")]
        del pins[("amb_recover", "rc->probe")]
        # the probe completes in the branch of amb_recover that no landing asked takes
        pins[("amb_recover", "landing")] = 0
        pins[("amb_recover", "dead")] = before
        pins[("amb_recover", "return")] = code
    return pins


def program(files: Mapping[str, bytes]) -> tuple[Program, Placement]:
    """The parsed rendered sources and their placement by ``F28335_amb.cmd``."""
    prog = csyntax.parse(files)
    return prog, placement(files["F28335_amb.cmd"].decode("utf-8"), prog)


def isr_costs(files: Mapping[str, bytes]) -> IsrCost:
    """The whole control ISR's worst case per mode and path, from the rendered ``files``."""
    prog, place = program(files)
    isr = isr_name(prog)
    # every path's walk shares the activations priced before (most functions are entered
    # alike on many paths)
    memo = Memo(prog, place)
    helpers: set[str] = set()
    modes = []
    for mode in MODE_CODES:
        paths = {}
        for path in PATHS:
            w = Walker(prog, place, path_pins(mode, path), memo)
            w.part_owners = (isr, "amb_step")
            f = prog.functions[isr]
            flash = place.section_kind(place.code_section(isr)) != "ram"
            ops, _ = w.function(f, {}, flash)
            ops += Counter({"isr": 1})
            helpers |= w.helpers
            parts = sorted(
                [("isr entry/exit", PRICES["isr"].cycles), *w.parts.items()], key=lambda kv: -kv[1]
            )
            paths[path] = PathCost(ops, cycles(ops), tuple(parts))
        modes.append(ModeCost(mode, paths))
    return IsrCost(isr, tuple(modes), memo.facts.call_graph(isr), tuple(sorted(helpers)))
