"""Benchmark of the test suite (prints figures; not a test): ``make test``'s wall time and its
ten slowest tests.

Runs the suite as ``make test`` does (pytest-xdist on every core, :data:`JOBS`) with
``--durations=10`` and prints the wall time against the 9-minute target on a 2-core machine,
then pytest's ten slowest phases (a session fixture's set-up is charged to the first test
that asks for it).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

#: pytest-xdist's workers (``make test``'s ``JOBS``).
JOBS = os.environ.get("JOBS", "auto")
#: The suite's time target on the 2-core machine [s].
TARGET_S = 9 * 60.0
ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    """Run the suite once and print its wall time and its ten slowest tests."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-n", JOBS, "--dist", "worksteal"]
    cmd += ["--durations=10", "-p", "no:cacheprovider"]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    out = res.stdout
    slow = out.split("slowest 10 durations", 1)[-1].splitlines()[1:12]
    rows = [line for line in slow if re.match(r"^\d+\.\d+s ", line)]
    tail = [line for line in out.splitlines() if re.search(r"\d+ (passed|failed)", line)]
    print(
        f"test suite (pytest -n {JOBS}, {os.cpu_count()} cores): {wall:.0f} s wall, "
        f"target {TARGET_S:.0f} s: {'met' if wall <= TARGET_S else 'MISSED'}"
    )
    print("  " + (tail[-1].strip("= ") if tail else "no result line"))
    print("  ten slowest:")
    for line in rows:
        print(f"    {line}")
    if res.returncode != 0:
        print(out[-3000:], file=sys.stderr)
        raise SystemExit(res.returncode)


if __name__ == "__main__":
    main()
