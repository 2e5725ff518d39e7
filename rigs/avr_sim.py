"""The generated controller on a 16-bit-int machine: avr-gcc builds, simavr runs.

An ATmega1284p (16 KB SRAM, 128 KB flash) holds the default configuration's 11.6 KB of gain
tables in RAM, where avr-gcc puts ``const`` data; the generated C is built unchanged (no
``PROGMEM``). ``rigs/avr/avr_main.c`` steps the controller on records the host runner
``rigs/avr/avr_host.c`` (linked against simavr's library) feeds it from a file, writes every
output and the exact cycle count of each ``amb_step`` call back, and prints a CRC-32 of all
outputs on its UART.

Used by ``tests/test_c_avr.py`` (through ``tests/avr_sim.py``, which skips a test when a tool
is missing) and ``bench/bench_avr.py``; the tools' paths are arguments, so the rig itself
neither skips nor fails for a missing tool: :func:`missing` names what is not installed.
"""

from __future__ import annotations

import ctypes.util
import re
import shutil
import struct
import subprocess
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from amb_codegen.host.intmodel import IntOutput
from amb_codegen.host.library import STRICT
from amb_codegen.interface import INPUT_FIELDS, OUTPUT_FIELDS

HERE = Path(__file__).resolve().parent / "avr"
#: Where Debian's libsimavr-dev puts the simulator's headers.
SIMAVR_INCLUDE = Path("/usr/include/simavr")
#: Debian package of each program and file the rig needs.
PACKAGES: dict[str, str] = {
    "gcc": "gcc",
    "avr-gcc": "gcc-avr avr-libc",
    "avr-size": "gcc-avr",
    "sim_avr.h": "libsimavr-dev",
    "libsimavr": "libsimavr-dev",
}
MCU = "atmega1284p"
F_CPU = 16_000_000
#: SRAM of the MCU and what the stack needs on top of .data and .bss (amb_step's frame and
#: the int64 helpers' stay well below; an overflow would also break the bit-exact comparison).
SRAM_BYTES = 16 * 1024
STACK_RESERVE = 1024
#: The bound a run may take before the runner gives up (a hung program fails, not hangs).
MAX_CYCLES = 20_000_000_000

CTRL_INIT = 0x0001
CTRL_STEP = 0x0002
#: struct letter of each C type of the interface (AVR: little endian, no padding)
_LETTER = {"int16_t": "h", "uint16_t": "H", "int32_t": "i", "uint32_t": "I"}


def _layout(fields: Sequence[Any]) -> str:
    return "".join(f"{f.count}{_LETTER[f.ctype]}" for f in fields)


IN_RECORD = struct.Struct("<H" + _layout(INPUT_FIELDS))  # ctrl + amb_input_t as avr-gcc lays it out
OUT_RECORD = struct.Struct("<" + _layout(OUTPUT_FIELDS))  # amb_output_t
#: The inputs the rig does not vary: a valid speed, no command.
_SPEED_OK, _COMMAND = 1, 0
UART_LINE = re.compile(r"AMB-AVR steps=(\d+) crc32=([0-9A-F]{8})")

Output = tuple[tuple[int, int, int, int], int, int]
#: One period's inputs: positions, measured currents, speed, amplifier status (raw units).
Inputs = tuple[list[int], list[int], int, int]


@dataclass(frozen=True)
class Event:
    """One record of a sequence: ``amb_init`` (``inputs`` None) or one step and its result."""

    init: bool
    inputs: Inputs | None = None
    expected: IntOutput | None = None


def missing() -> list[str]:
    """What the rig needs and does not find: program names, ``sim_avr.h``, ``libsimavr``."""
    out = [t for t in ("gcc", "avr-gcc", "avr-size") if shutil.which(t) is None]
    if not (SIMAVR_INCLUDE / "sim_avr.h").is_file():
        out.append("sim_avr.h")
    if ctypes.util.find_library("simavr") is None:
        out.append("libsimavr")
    return out


@dataclass(frozen=True)
class AvrRun:
    """The result of one simavr run: outputs and cycles per step, the UART's report."""

    outputs: list[Output]
    cycles: np.ndarray
    uart_steps: int
    uart_crc32: int
    total_cycles: int


def build_runner(work: Path, gcc: str, inc: Path = SIMAVR_INCLUDE) -> Path:
    """Compile the host runner with ``gcc`` against simavr's headers in ``inc`` and library."""
    exe = work / "avr_host"
    cmd = [gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"]
    cmd += [f"-I{inc}", "-o", str(exe), str(HERE / "avr_host.c"), "-lsimavr"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return exe


def _section_bytes(elf: Path, avr_size: str) -> dict[str, int]:
    res = subprocess.run([avr_size, "-A", str(elf)], check=True, capture_output=True, text=True)
    out: dict[str, int] = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            out[parts[0]] = int(parts[1])
    return out


def build_elf(
    out_dir: Path,
    manifest: dict[str, Any],
    work: Path,
    gcc: str,
    size: str,
    opt: str = "-O2",
) -> Path:
    """The manifest's sources (strict warnings, C99) and the AVR driver, linked for :data:`MCU`
    with the programs ``gcc`` (avr-gcc) and ``size`` (avr-size).

    Raises AssertionError if .data + .bss leave less than :data:`STACK_RESERVE` bytes of SRAM.
    """
    arch = [f"-mmcu={MCU}", opt]
    incs = [f"-I{out_dir / d}" for d in manifest["include_dirs"]]
    objs = []
    for src in manifest["sources"]:
        obj = work / f"{src}.avr.o"
        cmd = [gcc, *arch, *STRICT, *incs, "-c", str(out_dir / src), "-o", str(obj)]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        objs.append(str(obj))
    main_flags = [a if a != "-std=c99" else "-std=c11" for a in STRICT]
    elf = work / "amb_avr.elf"
    cmd = [gcc, *arch, *main_flags, *incs, "-o", str(elf), str(HERE / "avr_main.c"), *objs]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    sec = _section_bytes(elf, size)
    ram = sec.get(".data", 0) + sec.get(".bss", 0)
    assert ram + STACK_RESERVE <= SRAM_BYTES, f"{MCU}: .data + .bss = {ram} bytes"
    return elf


def encode(events: Sequence[Event]) -> bytes:
    """The runner's input file: one record per event (init and/or step)."""
    chunks = []
    for e in events:
        ctrl = (CTRL_INIT if e.init else 0) | (CTRL_STEP if e.inputs is not None else 0)
        if e.inputs is None:
            chunks.append(IN_RECORD.pack(ctrl, *[0] * 12))
            continue
        pos, cur, omega, amp = e.inputs
        chunks.append(IN_RECORD.pack(ctrl, *pos, *cur, omega, amp, _SPEED_OK, _COMMAND))
    return b"".join(chunks)


def expected_outputs(events: Sequence[Event]) -> list[Output]:
    """The outputs the trace recorded (host C = Python model), in step order."""
    out: list[Output] = []
    for e in events:
        if e.expected is not None:
            x = e.expected
            out.append((tuple(x.i_ref), x.mode, x.flags))  # type: ignore[arg-type]
    return out


def crc32(outputs: Sequence[Output]) -> int:
    """CRC-32 (IEEE) of the outputs serialized as the AVR's amb_output_t bytes."""
    return zlib.crc32(b"".join(OUT_RECORD.pack(*r[0], r[1], r[2]) for r in outputs))


def run(runner: Path, elf: Path, events: Sequence[Event], work: Path) -> AvrRun:
    """Replay ``events`` on the AVR build under simavr."""
    inp, out, cyc = work / "in.bin", work / "out.bin", work / "cycles.bin"
    inp.write_bytes(encode(events))
    res = subprocess.run(
        [str(runner), MCU, str(F_CPU), str(elf), str(inp), str(out), str(cyc), str(MAX_CYCLES)],
        check=True,
        capture_output=True,
        text=True,
    )
    m = UART_LINE.search(res.stdout)
    assert m is not None, f"no report on the UART: {res.stdout!r}"
    total = re.search(r"^cycles (\d+)$", res.stdout, re.M)
    assert total is not None, res.stdout
    raw = out.read_bytes()
    outputs = [(r[:4], r[4], r[5]) for r in OUT_RECORD.iter_unpack(raw)]
    return AvrRun(
        outputs=outputs,  # type: ignore[arg-type]
        cycles=np.frombuffer(cyc.read_bytes(), dtype="<u4"),
        uart_steps=int(m.group(1)),
        uart_crc32=int(m.group(2), 16),
        total_cycles=int(total.group(1)),
    )
