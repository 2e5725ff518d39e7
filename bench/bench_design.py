"""Benchmark of the design half of the pipeline (prints figures; not a test).

1. The ``design`` command on the embedded default, wall time (target < 2 s on 2 cores before
   the tolerance corners; with them the target is the build's 5 s, ``bench_tolerance.py``).
2. The whole ``design`` command after loading, at exact parameters (analysis, the three
   schedules and the verification on the fine grid: :func:`amb_codegen.pipeline.run` up to
   the verification, what ``amb-codegen design`` runs) with tables of 64, 256 and 1024
   points, against a plain per-point loop of ``control.c2d`` + ``control.dlqr`` that
   designs only the two fault schedules and verifies nothing (target: ratio >= 1, the
   command as fast as the plain loop although it also designs the normal mode and verifies
   every loop; fault gains equal to the plain loop's to 1e-9 relative).
3. Beside it, the design stage alone for the same two fault schedules (the batched,
   warm-started :func:`amb_codegen.design.design_fault_mode`) against the same plain loop
   (target >= 3x).

Like the command line, the benchmark asks for one BLAS thread (:mod:`amb_codegen.threads`)
before numpy loads; the plain loop runs under the same setting. Every figure is the smallest
of :data:`REPEATS` runs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

from amb_codegen.threads import single_threaded_blas

single_threaded_blas()

import control  # noqa: E402
import numpy as np  # noqa: E402

from amb_codegen import admit, config, design, model, pipeline  # noqa: E402

REPEATS = 3
POINTS = (64, 256, 1024)
#: The fault modes the plain loop designs.
FAULT_MODES = ("fault_A", "fault_B")


def best_of(fn: Callable[[], object], repeats: int = REPEATS) -> tuple[float, object]:
    """Smallest wall time of ``repeats`` calls [s] and the last call's result."""
    best = float("inf")
    out: object = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def with_points(points: int) -> config.Config:
    """The embedded default with ``[schedule] points = points`` and exact parameters.

    Tables of more than 45 points exceed the C's memory budget, which the loader refuses
    (``schedule.points``); the benchmark measures how the design command scales beyond it, so
    it sets the table size on the loaded configuration. Every ``[tolerance]`` is 0 here: the
    comparison with the plain loop is of the nominal design and verification; the tolerance
    corners and the weight search are measured by ``bench_tolerance.py``.
    """
    cfg = admit.load(None)
    zero = config.ToleranceConfig(0.0, 0.0, 0.0, (0.0, 0.0), (0.0, 0.0), 0.0)
    return replace(cfg, schedule=replace(cfg.schedule, points=points), tolerance=zero)


def design_command(cfg: config.Config) -> pipeline.Run:
    """What ``amb-codegen design CONFIG`` computes after loading: analyze, design, verify."""
    return pipeline.run(cfg, until="verification")


def plain_loop(cfg: config.Config, mode: str, speeds: np.ndarray) -> np.ndarray:
    """The straightforward design: per speed, control.c2d then control.dlqr."""
    plant = model.continuous_plant(cfg, mode)
    sensors = list(model.MODES[mode].integrator_sensors)
    Q, R = design.fault_weights(cfg, mode)
    r = cfg.fault_design.radius
    out = []
    for w in speeds:
        sysd = control.c2d(control.ss(plant.A(float(w)), plant.B, plant.C, 0), cfg.Ts, "zoh")
        Phi, Gam = np.asarray(sysd.A), np.asarray(sysd.B)
        Pe = np.block([[Phi, np.zeros((8, 2))], [-plant.C[sensors], np.eye(2)]])
        Ge = np.vstack([Gam, np.zeros((2, 2))])
        K, _, _ = control.dlqr(Pe / r, Ge / r, Q, R)
        out.append(np.asarray(K))
    return np.asarray(out)


def design_command_default() -> pipeline.Run:
    """``amb-codegen design`` on the embedded default."""
    return pipeline.run(admit.load(None), until="verification")


def run_fault_design(cfg: config.Config) -> dict[str, np.ndarray]:
    """Both fault schedules at the table speeds with the package's batched design."""
    return {mode: design.design_fault_mode(cfg, mode)[0].K for mode in FAULT_MODES}


def run_plain(cfg: config.Config) -> dict[str, np.ndarray]:
    """Both fault schedules at the table speeds with the plain per-point loop."""
    speeds = design.table_speeds(cfg)
    return {mode: plain_loop(cfg, mode, speeds) for mode in FAULT_MODES}


def max_rel_diff(run: pipeline.Run, plain: dict[str, np.ndarray]) -> float:
    """Largest gain difference of the command's fault schedules to the plain loop's, relative
    to the largest gain of each speed."""
    errs = []
    for mode, K in plain.items():
        ours = run.design.modes[mode].K
        scale = np.max(np.abs(K), axis=(1, 2), keepdims=True)
        errs.append(float(np.max(np.abs(ours - K) / scale)))
    return max(errs)


def main() -> None:
    """Print the figures."""
    t, _ = best_of(design_command_default)
    print(f"design command on the default (32 points, 3 modes, verified): {t:.3f} s (target < 2 s)")
    print()
    print(
        "design command (load + analysis + 3 schedules + verification) against the plain "
        "loop (c2d + dlqr, 2 fault schedules, no verification); ratio = plain / command, "
        "target >= 1"
    )
    head = f"{'points':>6} {'command [s]':>12} {'plain [s]':>10} {'ratio':>6} {'max rel dK':>11}"
    print(f"{head} {'loops':>7} verdict {'fault design [s]':>16} {'ratio':>6}")
    for n in POINTS:
        cfg = with_points(n)
        t_cmd, res = best_of(lambda c=cfg: design_command(c))
        assert isinstance(res, pipeline.Run) and res.verification is not None
        t_plain, plain = best_of(lambda c=cfg: run_plain(c))
        assert isinstance(plain, dict)
        t_fault, _ = best_of(lambda c=cfg: run_fault_design(c))
        err = max_rel_diff(res, plain)
        ver = res.verification
        loops = sum(m.n_loops for m in ver.modes.values())
        print(
            f"{n:>6} {t_cmd:>12.3f} {t_plain:>10.3f} {t_plain / t_cmd:>6.2f} {err:>11.2e} "
            f"{loops:>7} {'PASS' if ver.passed else 'FAIL':>7} {t_fault:>16.3f} "
            f"{t_plain / t_fault:>6.1f}"
        )


if __name__ == "__main__":
    main()
