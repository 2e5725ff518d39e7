"""The tables' memory: what the generated C declares, the quantized storage and the bound
computed from the configuration alone (the tables without compression)."""

from __future__ import annotations

import math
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


def _notch_text(text: str) -> str:
    """``text`` with its ``[unbalance_rejection]`` section enabled."""
    at = text.index("[unbalance_rejection]")
    return text[:at] + text[at:].replace("enabled = false", "enabled = true", 1)


def test_notch_table_words_from_the_configuration() -> None:
    """``amb_nf_t``'s size from the configuration alone, derived here from the grid: 32 points
    over 0 ... 1047.2 rad/s are 1047.2 / 31 = 33.78 rad/s apart; the notch's gains are
    tabulated from one spacing below the fade-in's start on (300 - 50 - 33.78 = 216.2 rad/s:
    points 7 ... 31, 25 of them), after a zero row: 26 rows x 3 modes x 32 int32."""
    text = config.default_text()
    assert helpers.from_text(text).unbalance_rejection.enabled is False
    assert quantize.memory.notch_words(helpers.from_text(text)) == 0
    cfg = helpers.from_text(_notch_text(text))
    spacing = 1047.2 / 31
    first = math.ceil((300.0 - 50.0 - spacing) / spacing)
    assert first == 7
    assert quantize.memory.notch_words(cfg) == 2 * 3 * (1 + 32 - first) * 32 == 4992
    # the gains' bound without compression no longer fits beside it (5824 + 4992 > 8192): with
    # the notch the load checks the part known before the design (notch and thresholds)
    bound = quantize.table_words(32, "nearest")
    assert bound + 4992 > quantize.TABLE_WORDS_MAX
    assert quantize.memory.least_words(cfg) == 4992 + 2 * 32 * 3


def test_notch_table_beyond_the_budget_is_refused_at_load() -> None:
    """A band from 60 rad/s (fade-in from 10) tabulates every point: with 45 points (the most
    the gains' bound allows) 46 rows x 3 x 64 = 8832 words, beyond 8192 before the gains:
    refused at load naming both keys; 40 points (41 rows: 7872 + 240 thresholds) load."""
    text = _notch_text(config.default_text()).replace(
        "band = [300.0, 1047.2]", "band = [60.0, 1047.2]", 1
    )
    with pytest.raises(config.ConfigError, match=r"x\.toml: schedule\.points") as err:
        helpers.from_text(text.replace("points = 32", "points = 45"), "x.toml")
    assert "unbalance_rejection.enabled" in str(err.value) and "8832" in str(err.value)
    cfg = helpers.from_text(text.replace("points = 32", "points = 40"), "x.toml")
    assert quantize.memory.least_words(cfg) == 2 * 3 * 41 * 32 + 2 * 40 * 3 <= 8192


def test_built_tables_with_the_notch(notch_build: pipeline.Run) -> None:
    """With the notch the built tables count ``amb_nf_t`` (every int32 literal of its
    initializer in amb_controller.c, two words each) beside amb_tables.c's arrays, and it is
    placed in the tables' section (amb_tables, the budget's memory), not in .econst."""
    q, files = notch_build.quantized, notch_build.files
    assert q is not None and files is not None
    text = files["amb_controller.c"].decode()
    body = text[text.index("amb_nf_t[3][26][AMB_NF_ROW] = {") :]
    body = body[: body.index("\n};")]
    literals = len(re.findall(r"INT32_C\(-?\d+\)", body))
    assert literals == 3 * 26 * 32
    assert q.notch_words == 2 * literals == quantize.memory.notch_words(notch_build.cfg)
    assert q.table_words == c_array_words(files) + 2 * literals <= quantize.TABLE_WORDS_MAX
    assert '#pragma DATA_SECTION(amb_nf_t, "amb_tables")' in text
    assert quantize.memory.refusal(notch_build.cfg, q.table_words, q.gain_words) is None
    line = quantize.memory.refusal(notch_build.cfg, 8193, 8193 - 4992 - 192)
    assert line is not None and "\n" not in line and "8193" in line
    assert "schedule.points" in line and "unbalance_rejection.enabled" in line
