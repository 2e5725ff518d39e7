"""Cost of the generated ``amb_step`` on the host: instructions per period, per mode (a benchmark).

The default configuration is built (:func:`amb_codegen.pipeline.build`), compiled with
``gcc -O2`` together with the driver ``tests/c/amb_driver.c``, and run under
``valgrind --tool=callgrind --toggle-collect=amb_step`` for each mode: the instruction count
inside ``amb_step`` (callees included) divided by the periods is exact and repeatable. The
inputs are a healthy closed loop's: positions of tens of micrometres, a speed ramp across the
table (so the scheduler updates and searches), coil currents equal to the previous references,
and the mode held by the amplifier bits from the first period.

Host x86-64 instructions are not C28x cycles: they are printed next to the whole control
ISR's worst-case operations and C28x cycles (:mod:`amb_codegen.emit.cost`) as a cross-check of
the relative cost of the modes, not as a timing of the target.

Usage: ``python bench/bench_c.py [CONFIG]``.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # measure this tree's generator, not an installed one

from amb_codegen import admit, config, pipeline  # noqa: E402

DRIVER = ROOT / "tests" / "c" / "amb_driver.c"
#: Periods per mode: 0.2 s at 10 kHz, 20 scheduler updates.
PERIODS = 2000
MODES = ("NORMAL", "FAULT_A", "FAULT_B", "OFF")
SEED = 7


def records(cfg: config.Config, mode_code: int, periods: int) -> np.ndarray:
    """Driver records (ctrl, pos[4], cur[4], omega, amp_fault), raw units (nm, uA, mrad/s)."""
    rng = np.random.default_rng(SEED)
    t = np.arange(periods) * cfg.Ts
    rec = np.zeros((periods, 11), dtype=np.int64)
    rec[:, 0] = 2  # healthy coils: cur = previous i_ref
    rec[0, 0] |= 1
    f = rng.uniform(20.0, 300.0, size=4)
    rec[:, 1:5] = np.rint(20e3 * np.sin(2 * np.pi * f * t[:, None])).astype(np.int64)
    rec[:, 9] = np.rint(np.linspace(0.1, 0.9, periods) * cfg.speed_max * 1e3).astype(np.int64)
    rec[:, 10] = mode_code
    return rec


def callgrind_ir(exe: Path, inp: Path, work: Path) -> int:
    """Instructions executed inside ``amb_step`` over the whole input."""
    out = work / "callgrind.out"
    subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            "--toggle-collect=amb_step",
            f"--callgrind-out-file={out}",
            str(exe),
            str(inp),
            "-",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    for line in out.read_text().splitlines():
        if line.startswith(("summary:", "totals:")):
            return int(line.split()[1])
    raise RuntimeError("callgrind wrote no totals")


def main(argv: list[str]) -> int:
    if shutil.which("valgrind") is None or shutil.which("gcc") is None:
        print("bench_c: needs gcc and valgrind", file=sys.stderr)
        return 2
    cfg = admit.load(argv[0] if argv else None)
    b = pipeline.build(cfg)
    costs = {c.mode: c for c in b.costs.modes}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, data in b.files.items():
            (work / name).write_bytes(data)
        manifest = json.loads(b.files["manifest.json"])
        sources = [str(work / s) for s in manifest["sources"]]
        exe = work / "amb_driver"
        subprocess.run(
            ["gcc", "-std=c99", "-O2", f"-I{work}", "-o", str(exe), str(DRIVER), *sources],
            check=True,
        )
        print(
            f"amb_step cost, {PERIODS} periods per mode (host gcc -O2 x86-64, callgrind Ir; "
            "generator: the whole ISR's worst case on the C28x counted from the C, scheduler "
            "update and switch period)"
        )
        print(
            f"{'mode':8s} {'Ir/period':>10s} {'ops (gen)':>10s} {'C28x cycles':>12s} {'switch':>7s}"
        )
        for mode in MODES:
            code = int(manifest["modes"][mode])
            inp = work / f"in_{mode}.bin"
            inp.write_bytes(records(cfg, code, PERIODS).tobytes())
            ir = callgrind_ir(exe, inp, work)
            c = costs.get(mode)
            ops = sum(c.paths["update"].ops.values()) if c else 0
            cyc = c.paths["update"].cycles if c else 0
            sw = c.paths["switch"].cycles if c else 0
            print(f"{mode:8s} {ir / PERIODS:10.1f} {ops:10d} {cyc:12d} {sw:7d}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
