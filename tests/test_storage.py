"""The gain tables hold only what varies: every storage class (zero, constant, affine,
tabulated), the values the compressed form gives against the rounded design, the generated C's
products and the C against the integer model with each class."""

from __future__ import annotations

import random
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from amb_codegen import config, design, pipeline, quantize
from amb_codegen.emit import render
from amb_codegen.fixed import T_BITS
from amb_codegen.host import intmodel
from amb_codegen.host.harness import CController
from amb_codegen.law.scheduler import fine_grid
from amb_codegen.quantize.storage import (
    AFFINE,
    AFFINE_TOLERANCE_LSB,
    CONST,
    KINDS,
    TABLE,
    ZERO,
    compress,
)
from tests import cbuild, helpers
from tests.sequences import SEED, compare, random_blocks

#: Between two table speeds the C's value of a tabulated entry is the interpolation of its two
#: rows rounded (rshr of (b - a) t: half an LSB), and an affine entry's is its line rounded
#: (half an LSB), while the line's values at the table speeds, rounded, are within
#: AFFINE_TOLERANCE_LSB of the rounded gains (the compression's criterion): the line itself is
#: within the tolerance and half an LSB at both ends. So both lie within the tolerance and one
#: LSB of the straight interpolation, at the C's own weight t, of the rounded gains.
INTERP_EXTRA_LSB = 1.0
#: Periods per mode of the C-against-model run of each storage variant.
PERIODS = 2_000


def _kinds(cols: list[list[int]]) -> tuple[str, ...]:
    sets = [tuple(c[j] for c in cols) for j in range(len(cols[0]))]
    return compress(sets).kinds


def test_each_class_is_recognised() -> None:
    n = 9
    zero = [0] * n
    const = [-123456789] * n
    line = [round(1000.0 + 3e6 * j / 7.0) for j in range(n)]  # affine, nonzero intercept
    wiggle = [round(1000.0 + 1e6 * j + (5 if j % 2 else 0)) for j in range(n)]  # not affine
    assert _kinds([zero, const, line, wiggle]) == (ZERO, CONST, AFFINE, TABLE)
    sets = [(zero[j], const[j], line[j], wiggle[j]) for j in range(n)]
    st = compress(sets)
    assert st.consts == (-123456789,) and st.n_table == 1 and len(st.affine) == 1
    assert st.affine[0][0] != 0  # the intercept is stored
    # no affine entries when not allowed: the rounded values exactly
    plain = compress(sets, allow_affine=False)
    assert plain.count(AFFINE) == 0 and plain.value_sets() == tuple(sets)
    # words: 1 constant + 2 coefficients + 9 tabulated, 2 words each
    assert st.words == 2 * (1 + 2 + n)


def test_affine_values_within_one_step_and_bounded_between_the_ends() -> None:
    rng = random.Random(SEED)
    n = 32
    for _ in range(200):
        slope = rng.uniform(-6e7, 6e7)
        b = rng.uniform(-2e8, 2e8)
        col = [round(b + slope * j) for j in range(n)]
        st = compress([(v, 7) for v in col])
        assert st.kinds == (AFFINE, CONST)
        got = [s[0] for s in st.value_sets()]
        assert max(abs(g - v) for g, v in zip(got, col, strict=True)) <= AFFINE_TOLERANCE_LSB
        # at every grid position the value lies between its values at the ends
        lo, hi = sorted((got[0], got[-1]))
        for x in [rng.randint(0, (n - 1) << T_BITS) for _ in range(50)]:
            assert lo <= st.affine_value(0, x) <= hi


@pytest.fixture(scope="module")
def interp_q() -> tuple[config.Config, design.Design, quantize.Quantized]:
    cfg = helpers.from_text(
        config.default_text().replace('method = "nearest"', 'method = "interpolate"')
    )
    des = design.design(cfg)
    return cfg, des, quantize.quantize(helpers.pinned(cfg), des)


def test_compressed_values_within_one_step_of_the_rounded_design(
    default_build: pipeline.Run,
    interp_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    """What the C computes at every table speed (and, interpolating, at every speed of the
    verification's fine grid) is within one quantization step of the designed gains rounded."""
    q = default_build.quantized
    assert q is not None
    for t in q.modes.values():
        diff = np.abs(np.asarray(t.sets) - np.asarray(t.rounded))
        assert diff.max() <= AFFINE_TOLERANCE_LSB, t.name
    cfg, _, qi = interp_q
    omegas = fine_grid(qi.speeds, cfg.verify.grid_factor)
    for t in qi.modes.values():
        rounded = np.asarray(t.rounded, dtype=float)
        for w in omegas:
            j, tt = intmodel.grid_position(qi.sched, round(float(w) * 1e3))
            got = np.asarray(t.storage.expand(t.storage.gain_set(j, tt)), dtype=float)
            u = tt / 2.0**T_BITS
            want = (1.0 - u) * rounded[j] + u * rounded[j + 1]
            assert np.abs(got - want).max() <= AFFINE_TOLERANCE_LSB + INTERP_EXTRA_LSB, t.name


def test_the_verification_reads_the_compressed_values(default_build: pipeline.Run) -> None:
    """The gains the quantized verification judges are the compressed form's values."""
    q, impl = default_build.quantized, default_build.implemented
    assert q is not None and impl is not None
    t = q.modes["normal"]
    law, st = t.law, t.storage
    checked = 0
    for b in law.blocks:
        block = str(b.block)
        w = law.width(block)
        for r in range(law.rows):
            for c in range(w):
                e = law.offset(block, r) + c
                if st.kinds[e] != AFFINE:
                    continue
                value = [
                    st.affine_value(st.slots[e] - st.n_table, j << T_BITS) for j in range(st.points)
                ]
                got = getattr(impl["normal"], block)[:, r, c] / t.format(block).lsb
                assert np.array_equal(np.rint(got), value)
                checked += 1
    assert checked == st.count(AFFINE) > 0


def _law_functions(text: str) -> dict[str, str]:
    out = {}
    for m in re.finditer(r"^static void amb_law_(\w+)\(.*?^\}", text, re.M | re.S):
        out[m.group(1)] = m.group(0)
    return out


def test_zero_entries_are_never_multiplied(default_build: pipeline.Run) -> None:
    """The law of each mode has one product per entry that is not 0 at every table speed
    (counted from the rounded designed gains, not from the storage)."""
    q = default_build.quantized
    assert q is not None
    text = default_build.files["amb_controller.c"].decode()
    laws = _law_functions(text)
    assert "amb_dot4(" not in text.split("amb_law_normal", 1)[1]
    for t in q.modes.values():
        fn = laws[render.c_ident(t.name)]
        products = re.findall(r"\(int64_t\)(amb_gains_\w+_const\[\d+\]|g\[\d+\]) \* ", fn)
        nonzero = sum(1 for e in range(t.stride) if any(s[e] != 0 for s in t.rounded))
        assert len(products) == nonzero, t.name
    normal = q.modes["normal"]
    assert normal.storage.count(ZERO) == 16  # half of P, D and I: the planes are decoupled


def test_default_uses_every_class(default_build: pipeline.Run) -> None:
    """Between them the default's modes hold every storage class, so the bit-exact tests of the
    default (tests/test_c_bitexact.py, nearest and interpolating) run each one."""
    q = default_build.quantized
    assert q is not None
    used = {k for t in q.modes.values() for k in t.storage.kinds}
    assert used == set(KINDS)
    normal = q.modes["normal"].storage
    assert normal.count(TABLE) == 0 and normal.count(AFFINE) == 8 and normal.count(CONST) == 24


def _tabulated(q: quantize.Quantized) -> quantize.Quantized:
    """``q`` with the normal mode stored without affine entries (zero, constant, tabulated)."""
    t = q.modes["normal"]
    st = compress(t.rounded, allow_affine=False)
    return replace(q, modes={**q.modes, "normal": replace(t, storage=st, sets=st.value_sets())})


@pytest.mark.parametrize("variant", ["affine", "tabulated"])
def test_c_equals_the_model_with_each_storage(
    default_build: pipeline.Run, tmp_path: Path, variant: str
) -> None:
    q = default_build.quantized
    assert q is not None
    if variant == "tabulated":
        q = _tabulated(q)
        assert q.modes["normal"].storage.count(TABLE) == 8
    files = render.render(default_build.cfg, q)
    b = cbuild.from_files(files, tmp_path / "amb", q)
    c = CController.load(b.lib, b.manifest)
    model = intmodel.IntController(q)
    per_mode = compare(c, model, random_blocks(q, SEED + 7, PERIODS))
    assert min(per_mode) >= PERIODS, per_mode
