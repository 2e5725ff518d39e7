"""The tables' memory: what the generated C declares, the quantized storage and the bound
computed from the configuration alone (the tables without compression)."""

from __future__ import annotations

import re

import pytest

from amb_codegen import config, design, pipeline, quantize
from amb_codegen.emit import render
from tests import helpers

#: The normal mode's gain tables of the default fit this many 16-bit words (one eighth of a
#: 4K-word SARAM block, so that every table of the default can be copied to RAM).
NORMAL_WORDS_TARGET = 512
_ARRAY = re.compile(r"^const int32_t (\w+)\[(\d+)\] = \{(.*?)^\};", re.M | re.S)


def c_array_words(files: dict[str, bytes], prefix: str = "") -> int:
    """16-bit words of the const int32 arrays (name starting with ``prefix``) that
    ``amb_tables.c`` defines, counted from their initializers (an int32 is 2 words)."""
    text = files["amb_tables.c"].decode()
    words = 0
    for name, size, body in _ARRAY.findall(text):
        if not name.startswith(prefix):
            continue
        values = re.findall(r"^\s*(-?\d+),", body, re.M)
        assert len(values) == int(size), name
        words += 2 * len(values)
    return words


def test_default_tables_are_what_the_c_declares(default_build: pipeline.Run) -> None:
    q = default_build.quantized
    cfg = default_build.cfg
    files = default_build.files
    assert q.table_words == c_array_words(files)
    for t in q.modes.values():
        assert t.words == c_array_words(files, f"amb_gains_{render.c_ident(t.name)}")
    assert c_array_words(files, "amb_gains_normal") <= NORMAL_WORDS_TARGET
    # without compression: 32 speeds x (normal 4 x 12 + two fault modes 2 x 10) int32 +
    # 3 x 32 thresholds, 2 words each; the configuration's check uses this bound
    bound = quantize.table_words(cfg.schedule.points, cfg.schedule.method)
    assert bound == 2 * 32 * (48 + 20 + 20 + 3)
    assert q.table_words < bound


@pytest.mark.parametrize("method", ["nearest", "interpolate"])
def test_small_tables_are_what_the_c_declares(method: str) -> None:
    text = config.default_text().replace("points = 32", "points = 3")
    cfg = helpers.from_text(text.replace('method = "nearest"', f'method = "{method}"'))
    q = quantize.quantize(helpers.pinned(cfg), design.design(cfg))
    files = render.render(cfg, q)
    assert q.table_words == c_array_words(files) <= quantize.table_words(3, method)


def test_budget_edge_is_points_max() -> None:
    for method in ("nearest", "interpolate"):
        n = quantize.points_max(method)
        assert quantize.table_words(n, method) <= quantize.TABLE_WORDS_MAX
        assert quantize.table_words(n + 1, method) > quantize.TABLE_WORDS_MAX
