"""The notch through the speed ramps the configuration allows (``speed.validity.rate_max``).

The frozen-speed verification (:mod:`amb_codegen.verify.notch`) judges the loop with the notch
at every fine-grid speed. Along a run-up or run-down at ``rate_max`` the speed moves on: this
stage follows the implemented loop through the notch's whole running region with the
configured unbalance, the speed a staircase of :data:`STEP_RAD_S` steps, each held for the
time the ramp takes over one; the loops are made anew at every step (the exact plant, the
notch's rotation, output factor and fade, the table ``T`` and the gain set the scheduler holds
there on that ramp, the firmware's delay). At a step from speed ``i`` to ``i + 1`` the steady
state jumps from ``Re{X_i e^(j phi)}`` to ``Re{X_i+1 e^(j phi)}`` (``X = (z I - A)^-1 Bd F``,
``F`` the unbalance load, ``phi`` the rotor's angle at the step); the deviation ``delta`` from
the new steady state is carried through the hold exactly, ``A^n delta`` (matrix powers), and
the largest coil reference of the deviation, sampled at ``k = 0, 1, 2, 4, ...`` periods into
the hold, is what the notch has not yet rejected. On a continuous ramp the steps become a lag
of about ``(2/eps) |dX/dOmega| rate``.

A mode passes when, from :data:`SETTLE_S` after the notch's full weight on, inside the band,
the largest synchronous reference with the notch stays at most :data:`RAMP_SHARE` of the
loop's without the notch at that speed (20 dB); a ramp that leaves the band before fails.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design, ModeSchedule
from amb_codegen.law.notch import fade_weight
from amb_codegen.law.statespace import ClosedLoop
from amb_codegen.verify.loops import influence, loop_io, mode_loops
from amb_codegen.verify.notch import NotchCheck, NotchTable, on
from amb_codegen.verify.unbalance import forcing

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Share of the synchronous reference without the notch that the ramp may leave (20 dB).
RAMP_SHARE = 0.1
#: Step of the staircase [rad/s]: the loops are made anew at every step (exact plant,
#: rotation and fade), so the staircase's own transients are those of a 0.25 rad/s step:
#: the largest reference of a 100 rad/s^2 run-up at 330-400 rad/s is 0.490 mA with it,
#: 0.485 mA with 0.125 rad/s steps, 0.975 mA with 0.5 rad/s.
STEP_RAD_S = 0.25
#: Time after the notch's full weight from which the share is asked [s]: the notch's
#: convergence to 10 % after a step of the unbalance (0.3 s, its target).
SETTLE_S = 0.3


@dataclass(frozen=True)
class RampRun:
    """One ramp of one mode: its direction, the staircase's speeds (ascending), the largest
    coil reference with the notch during each hold [A] (steady part and the deviation's), the
    same without the notch [A], and whether each speed is judged."""

    direction: str
    speeds: Array
    with_notch: Array
    without: Array
    judged: NDArray[np.bool_]

    @property
    def ratio(self) -> float:
        """Largest ``with / without`` over the judged speeds (0: none judged)."""
        if not self.judged.any():
            return 0.0
        return float((self.with_notch[self.judged] / self.without[self.judged]).max())

    @property
    def passed(self) -> bool:
        """Within :data:`RAMP_SHARE` at some judged speed and all of them (a ramp that leaves
        the band before the notch has had :data:`SETTLE_S` at full weight fails)."""
        return bool(self.judged.any()) and self.ratio <= RAMP_SHARE


@dataclass(frozen=True)
class RampCheck:
    """Every mode's run-up and run-down at ``rate`` [rad/s^2]."""

    rate: float
    modes: Mapping[str, tuple[RampRun, RampRun]]

    def refusals(self) -> tuple[str, ...]:
        """One line per ramp that fails."""
        out = []
        for name, runs in self.modes.items():
            for r in runs:
                if not r.passed:
                    k = int(np.argmax(np.where(r.judged, r.with_notch / r.without, -1.0)))
                    out.append(
                        f"{name}: the notch through a {r.direction} at speed.validity.rate_max "
                        f"{self.rate:g} rad/s^2 leaves {r.ratio:.3f} of the synchronous "
                        f"reference without it (<= {RAMP_SHARE:g} needed; worst at "
                        f"{r.speeds[k]:.1f} rad/s); the keys that set it: speed.validity.rate_max, "
                        "unbalance_rejection.epsilon"
                    )
        return tuple(out)

    @property
    def ok(self) -> bool:
        """Every ramp of every mode passes."""
        return not self.refusals()


def _powers(A: Array, n: int) -> list[tuple[int, Array]]:
    """``(k, A^k)`` for ``k = 1, 2, 4, ...`` below ``n``, and ``(n, A^n)``."""
    out: list[tuple[int, Array]] = []
    P, k = A.copy(), 1
    while k < n:
        out.append((k, P))
        P, k = P @ P, 2 * k
    out.append((n, np.linalg.matrix_power(A, n)))
    return out


def ramps(
    cfg: Config,
    sched: ModeSchedule,
    tab: NotchTable,
    rate: float,
    extra: Sequence[float] = (),
) -> tuple[RampRun, RampRun]:
    """The staircase run-up and run-down of one mode at ``rate`` [rad/s^2] (module
    docstring), on one set of loops."""
    r = cfg.unbalance_rejection
    lo, hi = r.band[0] - r.fade, min(r.band[1] + r.fade, cfg.speed_max)
    steps = np.arange(lo + STEP_RAD_S / 2.0, hi, STEP_RAD_S)
    full = mode_loops(cfg, sched, (*extra, *steps.tolist()))
    # the notch's loops (on() weights T on the whole grid's gain sets: the full stack first)
    running = np.flatnonzero(fade_weight(full.speeds, r.band, r.fade) > 0.0)
    notched = on(cfg, full, sched, tab)
    every = loop_io(notched, cfg.Ts, cfg.verify.delay_periods)  # the term holds every loop

    def run(direction: str) -> RampRun:
        # one loop per speed of the staircase: the set the scheduler holds there on this ramp
        # (within a hysteresis band two are in force: the lower table point's on a run-up, the
        # upper's on a run-down)
        point = np.argmax(influence(cfg, sched, full.grid), axis=1)[running]
        speeds_on = full.speeds[running]
        cand = np.flatnonzero(np.isin(speeds_on, steps) & full.finite[running])
        rank = point[cand] if direction == "run-up" else -point[cand]
        pick = cand[np.lexsort((rank, speeds_on[cand]))]
        _, first = np.unique(speeds_on[pick], return_index=True)
        sel = pick[first]
        lp = full.take(running[sel])
        w = fade_weight(lp.speeds, r.band, r.fade)
        d = cfg.verify.delay_periods
        n_loops = every.A.shape[0]
        cl = ClosedLoop(
            *(
                a[sel] if a.ndim == 3 and a.shape[0] == n_loops else a
                for a in (getattr(every, f.name) for f in fields(ClosedLoop))
            )
        )
        cl0 = loop_io(lp, cfg.Ts, d)
        speeds = lp.speeds
        static, couple = forcing(cfg, speeds)
        F = static + couple
        z = np.exp(1j * speeds * cfg.Ts)

        def steady(A: Array, Bd: Array) -> CArray:
            M = z[:, None, None] * np.eye(A.shape[1]) - A
            return np.asarray(np.linalg.solve(M, (Bd @ F[:, :, None]))[..., 0], dtype=np.complex128)

        X = steady(cl.A, cl.Bd)
        without = np.abs(np.einsum("lij,lj->li", cl0.Cu, steady(cl0.A, cl0.Bd))).max(axis=1)
        steady_ref = np.abs(np.einsum("lij,lj->li", cl.Cu, X)).max(axis=1)
        order = np.arange(speeds.size) if direction == "run-up" else np.arange(speeds.size)[::-1]
        n = max(1, round(STEP_RAD_S / (rate * cfg.Ts)))
        dev = np.zeros(cl.A.shape[1])
        phi = 0.0
        peak = np.zeros(speeds.size)
        prev: int | None = None
        for i in order:
            if prev is not None:
                dev = dev + np.real((X[prev] - X[i]) * np.exp(1j * phi))
            worst = float(np.abs(cl.Cu[i] @ dev).max())
            end = dev
            for _k, P in _powers(cl.A[i], n):
                end = P @ dev
                worst = max(worst, float(np.abs(cl.Cu[i] @ end).max()))
            dev = end
            peak[i] = steady_ref[i] + worst
            phi += speeds[i] * cfg.Ts * n
            prev = i
        t = np.arange(1, order.size + 1) * n * cfg.Ts
        wo = w[order]
        whole = np.flatnonzero(wo >= 1.0)
        judged = np.zeros(speeds.size, dtype=bool)
        if whole.size:
            judged[order] = (t >= t[whole[0]] + SETTLE_S) & (wo >= 1.0)
        return RampRun(direction, speeds, peak, without, judged)

    return run("run-up"), run("run-down")


def check(
    cfg: Config, design: Design, nc: NotchCheck, extra: Mapping[str, Sequence[float]]
) -> RampCheck:
    """Every mode's run-up and run-down at ``speed.validity.rate_max`` with its notch table
    (``nc``: the frozen-speed verification's)."""
    rate = cfg.speed_validity.rate_max
    modes = {
        n: ramps(cfg, ms, nc.modes[n].table, rate, tuple(extra.get(n, ())))
        for n, ms in design.modes.items()
    }
    return RampCheck(rate, modes)


def text(rc: RampCheck) -> str:
    """The build summary's line per mode: the largest share left during each ramp."""
    lines = [
        f"notch through the ramps at {rc.rate:g} rad/s^2 (speed.validity.rate_max; from "
        f"{SETTLE_S:g} s after full weight, in the band): largest share of the synchronous "
        "reference without the notch, run-up / run-down"
    ]
    for n, (up, down) in rc.modes.items():
        verdict = "PASS" if up.passed and down.passed else "FAIL"
        lines.append(f"  {n:8s} {verdict} {up.ratio:.4f} / {down.ratio:.4f} (<= {RAMP_SHARE:g})")
    return "\n".join(lines)


__all__ = ["RAMP_SHARE", "SETTLE_S", "RampCheck", "RampRun", "check", "ramps", "text"]
