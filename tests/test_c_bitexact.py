"""The generated C equals the Python integer model bit for bit (i_ref, mode, flags).

Random and structured input sequences, each at least :data:`MIN_PERIODS` periods in every
mode, with mode switches (amplifier flags and residual faults), speed sweeps across every
hysteresis band, saturation, the full int32 range of every input and re-initialisations. The C
is driven through ctypes with the types ``manifest.json`` declares; each sequence's inputs are
computed from the C's previous outputs (a current loop that follows the references), and both
controllers get the same inputs.
"""

from __future__ import annotations

import itertools

import pytest

from amb_codegen import config, interface
from amb_codegen.host.harness import CController
from amb_codegen.host.intmodel import IntController
from amb_codegen.interface import FLAG_MASK
from tests import cbuild, helpers
from tests.sequences import (
    LANDING_STORIES,
    RECOVERY_STORIES,
    SEED,
    STORIES,
    VALIDITY_STORIES,
    Story,
    compare,
    full_range_blocks,
    random_blocks,
    story_blocks,
)

#: Periods per mode each kind of sequence (random, structured) must cover (at least 1e4).
MIN_PERIODS = 10_000
#: Shorter run for the interpolating scheduler (the same arithmetic apart from the scheduler).
MIN_PERIODS_INTERP = 2_000


@pytest.fixture(scope="module")
def default_pair(default_c: cbuild.CBuild) -> tuple[CController, IntController]:
    return CController.load(default_c.lib, default_c.manifest), IntController(default_c.quantized)


@pytest.fixture(scope="module")
def interp_pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[CController, IntController]:
    cfg = helpers.from_text(
        config.default_text()
        .replace('method = "nearest"', 'method = "interpolate"')
        .replace("update_divider = 10", "update_divider = 3")
    )
    b = cbuild.build_variant(cfg, tmp_path_factory.mktemp("interp") / "amb")
    return CController.load(b.lib, b.manifest), IntController(b.quantized)


def test_random_sequences_every_mode(default_pair: tuple[CController, IntController]) -> None:
    c, model = default_pair
    per_mode = compare(c, model, random_blocks(model.q, SEED, MIN_PERIODS))
    assert min(per_mode) >= MIN_PERIODS, per_mode


def test_structured_sequences_every_mode(default_pair: tuple[CController, IntController]) -> None:
    c, model = default_pair
    per_mode = compare(c, model, story_blocks(model.q, STORIES))
    assert min(per_mode) >= MIN_PERIODS, per_mode


def test_interpolating_scheduler(interp_pair: tuple[CController, IntController]) -> None:
    c, model = interp_pair
    stories = (
        Story(3_000),
        Story(3_000, dead=((300, (0,)),)),
        Story(3_000, amp=((200, 2),), delay=1),
        Story(2_500, amp=((100, 3),)),
    )
    per_mode = compare(c, model, story_blocks(model.q, stories))
    per_mode_r = compare(c, model, random_blocks(model.q, SEED + 1, MIN_PERIODS_INTERP // 2))
    assert min(per_mode) >= MIN_PERIODS_INTERP, per_mode
    assert min(per_mode_r) >= MIN_PERIODS_INTERP // 2, per_mode_r


def test_full_range_of_every_field(default_pair: tuple[CController, IntController]) -> None:
    """Every combination of extreme raw values, fed twice so that the derivative sees them."""
    c, model = default_pair
    per_mode = compare(c, model, full_range_blocks())
    assert sum(per_mode) == 2 * 5 * 5 * 5 * 3


def test_recovery_sequences(default_pair: tuple[CController, IntController]) -> None:
    """Sequences with AMB_CMD_CLEAR_FAULT: probes that pass and fail, lift-offs from OFF, a fault
    during a lift-off, a command held, a restart; every return to NORMAL is among them (not
    counting amb_init's)."""
    c, model = default_pair
    modes: list[int] = []
    per_mode = compare(c, model, story_blocks(model.q, RECOVERY_STORIES), modes=modes)
    switches = {(a, b) for a, b in itertools.pairwise(modes) if a != b and min(a, b) >= 0}
    # back to NORMAL from both fault modes (probe) and from OFF (lift-off), and out again
    assert {(1, 0), (2, 0), (3, 0), (0, 1), (0, 2), (0, 3)} <= switches, switches
    assert min(per_mode) > 0, per_mode


def test_landing_sequences(default_pair: tuple[CController, IntController]) -> None:
    """Sequences with AMB_CMD_LAND and the trips: C and model agree; every story lifts off at
    its start, the first three land by the command (NORMAL, FAULT_A, during the lift-off), the
    fourth trips on position; OFF by a landing and by a double fault during one; a lift-off
    from the landed OFF."""
    c, model = default_pair
    modes: list[int] = []
    seen: list[int] = []
    compare(c, model, story_blocks(model.q, LANDING_STORIES), modes=modes, flags_seen=seen)
    switches = {(a, b) for a, b in itertools.pairwise(modes) if a != b and min(a, b) >= 0}
    assert {(0, 3), (3, 0), (0, 1), (1, 3)} <= switches, switches
    lifting, landing = FLAG_MASK["LIFTING"], FLAG_MASK["LANDING"]
    assert all(f & lifting for f in seen), seen
    assert [bool(f & landing) for f in seen] == [True, True, True, True], seen
    trip = FLAG_MASK["TRIP_POSITION"] | FLAG_MASK["TRIP_VIBRATION"]
    assert [bool(f & trip) for f in seen] == [False, False, False, True], seen


def _speed_flags(c: CController, model: IntController) -> list[int]:
    seen: list[int] = []
    compare(c, model, story_blocks(model.q, VALIDITY_STORIES), flags_seen=seen)
    return seen


def test_speed_validity_sequences(default_pair: tuple[CController, IntController]) -> None:
    """Held speed, fallback, faults while the speed is invalid, restart before the first
    frame, single invalid periods: C and model agree and every story reaches its state."""
    c, model = default_pair
    seen = _speed_flags(c, model)
    invalid, fallback = FLAG_MASK["SPEED_INVALID"], FLAG_MASK["SPEED_FALLBACK"]
    assert all(f & invalid for f in seen), seen
    # every window outlasts the hold (300 periods); single invalid periods never do
    assert [bool(f & fallback) for f in seen] == [True, True, True, True, False], seen


def test_speed_validity_interpolating(interp_pair: tuple[CController, IntController]) -> None:
    c, model = interp_pair
    seen = _speed_flags(c, model)
    assert [bool(f & FLAG_MASK["SPEED_FALLBACK"]) for f in seen] == [True] * 4 + [False]


# ---------------------------------------------------------------------------------------------
# The interpolating scheduler's chunked fill: a set is never half old, half new
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def interp_default_pair(interpolating: cbuild.CBuild) -> tuple[CController, IntController]:
    """The default with ``schedule.method = "interpolate"`` (update every 10 periods: the fault
    modes' 20 tabulated entries take 10 periods, the normal mode's 8 affine ones 8): the
    session's build of it (``tests/conftest.py``)."""
    b = interpolating
    assert b.quantized.limits.divider == 10
    return CController.load(b.lib, b.manifest), IntController(b.quantized)


@pytest.mark.slow
def test_mode_switch_in_every_period_of_a_fill(
    interp_default_pair: tuple[CController, IntController],
) -> None:
    """The amplifier flag of bearing B, and of both, raised in each period of the scheduler's
    cycle in turn, so that the switch into FAULT_B (and OFF) falls in every period of an
    update's fill, while the speed sweeps (every update starts a new fill); and the recovery
    stories (back to NORMAL from the fault modes and OFF, in whichever period the probe
    ends). The C equals the model, whose set in force is always a whole set: the previous
    update's, or the whole set of the new mode put in force in the switch period."""
    c, model = interp_default_pair
    div = model.q.limits.divider
    stories = tuple(Story(400, amp=((150 + k, 2),)) for k in range(div)) + tuple(
        Story(300, amp=((100 + k, 2), (180 + 3 * k, 3))) for k in range(div)
    )
    modes: list[int] = []
    per_mode = compare(c, model, story_blocks(model.q, stories + RECOVERY_STORIES), modes=modes)
    switches = {(a, b) for a, b in itertools.pairwise(modes) if a != b and min(a, b) >= 0}
    assert {(0, 2), (2, 3), (1, 0), (2, 0), (3, 0)} <= switches, switches
    assert min(per_mode) > 0, per_mode


# ---------------------------------------------------------------------------------------------
# The spread fill of both schedulers: mode switches in every period of a fill, the speed lost
# and back, and the shortest dividers (the fill in the sample's own period, or in the one
# after it)
# ---------------------------------------------------------------------------------------------
def test_mode_switch_in_every_period_of_a_nearest_fill(
    default_pair: tuple[CController, IntController],
) -> None:
    """The nearest scheduler fills the normal mode's set (8 affine entries, one per period)
    after each index change of the speed sweep; the switch into FAULT_B (and OFF) falls in
    every period of the divider in turn, so in every period of a fill. The C equals the model,
    whose set in force is always whole: a table row, the fallback set or a complete fill."""
    c, model = default_pair
    div = model.q.limits.divider
    stories = tuple(Story(400, amp=((150 + k, 2),)) for k in range(div)) + tuple(
        Story(300, amp=((100 + k, 2), (180 + 3 * k, 3))) for k in range(div)
    )
    modes: list[int] = []
    per_mode = compare(c, model, story_blocks(model.q, stories), modes=modes)
    switches = {(a, b) for a, b in itertools.pairwise(modes) if a != b and min(a, b) >= 0}
    assert {(0, 2), (2, 3)} <= switches, switches
    normal, fault_b, off = (per_mode[interface.MODE_CODES[m]] for m in ("NORMAL", "FAULT_B", "OFF"))
    assert min(normal, fault_b, off) > 0, per_mode


@pytest.fixture(scope="module", params=[("nearest", 2), ("interpolate", 1)], ids=str)
def short_divider_pair(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[CController, IntController]:
    """``update_divider`` 2 (the fill in the one period between samples) and 1 (the whole
    fill in the sample's own period)."""
    method, div = request.param
    cfg = helpers.from_text(
        config.default_text()
        .replace('method = "nearest"', f'method = "{method}"')
        .replace("update_divider = 10", f"update_divider = {div}")
    )
    assert cfg.schedule.update_divider == div
    b = cbuild.build_variant(cfg, tmp_path_factory.mktemp(f"{method}{div}") / "amb")
    return CController.load(b.lib, b.manifest), IntController(b.quantized)


@pytest.mark.slow
def test_short_dividers(short_divider_pair: tuple[CController, IntController]) -> None:
    c, model = short_divider_pair
    stories = (
        Story(1_500, amp=((200, 2),)),
        Story(1_500, amp=((100, 1), (300, 3))),
        Story(1_500, dead=((300, (0,)),)),
    )
    per_mode = compare(c, model, story_blocks(model.q, stories + RECOVERY_STORIES))
    per_mode_r = compare(c, model, random_blocks(model.q, SEED + 2, MIN_PERIODS_INTERP // 2))
    assert min(per_mode) > 0, per_mode
    assert min(per_mode_r) >= MIN_PERIODS_INTERP // 2, per_mode_r
    seen = _speed_flags(c, model)
    assert [bool(f & FLAG_MASK["SPEED_FALLBACK"]) for f in seen] == [True] * 4 + [False]
