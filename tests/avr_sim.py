"""The AVR rig (:mod:`rigs.avr_sim`) for the tests: a missing tool skips the test (fails on CI).

Used by ``tests/test_c_avr.py``; ``bench/bench_avr.py`` uses the rig directly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rigs import avr_sim as rig
from rigs.avr_sim import MCU, AvrRun, crc32, encode, expected_outputs, run
from tests import cbuild, tools

__all__ = [
    "MCU",
    "AvrRun",
    "build_elf",
    "build_runner",
    "crc32",
    "encode",
    "expected_outputs",
    "run",
]


def build_runner(work: Path) -> Path:
    """:func:`rigs.avr_sim.build_runner` with the host gcc and simavr's headers, or skip."""
    return rig.build_runner(work, cbuild.require("gcc"), tools.simavr_include())


def build_elf(out_dir: Path, manifest: dict[str, Any], work: Path, opt: str = "-O2") -> Path:
    """:func:`rigs.avr_sim.build_elf` with avr-gcc and avr-size, or skip."""
    return rig.build_elf(
        out_dir, manifest, work, tools.tool("avr-gcc"), tools.tool("avr-size"), opt
    )
