"""The table memory computed from the configuration alone equals the quantized tables' size."""

from __future__ import annotations

import pytest

from amb_codegen import config, design, pipeline, quantize
from tests import helpers


def _words_of_the_integer_tables(q: quantize.Quantized) -> int:
    """16-bit words counted from the integer tuples themselves (an int32 is 2 words)."""
    gains = sum(len(s) for t in q.modes.values() for s in t.sets)
    sched = len(q.sched.mid) + len(q.sched.hold_lo) + len(q.sched.hold_hi)
    return 2 * (gains + sched)


def test_default_tables_have_the_predicted_size(default_build: pipeline.Run) -> None:
    q = default_build.quantized
    cfg = default_build.cfg
    predicted = quantize.table_words(cfg.schedule.points, cfg.schedule.method)
    assert q.table_words == predicted == _words_of_the_integer_tables(q)
    # 32 speeds x (normal 4 x 12 + two fault modes 2 x 10) int32 + 3 x 32 thresholds, 2 words
    assert predicted == 2 * 32 * (48 + 20 + 20 + 3)


@pytest.mark.parametrize("method", ["nearest", "interpolate"])
def test_small_tables_have_the_predicted_size(method: str) -> None:
    text = config.default_text().replace("points = 32", "points = 3")
    cfg = helpers.from_text(text.replace('method = "nearest"', f'method = "{method}"'))
    q = quantize.quantize(cfg, design.design(cfg))
    assert q.table_words == quantize.table_words(3, method) == _words_of_the_integer_tables(q)


def test_budget_edge_is_points_max() -> None:
    for method in ("nearest", "interpolate"):
        n = quantize.points_max(method)
        assert quantize.table_words(n, method) <= quantize.TABLE_WORDS_MAX
        assert quantize.table_words(n + 1, method) > quantize.TABLE_WORDS_MAX
