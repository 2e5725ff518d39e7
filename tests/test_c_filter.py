"""The derivative's low-pass (:class:`amb_codegen.law.terms.FilteredDifference`): the C equals
the integer model bit for bit at the ends of the cutoff range, and the integer model's filter
is the first-order low-pass it claims to be."""

from __future__ import annotations

import math
import re

import pytest

from amb_codegen import config, design, quantize
from amb_codegen.host.harness import CController
from amb_codegen.host.intmodel import IntController
from amb_codegen.law.terms import FilteredDifference
from amb_codegen.quantize.filter import COEF_BITS, derivative_term
from tests import cbuild, helpers
from tests.sequences import SEED, compare, full_range_blocks, random_blocks

#: Periods per mode of the random sequences: the filter's state is compared through every
#: reference, and a 20 Hz filter forgets within ~100 periods, so 3000 cover it many times.
PERIODS = 3_000
#: Cutoffs of the variants [Hz]: a long memory (a ~ 0.013, the largest state relative to each
#: step) and nearly the raw difference (a ~ 0.92).
CUTOFFS = (20.0, 4000.0)


def _cfg(cutoff_hz: float) -> config.Config:
    text = re.sub(
        r"^derivative_cutoff_hz = .*$",
        f"derivative_cutoff_hz = {cutoff_hz}",
        config.default_text(),
        count=1,
        flags=re.M,
    )
    return helpers.from_text(text)


@pytest.fixture(scope="module", params=CUTOFFS)
def pair(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[CController, IntController]:
    cfg = _cfg(float(request.param))
    b = cbuild.build_variant(cfg, tmp_path_factory.mktemp("filter") / "amb")
    return CController.load(b.lib, b.manifest), IntController(b.quantized)


def test_filter_is_bit_exact_in_every_mode(pair: tuple[CController, IntController]) -> None:
    c, model = pair
    per_mode = compare(c, model, random_blocks(model.q, SEED + 7, PERIODS))
    assert min(per_mode) >= PERIODS, per_mode
    per_mode = compare(c, model, full_range_blocks())
    assert sum(per_mode) == 2 * 5 * 5 * 5 * 3


@pytest.mark.parametrize("cutoff_hz", CUTOFFS)
def test_integer_filter_is_the_first_order_low_pass(cutoff_hz: float) -> None:
    """A step of the positions: the filtered difference is a (1 - a)^(k-1) of the step in
    period k (the difference is the step once), up to the state's truncation of less than a
    count a period, which the filter keeps at most 1 / a of (always downwards)."""
    cfg = _cfg(cutoff_hz)
    q = quantize.quantize(cfg, design.design(cfg))
    term = next(t for t in q.modes["normal"].law.terms if isinstance(t, FilteredDifference))
    a = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * cfg.Ts)  # the exact ZOH low-pass
    assert abs(term.alpha - a) <= 2.0 ** -(COEF_BITS + 1)
    ctl = IntController(q)
    step = 40_000  # nm: the filter state only (the output may saturate, the state does not)
    ctl.step((0, 0, 0, 0), (0, 0, 0, 0), 0, 0)
    one = 1 << term.frac_bits
    for k in range(1, 60):
        ctl.step((step, -step, step // 2, 0), (0, 0, 0, 0), 0, 0)
        expect = step * one * term.alpha * (1.0 - term.alpha) ** (k - 1)
        got = ctl.state["df"][0]
        assert -1.0 / term.alpha <= got - expect <= 0.0, (k, got, expect)
        assert ctl.state["df"][3] == 0


def test_raw_difference_beyond_nyquist() -> None:
    assert not isinstance(derivative_term(5000.0, 100e-6, 500e-6), FilteredDifference)
    assert isinstance(derivative_term(4999.0, 100e-6, 500e-6), FilteredDifference)
