"""Verification stage: the loop *as implemented*, closed on a speed grid finer than the table.

For each mode, each speed of the fine grid (both ends, plus every speed where the analysis
found reachability lost) and each gain set the scheduler can have in force there
(:mod:`amb_codegen.schedule`), the discrete plant at that speed is closed with the firmware's
control law: backward-difference derivative, integrators that integrate after the gain, and a
computation delay of 0 and of ``verify.delay_periods`` periods (the host harness applies the
references in the same period, the F28335 at the next PWM period). Every eigenvalue must decay at
least at ``decay_rate_min`` and every oscillatory one be damped at least ``damping_min``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .config import Config
from .design import Design, ModeSchedule
from .model import continuous_plant, discretize
from .schedule import Scheduler, fine_grid

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: |z| below this is a deadbeat pole (the delay and difference states): infinite decay rate.
DEADBEAT = 1e-9
#: |Im s| [rad/s] below which a continuous-equivalent pole counts as real (not oscillatory):
#: far below any rotor mode, above the round-off of log(z)/Ts for real z.
REAL_POLE = 1e-3


@dataclass(frozen=True)
class Critical:
    """A speed the analysis flags (reachability lost) and what it says about it."""

    speed_rad_s: float
    mode_rad_s: float
    explanation: str


@dataclass(frozen=True)
class Pole:
    """One closed-loop eigenvalue and where it occurred."""

    speed_rad_s: float
    delay: int
    z: complex
    decay_rate: float
    damping: float
    freq_rad_s: float

    @property
    def abs_z(self) -> float:
        """|z|."""
        return float(abs(self.z))


@dataclass(frozen=True)
class ModeVerification:
    """Verdict for one mode.

    ``worst`` is the pole of largest |z| over grid, gain sets and delays; ``least_damped`` the
    oscillatory pole of smallest damping ratio; ``bands`` the failing speed intervals.
    """

    mode: str
    passed: bool
    n_speeds: int
    n_loops: int
    worst: Pole
    least_damped: Pole | None
    bands: tuple[tuple[float, float], ...]
    message: str


@dataclass(frozen=True)
class Verification:
    """Verdict for all modes and the margins they were held to."""

    modes: dict[str, ModeVerification]
    decay_rate_min: float
    damping_min: float
    delays: tuple[int, ...]

    @property
    def passed(self) -> bool:
        """True when every mode meets its margins."""
        return all(m.passed for m in self.modes.values())


def closed_loop(
    Phi: Array,
    Gamma: Array,
    C: Array,
    P: Array,
    D: Array,
    I: Array,
    sensors: tuple[int, ...],
    Ts: float,
    delay: int,
) -> Array:
    """Closed-loop matrices of the implemented controller (stacked over the first axis).

    State ``[z (8), y_{k-1} (4), s (nu)]`` and, with ``delay = 1``, the pending reference
    ``u_{k-1} (nu)``. The law is ``u_k = -(P y_k + D (y_k - y_{k-1})/Ts + s_k)``,
    ``s_{k+1} = s_k - I y_int,k``.
    """
    N, n, _ = Phi.shape
    nu = Gamma.shape[2]
    ny = C.shape[0]
    E = np.eye(ny)[list(sensors)]
    size = n + ny + nu + (nu if delay else 0)
    A = np.zeros((N, size, size))
    iy, isx, iu = n, n + ny, n + ny + nu
    # u_k in terms of the state
    Uz = -np.einsum("kij,jl->kil", P + D / Ts, C)
    Uy = D / Ts
    Us = -np.broadcast_to(np.eye(nu), (N, nu, nu))
    if delay == 0:
        A[:, :n, :n] = Phi + Gamma @ Uz
        A[:, :n, iy:isx] = Gamma @ Uy
        A[:, :n, isx:iu] = Gamma @ Us
    else:
        A[:, :n, :n] = Phi
        A[:, :n, iu:] = Gamma
        A[:, iu:, :n] = Uz
        A[:, iu:, iy:isx] = Uy
        A[:, iu:, isx:iu] = Us
    A[:, iy:isx, :n] = C[None]
    A[:, isx:iu, :n] = -np.einsum("kij,jl->kil", I, E @ C)
    A[:, isx:iu, isx:iu] = np.eye(nu)[None]
    return A


def pole_metrics(z: CArray, Ts: float) -> tuple[Array, Array, Array]:
    """Decay rate ``-ln|z|/Ts`` [1/s], damping ratio and frequency |Im s| of ``s = ln z / Ts``."""
    mag = np.abs(z)
    dead = mag < DEADBEAT
    s = np.log(np.where(dead, 1.0, z)) / Ts
    decay = np.where(dead, np.inf, -s.real)
    freq = np.where(dead, 0.0, np.abs(s.imag))
    damping = np.where(
        dead | (freq < REAL_POLE), 1.0, -s.real / np.maximum(np.abs(s), np.finfo(float).tiny)
    )
    return decay, damping, freq


def _bands(speeds: Array, bad: NDArray[np.bool_]) -> tuple[tuple[float, float], ...]:
    out: list[tuple[float, float]] = []
    start: float | None = None
    for w, b in zip(speeds, bad, strict=True):
        if b and start is None:
            start = float(w)
        if b:
            end = float(w)
        if not b and start is not None:
            out.append((start, end))
            start = None
    if start is not None:
        out.append((start, end))
    return tuple(out)


def _pole(
    speeds: Array, delay: int, metrics: tuple[CArray, Array, Array, Array], flat: int
) -> Pole:
    """The pole at flat index ``flat`` of the (loops x eigenvalues) arrays ``metrics``."""
    z, decay, damping, freq = metrics
    r, c = divmod(flat, z.shape[1])
    return Pole(
        float(speeds[r]),
        delay,
        complex(z[r, c]),
        float(decay[r, c]),
        float(damping[r, c]),
        float(freq[r, c]),
    )


def verify_mode(
    cfg: Config,
    sched: ModeSchedule,
    critical: Sequence[Critical] = (),
) -> ModeVerification:
    """Close the implemented loop of one mode on the fine grid and judge it.

    Parameters
    ----------
    cfg : Config
        Margins, grid factor, delay, scheduler method.
    sched : ModeSchedule
        The gains to verify: floating point from :mod:`design`, or the quantized gains read
        back from the integer tables.
    critical : sequence of Critical
        Speeds the analysis flags; they are added to the grid and explain a failure there.
    """
    v = cfg.verify
    scheduler = Scheduler(sched.speeds, cfg.schedule.method, cfg.schedule.hysteresis)
    grid = fine_grid(sched.speeds, v.grid_factor, tuple(c.speed_rad_s for c in critical))
    plants = discretize(continuous_plant(cfg, sched.name), grid, cfg.Ts)
    gains = np.concatenate(
        [
            sched.P.reshape(sched.P.shape[0], -1),
            sched.D.reshape(sched.D.shape[0], -1),
            sched.I.reshape(sched.I.shape[0], -1),
        ],
        axis=1,
    )
    rows: list[int] = []
    sets: list[Array] = []
    for k, w in enumerate(grid):
        for g in scheduler.gains_at(gains, float(w)):
            rows.append(k)
            sets.append(g)
    G = np.asarray(sets)
    nu, ny = sched.P.shape[1], sched.P.shape[2]
    ni = sched.I.shape[2]
    P = G[:, : nu * ny].reshape(-1, nu, ny)
    D = G[:, nu * ny : 2 * nu * ny].reshape(-1, nu, ny)
    I = G[:, 2 * nu * ny :].reshape(-1, nu, ni)
    idx = np.asarray(rows)
    delays = tuple(sorted({0, v.delay_periods}))
    worst: Pole | None = None
    least: Pole | None = None
    bad = np.zeros(grid.size, dtype=bool)
    finite = np.all(np.isfinite(G), axis=1)
    bad[idx[~finite]] = True
    for delay in delays:
        A = closed_loop(
            plants.Phi[idx],
            plants.Gamma[idx],
            plants.C[:, :8] @ np.eye(8),
            P,
            D,
            I,
            sched.mode.integrator_sensors,
            cfg.Ts,
            delay,
        )
        A[~finite] = 0.0
        z = np.linalg.eigvals(A).astype(np.complex128)
        decay, damping, freq = pole_metrics(z, cfg.Ts)
        fails = (decay < v.decay_rate_min) | (damping < v.damping_min)
        fails &= finite[:, None]
        np.logical_or.at(bad, idx, fails.any(axis=1))

        # rows without finite gains (no LQR there) are already failures; rank them last
        mag = np.where(finite[:, None], np.abs(z), -1.0)
        metrics = (z, decay, damping, freq)
        cand = _pole(grid[idx], delay, metrics, int(np.argmax(mag)))
        if worst is None or cand.abs_z > worst.abs_z:
            worst = cand
        osc = np.where((freq >= REAL_POLE) & finite[:, None], damping, np.inf)
        if np.isfinite(osc).any():
            cand = _pole(grid[idx], delay, metrics, int(np.argmin(osc)))
            if least is None or cand.damping < least.damping:
                least = cand
    assert worst is not None
    bands = _bands(grid, bad)
    passed = not bad.any()
    msg = "" if passed else _explain(cfg, sched, worst, least, bands, critical, ~finite.all())
    return ModeVerification(
        sched.name, passed, int(grid.size), int(idx.size) * len(delays), worst, least, bands, msg
    )


def _explain(
    cfg: Config,
    sched: ModeSchedule,
    worst: Pole,
    least: Pole | None,
    bands: tuple[tuple[float, float], ...],
    critical: Sequence[Critical],
    unstabilizable: bool,
) -> str:
    v = cfg.verify
    where = ", ".join(
        f"{lo:.1f}-{hi:.1f} rad/s" if hi > lo else f"{lo:.1f} rad/s" for lo, hi in bands
    )
    parts = [f"{sched.name}: the implemented loop misses its margins at {where}"]
    parts.append(
        f"worst pole |z| = {worst.abs_z:.7f} at {worst.speed_rad_s:.2f} rad/s (delay "
        f"{worst.delay}): decay {worst.decay_rate:.3g} 1/s (min {v.decay_rate_min:g}), "
        f"{worst.freq_rad_s:.2f} rad/s, damping {worst.damping:.3f}"
    )
    if least is not None and least.damping < v.damping_min:
        parts.append(
            f"least damped pole {least.damping:.4f} (min {v.damping_min:g}) at "
            f"{least.speed_rad_s:.2f} rad/s, {least.freq_rad_s:.2f} rad/s"
        )
    hits = [c for c in critical if any(lo - 1e-9 <= c.speed_rad_s <= hi + 1e-9 for lo, hi in bands)]
    if hits:
        parts.extend(c.explanation for c in hits)
    elif unstabilizable:
        parts.append(
            "no stabilizing LQR exists at some table speed: the plant is not "
            "stabilizable there; see `amb-codegen analyze`"
        )
    else:
        parts.append(
            "remedy: add table points (schedule.points) or use schedule.method = "
            '"interpolate" if the loop fails between table speeds; otherwise raise the state '
            "weights (design.*) or relax verify.decay_rate_min / verify.damping_min"
        )
    return "; ".join(parts)


def verify(
    cfg: Config, design: Design, critical: Mapping[str, Sequence[Critical]] | None = None
) -> Verification:
    """Verify every mode of ``design`` (see :func:`verify_mode`)."""
    crit = critical or {}
    modes = {name: verify_mode(cfg, ms, crit.get(name, ())) for name, ms in design.modes.items()}
    return Verification(
        modes=modes,
        decay_rate_min=cfg.verify.decay_rate_min,
        damping_min=cfg.verify.damping_min,
        delays=tuple(sorted({0, cfg.verify.delay_periods})),
    )


def to_json(ver: Verification) -> dict[str, object]:
    """Per-mode verdict, worst |z| with its decay rate, and the least damped pole."""

    def pole(p: Pole | None) -> object:
        if p is None:
            return None
        return {
            "speed_rad_s": round(p.speed_rad_s, 3),
            "delay": p.delay,
            "abs_z": p.abs_z,
            "decay_rate": p.decay_rate,
            "damping": p.damping,
            "freq_rad_s": p.freq_rad_s,
        }

    return {
        "passed": ver.passed,
        "decay_rate_min": ver.decay_rate_min,
        "damping_min": ver.damping_min,
        "delays": list(ver.delays),
        "modes": {
            n: {
                "passed": m.passed,
                "speeds": m.n_speeds,
                "loops": m.n_loops,
                "worst": pole(m.worst),
                "least_damped": pole(m.least_damped),
                "failing_bands_rad_s": [list(b) for b in m.bands],
                "message": m.message,
            }
            for n, m in ver.modes.items()
        },
    }


def to_text(ver: Verification) -> str:
    """Human-readable verdict: one block per mode."""
    lines = [
        f"verification (implemented loop, delays {', '.join(map(str, ver.delays))} periods; "
        f"decay >= {ver.decay_rate_min:g} 1/s, damping >= {ver.damping_min:g}):"
    ]
    for name, m in ver.modes.items():
        w = m.worst
        verdict = "PASS" if m.passed else "FAIL"
        lines.append(
            f"  {name:8s} {verdict}  {m.n_speeds} speeds, {m.n_loops} loops; worst |z| = "
            f"{w.abs_z:.7f} at {w.speed_rad_s:.1f} rad/s (decay {w.decay_rate:.3g} 1/s)"
        )
        if m.least_damped is not None:
            p = m.least_damped
            lines.append(
                f"           least damped: zeta = {p.damping:.3f} at {p.speed_rad_s:.1f} rad/s "
                f"({p.freq_rad_s:.1f} rad/s)"
            )
        if m.message:
            lines.append(f"           {m.message}")
    return "\n".join(lines)
