"""Benchmark of the tolerance work on the embedded default (prints figures; not a test).

1. ``amb-codegen build`` of the default as the user runs it (a fresh process, wall time;
   target <= 5 s on 2 cores).
2. Its stages after loading: analysis, the eq. 47 design, the robust weight search
   (:func:`amb_codegen.search.robust.harden`: the fault modes at every corner, then the
   candidates), the nominal verification and the corner verification
   (:func:`amb_codegen.verify.tolerance.verify_corners`, which reuses the search's loops).
3. The corner counts, the loops closed and the worst corner of each mode, before (eq. 47 at
   every point) and after the search.

Like the command line, the benchmark asks for one BLAS thread before numpy loads. Every
figure is the smallest of :data:`REPEATS` runs.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from amb_codegen.threads import single_threaded_blas

single_threaded_blas()

from amb_codegen import admit, analysis, design, pipeline, verify  # noqa: E402
from amb_codegen.search import cutoff, robust  # noqa: E402
from amb_codegen.verify import tolerance  # noqa: E402

REPEATS = 3


def best_of(fn: Callable[[], object], repeats: int = REPEATS) -> tuple[float, object]:
    """Smallest wall time of ``repeats`` calls [s] and the last call's result."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def build_process() -> float:
    """Wall time of ``python -m amb_codegen build`` of the default into a new folder [s]."""
    best = float("inf")
    for _ in range(REPEATS):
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
    print(
        f"amb-codegen build of the default (fresh process): {build_process():.2f} s (target <= 5 s)"
    )
    cfg = cutoff.pinned(admit.load(None))  # the cutoff resolved, as the pipeline pins it
    t_an, an = best_of(lambda: analysis.analyze(cfg))
    assert isinstance(an, analysis.Analysis)
    crit = pipeline.critical_speeds(an)
    t_des, des = best_of(lambda: design.design(cfg))
    assert isinstance(des, design.Design)
    t_rob, res = best_of(lambda: robust.harden(cfg, des, crit))
    hard, searches = res  # type: ignore[misc]
    t_ver, _ = best_of(lambda: verify.verify(cfg, hard, crit))
    prior = {n: s.screen for n, s in searches.items()}
    t_cor, cv = best_of(lambda: tolerance.verify_corners(cfg, hard, crit, prior))
    t_cold, before = best_of(lambda: tolerance.verify_corners(cfg, des, crit), 1)
    assert isinstance(cv, dict) and isinstance(before, dict)
    print(
        f"stages [s]: analysis {t_an:.3f}, eq. 47 design {t_des:.3f}, weight search "
        f"{t_rob:.3f}, nominal verification {t_ver:.3f}, corner verification {t_cor:.3f} "
        f"(without the search's loops: {t_cold:.3f})"
    )
    print(f"{'mode':8s} {'points':>6} {'loops':>7}  worst-corner decay [1/s] eq. 47 -> searched")
    for name, m in cv.items():
        b = before[name]
        assert m.slowest is not None and b.slowest is not None
        print(
            f"{name:8s} {m.n_corners:>6} {m.n_loops:>7}  {b.slowest.decay_rate:7.3g} at "
            f"{b.slowest.speed_rad_s:6.1f} rad/s -> {m.slowest.decay_rate:.3g} at "
            f"{m.slowest.speed_rad_s:.1f} rad/s ({'PASS' if m.passed else 'FAIL'})"
        )
    for line in robust.search_text(searches):
        print(line)


if __name__ == "__main__":
    main()
