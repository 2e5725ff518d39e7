"""The generated C under AddressSanitizer and UndefinedBehaviorSanitizer, over every input.

A small C driver (``tests/c/amb_driver.c``) compiled with the sanitizers together with the
manifest's sources reads raw input records from a file and writes the outputs. The records
cover the full range of every field's C type (INT32_MIN/MAX, 0, +-1, uniform random, all 16
bits of ``amp_fault``), in blocks that each start with ``amb_init``; half the blocks feed the
coils' currents back as a healthy current loop would (so the controller stays in its normal and
fault modes instead of declaring every actuator dead), half feed arbitrary currents.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from amb_codegen import admit, config
from tests.cbuild import require

DRIVER = Path(__file__).parent / "c" / "amb_driver.c"
SANITIZE = ["-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-g", "-O1"]

#: Periods driven (>= 1e5 asked for): 128 blocks of 1024 periods.
BLOCKS, BLOCK = 128, 1024
#: Every mode must be exercised for at least this many periods, else the test proves little.
MIN_PERIODS_PER_MODE = 1000
SEED = 20240615

I32 = (-(2**31), 2**31 - 1)

pytestmark = pytest.mark.slow


def build_driver(out_dir: Path, manifest: dict[str, Any], exe: Path, flags: list[str]) -> None:
    """Compile the manifest's sources with the driver into ``exe``."""
    sources = [str(out_dir / s) for s in manifest["sources"]]
    incs = [f"-I{out_dir / d}" for d in manifest.get("include_dirs", ["."])]
    cmd = [require("gcc"), "-std=c99", *flags, *incs, "-o", str(exe), str(DRIVER), *sources]
    subprocess.run(cmd, check=True, capture_output=True, text=True)


def _field_values(rng: np.random.Generator, n: int, lo: int, hi: int) -> np.ndarray:
    """Extremes, zero, +-1 and uniform values of a C type's range, mixed."""
    special = np.array([lo, hi, 0, 1, -1 if lo < 0 else 2, lo + 1, hi - 1], dtype=np.int64)
    pick = rng.integers(0, 3, size=n)
    out = rng.integers(lo, hi, size=n, endpoint=True, dtype=np.int64)
    sp = special[rng.integers(0, special.size, size=n)]
    return np.where(pick == 0, sp, out)


def records(cfg: config.Config, manifest: dict[str, Any]) -> np.ndarray:
    """The input records (ctrl, pos[4], cur[4], omega, amp_fault) of the whole run."""
    rng = np.random.default_rng(SEED)
    spec = {f["name"]: f for f in manifest["structs"]["amb_input_t"]}
    pos_full = 1.0 / float(spec["pos"]["scale"])  # raw per metre
    om_full = 1.0 / float(spec["omega"]["scale"])
    rec = np.zeros((BLOCKS * BLOCK, 11), dtype=np.int64)
    for b in range(BLOCKS):
        r = rec[b * BLOCK : (b + 1) * BLOCK]
        n = BLOCK
        healthy = b % 2 == 0
        r[:, 0] = 2 if healthy else 0
        r[0, 0] |= 1
        if b % 4 < 2:  # the whole int32 range
            r[:, 1:5] = _field_values(rng, 4 * n, *I32).reshape(n, 4)
            r[:, 9] = _field_values(rng, n, *I32)
        else:  # inside and just beyond the declared ranges, where the arithmetic is exercised
            rng_pos = 1.5 * cfg.limits.sensor_range * pos_full
            r[:, 1:5] = rng.uniform(-rng_pos, rng_pos, size=(n, 4)).astype(np.int64)
            r[:, 9] = rng.uniform(-0.1, 1.2, size=n) * cfg.speed_max * om_full
        r[:, 5:9] = _field_values(rng, 4 * n, *I32).reshape(n, 4)
        # amp_fault: per block one of 0..3 held, or all 16 bits random
        r[:, 10] = (b // 2) % 4 if b % 8 < 6 else rng.integers(0, 2**16, size=n)
    return rec


@pytest.fixture(scope="module")
def sanitized_run(
    built_c: tuple[Path, Path, dict[str, Any]], tmp_path_factory: pytest.TempPathFactory
) -> tuple[np.ndarray, np.ndarray, subprocess.CompletedProcess[str], dict[str, Any]]:
    out_dir, _, manifest = built_c
    tmp = tmp_path_factory.mktemp("ubsan")
    exe = tmp / "amb_driver_san"
    build_driver(out_dir, manifest, exe, SANITIZE)
    cfg = admit.load(None)
    rec = records(cfg, manifest)
    (tmp / "in.bin").write_bytes(rec.tobytes())
    spec_in = {f["name"]: f for f in manifest["structs"]["amb_input_t"]}
    spec_out = {f["name"]: f for f in manifest["structs"]["amb_output_t"]}
    cur_per_iref = float(spec_out["i_ref"]["scale"]) / float(spec_in["cur"]["scale"])
    env = dict(os.environ)
    env["ASAN_OPTIONS"] = "detect_leaks=1:halt_on_error=1:abort_on_error=0"
    env["UBSAN_OPTIONS"] = "print_stacktrace=1:halt_on_error=1"
    proc = subprocess.run(
        [str(exe), str(tmp / "in.bin"), str(tmp / "out.bin"), repr(cur_per_iref)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
        timeout=300,
    )
    out = np.frombuffer((tmp / "out.bin").read_bytes(), dtype=np.int64).reshape(-1, 6)
    return rec, out, proc, manifest


UB_PROGRAM = """#include <limits.h>
#include <stdio.h>
int main(int argc, char **argv) {
    volatile int a = INT_MAX;
    int x = a + argc;
    (void)argv;
    printf("%d\\n", x);
    return 0;
}
"""


def test_sanitizers_are_live(tmp_path: Path) -> None:
    """The same flags turn a signed overflow into a report and a failing exit status."""
    src = tmp_path / "ub.c"
    src.write_text(UB_PROGRAM)
    exe = tmp_path / "ub"
    subprocess.run([require("gcc"), "-std=c99", *SANITIZE, "-o", str(exe), str(src)], check=True)
    proc = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
    assert proc.returncode != 0
    assert "runtime error" in proc.stderr


def test_no_sanitizer_report(
    sanitized_run: tuple[np.ndarray, np.ndarray, subprocess.CompletedProcess[str], Any],
) -> None:
    rec, out, proc, _ = sanitized_run
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "runtime error" not in proc.stderr, proc.stderr[-4000:]
    assert "AddressSanitizer" not in proc.stderr, proc.stderr[-4000:]
    assert out.shape[0] == rec.shape[0] >= 100_000


def test_outputs_bounded_and_consistent(
    sanitized_run: tuple[np.ndarray, np.ndarray, subprocess.CompletedProcess[str], Any],
) -> None:
    _, out, _, manifest = sanitized_run
    cfg = admit.load(None)
    spec_out = {f["name"]: f for f in manifest["structs"]["amb_output_t"]}
    i_max = cfg.limits.current_max / float(spec_out["i_ref"]["scale"])
    i_ref, mode, flags = out[:, :4], out[:, 4], out[:, 5]
    assert np.abs(i_ref).max() <= round(i_max)
    modes = manifest["modes"]
    assert set(np.unique(mode)) <= set(modes.values())
    dead = {modes["FAULT_A"]: [0, 2], modes["FAULT_B"]: [1, 3], modes["OFF"]: [0, 1, 2, 3]}
    for code, coils in dead.items():
        assert np.all(i_ref[mode == code][:, coils] == 0), f"mode {code}: a dead coil driven"
    counts = {name: int(np.sum(mode == code)) for name, code in modes.items()}
    print(f"sanitized periods {mode.size}, per mode {counts}, max |i_ref| {np.abs(i_ref).max()}")
    assert min(counts.values()) >= MIN_PERIODS_PER_MODE, counts
    known = 0
    for v in manifest["flags"].values():
        known |= int(v)
    assert np.all(flags & ~known == 0)
