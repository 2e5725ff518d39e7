"""Benchmark of the design half of the pipeline (prints figures; not a test).

1. Design + verification of the embedded default, wall time (target < 2 s on 2 cores).
2. Fault-mode gain tables of 64, 256 and 1024 points: the batched, warm-started design against
   a plain per-point loop of ``control.c2d`` + ``control.dlqr`` giving the same gains
   (target >= 3x faster, gains equal to 1e-9 relative).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import control
import numpy as np

from amb_codegen import config, design, model, pipeline

REPEATS = 3


def best_of(fn: Callable[[], object], repeats: int = REPEATS) -> float:
    """Smallest wall time of ``repeats`` calls [s]."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def plain_loop(cfg: config.Config, mode: str, speeds: np.ndarray) -> np.ndarray:
    """The straightforward design: per speed, control.c2d then control.dlqr."""
    plant = model.continuous_plant(cfg, mode)
    sensors = list(model.MODES[mode].integrator_sensors)
    Q, R = design.fault_weights(cfg)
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


def run_ours(cfg: config.Config, speeds: np.ndarray, out: dict[str, np.ndarray]) -> None:
    """Both fault modes with the package's batched design."""
    for mode in ("fault_A", "fault_B"):
        out[mode] = design.design_fault_mode(cfg, mode, speeds)[0].K


def run_plain(cfg: config.Config, speeds: np.ndarray, out: dict[str, np.ndarray]) -> None:
    """Both fault modes with the plain per-point loop."""
    for mode in ("fault_A", "fault_B"):
        out[mode] = plain_loop(cfg, mode, speeds)


def main() -> None:
    """Print the figures."""
    cfg = config.load(None)
    t = best_of(lambda: pipeline.run(cfg, until="verification"))
    print(
        f"design + verification of the default ({cfg.schedule.points} points, 3 modes): "
        f"{t:.3f} s (target < 2 s)"
    )
    print()
    print(f"{'points':>6} {'ours [s]':>9} {'plain [s]':>10} {'ratio':>6} {'max rel dK':>11}")
    for n in (64, 256, 1024):
        speeds = np.linspace(0.0, cfg.speed_max, n)
        ours: dict[str, np.ndarray] = {}
        plain: dict[str, np.ndarray] = {}
        t_ours = best_of(lambda o=ours, s=speeds: run_ours(cfg, s, o))
        t_plain = best_of(lambda p=plain, s=speeds: run_plain(cfg, s, p), 1)
        err = max(
            float(
                np.max(
                    np.abs(ours[m] - plain[m])
                    / np.max(np.abs(plain[m]), axis=(1, 2), keepdims=True)
                )
            )
            for m in ours
        )
        print(f"{n:>6} {t_ours:>9.3f} {t_plain:>10.3f} {t_plain / t_ours:>6.1f} {err:>11.2e}")


if __name__ == "__main__":
    main()
