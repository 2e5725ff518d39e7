"""Static radial load: each mode's compliance and whether it holds ``[load]``.

A constant radial force ``F`` at the COG in direction ``theta`` (``[load]``) is the load input
``d = F [0, cos theta, 0, sin theta]`` (``[torque_beta, F_x, torque_alpha, F_y]``) of the
implemented loop (:func:`amb_codegen.verify.loops.loop_io`, ZOH load held over each period).
For every loop of :func:`~amb_codegen.verify.loops.mode_loops` and both verified delays:

* the **final offset** ``X = (I - A)^-1 Bd d`` the integrators leave: zero at the integrator
  sensors, and for a fault mode the dead bearing's offset of the 2020 paper's eq. 25,
  ``x_B = (M_d - a f_d) / (k_xB (a - b))`` (written for bearing B dead; with A dead swap the
  roles), for any controller;
* the **transient peak** of the step response over :data:`STEP_HORIZON_S`, where the slow
  integrators have not yet pulled the working bearing back.

The figures are per newton (the loop is linear) at the sensors and bearings
(:data:`~amb_codegen.verify.points.POINTS`); a mode whose peak or final offset under the
configured force reaches half of ``fault.touchdown_clearance`` is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design
from amb_codegen.verify.loops import Loops, loop_io, mode_loops
from amb_codegen.verify.points import POINTS, plane_outputs

Array = NDArray[np.float64]

#: Step-response horizon [s]. The transient peaks lie within 0.1 s (the slowest non-integral
#: poles of the default decay at ~40 1/s); after the horizon the integrators (>= 4 1/s) only
#: carry the response towards the final offset, which is computed exactly and checked too.
STEP_HORIZON_S = 0.5

#: Periods per step of the step response. Sampling the response every 0.5 ms (at 10 kHz)
#: misses at most 0.3 % of a peak of the fastest (~100 rad/s) load-response mode.
STEP_STRIDE = 5

#: Fraction of ``fault.touchdown_clearance`` a static load may use.
CLEARANCE_SHARE = 0.5


@dataclass(frozen=True)
class Compliance:
    """One mode's response to 1 N at the COG in the configured direction, worst over speed.

    Attributes
    ----------
    mode : str
    peak : ndarray, shape (4,)
        Largest radial displacement of the step response [m/N] at each of ``POINTS``, worst
        over the loops, delays and the horizon (the final offset included).
    final : ndarray, shape (4,)
        Radial final offset [m/N] at each point, worst over the loops.
    final_signed : ndarray, shape (4,)
        Final offset [m/N] along the load's direction at standstill (sign: with the load).
    current : float
        Largest final coil current [A/N].
    peak_speed, final_speed : float
        Speed [rad/s] of the loop with the largest ``peak`` and ``final`` offset.
    speeds : ndarray, shape (L,)
        Speed of every loop; ``peak_by_speed`` and ``final_by_speed`` (shape (L,)) the largest
        point figure of each loop (worst delay), for the report.
    step_t, step : ndarray
        Step response at standstill [s] and radial displacement [m/N] at every point, shape
        (K, 4), delay ``verify.delay_periods``, for the report.
    """

    mode: str
    peak: Array
    final: Array
    final_signed: Array
    current: float
    peak_speed: float
    final_speed: float
    speeds: Array
    peak_by_speed: Array
    final_by_speed: Array
    step_t: Array
    step: Array


@dataclass(frozen=True)
class LoadCheck:
    """Every mode's :class:`Compliance` and the verdict for the configured ``[load]``."""

    force: float
    direction_deg: float
    limit: float
    current_max: float
    modes: dict[str, Compliance]

    def refusals(self) -> tuple[str, ...]:
        """One line per mode that cannot hold the configured force (empty: all hold it)."""
        out = []
        for c in self.modes.values():
            k = int(np.argmax(c.peak))
            offset = self.force * float(c.peak[k])
            if offset >= self.limit:
                out.append(
                    f"{c.mode} cannot hold the {self.force:g} N static load: offset "
                    f"{offset * 1e6:.1f} um at {POINTS[k]} ({c.peak_speed:.1f} rad/s; final "
                    f"{self.force * float(c.final[k]) * 1e6:.1f} um there) >= "
                    f"{self.limit * 1e6:.1f} um, half the touchdown clearance"
                )
            if self.force * c.current > self.current_max:
                out.append(
                    f"{c.mode} needs {self.force * c.current:.2f} A to hold the "
                    f"{self.force:g} N static load, more than limits.current_max "
                    f"{self.current_max:g} A"
                )
        return tuple(out)

    @property
    def ok(self) -> bool:
        """Every mode holds the configured load."""
        return not self.refusals()


def load_vector(direction_deg: float) -> Array:
    """The COG load of 1 N in ``direction_deg``: ``[0, cos, 0, sin]``."""
    th = math.radians(direction_deg)
    return np.array([0.0, math.cos(th), 0.0, math.sin(th)])


def radial(cfg: Config, Cy: Array, X: Array) -> Array:
    """Radial displacement at every point of closed-loop states ``X`` (..., size) -> (..., 4)."""
    Rx, Ry = plane_outputs(cfg, Cy)
    return np.asarray(np.hypot(X @ Rx.T, X @ Ry.T), dtype=float)


def mode_compliance(cfg: Config, mode: str, loops: Loops) -> Compliance:
    """:class:`Compliance` of one mode's loops (delays 0 and ``verify.delay_periods``)."""
    d = load_vector(cfg.load.direction_deg)
    delays = sorted({0, cfg.verify.delay_periods})
    keep = np.flatnonzero(loops.finite)
    speeds = loops.speeds[keep]
    peak = np.zeros((len(keep), 4))
    final = np.zeros((len(keep), 4))
    current = np.zeros(len(keep))
    signed = np.zeros(4)
    steps = round(STEP_HORIZON_S / cfg.Ts) // STEP_STRIDE
    step_t: Array = np.arange(steps + 1, dtype=np.float64) * (STEP_STRIDE * cfg.Ts)
    step = np.zeros((steps + 1, 4))
    for delay in delays:
        cl = loop_io(loops, cfg.Ts, delay)
        A, b = cl.A[keep], cl.Bd[keep] @ d
        n = A.shape[1]
        X = np.asarray(np.linalg.solve(np.eye(n)[None] - A, b[..., None])[..., 0], dtype=float)
        fin = radial(cfg, cl.Cy, X)
        final = np.maximum(final, fin)
        peak = np.maximum(peak, fin)
        U = np.einsum("lij,lj->li", cl.Cu[keep], X)
        current = np.maximum(current, np.abs(U).max(axis=1))
        As, bs = _strided(A, b, STEP_STRIDE)
        x = np.zeros((*b.shape, 1))
        rest = int(np.argmin(speeds)) if speeds.size else 0
        Rx, Ry = plane_outputs(cfg, cl.Cy)
        R = np.vstack([Rx, Ry])
        for k in range(steps):
            x = As @ x + bs[..., None]
            xy = x[..., 0] @ R.T
            r = np.hypot(xy[:, :4], xy[:, 4:])
            np.maximum(peak, r, out=peak)
            if delay == cfg.verify.delay_periods:
                step[k + 1] = r[rest]
        if delay == cfg.verify.delay_periods and speeds.size:
            signed = (Rx * d[1] + Ry * d[3]) @ X[rest]
    ip = int(np.argmax(peak.max(axis=1))) if speeds.size else 0
    jf = int(np.argmax(final.max(axis=1))) if speeds.size else 0
    return Compliance(
        mode=mode,
        peak=peak.max(axis=0) if speeds.size else np.full(4, np.nan),
        final=final.max(axis=0) if speeds.size else np.full(4, np.nan),
        final_signed=signed,
        current=float(current.max()) if speeds.size else math.nan,
        peak_speed=float(speeds[ip]) if speeds.size else math.nan,
        final_speed=float(speeds[jf]) if speeds.size else math.nan,
        speeds=speeds,
        peak_by_speed=peak.max(axis=1),
        final_by_speed=final.max(axis=1),
        step_t=step_t,
        step=step,
    )


def _strided(A: Array, b: Array, m: int) -> tuple[Array, Array]:
    """``A^m`` and ``(I + A + ... + A^(m-1)) b``: ``m`` periods of ``x+ = A x + b`` at once."""
    As = np.broadcast_to(np.eye(A.shape[1]), A.shape).copy()
    bs = np.zeros_like(b)
    for _ in range(m):
        bs = np.einsum("lij,lj->li", A, bs) + b
        As = A @ As
    return As, bs


def check(cfg: Config, design: Design, extra: dict[str, tuple[float, ...]]) -> LoadCheck:
    """The :class:`LoadCheck` of every mode of ``design``.

    Parameters
    ----------
    cfg : Config
    design : Design
        The gain schedules (floating point; the quantized ones differ by < 1e-9 relative).
    extra : dict
        Per mode, the speeds added to the fine grid (the analysis's critical speeds).
    """
    modes = {
        name: mode_compliance(cfg, name, mode_loops(cfg, ms, extra.get(name, ())))
        for name, ms in design.modes.items()
    }
    return LoadCheck(
        force=cfg.load.force,
        direction_deg=cfg.load.direction_deg,
        limit=CLEARANCE_SHARE * cfg.fault.touchdown_clearance,
        current_max=cfg.limits.current_max,
        modes=modes,
    )


def text(lc: LoadCheck) -> str:
    """The build summary's lines: per mode the peak and final offset per newton at each point."""
    lines = [
        f"static load (1 N at the COG towards {lc.direction_deg:g} deg; configured "
        f"{lc.force:g} N, limit {lc.limit * 1e6:g} um): peak / final um/N at " + ", ".join(POINTS)
    ]
    for c in lc.modes.values():
        figs = ", ".join(
            f"{p * 1e6:.1f}/{f * 1e6:.1f}" for p, f in zip(c.peak, c.final, strict=True)
        )
        lines.append(
            f"  {c.mode:8s} {figs} (peak at {c.peak_speed:.0f} rad/s); {c.current:.3f} A/N"
        )
    return "\n".join(lines)
