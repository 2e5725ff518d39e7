"""Cycles of one ``amb_step`` per mode on a 16-bit-int machine, measured under simavr.

The default configuration is built (:func:`amb_codegen.pipeline.build`), compiled unchanged
with ``avr-gcc -O2`` for an ATmega1284p and run under simavr (``rigs/avr_sim.py``): the host
runner reads the simulator's cycle counter at the two writes that enclose each ``amb_step``
call, so every figure is exact and repeatable. The inputs are a healthy closed loop's, as in
``bench_c.py``: positions of tens of micrometres, a speed ramp across the table (the scheduler
updates and searches), coil currents equal to the previous references, the mode held by the
amplifier bits from the first period.

The AVR is an 8-bit core without a 32 x 32 multiplier, so its cycles are not C28x cycles: they
are the second, measured figure next to the generator's worst-case C28x estimate
(:mod:`amb_codegen.emit.cycles`), a check of the relative cost of the modes and of the worst case.

Usage: ``python bench/bench_avr.py [CONFIG]``; needs gcc-avr, avr-libc and libsimavr-dev.
Without them it prints what is missing and how to install it, and exits 0 (the AVR tests skip
for the same reason).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the AVR rig lives at the top of the repository

from amb_codegen import admit, config, pipeline  # noqa: E402
from amb_codegen.files import write_tree  # noqa: E402
from amb_codegen.host.intmodel import IntController  # noqa: E402
from rigs import avr_sim  # noqa: E402
from rigs.avr_sim import Event  # noqa: E402

#: Periods per mode: 0.2 s at 10 kHz, 20 scheduler updates.
PERIODS = 2000
MODES = ("NORMAL", "FAULT_A", "FAULT_B", "OFF")
SEED = 7


def trace(model: IntController, cfg: config.Config, mode_code: int) -> list[Event]:
    """A healthy closed loop held in ``mode_code`` by the amplifier bits (raw units)."""
    rng = np.random.default_rng(SEED)
    t = np.arange(PERIODS) * cfg.Ts
    f = rng.uniform(20.0, 300.0, size=4)
    pos = np.rint(20e3 * np.sin(2 * np.pi * f * t[:, None])).astype(np.int64)
    omega = np.rint(np.linspace(0.1, 0.9, PERIODS) * cfg.speed_max * 1e3).astype(np.int64)
    model.init()
    events: list[Event] = []
    cur = [0, 0, 0, 0]
    for k in range(PERIODS):
        inp = ([int(v) for v in pos[k]], list(cur), int(omega[k]), mode_code)
        out = model.step(*inp)
        events.append(Event(k == 0, inp, out))
        cur = list(out.i_ref)
    return events


def _path(program: str) -> str:
    path = shutil.which(program)
    assert path is not None, program  # avr_sim.missing() found it
    return path


def main(argv: list[str]) -> int:
    """Print the cycles per mode; 0 also when the AVR tools are missing (skipped), 1 when the
    AVR's outputs differ from the integer model's."""
    absent = avr_sim.missing()
    if absent:
        packages = sorted({p for a in absent for p in avr_sim.PACKAGES[a].split()})
        print(
            f"bench_avr: skipped: {', '.join(absent)} not found "
            f"(apt-get install -y {' '.join(packages)})"
        )
        return 0
    cfg = admit.load(argv[0] if argv else None)
    b = pipeline.build(cfg)
    costs = {c.mode: c for c in b.costs.modes}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        out = work / "amb"
        write_tree(out, b.files)
        manifest = json.loads(b.files["manifest.json"])
        runner = avr_sim.build_runner(work, _path("gcc"))
        elf = avr_sim.build_elf(out, manifest, work, _path("avr-gcc"), _path("avr-size"))
        model = IntController(b.quantized)
        print(
            f"amb_step cycles, {PERIODS} periods per mode (simavr {avr_sim.MCU}, avr-gcc -O2, "
            "exact; generator: C28x worst-case estimate)"
        )
        print(f"{'mode':8s} {'AVR mean':>9s} {'AVR max':>8s} {'C28x ISR':>10s} {'switch':>7s}")
        for mode in MODES:
            code = int(manifest["modes"][mode])
            events = trace(model, cfg, code)
            run = avr_sim.run(runner, elf, events, work)
            if run.outputs != avr_sim.expected_outputs(events):
                print(
                    f"bench_avr: {mode}: the AVR's outputs differ from the model", file=sys.stderr
                )
                return 1
            c = costs.get(mode)
            est = c.paths["update"].cycles if c else 0
            sw = c.paths["switch"].cycles if c else 0
            print(
                f"{mode:8s} {float(run.cycles.mean()):9.0f} {int(run.cycles.max()):8d} "
                f"{est:10d} {sw:7d}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
