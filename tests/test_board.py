"""The firmware shell's exact 32-bit conversions (:mod:`amb_codegen.quantize.board`): the
ADC forms equal the int64 forms for every code of every channel, the reference form equals
the int64 form for every int32 reference, and every intermediate fits int32."""

from __future__ import annotations

import random

import numpy as np
import pytest

from amb_codegen import admit, config
from amb_codegen.fixed import INT32_MAX
from amb_codegen.quantize import board
from tests import helpers
from tests.test_firmware import ODD_BOARD, WIDE_BOARD

SEED = 11
INT32_MIN = -INT32_MAX - 1
CODES = np.arange(board.ADC_CODES, dtype=np.int64)


def _boards() -> dict[str, board.BoardConsts]:
    head = config.default_text().split("\n[board]")[0]
    return {
        "default": board.board(admit.load(None)),
        "odd": board.board(helpers.from_text(head + ODD_BOARD)),
        "wide": board.board(helpers.from_text(head + WIDE_BOARD)),
    }


BOARDS = _boards()


def _check_form(a: board.Affine, k: int, g: int, o: int, s: int) -> None:
    """(x g + o) >> s equals a.apply for every code, with every intermediate an int32."""
    prod = CODES * g
    acc = prod + o
    assert INT32_MIN <= prod.min() and prod.max() <= INT32_MAX
    assert INT32_MIN <= acc.min() and acc.max() <= INT32_MAX
    assert 0 <= s <= 31
    exact = [a.apply(k, int(x)) for x in CODES]  # the int64 form, in Python integers
    assert (acc >> s).tolist() == exact


@pytest.mark.parametrize("which", ["default", "odd"])
def test_adc_32bit_form_equals_the_int64_form_on_every_code(which: str) -> None:
    bc = BOARDS[which]
    for a, a32 in ((bc.pos, bc.pos32), (bc.cur, bc.cur32)):
        assert a32 is not None, which  # these boards' calibrations have one
        for k in range(4):
            _check_form(a, k, a32.gain[k], a32.offset[k], a32.shift[k])


def test_default_board_forms_are_the_calibration() -> None:
    """1 mm / 4096 counts = 15625/64 nm and 16 A / 4096 = 15625/4 uA per count, 0 at 2048."""
    bc = BOARDS["default"]
    assert bc.pos32 == board.Affine32((15625,) * 4, (-2048 * 15625 + 32,) * 4, (6,) * 4)
    assert bc.cur32 == board.Affine32((15625,) * 4, (-2048 * 15625 + 2,) * 4, (2,) * 4)


def test_random_calibrations_are_exact_or_refused() -> None:
    """Whatever exact32 returns is exact on every code and stays in int32; calibrations that
    are a whole number of units per count always have a form."""
    rng = random.Random(SEED)
    found = 0
    for _ in range(60):
        nice = rng.random() < 0.5
        gain = rng.choice([-1, 1]) * (rng.randint(1, 4000) if nice else rng.uniform(1.0, 4000.0))
        zero = rng.uniform(1800.0, 2300.0)
        a = board.affine((gain,), (-zero * gain,), board.ADC_CODES - 1)
        form = board.exact32(a, 0)
        if form is not None:
            found += 1
            _check_form(a, 0, *form)
        else:
            assert not nice, (gain, zero)
    assert found >= 30


def test_wide_board_keeps_the_int64_form() -> None:
    bc = BOARDS["wide"]
    assert bc.pos32 is None and bc.cur32 is not None


#: References per numpy slice of the window (memory, not accuracy).
CHUNK = 1 << 20
#: Codes of margin beyond the reference window's ends (where the count leaves [0, TBPRD]).
WINDOW_MARGIN = 4


@pytest.mark.parametrize("which", ["default", "odd", "wide"])
def test_reference_32bit_form_equals_the_int64_form_for_every_reference(which: str) -> None:
    """Every int32 reference inside the window where the count crosses 0 .. TBPRD, and both
    sides of it: the two forms are non-decreasing in i_ref (gain > 0), so equal clamped
    values at the window's ends and inside it make them equal for every int32."""
    bc = BOARDS[which]
    r32 = bc.ref32
    assert r32 is not None and r32.gain > 0
    g, o, s = bc.ref.gain[0], bc.ref.offset[0], bc.ref.shift
    lo = -(o // g) - WINDOW_MARGIN  # the count is < 0 below lo, above TBPRD above hi
    hi = ((bc.ref_tbprd + 1) * 2**s - o) // g + WINDOW_MARGIN
    for first in range(lo, hi + 1, CHUNK):
        i = np.arange(first, min(first + CHUNK, hi + 1), dtype=np.int64)
        exact = np.clip((i * g + o) >> s, 0, bc.ref_tbprd)  # |i g + o| < 2^62: no overflow
        high = (i * r32.gain) >> 32
        assert np.abs(high + r32.add).max() <= INT32_MAX
        assert np.array_equal(np.clip((high + r32.add) >> r32.shift, 0, bc.ref_tbprd), exact)
    assert board.board_refs(bc, (lo, hi)) == (0, bc.ref_tbprd)
    rng = np.random.default_rng(SEED)
    ends = [INT32_MIN, INT32_MIN + 1, -1, 0, 1, INT32_MAX - 1, INT32_MAX]
    for v in [*ends, *rng.integers(INT32_MIN, INT32_MAX, size=2000, endpoint=True).tolist()]:
        assert min(max(r32.apply(int(v)), 0), bc.ref_tbprd) == board.board_refs(bc, (int(v),))[0]


def test_reference_form_needs_a_whole_high_word() -> None:
    """More than 1/8 count per uA: the int64 form's shift is below 33, no 32-bit form."""
    coarse = board.affine((0.3,), (750.5,), INT32_MAX)
    assert coarse.shift < 33 and board.ref32(coarse) is None
