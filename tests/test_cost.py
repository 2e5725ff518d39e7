"""Operation counts by construction, the C28x cycle estimate and the RAM of the state."""

from __future__ import annotations

from amb_codegen import pipeline
from amb_codegen.law import cycles


def test_products_per_mode_follow_the_law(default_build: pipeline.Run) -> None:
    ops = {m.mode: m.ops for m in default_build.costs}
    # a row multiplies 4 positions (P), 4 differences (D/Ts) and its integrator inputs (I);
    # every period, whatever the mode, the derivative's low-pass multiplies 4 errors by a
    assert ops["NORMAL"]["mul"] == 4 * (4 + 4 + 4) + 4
    assert ops["FAULT_A"]["mul"] == ops["FAULT_B"]["mul"] == 2 * (4 + 4 + 2) + 4
    assert ops["OFF"]["mul"] == 4
    # the nearest scheduler searches ceil(log2(32)) = 5 steps in its worst period
    assert default_build.quantized.sched.search_steps == 5


def test_worst_mode_within_the_cycle_target(default_build: pipeline.Run) -> None:
    worst = max(m.cycles for m in default_build.costs)
    assert worst == next(m.cycles for m in default_build.costs if m.mode == "NORMAL")
    target = cycles.cycle_target(default_build.cfg.Ts)
    assert worst <= target
    assert max(m.switch_cycles for m in default_build.costs) <= target


def test_cycle_budget_follows_the_period() -> None:
    """150 MHz: 15 000 cycles per 100 us period, 30 000 per 200 us; the budget is 10 %."""
    assert (cycles.period_cycles(100e-6), cycles.cycle_target(100e-6)) == (15_000, 1_500)
    assert (cycles.period_cycles(200e-6), cycles.cycle_target(200e-6)) == (30_000, 3_000)


def test_state_words(default_build: pipeline.Run) -> None:
    # first, mode; y_prev[4], df[4], s[4], x[4] (int32); fault: dead, primed, count[2],
    # ref1[4], ref2[4]; scheduler: tick, idx, valid, fallback, stale (uint32_t)
    # ->  2 + 8 + 8 + 8 + 8 + 20 + 6 words
    assert cycles.state_words(default_build.quantized) == 60


def test_summary_reports_formats_and_costs(default_build: pipeline.Run) -> None:
    text = default_build.summary
    for t in default_build.quantized.modes.values():
        assert f"P Q{t.p.frac_bits}, D Q{t.d.frac_bits}, I Q{t.i.frac_bits}" in text
    assert f"tables {default_build.quantized.table_words} words" in text
    for m in default_build.costs:
        assert f"~{m.cycles} cycles" in text
