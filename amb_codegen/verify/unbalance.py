"""Unbalance: each mode's synchronous response over the speed range, and whether it is allowed.

A rotor whose COG lies ``e`` off the axis of rotation and whose principal axis is tilted by
``chi`` from it (``[unbalance]``) feels, spinning at ``Omega`` (phase ``phi = Omega t``, forward:
from x towards y, the sense of the gyroscopic matrix of the 2020 paper's eq. 5):

* the static part ``m e Omega^2 [cos phi, sin phi]`` on ``(F_x, F_y)``: the COG is at
  ``x_s + e cos phi``, so ``m x_s'' = ... + m e Omega^2 cos phi``;
* the couple part ``(I_e - I_p) chi Omega^2 [cos phi, sin phi]`` on ``(torque_beta,
  torque_alpha)``: eq. 9 holds for the principal axis, tilted ``(beta + chi cos phi, alpha +
  chi sin phi)``; substituted, ``I_e (chi cos phi)''`` gives ``I_e chi Omega^2 cos phi`` and the
  gyroscopic term ``Omega I_p (chi sin phi)'`` gives ``-I_p chi Omega^2 cos phi`` on the
  shaft's beta row (likewise for alpha). A disc (``I_p > I_e``) is self-centring, a long rotor
  is pushed further.

The ISO 21940-11 balance grade ``G = e Omega_max`` gives ``e = G / speed.max``.

The steady state of the implemented loop (ZOH load, :func:`amb_codegen.verify.loops.loop_io`)
under the sampled forcing ``Re{D e^(j Omega k Ts)}`` is ``X = (z I - A)^-1 Bd D`` at
``z = e^(j Omega Ts)``; a point's orbit is the ellipse of its x and y phasors, radius
``(|X + jY| + |X - jY|) / 2``. The static and couple parts have an unknown relative phase:
their orbits (and coil current amplitudes) are added, the worst case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design
from amb_codegen.model import unbalance_load
from amb_codegen.verify.load import CLEARANCE_SHARE
from amb_codegen.verify.loops import Loops, loop_io, mode_loops
from amb_codegen.verify.points import POINTS, plane_outputs

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


def eccentricity(cfg: Config) -> float:
    """The static unbalance [m]: ``unbalance.eccentricity``, or ``grade / speed.max``."""
    u = cfg.unbalance
    return u.grade / cfg.speed_max if u.grade > 0.0 else u.eccentricity


def forcing(cfg: Config, omega: Array) -> tuple[CArray, CArray]:
    """Phasors of the configured static and couple unbalance load at ``omega``, each (S, 4).

    The load is ``Re{D e^(j Omega t)}`` on ``[torque_beta, F_x, torque_alpha, F_y]``.
    """
    return unbalance_load(cfg.rotor, eccentricity(cfg), cfg.unbalance.couple, omega)


def orbit_radius(X: CArray, Y: CArray) -> Array:
    """Semi-major axis of the ellipse ``(Re{X e^(j phi)}, Re{Y e^(j phi)})``."""
    return np.asarray((np.abs(X + 1j * Y) + np.abs(X - 1j * Y)) / 2.0, dtype=float)


@dataclass(frozen=True)
class SyncResponse:
    """One mode's synchronous response, worst over delays, per loop.

    ``orbit`` (L, 4) [m] at each of ``POINTS`` and ``current`` (L,) [A] the largest coil
    current amplitude (static and couple parts added); ``speeds`` (L,) [rad/s].
    """

    mode: str
    speeds: Array
    orbit: Array
    current: Array

    @property
    def orbit_max(self) -> float:
        """Largest orbit radius at any point and speed [m]."""
        return float(self.orbit.max()) if self.orbit.size else float("nan")

    @property
    def current_max(self) -> float:
        """Largest synchronous coil current amplitude [A]."""
        return float(self.current.max()) if self.current.size else float("nan")


def phasors(cfg: Config, loops: Loops, delay: int, load: CArray) -> tuple[CArray, CArray, CArray]:
    """Steady state of every loop of ``loops`` under the load phasors ``load``.

    ``load`` has shape (L, 4), or (L, 4, P) for P loads solved together. Returns the x and y
    displacement phasors at every point (each (L, 4) or (L, 4, P)) and the coil current
    phasors ((L, nu) or (L, nu, P)).
    """
    D = load if load.ndim == 3 else load[..., None]
    cl = loop_io(loops, cfg.Ts, delay)
    z = np.exp(1j * loops.speeds * cfg.Ts)
    n = cl.A.shape[1]
    M = z[:, None, None] * np.eye(n)[None] - cl.A
    X = np.linalg.solve(M, cl.Bd.astype(np.complex128) @ D)
    Rx, Ry = plane_outputs(cfg, cl.Cy)
    out = (Rx @ X, Ry @ X, cl.Cu @ X)
    if load.ndim == 2:
        out = tuple(a[..., 0] for a in out)  # type: ignore[assignment]
    return (
        np.asarray(out[0], dtype=np.complex128),
        np.asarray(out[1], dtype=np.complex128),
        np.asarray(out[2], dtype=np.complex128),
    )


def mode_response(cfg: Config, mode: str, loops: Loops) -> SyncResponse:
    """:class:`SyncResponse` of one mode (delays 0 and ``verify.delay_periods``)."""
    keep = loops.finite
    static, couple = forcing(cfg, loops.speeds)
    parts = np.stack([static, couple], axis=2)
    orbit = np.zeros((loops.rows.size, 4))
    current = np.zeros(loops.rows.size)
    for delay in sorted({0, cfg.verify.delay_periods}):
        Xp, Yp, U = phasors(cfg, loops, delay, parts)
        orbit = np.maximum(orbit, orbit_radius(Xp, Yp).sum(axis=2))
        current = np.maximum(current, np.abs(U).sum(axis=2).max(axis=1))
    return SyncResponse(
        mode=mode, speeds=loops.speeds[keep], orbit=orbit[keep], current=current[keep]
    )


@dataclass(frozen=True)
class UnbalanceCheck:
    """Every mode's :class:`SyncResponse` and the verdict."""

    eccentricity: float
    couple: float
    limit: float
    current_max: float
    modes: dict[str, SyncResponse]

    def refusals(self) -> tuple[str, ...]:
        """One line per mode whose orbit or synchronous current is too large."""
        out = []
        for r in self.modes.values():
            if r.orbit_max >= self.limit:
                lk, k = np.unravel_index(int(np.argmax(r.orbit)), r.orbit.shape)
                out.append(
                    f"{r.mode}: unbalance orbit {r.orbit_max * 1e6:.1f} um at {POINTS[k]} "
                    f"({r.speeds[lk]:.1f} rad/s) >= {self.limit * 1e6:.1f} um, half the "
                    "touchdown clearance"
                )
            if r.current_max > self.current_max:
                at = float(r.speeds[int(np.argmax(r.current))])
                out.append(
                    f"{r.mode}: synchronous current {r.current_max:.2f} A "
                    f"({at:.1f} rad/s) > limits.current_max {self.current_max:g} A"
                )
        return tuple(out)

    @property
    def ok(self) -> bool:
        """No mode saturates or leaves half the clearance."""
        return not self.refusals()


def check(cfg: Config, design: Design, extra: dict[str, tuple[float, ...]]) -> UnbalanceCheck:
    """The :class:`UnbalanceCheck` of every mode of ``design`` over its fine grid."""
    modes = {
        name: mode_response(cfg, name, mode_loops(cfg, ms, extra.get(name, ())))
        for name, ms in design.modes.items()
    }
    return UnbalanceCheck(
        eccentricity=eccentricity(cfg),
        couple=cfg.unbalance.couple,
        limit=CLEARANCE_SHARE * cfg.fault.touchdown_clearance,
        current_max=cfg.limits.current_max,
        modes=modes,
    )


def text(uc: UnbalanceCheck) -> str:
    """The build summary's lines: per mode the largest orbit and synchronous current."""
    lines = [
        f"unbalance ({uc.eccentricity * 1e6:g} um + {uc.couple * 1e6:g} urad, worst phase; limits "
        f"{uc.limit * 1e6:g} um, {uc.current_max:g} A): largest orbit / current over speed"
    ]
    for r in uc.modes.values():
        lk, k = np.unravel_index(int(np.argmax(r.orbit)), r.orbit.shape)
        lines.append(
            f"  {r.mode:8s} {r.orbit_max * 1e6:.1f} um at {POINTS[k]} ({r.speeds[lk]:.0f} "
            f"rad/s), {r.current_max:.3f} A"
        )
    return "\n".join(lines)
