"""Worst-case cost of one ``amb_step``: operations counted by construction, C28x cycles, RAM.

The counts follow the generated C statement by statement (``templates/amb_controller.c.j2``,
``amb_fault.c.j2``, ``amb_scheduler.c.j2``, ``amb_fixed.h.j2``), for the worst path: every
conditional branch taken, the scheduler updating and searching in the same period (or, for
``interpolate``, filling the whole shadow set), both detectors running; functions declared
``static inline`` are counted inline, every other function as a call; loops are not unrolled.
Each operation class has one documented C28x cost (:data:`OP_CYCLES`); their sum is an
*estimate* for cl2000 ``-O2``, to be confirmed on the target with a CPU-timer measurement
around ``amb_step``.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from amb_codegen.interface import MODE_CODES
from amb_codegen.law.description import state_vars
from amb_codegen.law.term import CLAMP, ops
from amb_codegen.quantize import ModeTable, Quantized
from amb_codegen.quantize.board import SYSCLK_HZ

#: The share of the period the controller's worst mode may take (the rest is the shell's ISR,
#: the background loop and headroom).
BUDGET_SHARE = 0.1


def period_cycles(Ts: float) -> int:
    """CPU cycles per control period at the F28335's 150 MHz SYSCLKOUT (15 000 at 10 kHz)."""
    return round(SYSCLK_HZ * Ts)


def cycle_target(Ts: float) -> int:
    """The cycle budget of the worst mode: :data:`BUDGET_SHARE` of the period (1500 at 10 kHz)."""
    return math.floor(BUDGET_SHARE * period_cycles(Ts))


@dataclass(frozen=True)
class OpCost:
    """C28x cycles of one operation class and where the figure comes from."""

    cycles: int
    why: str


#: Cycle cost per operation class (TMS320C28x CPU and Instruction Set Reference, SPRU430).
OP_CYCLES: dict[str, OpCost] = {
    "mul": OpCost(
        4,
        "32x32->64 product: MOVL XT + IMPYL P + QMPYL ACC (1 cycle each) + 1 "
        "for the operand address",
    ),
    "add64": OpCost(3, "64-bit add/subtract/negate: ADDUL P + ADDCL ACC + a MOVL of the pair"),
    "shift64": OpCost(2, "64-bit shift by a count: MOV T + ASR64/LSL64 ACC:P,T"),
    "alu": OpCost(1, "16/32-bit add, subtract, or, and, shift (ADDL, SUBL, OR, LSL: 1 cycle)"),
    "select": OpCost(
        3, "compare and conditional move or MINL/MAXL (the ?: saturations), 64-bit compare included"
    ),
    "branch": OpCost(7, "conditional branch or loop test, counted as taken (7; 4 when not)"),
    "move": OpCost(1, "16/32-bit load or store (MOV/MOVL)"),
    "call": OpCost(12, "call and return: LCR 4 + LRETR 4 + register save/restore ~4"),
}


def _n(c: Counter[str], k: int) -> Counter[str]:
    return Counter({key: v * k for key, v in c.items()})


RSHR_VAR = ops(add64=1, shift64=3)  # amb_rshr64 with a variable n: (1 << n) / 2, add, shift
LOOP = ops(branch=1, alu=1)  # one iteration's test and increment


def _inputs() -> Counter[str]:
    omega = ops(select=3, alu=1, move=2)  # two ?: and the flag
    per = _n(CLAMP, 2) + ops(move=2) + LOOP  # pos, cur, ref (the terms' history: _period)
    return omega + _n(per, 4)


def _fault(live: int) -> Counter[str]:
    coil = ops(alu=4, select=4, move=5) + LOOP  # 2 differences, 2 |.|, min, > threshold
    bearing = ops(branch=1) + _n(coil, 2) + ops(select=4, alu=3, move=3) + LOOP
    return (
        ops(call=1, branch=1, alu=2, move=3)
        + _n(bearing, live)
        + _n(LOOP + ops(branch=1), 2 - live)
    )


def _scheduler(q: Quantized, mode: ModeTable | None) -> Counter[str]:
    sc = q.sched
    c = ops(call=1, branch=1, alu=1, select=1, move=2)  # tick test, increment, wrap
    c += _validity()
    if sc.method == "interpolate":
        c += ops(mul=1, select=2, alu=2, move=4) + RSHR_VAR + ops(shift64=1)  # x, j, t
        if mode is not None:  # the update (or a switch) fills the shadow set
            row = ops(move=3, add64=2, mul=1) + RSHR_VAR + LOOP
            c += ops(call=1, branch=1, alu=3) + _n(row, mode.stride)
        return c
    search = ops(alu=3, move=1, select=3) + LOOP
    hold = ops(call=1, branch=1, select=3, alu=2, move=3)  # leave the band? then search
    return c + hold + _n(search, sc.search_steps)


def _validity() -> Counter[str]:
    """``amb_sched_validity`` on its worst path, a valid speed (the one that updates and
    searches): the test, the resync test, three stores, the tick reset and the update's
    ``speed_ok`` test."""
    return ops(call=1, branch=2, select=3, alu=1, move=4)


def _gains() -> Counter[str]:
    # amb_sched_gains: fallback or index, idx * stride, address
    return ops(call=1, alu=3, move=2) + ops(select=1)


def _law(t: ModeTable) -> Counter[str]:
    """The law of one mode (every row: its terms and its output, from the law description)."""
    return _gains() + ops(call=1, branch=2) + _n(t.law.row_ops(), t.rows)


def _bumpless(t: ModeTable) -> Counter[str]:
    """The switchover's handover: every row's terms hand over their state."""
    return (
        _gains()
        + ops(call=1, branch=2)
        + t.law.switch_prologue_ops()
        + _n(t.law.switch_ops(), t.rows)
    )


def _tail() -> Counter[str]:
    record = ops(call=1, move=1) + _n(ops(select=1, move=4) + LOOP, 4)
    outputs = _n(ops(move=2) + LOOP, 4) + ops(select=2, alu=2, move=3)
    return record + outputs


def _period(q: Quantized) -> Counter[str]:
    """The per-period parts of every term of every mode (each kind once)."""
    kinds: dict[type, Counter[str]] = {}
    for t in q.modes.values():
        for term in t.law.terms:
            kinds.setdefault(type(term), term.period_ops())
    c: Counter[str] = Counter()
    for v in kinds.values():
        c += v
    return c


def step_ops(q: Quantized, mode: str, switch: bool) -> Counter[str]:
    """Operations of the worst ``amb_step`` in ``mode`` (``switch``: the period entering it).

    The worst period of a mode is a scheduler update in which the index leaves its band (a
    full search, or for ``interpolate`` a full shadow fill) with every live coil checked.
    """
    code = MODE_CODES[mode]
    table = next((t for t in q.modes.values() if t.code == code), None)
    live = 2 - bin(code).count("1")
    c = ops(call=1, move=4) + _inputs() + _period(q) + _fault(live) + _tail()
    c += _scheduler(q, table)
    if table is not None:
        c += _law(table)
        if switch:
            c += _bumpless(table) + ops(branch=2)
    return c


def cycles(ops: Counter[str]) -> int:
    """Estimated C28x cycles of ``ops``."""
    return sum(OP_CYCLES[k].cycles * v for k, v in ops.items())


@dataclass(frozen=True)
class ModeCost:
    """Worst-case operations and cycles of one mode, steady and in its switch period."""

    mode: str
    ops: Counter[str]
    cycles: int
    switch_cycles: int


def _struct_words(fields: list[tuple[int, int]]) -> int:
    """Size in 16-bit words of a struct of (words, alignment) members on the C28x."""
    size = 0
    align = 1
    for words, al in fields:
        size += -size % al
        size += words
        align = max(align, al)
    return size + (-size % align)


#: The scheduler's speed-validity members: valid, fallback (uint16_t), stale (uint32_t).
_VALIDITY = [(1, 1), (1, 1), (2, 2)]


def state_words(q: Quantized) -> int:
    """RAM of the controller's static state ``amb_st`` in 16-bit words (C28x layout)."""
    fault = _struct_words([(1, 1), (1, 1), (2, 1), (8, 2), (8, 2)])
    if q.sched.method == "interpolate":
        stride = max(t.stride for t in q.modes.values())
        sched = _struct_words([(1, 1), (2, 2), (2, 2), (1, 1), (4 * stride, 2), *_VALIDITY])
    else:
        sched = _struct_words([(1, 1), (1, 1), *_VALIDITY])
    laws = [t.law for t in sorted(q.modes.values(), key=lambda t: t.code)]
    terms = [(2 * v.count, 2) for v in state_vars(laws)]  # int32_t arrays
    return _struct_words([(1, 1), (1, 1), *terms, (fault, 2), (sched, 2)])


def mode_costs(q: Quantized) -> list[ModeCost]:
    """Costs of every mode (``NORMAL`` ... ``OFF``)."""
    out = []
    for mode in MODE_CODES:
        ops = step_ops(q, mode, switch=False)
        sw = step_ops(q, mode, switch=mode != "NORMAL")
        out.append(ModeCost(mode, ops, cycles(ops), cycles(sw)))
    return out
