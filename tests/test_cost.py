"""The control ISR's cost counted from the generated C, its placement in RAM, the state's RAM."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest
from pycparser import c_ast, c_parser

from amb_codegen import config, pipeline, quantize
from amb_codegen.emit import cost, cparse, csyntax, cycles, render
from amb_codegen.emit.placement import Placement, placement
from amb_codegen.fixed import INT32_MAX
from amb_codegen.interface import BEARINGS, MODE_CODES
from amb_codegen.law import scheduler
from amb_codegen.summary import build_summary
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
    MINL / MAXL each: no compare, no select; a ternary choice is a compare and a select."""
    ops, helpers = _price(
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int32_t f(int32_t a, int32_t b) { return __lmin(__lmax(a, -b), b); }",
        "f",
    )
    assert ops == {"minmax": 2, "alu": 1} and helpers == set()  # the negation: one NEG
    ops, _ = _price(
        '#pragma CODE_SECTION(f, "ramfuncs")\n'
        "int32_t f(int32_t a, int32_t b) { return (a < b) ? a : b; }",
        "f",
    )
    assert ops == {"alu": 1, "select": 1}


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
    assert flash["load"] == ram["load"] == 4 and ram["loop"] == 5  # 4 trips and the exit test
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
    assert cost.cycles(get) == 1 + cost.PRICES["wait_periph"].cycles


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
    assert ops["mul64"] == 1 and ops["branch"] == 1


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
    assert free["mul64"] == 1 and free["branch"] == 1
    assert "mul64" not in fixed and "branch" not in fixed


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
    recovery period multiplies nothing more: the lift-off's ramp falls by a fixed step (its
    products, one per sensor, are in the period the lift-off starts)."""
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
        # a recovery period: the scheduler's update as in the update path; in OFF the
        # lift-off's start, one product per sensor for the ramp's step (amb_recover)
        start = 4 if mc.mode == "OFF" else 0
        assert step_products(mc.mode, "recover") == step_products(mc.mode, "update") + start
        # the whole ISR adds the shell's 4 reference conversions to a period that steps (in
        # OFF the shell's start-up wait, without products, is the dearer branch of every
        # period: its amb_step judges no bearing and runs no law)
        names = {name for name, _ in mc.paths["recover"].parts}
        if mc.mode == "OFF":
            assert "amb_isr_wait" in names and "amb_step" not in names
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
            assert paths["update"].cycles == paths["recover"].cycles < paths["switch"].cycles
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
def test_whole_isr_within_the_cycle_target(default_build: pipeline.Run, method: str) -> None:
    """The whole control ISR's worst case, every mode and path, both scheduler methods: at
    most 10 % of the period (1 500 cycles at 10 kHz)."""
    cfg = helpers.from_text(
        config.default_text().replace('method = "nearest"', f'method = "{method}"')
    )
    files = render.render(cfg, quantize.quantize(helpers.pinned(cfg), default_build.design))
    assert cost.isr_costs(files).worst <= cycles.cycle_target(cfg.Ts)


def test_cycle_budget_follows_the_period() -> None:
    """150 MHz: 15 000 cycles per 100 us period, 30 000 per 200 us; the budget is 10 %."""
    assert (cycles.period_cycles(100e-6), cycles.cycle_target(100e-6)) == (15_000, 1_500)
    assert (cycles.period_cycles(200e-6), cycles.cycle_target(200e-6)) == (30_000, 3_000)


def test_every_price_cites_a_manual() -> None:
    for name, p in cost.PRICES.items():
        assert p.cycles > 0 and p.source.startswith(("SPRU430", "SPRU514", "SPRS439")), name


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
#: methods: one twelfth (it is one of six parts of the ISR, and a period computes at most a
#: fixed part of a gain set, never a whole one; a whole set was ~310 cycles in the normal
#: mode's update period, ~535 in an interpolating switch into a fault mode).
SCHED_SHARE_OF_TARGET = 12


def _sched_share(files: dict[str, bytes], mode: str, path: str) -> int:
    """amb_sched_update with its call in ``path`` of ``mode``, walked on its own (the whole
    ISR's worst branch may be the shell's start-up wait, which does not schedule)."""
    prog, place = cost.program(files)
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
    bound = cycles.cycle_target(cfg.Ts) // SCHED_SHARE_OF_TARGET
    for mc in got.modes:
        for path in cost.PATHS:
            # the call as the whole ISR's path prices it (with its arguments), or walked on
            # its own where the path's dearer branch is the shell's start-up wait (OFF)
            in_isr = dict(mc.paths[path].parts).get("amb_sched_update")
            share = in_isr if in_isr is not None else _sched_share(files, mc.mode, path)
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
