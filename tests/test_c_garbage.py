"""``amb_step`` starts safe from any RAM content: a state that ``amb_init`` never wrote (no
``.ebss`` zeroing, a stray write) is re-initialised before the first period, and every table
index is bounds-checked. The generated controller is compiled with AddressSanitizer and
UndefinedBehaviorSanitizer around a driver that fills its static state with pseudo-random
bytes; its outputs must be those of a freshly initialised controller (the integer model)."""

from __future__ import annotations

import subprocess
from collections.abc import Mapping
from pathlib import Path

from amb_codegen import config, pipeline, quantize
from amb_codegen.files import write_tree
from amb_codegen.host.intmodel import IntController
from tests.cbuild import require

DRIVER = Path(__file__).parent / "c" / "amb_garbage.c"
SANITIZE = ["-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-g", "-O1"]
#: Random fillings of the state and periods run from each.
TRIALS, PERIODS = 200, 4
SEED = 20261216


def test_any_ram_content_starts_like_amb_init(default_build: pipeline.Run, tmp_path: Path) -> None:
    assert default_build.files is not None and default_build.quantized is not None
    _check(default_build.files, default_build.quantized, tmp_path)


def test_any_ram_content_interpolating(
    interpolating_build: tuple[config.Config, dict[str, bytes], quantize.Quantized],
    tmp_path: Path,
) -> None:
    """The interpolating scheduler's state (its fill in progress, the pointer to the set in
    force) from any RAM content too."""
    _, files, q = interpolating_build
    _check(files, q, tmp_path)


def _check(files: Mapping[str, bytes], q: quantize.Quantized, tmp_path: Path) -> None:
    out = tmp_path / "amb"
    write_tree(out, files)
    others = sorted(
        str(p)
        for p in out.glob("amb_*.c")
        if p.name in {"amb_fault.c", "amb_scheduler.c", "amb_tables.c"}
    )
    exe = tmp_path / "garbage"
    cmd = [require("gcc"), "-std=c99", *SANITIZE, f"-I{out}", "-o", str(exe), str(DRIVER), *others]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    run = subprocess.run(
        [str(exe), str(TRIALS), str(PERIODS), str(SEED)], check=True, capture_output=True, text=True
    )
    assert run.stderr == ""
    rows = [tuple(int(v) for v in line.split()) for line in run.stdout.splitlines()]
    assert len(rows) == TRIALS * PERIODS
    model = IntController(q)
    expected = []
    model.init()
    for k in range(PERIODS):
        o = model.step([k * 1000, -k * 500, 250, 0], [0, 0, 0, 0], 500_000, 0, speed_ok=1)
        expected.append((*o.i_ref, o.mode, o.flags))
    for t in range(TRIALS):
        got = [r[2:] for r in rows[t * PERIODS : (t + 1) * PERIODS]]
        assert got == expected, f"filling {t}"
