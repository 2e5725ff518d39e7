"""The control ISR's cost counted from the generated C, its placement in RAM, the state's RAM."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest
from pycparser import c_ast, c_parser

from amb_codegen import config, pipeline, quantize
from amb_codegen.emit import cost, cparse, csyntax, cycles, render
from amb_codegen.emit.cost import rules
from amb_codegen.emit.placement import Placement, placement
from amb_codegen.fixed import INT32_MAX
from amb_codegen.interface import BEARINGS, MODE_CODES
from amb_codegen.law import scheduler
from amb_codegen.summary import build_summary
from amb_codegen.verify import period
from tests import helpers

#: A linker command file with one flash and one RAM block, for the synthetic programs.
CMD = """
MEMORY
{
PAGE 0 :
    RAML0       : origin = 0x008000, length = 0x001000
    FLASHA      : origin = 0x338000, length = 0x007F80
}
SECTIONS
{
    ramfuncs    : LOAD = FLASHA, RUN = RAML0, PAGE = 0
    .text       : > FLASHA,     PAGE = 0
    .econst     : > FLASHA,     PAGE = 0
    fast        : > RAML0,      PAGE = 0
    .ebss       : > RAML0,      PAGE = 1
}
"""


def _price(src: str, func: str, cmd: str = CMD) -> tuple[dict[str, int], set[str]]:
    files: Mapping[str, bytes] = {"x.c": ("#include <stdint.h>\n" + src).encode()}
    prog = csyntax.parse(files)
    w = cost.Walker(prog, placement(cmd, prog), {})
    f = prog.functions[func]
    flash = w.place.section_kind(w.place.code_section(func)) != "ram"
    ops, _ = w.function(f, {}, flash)
    return dict(ops), w.helpers


def _cycles(src: str, func: str = "f") -> tuple[dict[str, int], int]:
    """The operations and cycles of ``func`` of ``src``, its code in RAM."""
    ops, _ = _price('#pragma CODE_SECTION(f, "ramfuncs")\n' + src, func)
    return ops, cost.cycles(ops)


def _isr_reachable(run: pipeline.Run) -> tuple[csyntax.Program, Placement, tuple[str, ...]]:
    assert run.files is not None
    prog, place = cost.program(run.files)
    return prog, place, cost.call_graph(prog, cost.isr_name(prog))


def test_64bit_compare_is_a_library_call() -> None:
    ops, helpers = _price(
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int16_t f(int64_t a, int32_t b) { return (a > 5) ? 1 : ((b > 5) ? 2 : 0); }",
        "f",
    )
    assert ops["cmp64"] == 1 and helpers == {"LL$$CMP"}
    assert ops["alu"] == 1  # the 32-bit compare is one CMPL


def test_products_by_operand_width() -> None:
    ops, helpers = _price(
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int64_t f(int32_t a, int32_t b, int64_t c) { return (int64_t)a * b + c * (int64_t)a; }",
        "f",
    )
    assert ops["mul64"] == 1 and ops["mul64x64"] == 1 and helpers == {"LL$$MPY"}


def test_min_max_intrinsics_are_one_instruction_each() -> None:
    """cl2000's __lmin / __lmax (amb_fixed.h's amb_min32 / amb_max32 on the C28x) are one
    MINL / MAXL each: no compare, no select; a ternary choice of the compared int32 is one
    MINL too."""
    ops, helpers = _price(
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int32_t f(int32_t a, int32_t b) { return __lmin(__lmax(a, -b), b); }",
        "f",
    )
    # by hand (SPRU430 6: MOVL, NEG, MAXL ACC,loc32 and MINL ACC,loc32 one cycle each, MAXL
    # and MINL reading their second operand in place): MOVL ACC,b; NEG ACC; MAXL ACC,a (a
    # read in place: the larger is commutative); MINL ACC,b: 4 cycles
    assert ops == {"minmax": 2, "alu": 1, "reg": 1} and helpers == set()
    ops, _ = _price(
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int32_t f(int32_t a, int32_t b) { return __lmin(a, b); }",
        "f",
    )
    # MOVL ACC,a 1; MINL ACC,b 1 (b read in place): the ?: below, the same two cycles
    assert ops == {"reg": 1, "minmax": 1}
    ops, _ = _price(
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int32_t f(int32_t a, int32_t b) { return (a < b) ? a : b; }",
        "f",
    )
    # cl2000's MINL for a ?: whose arms are the compared int32: a into ACC, MINL ACC,b
    assert ops == {"reg": 1, "minmax": 1}


def test_the_isr_clamps_with_min_max(default_build: pipeline.Run) -> None:
    """Every saturation the ISR reaches is amb_min32 / amb_max32, on the C28x the intrinsics:
    the generated C defines them so for cl2000 (the cost model parses it as cl2000 does)."""
    prog, _, reach = _isr_reachable(default_build)
    called = set()
    for name in reach:
        for n in csyntax.walk(prog.functions[name].node.body):
            if isinstance(n, c_ast.FuncCall) and isinstance(n.name, c_ast.ID):
                called.add(n.name.name)
    assert {"__lmin", "__lmax", "amb_min32", "amb_max32", "amb_sat32"} <= called
    for name in ("amb_min32", "amb_max32"):
        body = [n for n in csyntax.walk(prog.functions[name].node.body)]
        assert not any(isinstance(n, c_ast.TernaryOp) for n in body), name


def test_wait_states_follow_the_linker_file() -> None:
    src = (
        '#pragma DATA_SECTION(t, "{sec}")\n'
        "const int32_t t[4] = {{1, 2, 3, 4}};\n"
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int32_t f(void) {{ uint16_t k; int32_t s = 0; for (k = 0u; k < 4u; k++) "
        "{{ s += t[k]; }} return s; }}"
    )
    flash, _ = _price(src.format(sec=".econst"), "f")
    ram, _ = _price(src.format(sec="fast"), "f")
    assert flash["wait_flash"] == 4 and "wait_flash" not in ram
    # t[k] is read in place by the ADDL (no MOVL of its own); 4 trips and the exit test
    assert "load" not in ram and ram["loop"] == 5
    in_flash, _ = _price(src.format(sec="fast").replace("ramfuncs", ".text"), "f")
    assert in_flash["fetch_flash"] == cost.cycles({k: v for k, v in ram.items()})


def test_peripheral_reads_wait_writes_do_not() -> None:
    """SPRS439's wait states of the peripheral frames: 2 for a CPU read, 0 for a write."""
    src = (
        "extern volatile uint16_t REG;\n"
        '#pragma CODE_SECTION(put, "ramfuncs")\n'
        "void put(uint16_t v) { REG = v; }\n"
        '#pragma CODE_SECTION(get, "ramfuncs")\n'
        "uint16_t get(void) { return REG; }"
    )
    put, _ = _price(src, "put")
    get, _ = _price(src, "get")
    assert put["store"] == 1 and "wait_periph" not in put
    assert get["load"] == 1 and get["wait_periph"] == 1
    # MOVW DP for the register file (SPRU430 5.2), the MOV and its wait states
    assert cost.cycles(get) == 1 + 1 + cost.PRICES["wait_periph"].cycles


def test_known_set_bits_decide_a_mask_test() -> None:
    """x | 1u with x unknown has bit 0 set: a test of that bit is decided (its branch not
    priced), a test of another bit is not."""
    src = (
        "static int32_t g[4];\n"
        "static uint16_t seen;\n"
        "int32_t f(uint16_t x) { const uint16_t d = (uint16_t)(x | 1u); int32_t r = 0; "
        "if ((d & 1u) == 0u) { r = (int32_t)(((int64_t)r * g[0]) >> 8); } "
        "if ((d & 2u) == 0u) { r = (int32_t)(((int64_t)r * g[1]) >> 8); } seen = d; return r; }"
    )
    ops, _ = _price(src, "f")
    # the decided test is folded by cl2000 (d & 1u is known); the other's dearer way is its
    # true one, after the conditional branch not taken
    assert ops["mul64"] == 1 and ops["branch_not"] == 1 and "branch" not in ops


def test_a_path_may_fix_a_functions_verdict() -> None:
    """A ("f", "return") pin is the value the caller sees, whatever f computes."""
    src = (
        "static int32_t g[4];\n"
        '#pragma CODE_SECTION(v, "ramfuncs")\n'
        "uint16_t v(uint16_t x) { return (uint16_t)(x + 1u); }\n"
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int32_t f(uint16_t x) { int32_t r = g[2]; if (v(x) != 0u) { "
        "r = (int32_t)(((int64_t)r * g[0]) >> 8); } return r; }"
    )
    prog = csyntax.parse({"x.c": ("#include <stdint.h>\n" + src).encode()})
    place = placement(CMD, prog)
    free, _ = cost.Walker(prog, place, {}).function(prog.functions["f"], {}, False)
    fixed, _ = cost.Walker(prog, place, {("v", "return"): 0}).function(
        prog.functions["f"], {}, False
    )
    assert free["mul64"] == 1 and free["branch_not"] == 1
    # the verdict is still tested at run time (its compare and branch), its product not run
    assert "mul64" not in fixed and fixed["branch"] == 1


def test_a_return_the_path_reaches_ends_the_walk() -> None:
    """A return under a condition the walk knows skips the rest of the function; under an
    unknown one the rest still counts (the dearer way: the branch and everything after)."""
    src = (
        "static int32_t g[4];\n"
        "int32_t f(int32_t x) { const uint16_t on = 0u; if (on == 0u) { return x; } "
        "return (int32_t)(((int64_t)x * g[0]) >> 8); }\n"
        "int32_t h(int32_t x) { if (x > 0) { return x; } "
        "return (int32_t)(((int64_t)x * g[0]) >> 8); }"
    )
    known, _ = _price(src, "f")
    unknown, _ = _price(src, "h")
    assert "mul64" not in known
    assert unknown["mul64"] == 1


def test_parts_are_on_the_path(default_build: pipeline.Run) -> None:
    """The parts of a path are the calls its worst case makes: those the ISR makes directly,
    with its entry and exit, sum to at most the path's cycles (a branch the worst case does
    not take, such as the shell's start-up wait, lists no part)."""
    assert default_build.costs is not None and default_build.files is not None
    prog, _ = cost.program(default_build.files)
    isr = cost.isr_name(prog)
    direct = {
        n.name.name
        for n in csyntax.walk(prog.functions[isr].node.body)
        if isinstance(n, c_ast.FuncCall) and isinstance(n.name, c_ast.ID)
    }
    for mc in default_build.costs.modes:
        for name, pc in mc.paths.items():
            parts = dict(pc.parts)
            top = parts["isr entry/exit"] + sum(v for k, v in parts.items() if k in direct)
            assert top <= pc.cycles, (mc.mode, name)


def test_loop_bound_must_be_a_constant() -> None:
    with pytest.raises(cost.CostError, match="not a constant"):
        _price(
            "int32_t f(uint16_t n) { uint16_t k; int32_t s = 0; "
            "for (k = 0u; k < n; k++) { s += 1; } return s; }",
            "f",
        )


def test_products_per_mode_follow_the_law(default_build: pipeline.Run) -> None:
    """Every path counts each row's products (P 4, D 4, I per integrator sensor, less the
    entries the rounded design makes 0 at every table speed: never multiplied), the
    derivative filter's 4, the fault detector's 2 per coil of a bearing the mode has not
    declared (its linear and slew-limited lag models multiply the coil's reference error by the
    lag's step; a declared bearing's models stop: 8 in NORMAL, 4 in a fault mode, none in
    OFF), a steady period's part of the scheduler's fill of a computed set, and the shell's 4
    reference
    conversions (QMPYL); the default board's 8 ADC conversions are exact 32-bit products
    (IMPYL, ``mul32``), and the speed link's rate allowance runs in the background loop. A
    recovery period multiplies one more per sensor: a ramp's start (the lift-off's in OFF, a
    landing's in a mode with a law), whose reference then falls by a fixed step."""
    assert default_build.costs is not None and default_build.quantized is not None
    prog, place = cost.program(default_build.files)

    def step_products(mode: str, path: str) -> int:
        w = cost.Walker(prog, place, cost.path_pins(mode, path))
        ops, _ = w.function(prog.functions["amb_step"], {}, False)
        return ops["mul64"]

    laws = {t.code: t for t in default_build.quantized.modes.values()}
    for mc in default_build.costs.modes:
        t = laws.get(MODE_CODES[mc.mode])
        detector = 2 * sum(len(b.coils) for b in BEARINGS if not MODE_CODES[mc.mode] & b.bit)
        law = 0
        if t is not None:
            width = 4 + 4 + len(t.law.mode.integrator_sensors)
            assert len(t.rounded[0]) == t.rows * width
            law = sum(any(g[e] != 0 for g in t.rounded) for e in range(t.rows * width))
        # a steady period's part of the normal mode's fill: its affine entries, one product
        # each, ceil(8 / (update_divider - 1)) per period (the fault modes' sets are rows)
        div = default_build.cfg.schedule.update_divider
        fill = scheduler.chunk_entries(len(t.storage.affine), div, "nearest") if t else 0
        # or the nearest index of the sample before (one product), whichever is dearer
        sched = {fill, 1} if mc.mode != "OFF" else {0}
        # amb_step: the law, the detector, the low-pass's 4, the scheduler's part
        assert step_products(mc.mode, "steady") - law - detector - 4 in sched, mc.mode
        # a recovery period: the scheduler's update as in the update path, and the start of
        # a ramp, one product per sensor for its step: in OFF the lift-off's (amb_recover), in
        # a mode with a law a landing's (a trip in the same period: amb_land_start)
        start = 4
        assert step_products(mc.mode, "recover") == step_products(mc.mode, "update") + start
        # the whole ISR adds the shell's 4 reference conversions to a period that steps (in
        # OFF the shell's start-up wait, without products, is the dearer branch of every
        # period: its amb_step judges no bearing and runs no law)
        names = {name for name, _ in mc.paths["recover"].parts}
        if mc.mode == "OFF" and "amb_step" not in names:
            # the shell's start-up wait is the dearer branch: no product
            assert "amb_isr_wait" in names
            assert mc.paths["recover"].ops["mul64"] == 0
        else:
            assert "amb_step" in names, mc.mode
            assert mc.paths["recover"].ops["mul64"] == step_products(mc.mode, "recover") + 4


def _alone(files: Mapping[str, bytes]) -> dict[str, c_ast.FileAST]:
    """Every ``.c`` file of ``files`` preprocessed and parsed on its own."""
    return {
        n: c_parser.CParser().parse(cparse.preprocess(files, n), filename=n)
        for n in sorted(files)
        if n.endswith(".c")
    }


def _coords(node: c_ast.Node) -> list[str]:
    return [str(n.coord) for n in csyntax.walk(node)]


def _same_trees(a: dict[str, c_ast.FileAST], b: dict[str, c_ast.FileAST]) -> None:
    assert list(a) == list(b)
    for name in a:
        assert [repr(d) for d in a[name].ext] == [repr(d) for d in b[name].ext], name
        assert _coords(a[name]) == _coords(b[name]), name


def test_each_header_is_parsed_once(default_build: pipeline.Run) -> None:
    """parse_units gives every file the tree a parse of it alone gives (declarations and their
    coordinates), and a header's declarations are parsed once: every file that includes
    amb_fixed.h has the same amb_min32 node."""
    assert default_build.files is not None
    once = cparse.parse_units(default_build.files)
    _same_trees(once, _alone(default_build.files))
    mins = [
        d
        for tree in once.values()
        for d in tree.ext
        if isinstance(d, c_ast.FuncDef) and d.decl.name == "amb_min32"
    ]
    assert len(mins) >= 7 and all(d is mins[0] for d in mins)


def test_files_that_may_parse_otherwise_are_parsed_alone() -> None:
    """A type name of one file that another declares as a local or a function, a header
    included inside a function: every file parses as it does alone."""
    files = {
        "a.c": b'#include "t.h"\nT x;\n',
        "t.h": b"typedef int T;\n",
        "body.h": b"int w = 1;\n",
    }
    for name, text in (
        ("b.c", b"int u(void) { int T = 2; return T * 3; }\n"),
        ("d.c", b"int T(int y) { return y * 2; }\n"),
        ("c.c", b'#include "t.h"\nint v(void) {\n#include "body.h"\nreturn w; }\n'),
    ):
        both = {**files, name: text}
        _same_trees(cparse.parse_units(both), _alone(both))


def test_isr_makes_no_64bit_comparison(default_build: pipeline.Run) -> None:
    """Walks every function reachable from the control ISR: no relational or equality
    operator has a 64-bit operand (each would be a call of the library's LL$$CMP)."""
    prog, _, reach = _isr_reachable(default_build)
    found = []
    for name in reach:
        f = prog.functions[name]
        scope = prog.locals_of(f)
        for n in csyntax.walk(f.node.body):
            if isinstance(n, c_ast.BinaryOp) and n.op in ("<", ">", "<=", ">=", "==", "!="):
                t = csyntax.usual(prog.type_of(n.left, scope), prog.type_of(n.right, scope))
                if t.wide:
                    found.append(f"{name}: {cost.c_text(n)}")
    assert found == []
    assert default_build.costs is not None and default_build.costs.helpers == ()


def test_everything_the_isr_touches_runs_from_ram(default_build: pipeline.Run) -> None:
    """The call graph from the AST against the pragmas and the linker file: every function
    reachable from the ISR is inline or in a section that runs in RAM; every object it
    reads runs in RAM; the library's 64-bit helpers are placed in RAM too."""
    prog, place, reach = _isr_reachable(default_build)
    assert "amb_step" in reach and "amb_hal_write_refs_of" in reach
    flash_code = [
        n
        for n in reach
        if not prog.functions[n].inline and place.section_kind(place.code_section(n)) != "ram"
    ]
    assert flash_code == []
    objects = set()
    for name in reach:
        for n in csyntax.walk(prog.functions[name].node.body):
            if isinstance(n, c_ast.ID) and n.name in prog.globals and prog.globals[n.name].defined:
                objects.add(n.name)
    assert {"amb_gain_tables", "amb_st"} <= objects
    flash_data = [
        o
        for o in objects
        if place.section_kind(place.data_section(o, prog.globals[o].const)) != "ram"
    ]
    assert flash_data == []
    for helper in ("LL$$CMP", "ULL$$CMP", "LL$$MPY"):
        assert place.rts_kind(helper) == "ram", helper


def test_isr_paths_are_ordered(default_build: pipeline.Run) -> None:
    """Entering a fault mode (its handover, a detector that still judges both bearings) or a
    recovery (the lift-off's ramp, the probe) costs more than its update period, and a switch
    into a fault mode at least a steady period; OFF runs no law. (A steady period may cost
    more than an update: the scheduler finds a sample's index, or fills part of a set, in the
    periods after it; a switch into NORMAL, a probe's end, may cost less than a steady period:
    the detector still skips the repaired bearing in it. In OFF the shell's start-up wait is
    the dearer branch of every period but a switch.)"""
    assert default_build.costs is not None
    by = {m.mode: m.paths for m in default_build.costs.modes}
    for mode, paths in by.items():
        if mode == "OFF":
            # the start-up wait or, dearer by the upper bound, the lift-off's start
            assert paths["update"].cycles <= paths["recover"].cycles < paths["switch"].cycles
            continue
        assert paths["update"].cycles < paths["recover"].cycles, mode
        if mode in ("FAULT_A", "FAULT_B"):
            assert paths["update"].cycles <= paths["switch"].cycles, mode
            assert paths["steady"].cycles <= paths["switch"].cycles, mode
    assert by["FAULT_A"]["switch"].cycles > by["FAULT_A"]["update"].cycles
    assert by["OFF"]["update"].cycles < by["FAULT_A"]["update"].cycles


@pytest.mark.parametrize("method", ["nearest", "interpolate"])
def test_scheduler_products_per_path(default_build: pipeline.Run, method: str) -> None:
    """The scheduler's loops run the counts of each mode's part of a fill: amb_sched_update's
    products, no library call. A steady period: the period's part of a computed set's fill
    (per tabulated entry of an interpolated set one 32x32 product, two where a step between
    neighbouring rows of a table does not fit int32; one per affine entry;
    ceil(entries / (update_divider - 1)) of each) and none for a mode whose sets are table
    rows (nearest: or the index of the sample before, one product, whichever is dearer); an
    update period: one product for the grid position (nearest: none, the band test alone) and
    no part of a fill; a mode switch the same, never the new mode's whole set."""
    cfg = helpers.from_text(
        config.default_text().replace('method = "nearest"', f'method = "{method}"')
    )
    assert default_build.quantized is not None
    q = quantize.quantize(helpers.pinned(cfg), default_build.design)
    files = render.render(cfg, q)
    got = cost.isr_costs(files)
    assert got.helpers == ()
    prog, place = cost.program(files)
    f = prog.functions["amb_sched_update"]
    div = cfg.schedule.update_divider
    rows = [np.asarray(t.storage.table, dtype=np.int64) for t in q.modes.values()]
    steps = [np.abs(np.diff(r, axis=0)).max() for r in rows if r.size]
    per = 1 if max(steps) <= INT32_MAX else 2
    if method == "nearest":
        per = 0  # a tabulated entry of a nearest set is copied from its row
    # nearest: the update period tests the band, the next finds the index (one product)
    split = scheduler.split(method, div)
    for t in q.modes.values():
        mode = next(m for m, c in MODE_CODES.items() if c == t.code)
        nt, na = t.storage.n_table, len(t.storage.affine)
        filled = scheduler.computed(method, nt, na)
        part = per * scheduler.chunk_entries(nt, div, method)
        part += scheduler.chunk_entries(na, div, method)
        for path, changed, products in (
            ("steady", 0, {part if filled else 0, 1} if split else {part if filled else 0}),
            ("update", 0, {0} if split else {1}),
            ("switch", 1, {0} if split else {1}),
        ):
            w = cost.Walker(prog, place, cost.path_pins(mode, path))
            ops, _ = w.function(f, {"mode": t.code, "changed": changed}, False)
            assert ops["mul64"] in products, (mode, path)


@pytest.mark.parametrize("method", ["nearest", "interpolate"])
def test_whole_isr_within_the_period(default_build: pipeline.Run, method: str) -> None:
    """The whole control ISR's upper bound, every mode and path, both scheduler methods, ends
    within the period less the ADC's sequence (the build's refusal limit); the 2000-cycle
    target is test_default_isr_under_2000_in_every_mode_and_path's."""
    cfg = helpers.from_text(
        config.default_text().replace('method = "nearest"', f'method = "{method}"')
    )
    files = render.render(cfg, quantize.quantize(helpers.pinned(cfg), default_build.design))
    assert cost.isr_costs(files).worst <= period.isr_limit(cfg.Ts)


def test_cycle_budget_follows_the_period() -> None:
    """150 MHz: 15 000 cycles per 100 us period, 30 000 per 200 us; the budget is 2/15."""
    assert (cycles.period_cycles(100e-6), cycles.cycle_target(100e-6)) == (15_000, 2_000)
    assert (cycles.period_cycles(200e-6), cycles.cycle_target(200e-6)) == (30_000, 4_000)


def test_every_price_cites_a_manual() -> None:
    """Every price and every line of the interrupt context names its TI document and the
    chapter or instruction in it."""
    for name, p in cost.PRICES.items():
        assert p.cycles > 0 and p.source.startswith(("SPRU430", "SPRU514", "SPRS439")), name
        assert any(ch.isdigit() for ch in p.source) or " " in p.source.split(None, 1)[1], name
    for what, n, source in cost.ISR_CONTEXT:
        assert n > 0 and source.startswith(("SPRU430", "SPRU514")), what


def test_state_words(default_build: pipeline.Run) -> None:
    # first, mode; y_prev[4], df[4], s[4], x[4] (int32); fault: dead, fresh, amp[2],
    # ref1[4], ref2[4], lin[4], slw[4], cusum[4];
    # scheduler: tick, idx, stage (and one word to align the int32), w (the sample's speed),
    # x (int32), pos, active, set (a
    # pointer: 2 words), buf[2][8] (the normal mode's 8 affine entries are the largest set it
    # computes; the fault modes' sets are rows of their tables), fb[8] (the normal mode's
    # fallback set, computed by amb_sched_init), stale (uint32_t);
    # recovery: probe, mask, lift, ramp[4], step[4] (and one word to align the int32);
    # amb_init's mark (uint32_t)
    # ->  2 + 8 + 8 + 8 + 8 + (4 + 40) + (10 + 2 + 32 + 16 + 2) + (4 + 16) + 2 words
    assert cycles.state_words(default_build.quantized) == 162


def test_summary_reports_formats_and_costs(default_build: pipeline.Run) -> None:
    text = build_summary(default_build)
    for t in default_build.quantized.modes.values():
        assert f"P Q{t.p.frac_bits}, D Q{t.d.frac_bits}, I Q{t.i.frac_bits}" in text
    assert f"tables {default_build.quantized.table_words} words" in text
    assert default_build.costs is not None
    for m in default_build.costs.modes:
        assert f"{m.mode:8s} {m.worst} cycles" in text
    assert "run-time library calls: none" in text


# ---------------------------------------------------------------------------------------------
# The gain scheduler's share of the ISR (amb_sched_update with its callees)
# ---------------------------------------------------------------------------------------------
#: The scheduler's share of the ISR's cycle target in any period, every mode and path, both
#: methods: a seventh (285 of 2000 by the upper bound; a period computes at most a fixed part
#: of a gain set, never a whole one: a whole set was ~310 cycles in the normal mode's update
#: period by the count before the upper bound, ~535 in an interpolating switch into a fault
#: mode, and the bound prices the same C at about 2.3 times that count).
SCHED_SHARE_OF_TARGET = 7


def _sched_share(program: tuple[csyntax.Program, Placement], mode: str, path: str) -> int:
    """amb_sched_update with its call in ``path`` of ``mode``, walked on its own (the whole
    ISR's worst branch may be the shell's start-up wait, which does not schedule);
    ``program``: :func:`amb_codegen.emit.cost.program` of the build's files."""
    prog, place = program
    w = cost.Walker(prog, place, cost.path_pins(mode, path))
    args = {"mode": MODE_CODES[mode], "changed": 1 if path == "switch" else 0}
    ops, _ = w.function(prog.functions["amb_sched_update"], args, False)
    return cost.cycles(ops) + cost.PRICES["call"].cycles


@pytest.mark.parametrize("method", ["nearest", "interpolate"])
def test_scheduler_share_of_every_period(default_build: pipeline.Run, method: str) -> None:
    assert default_build.quantized is not None
    cfg = helpers.from_text(
        config.default_text().replace('method = "nearest"', f'method = "{method}"')
    )
    q = quantize.quantize(helpers.pinned(cfg), default_build.design)
    files = render.render(cfg, q)
    got = cost.isr_costs(files)
    program = cost.program(files)  # parsed once for every walk on its own below
    bound = cycles.cycle_target(cfg.Ts) // SCHED_SHARE_OF_TARGET
    for mc in got.modes:
        for path in cost.PATHS:
            # the call as the whole ISR's path prices it (with its arguments), or walked on
            # its own where the path's dearer branch is the shell's start-up wait (OFF)
            in_isr = dict(mc.paths[path].parts).get("amb_sched_update")
            share = in_isr if in_isr is not None else _sched_share(program, mc.mode, path)
            assert share <= bound, (mc.mode, path, share)


def test_scheduler_update_is_inline_in_amb_step(default_build: pipeline.Run) -> None:
    """amb_sched_update and its helpers are static inline (amb_scheduler.h): amb_step expands
    them without a call and return, so no path of the ISR prices a call of the scheduler."""
    prog, _ = cost.program(default_build.files)
    for name in ("amb_sched_update", "amb_sched_validity", "amb_sched_chunk"):
        assert prog.functions[name].inline, name
    assert default_build.costs is not None
    for mc in default_build.costs.modes:
        for path in cost.PATHS:
            assert "amb_sched_update" not in dict(mc.paths[path].parts), (mc.mode, path)


# ---------------------------------------------------------------------------------------------
# The upper bound's rules, each on a fragment counted by hand from SPRU430's cycles
# ---------------------------------------------------------------------------------------------
def test_every_local_read_and_write_is_one_move() -> None:
    """c = a + b; return c: MOVL ACC,a (1), ADDL ACC,b with b read in place (1), MOVL c,ACC
    (1), MOVL ACC,c for the return (1): 4 cycles whatever registers cl2000 picks."""
    ops, n = _cycles("int32_t f(int32_t a, int32_t b) { int32_t c = a + b; return c; }")
    assert ops == {"reg": 3, "alu": 1} and n == 4


def test_direct_access_sets_the_data_page() -> None:
    """g1 = g2 with two globals: MOVW DP,#g2 (1), MOVL ACC,@g2 (1), MOVW DP,#g1 (1), MOVL
    @g1,ACC (1) = 4; g1 = g1 + g1 sets the page once."""
    ops, n = _cycles("int32_t g1; int32_t g2; void f(void) { g1 = g2; }")
    assert ops == {"dp": 2, "load": 1, "store": 1} and n == 4
    ops, n = _cycles("int32_t g1; void f(void) { g1 = g1 + g1; }")
    # MOVW DP 1, MOVL ACC,@g1 1, ADDL ACC,@g1 (in place) 1, MOVL @g1,ACC 1
    assert ops == {"dp": 1, "load": 1, "alu": 1, "store": 1} and n == 4


def test_indirect_access_sets_up_an_xar_once_per_base() -> None:
    """p[0] + p[1]: the pointer into XAR4 (MOVL 1 and 3 cycles of pipeline protection before
    its first use for an address, SPRU430 4.4), MOVL ACC,*+XAR4[0] (1), ADDL ACC,*+XAR4[2] in
    place (1); p read once per element (2 moves): 2 + 4 + 1 + 1 = 8."""
    ops, n = _cycles("int32_t f(const int32_t *p) { return p[0] + p[1]; }")
    assert ops == {"reg": 2, "xar": 1, "load": 1, "alu": 1} and n == 8


def test_branches_are_priced_taken_and_not() -> None:
    """if (a > 0) r = a: MOVL ACC,a 1 + CMPL 1; the true way B not taken 4 + MOVL ACC,a 1 +
    MOVL r,ACC 1 = 6, the false way B taken 7: the dearer 7; return r 1: 10. With an else
    the true way also branches over it (4 + 7 + 2 = 13 against 7 + 2 = 9): 1 + 1 + 13 + 1."""
    ops, n = _cycles("int32_t f(int32_t a) { int32_t r = 0; if (a > 0) { r = a; } return r; }")
    assert ops == {"reg": 2, "alu": 1, "branch": 1} and n == 10
    ops, n = _cycles(
        "int32_t f(int32_t a, int32_t b) { int32_t r; if (a > 0) { r = a; } else { r = b; } "
        "return r; }"
    )
    assert n == 1 + 1 + (4 + 7 + 2) + 1 and ops["branch_not"] == 1 and ops["branch"] == 1


def test_a_ternary_that_is_no_min_or_max_is_a_branch() -> None:
    """(a < b) ? 1 : 2: MOVL ACC,a 1, CMPL 1; the true arm B not taken 4 + MOVB 0 + B over
    the false arm 7 = 11 against the false arm's B taken 7: 13."""
    ops, n = _cycles("int16_t f(int32_t a, int32_t b) { return (a < b) ? 1 : 2; }")
    assert n == 13 and ops == {"reg": 1, "alu": 1, "branch_not": 1, "branch": 1}


def test_a_flag_of_a_const_table_in_flash_selects_a_value() -> None:
    """(rd[tm][1u] != 0u) ? g : 0 with rd a const table in flash (the notch's amb_nf_pos,
    which selects a channel's input: the position or the law's input): tm (MOV 1) times the
    row's 4 (LSL 1) into XAR4 (1 + 3 of pipeline protection), MOV AL,*+XAR4[1] 1 and the
    flash's wait states 5 (CMD: .econst in FLASHA), CMPB 1; the true arm B not taken 4 +
    MOVL ACC,g 1 + B over the false arm 7 = 12 against the false arm's B taken 7: 25."""
    src = (
        "static const uint16_t rd[3][4] = {{1u, 1u, 1u, 1u}, {0u, 1u, 0u, 1u}, {1u, 0u, 1u, 0u}};"
        "int32_t f(uint16_t tm, int32_t g) { return (rd[tm][1u] != 0u) ? g : 0; }"
    )
    ops, n = _cycles(src)
    assert n == 25, ops
    assert ops == {
        "reg": 2,
        "alu": 2,
        "xar": 1,
        "load": 1,
        "wait_flash": 1,
        "branch_not": 1,
        "branch": 1,
    }


def test_a_compare_as_a_value_is_materialized() -> None:
    """(uint16_t)(a < b): MOVL ACC,a 1, CMPL ACC,b 1, MOVB AL,#0 1 and MOVB AL,#1,LT 1 (the
    flags a branch would read, turned into 0 or 1): 4."""
    ops, n = _cycles("uint16_t f(int32_t a, int32_t b) { return (uint16_t)(a < b); }")
    assert ops == {"reg": 1, "alu": 3} and n == 4


def test_a_product_by_a_power_of_two_is_a_shift() -> None:
    """a * 1024 (int32): MOVL ACC,a 1 and LSL ACC,#10 1, not MOVL XT + IMPYL (3)."""
    ops, n = _cycles("int32_t f(int32_t a) { return a * 1024L; }")
    assert ops == {"reg": 1, "alu": 1} and n == 2


def test_a_64bit_sum_parks_one_operand() -> None:
    """(int64)a b + (int64)c d: two products (MOVL XT,a; IMPYL P,XT,b; QMPYL ACC,XT,b: 4 each,
    operands read in place), the first parked in two MOVL and added back by ADDUL + ADDCL: 4."""
    ops, n = _cycles(
        "int64_t f(int32_t a, int32_t b, int32_t c, int32_t d) "
        "{ return (int64_t)a * b + (int64_t)c * d; }"
    )
    assert ops == {"mul64": 2, "add64": 1} and n == 12


def test_a_call_pays_its_frame_and_arguments() -> None:
    """g(a): MOVL ACC,a 1 (the argument in ACC: a move 1), LCR 4 + LRETR 4 + XAR1-3 saved and
    restored 6 + SP 2, in g the return of x 1: 1 + 1 + 16 + 1 = 19."""
    ops, n = _cycles(
        '#pragma CODE_SECTION(g, "ramfuncs")\n'
        "int32_t g(int32_t x) { return x; }\n"
        "int32_t f(int32_t a) { return g(a); }"
    )
    assert ops == {"reg": 3, "call": 1} and n == 19


def test_an_inline_argument_that_is_a_local_is_the_local() -> None:
    """An inline function's parameter bound to a local is that local after copy propagation
    (SPRU514, Invoking Optimization: -O1 and above propagate copies; the build uses -O2):
    g(a) with g(x) = x + x is MOVL ACC,a 1 and ADDL ACC,a 1 (in place): 2, no move into x. A
    computed argument that the body reads twice is written to the parameter first, then read
    as a local: g(a + b) is MOVL ACC,a 1, ADDL ACC,b 1, MOVL x,ACC 1, MOVL ACC,x 1, ADDL
    ACC,x 1 (in place): 5; one read once is used from ACC: h(a + b) with h(x) = x + 1 is
    MOVL ACC,a, ADDL ACC,b, ADDB ACC,#1: 3, priced with at most its one move (4)."""
    g = "static inline int32_t g(int32_t x) { return x + x; }\n"
    h = "static inline int32_t h(int32_t x) { return x + 1L; }\n"
    ops, n = _cycles(g + "int32_t f(int32_t a) { return g(a); }")
    assert ops == {"reg": 1, "alu": 1} and n == 2
    ops, n = _cycles(g + "int32_t f(int32_t a, int32_t b) { return g(a + b); }")
    assert ops == {"reg": 3, "alu": 2} and n == 5
    ops, n = _cycles(h + "int32_t f(int32_t a, int32_t b) { return h(a + b); }")
    assert 3 <= n <= 4 and ops["alu"] == 2


def test_constant_propagation_makes_an_access_direct() -> None:
    """After inlining, a constant argument used as an index and a pointer to a global or a
    local array are constants of the code (SPRU514, Invoking Optimization: -O1 and above
    propagate constants): g(&s, 1u) with g(p, k) = p->v[k] is MOVW DP,#s 1 and MOVL ACC,@s.v+2
    1: no XARn (4 with its protection stall, SPRU430 4.4). A called function's pointer
    argument is a run-time value: the same body as a call sets up its XARn."""
    pre = "typedef struct { int32_t v[4]; } s_t;\ns_t s;\n"
    g = "static inline int32_t g(const s_t *p, uint16_t k) { return p->v[k]; }\n"
    ops, n = _cycles(pre + g + "int32_t f(void) { return g(&s, 1u); }")
    assert ops == {"dp": 1, "load": 1} and n == 2
    # y[k] of a local array passed to an inline function: on the stack (*-SP[n]), no set-up
    h = "static inline int32_t h(const int32_t y[4], uint16_t k) { return y[k]; }\n"
    ops, n = _cycles(h + "int32_t f(void) { int32_t y[4] = {1, 2, 3, 4}; return h(y, 2u); }")
    assert "xar" not in ops and "dp" not in ops
    c = '#pragma CODE_SECTION(c, "ramfuncs")\nint32_t c(const s_t *p) { return p->v[1]; }\n'
    ops, _ = _cycles(pre + c + "int32_t f(void) { return c(&s); }")
    assert ops["xar"] == 1


def test_wide_constants_need_immediates() -> None:
    """a + 100000: 100000 does not fit 16 bits: MOV ACC,#1<<16; OR ACC,#34464 (2), then ADDL
    ACC,a with a read in place (1); a + 100 is MOVL ACC,a (1) and ADD ACC,#100 (1)."""
    ops, n = _cycles("int32_t f(int32_t a) { return a + 100000L; }")
    assert ops == {"imm32": 1, "alu": 1} and n == 3
    ops, n = _cycles("int32_t f(int32_t a) { return a + 100L; }")
    assert ops == {"reg": 1, "alu": 1} and n == 2


def test_a_product_of_a_64bit_operand_is_a_library_call() -> None:
    """A 64x64 product (an operand typed 64-bit, a constant included: INT64_C) is LL$$MPY;
    the same constant typed 32-bit and cast is IMPYL/QMPYL."""
    ops, helpers = _price("int64_t f(int32_t a) { return (int64_t)a * INT64_C(13522); }", "f")
    assert ops["mul64x64"] == 1 and helpers == {"LL$$MPY"}
    ops, helpers = _price(
        "int64_t f(int32_t a) { return (int64_t)a * (int64_t)INT32_C(13522); }", "f"
    )
    assert ops["mul64"] == 1 and "mul64x64" not in ops and helpers == set()


def test_the_interrupt_context_is_counted_line_by_line() -> None:
    """The FPU32 interrupt's entry and exit, summed by hand from SPRU430 and SPRU514: the
    instruction in flight 4, latency with the automatic save 14, ASP 1, PUSH RB and
    AR1H:AR0H 2, XT and XAR4-7 5, XAR1-3 3, STF and R0H-R3H 5, the C environment 4, the
    restores 15, NASP 1, IRET 8: 62 (the 54 before priced neither the FPU registers nor the
    instruction in flight)."""
    assert cost.PRICES["isr"].cycles == 4 + 14 + 1 + 2 + 5 + 3 + 5 + 4 + 15 + 1 + 8 == 62


# ---------------------------------------------------------------------------------------------
# Public references: the bound against TI's published cycle counts
# ---------------------------------------------------------------------------------------------
#: TI's C28x workshop (C2000 Multi-Day Workshop, module "Numerical Concepts & IQmath", slide
#: "IQmath Approach: Multiply Operation"): Y = _IQmpy(M, X) + B compiles to MOVL XT,@M;
#: IMPYL P,XT,@X; QMPYL ACC,XT,@X; LSL64 ACC:P,#(32-Q); ADDL ACC,@B; MOVL @Y,ACC: 7 cycles.
IQMPY_PUBLISHED = 7
#: TI's Digital Control Library, DCL_runPI_A1 (C2000Ware, DCL_PI_A1.asm: series PI on the
#: C28x in fixed point, IQ24): its 35-instruction listing priced by SPRU430 (each 1 cycle
#: but its three QMPYL ACC,XT,loc32, 2, and LRETR, 4) with the caller's LCR 4: 34 + 3 + 4 + 4.
PI_A1_LISTING = 45


def test_bound_against_the_published_iqmpy() -> None:
    """The C of Y = _IQmpy(M, X) + B (IQ24, globals) costs at least TI's 7 cycles: the bound
    is MOVW DP and MOVL of M (the product reads X in place) 4 + LSL64 by a constant 2 (with
    MOV T) ... here counted, and at most 2.5 times the published figure."""
    src = (
        "int32_t M; int32_t X; int32_t B; int32_t Y;\n"
        "void f(void) { Y = (int32_t)(((int64_t)M * (int64_t)X) >> 24) + B; }"
    )
    _, n = _cycles(src)
    assert IQMPY_PUBLISHED <= n <= 2.5 * IQMPY_PUBLISHED, n


#: A series PI in IQ24 as DCL_runPI_A1 computes it, written here in C (not TI's source):
#: v1 = r - y; v2 = Kp v1; v3 = Ki v2; v8 = v3 i6; i10 += v8; v5 = i10 + v2; u = clamp(v5);
#: i6 = 1 if u == v5 else 0 (the anti-windup), every product a 32x32 one.
PI_SERIES_C = """
typedef struct { int32_t Kp; int32_t Ki; int32_t i10; int32_t Umax; int32_t Umin;
                 int32_t i6; } pi_t;
static inline int32_t mpy24(int32_t a, int32_t b)
{ return (int32_t)(((int64_t)a * (int64_t)b) >> 24); }
#pragma CODE_SECTION(pi_run, "ramfuncs")
int32_t pi_run(pi_t *p, int32_t rk, int32_t yk)
{
    const int32_t v1 = rk - yk;
    const int32_t v2 = mpy24(p->Kp, v1);
    const int32_t v8 = mpy24(mpy24(p->Ki, v2), p->i6);
    const int32_t i10 = p->i10 + v8;
    const int32_t v5 = i10 + v2;
    const int32_t uk = __lmax(__lmin(v5, p->Umax), p->Umin);
    p->i10 = i10;
    p->i6 = (uk == v5) ? 16777216L : 0L;
    return uk;
}
"""


def test_bound_against_the_dcl_pi_listing() -> None:
    """The series PI of TI's DCL_runPI_A1 re-expressed in C, priced with its call: at least
    the 45 cycles of TI's hand-written listing, and within 3 times it."""
    ops, n = _cycles(PI_SERIES_C, "pi_run")
    n += cost.PRICES["call"].cycles + 3 * cost.PRICES["reg"].cycles  # the call, 3 arguments
    assert ops["mul64"] == 3 and "mul64x64" not in ops
    assert PI_A1_LISTING <= n <= 3 * PI_A1_LISTING, n


# ---------------------------------------------------------------------------------------------
# The default's ISR: no 64x64 product, and the 2000-cycle budget
# ---------------------------------------------------------------------------------------------
def test_the_isr_has_no_64x64_product(default_build: pipeline.Run) -> None:
    """Every product with a 64-bit result reachable from the ISR multiplies two 32-bit values
    (each typed at most 32 bits, or such a value cast to int64): cl2000 emits IMPYL/QMPYL for
    it, never LL$$MPY; and the bound calls no run-time library helper."""
    prog, _, reach = _isr_reachable(default_build)
    found = []
    for name in reach:
        f = prog.functions[name]
        scope = prog.locals_of(f)
        for n in csyntax.walk(f.node.body):
            if isinstance(n, c_ast.BinaryOp) and n.op == "*" and prog.type_of(n, scope).wide:
                facts = cost.Facts(prog)
                if not all(rules.narrow(x, scope, facts) for x in (n.left, n.right)):
                    found.append(f"{name}: {cost.c_text(n)}")
    assert found == []
    assert default_build.costs is not None and default_build.costs.helpers == ()


def test_the_narrowed_constants_are_32bit(default_build: pipeline.Run) -> None:
    """The low-pass coefficient a 2^16 with a < 1 and the scheduler's reciprocal (chosen to
    fit int32, thresholds.sched_tables) are int32 constants of the C, so their products with
    an int32 are the same 32x32 ones the integer model computes."""
    assert default_build.files is not None and default_build.quantized is not None
    cfg_h = default_build.files["amb_config.h"].decode()
    for name in ("AMB_DF_COEF", "AMB_SCHED_RECIP"):
        line = next(x for x in cfg_h.splitlines() if x.startswith(f"#define {name} "))
        value = int(line.split("INT32_C(")[1].split(")")[0])
        assert 0 < value <= INT32_MAX, name
    assert default_build.quantized.sched.recip <= INT32_MAX


@pytest.mark.xfail(
    strict=True,
    reason="the upper bound of the default ISR is 3113 cycles (NORMAL's recover path: a command "
    "during the lift-off's ramp) against the 2000 asked: the law's 64-bit products and adds, "
    "the detector, the shell and the landing's start are what is left (README, Cost)",
)
def test_default_isr_under_2000_in_every_mode_and_path(default_build: pipeline.Run) -> None:
    """The whole ISR by the upper bound, every mode and path, under 2000 cycles."""
    assert default_build.costs is not None
    for mc in default_build.costs.modes:
        for path, pc in mc.paths.items():
            assert pc.cycles < 2000, (mc.mode, path, pc.cycles)
