"""The naive floor of the build: one LAPACK eigenvalue call per loop the verification judges.

The build's verification judges the implemented loop of every mode on the fine grid (both
delays, :func:`amb_codegen.verify.verify`) and at every tolerance corner (the firmware's delay,
:func:`amb_codegen.verify.tolerance.verify_corners`): the ``n_loops`` of the build summary.
The floor is the time of ``np.linalg.eigvals`` of each of those closed-loop matrices, one call
per matrix in a plain Python loop, with one BLAS thread (assembling the matrices is not
timed). The build of the default should take at most half of it (:data:`TARGET_RATIO`).

Usage: ``python bench/bench_floor.py`` prints the loops, the floor and ``amb-codegen build``
of the default in a fresh process against it; :func:`floor` is the measurement alone.
Every figure is the smallest of :data:`REPEATS` runs.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from amb_codegen.threads import single_threaded_blas

single_threaded_blas()

import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from amb_codegen import admit, pipeline  # noqa: E402
from amb_codegen.verify import corners as corner_box  # noqa: E402
from amb_codegen.verify.loops import loop_matrices, mode_loops  # noqa: E402

REPEATS = 3
#: The build must take at most this share of the floor (twice as fast as the naive loop).
TARGET_RATIO = 0.5


def judged_matrices(r: pipeline.Run) -> Iterator[NDArray[np.float64]]:
    """The closed-loop matrices the verification of ``r`` judges, one stack per mode, delay and
    corner (nominal grid at both delays, then every corner at the corners' delay)."""
    cfg = r.pinned  # the cutoff resolved, as the stages took it
    assert r.design is not None and r.critical is not None
    for name, ms in r.design.modes.items():
        extra = [c.speed_rad_s for c in r.critical.get(name, ())]
        loops = mode_loops(cfg, ms, extra)
        for d in sorted({0, cfg.verify.delay_periods}):
            yield loop_matrices(loops, cfg.Ts, d)
        for corner in corner_box.corners(cfg, name):
            cl = mode_loops(corner.cfg, ms, extra)
            for d in corner_box.delays(cfg):
                yield loop_matrices(cl, cfg.Ts, d)


def floor(r: pipeline.Run | None = None, repeats: int = REPEATS) -> tuple[float, int]:
    """The floor [s] (smallest of ``repeats``) and the number of loops it solves.

    ``r``: a run of the default up to the corner verification (made when omitted). Only the
    eigenvalue loop is timed; the matrices are made stack by stack to keep the memory small.
    """
    if r is None:
        r = pipeline.run(admit.load(None), until="verification")
    best, loops = float("inf"), 0
    for _ in range(repeats):
        total, loops = 0.0, 0
        for A in judged_matrices(r):
            mats = list(A)
            t0 = time.perf_counter()
            for a in mats:
                np.linalg.eigvals(a)
            total += time.perf_counter() - t0
            loops += len(mats)
        best = min(best, total)
    return best, loops


def reported_loops(r: pipeline.Run) -> int:
    """The loops the verification reports (nominal and corners), to check :func:`floor`'s."""
    assert r.verification is not None and r.corners is not None
    nominal = sum(m.n_loops for m in r.verification.modes.values())
    return nominal + sum(m.n_loops for m in r.corners.values())


def build_process(repeats: int = REPEATS) -> float:
    """Wall time of ``python -m amb_codegen build`` of the default into a new folder [s]."""
    best = float("inf")
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "amb_codegen", "build", "-o", str(Path(tmp) / "amb")],
                check=True,
                capture_output=True,
            )
            best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    """Print the figures."""
    r = pipeline.run(admit.load(None), until="verification")
    t_floor, n = floor(r)
    assert n == reported_loops(r), (n, reported_loops(r))
    t_build = build_process()
    print(
        f"naive floor: {n} loops (nominal grid at both delays and every tolerance corner), one "
        f"np.linalg.eigvals each: {t_floor:.2f} s ({1e6 * t_floor / n:.0f} us a loop)"
    )
    print(
        f"amb-codegen build of the default (fresh process): {t_build:.2f} s = "
        f"{t_build / t_floor:.2f} x the floor (target <= {TARGET_RATIO:g})"
    )


if __name__ == "__main__":
    main()
