"""The generated controller runs bit-identically on a 16-bit-int machine (avr-gcc + simavr).

avr-gcc has the C28x's integer widths (int 16, long 32, long long 64) and 8-bit char (the
cppcheck platform covers that difference, ``test_c_target.py``). The default configuration is
built unchanged for an ATmega1284p (its 11.6 KB of const tables fit the 16 KB SRAM) and run
under simavr on the same input sequences as the host bit-exact test (``tests/sequences.py``):
each sequence is first run on the host library and the Python integer model in lockstep
(:func:`tests.sequences.compare`, which fails at a difference), recorded, and replayed on the
AVR. Every AVR output must equal the recorded one, and the CRC-32 the AVR prints over its UART
must equal the CRC of the recorded outputs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from amb_codegen import config
from amb_codegen.host.harness import CController
from amb_codegen.host.intmodel import IntController
from tests import avr_sim, cbuild, helpers
from tests.sequences import (
    SEED,
    STORIES,
    Event,
    Story,
    compare,
    full_range_blocks,
    random_blocks,
    story_blocks,
)

#: Periods per mode of the random sequences: the host bit-exact test's count.
MIN_PERIODS = 10_000


@pytest.fixture(scope="module")
def runner(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return avr_sim.build_runner(tmp_path_factory.mktemp("avr_host"))


@pytest.fixture(scope="module")
def default_avr(
    default_c: cbuild.CBuild, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, CController, IntController]:
    elf = avr_sim.build_elf(default_c.out_dir, default_c.manifest, tmp_path_factory.mktemp("avr"))
    c = CController.load(default_c.lib, default_c.manifest)
    return elf, c, IntController(default_c.quantized)


def replay(runner: Path, elf: Path, trace: list[Event], work: Path) -> avr_sim.AvrRun:
    """Run the recorded trace on the AVR and check every output and the UART's CRC."""
    run = avr_sim.run(runner, elf, trace, work)
    expected = avr_sim.expected_outputs(trace)
    assert len(run.outputs) == len(expected) == run.uart_steps
    for k, (got, exp) in enumerate(zip(run.outputs, expected, strict=True)):
        assert got == exp, f"step {k}: AVR {got}, host and model {exp}"
    assert run.uart_crc32 == avr_sim.crc32(expected)
    assert run.cycles.size == len(expected) and int(run.cycles.min()) > 0
    return run


def test_random_sequences_on_avr(
    runner: Path, default_avr: tuple[Path, CController, IntController], tmp_path: Path
) -> None:
    elf, c, model = default_avr
    trace: list[Event] = []
    per_mode = compare(c, model, random_blocks(model.q, SEED, MIN_PERIODS), trace)
    assert min(per_mode) >= MIN_PERIODS, per_mode
    replay(runner, elf, trace, tmp_path)


def test_structured_sequences_on_avr(
    runner: Path, default_avr: tuple[Path, CController, IntController], tmp_path: Path
) -> None:
    elf, c, model = default_avr
    trace: list[Event] = []
    per_mode = compare(c, model, story_blocks(model.q, STORIES), trace)
    assert min(per_mode) >= MIN_PERIODS, per_mode
    replay(runner, elf, trace, tmp_path)


def test_full_range_on_avr(
    runner: Path, default_avr: tuple[Path, CController, IntController], tmp_path: Path
) -> None:
    elf, c, model = default_avr
    trace: list[Event] = []
    compare(c, model, full_range_blocks(), trace)
    run = replay(runner, elf, trace, tmp_path)
    assert len(run.outputs) == 2 * 5 * 5 * 5 * 3


def test_interpolating_scheduler_on_avr(
    runner: Path, tmp_path_factory: pytest.TempPathFactory, tmp_path: Path
) -> None:
    cfg = helpers.from_text(
        config.default_text()
        .replace('method = "nearest"', 'method = "interpolate"')
        .replace("update_divider = 10", "update_divider = 3")
    )
    b = cbuild.build_variant(cfg, tmp_path_factory.mktemp("interp") / "amb")
    elf = avr_sim.build_elf(b.out_dir, b.manifest, tmp_path_factory.mktemp("avr_interp"))
    c, model = CController.load(b.lib, b.manifest), IntController(b.quantized)
    stories = (
        Story(3_000),
        Story(3_000, dead=((300, (0,)),)),
        Story(3_000, amp=((200, 2),), delay=1),
        Story(2_500, amp=((100, 3),)),
    )
    trace: list[Event] = []
    per_mode = compare(c, model, story_blocks(model.q, stories), trace)
    compare(c, model, random_blocks(model.q, SEED + 1, 1_000), trace)
    assert min(per_mode) >= 2_000, per_mode
    replay(runner, elf, trace, tmp_path)


def test_a_wrong_output_is_caught(
    runner: Path, default_avr: tuple[Path, CController, IntController], tmp_path: Path
) -> None:
    """The replay compares for real: one recorded output off by 1 uA fails it."""
    elf, c, model = default_avr
    trace: list[Event] = []
    compare(c, model, story_blocks(model.q, (Story(300),)), trace)
    k = int(np.flatnonzero([e.expected is not None for e in trace])[150])
    e = trace[k]
    assert e.expected is not None
    i_ref = (e.expected.i_ref[0] + 1, *e.expected.i_ref[1:])
    trace[k] = Event(e.init, e.inputs, type(e.expected)(i_ref, e.expected.mode, e.expected.flags))
    with pytest.raises(AssertionError, match="step 150"):
        replay(runner, elf, trace, tmp_path)
