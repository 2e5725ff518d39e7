"""Operation counts by construction, the C28x cycle estimate and the RAM of the state."""

from __future__ import annotations

from amb_codegen import pipeline
from amb_codegen.law import cycles
from amb_codegen.law.description import Transfer


def test_products_per_mode_follow_the_law(default_build: pipeline.Run) -> None:
    ops = {m.mode: m.ops for m in default_build.costs}
    # a row multiplies 4 positions (P), 4 differences (D/Ts) and its integrator inputs (I);
    # every period, whatever the mode, the derivative's low-pass multiplies 4 errors by a;
    # in NORMAL the lift-off's reference multiplies each rest position by its ramp
    assert ops["NORMAL"]["mul"] == 4 * (4 + 4 + 4) + 4 + 4
    assert ops["FAULT_A"]["mul"] == ops["FAULT_B"]["mul"] == 2 * (4 + 4 + 2) + 4
    assert ops["OFF"]["mul"] == 4
    # the nearest scheduler searches ceil(log2(32)) = 5 steps in its worst period
    assert default_build.quantized.sched.search_steps == 5


def test_worst_mode_within_the_cycle_target(default_build: pipeline.Run) -> None:
    """Every mode within the target but NORMAL by the recovery's share: the fading transfer of
    its rows (the bumpless return from a fault mode) and the lift-off's ramp; the summary and
    the README report the excess."""
    costs = {m.mode: m for m in default_build.costs}
    worst = max(m.cycles for m in default_build.costs)
    assert worst == costs["NORMAL"].cycles
    target = cycles.cycle_target(default_build.cfg.Ts)
    for mode in ("FAULT_A", "FAULT_B", "OFF"):
        assert costs[mode].cycles <= target and costs[mode].switch_cycles <= target, mode
    normal = next(t for t in default_build.quantized.modes.values() if t.code == 0)
    transfer = next(t for t in normal.law.terms if isinstance(t, Transfer))
    share = cycles.cycles(cycles.recovery_ops("NORMAL")) + normal.rows * cycles.cycles(
        transfer.row_ops(normal.law)
    )
    assert costs["NORMAL"].cycles - share <= target


def test_cycle_budget_follows_the_period() -> None:
    """150 MHz: 15 000 cycles per 100 us period, 30 000 per 200 us; the budget is 10 %."""
    assert (cycles.period_cycles(100e-6), cycles.cycle_target(100e-6)) == (15_000, 1_500)
    assert (cycles.period_cycles(200e-6), cycles.cycle_target(200e-6)) == (30_000, 3_000)


def test_state_words(default_build: pipeline.Run) -> None:
    # first, mode; y_prev[4], df[4], s[4], x[4] (int32); fault: dead, primed, count[2],
    # ref1[4], ref2[4]; scheduler: tick, idx; recovery: probe, mask, lift, (pad), y0[4]
    #   ->  2 + 8 + 8 + 8 + 8 + 20 + 2 + (3 + 1 + 8) words
    assert cycles.state_words(default_build.quantized) == 68


def test_summary_reports_formats_and_costs(default_build: pipeline.Run) -> None:
    text = default_build.summary
    for t in default_build.quantized.modes.values():
        assert f"P Q{t.p.frac_bits}, D Q{t.d.frac_bits}, I Q{t.i.frac_bits}" in text
    assert f"tables {default_build.quantized.table_words} words" in text
    for m in default_build.costs:
        assert f"~{m.cycles} cycles" in text
