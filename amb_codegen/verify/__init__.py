"""Verification stage: the loop *as implemented*, closed on a speed grid finer than the table.

For each mode, each speed of the fine grid (both ends, plus every speed where the analysis
found reachability lost) and each gain set the scheduler can have in force there
(:mod:`amb_codegen.law.scheduler`), the discrete plant at that speed is closed with the firmware's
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

from amb_codegen.config import Config
from amb_codegen.design import Design, ModeSchedule
from amb_codegen.law.statespace import closed_loop
from amb_codegen.verify.loops import Loops, loop_matrices, loop_poles, mode_loops

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

__all__ = [
    "DEADBEAT",
    "REAL_POLE",
    "Critical",
    "Loops",
    "ModeVerification",
    "Pole",
    "Verification",
    "closed_loop",
    "loop_matrices",
    "loop_poles",
    "mode_loops",
    "pole_metrics",
    "to_json",
    "to_text",
    "verify",
    "verify_mode",
]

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
    loops = mode_loops(cfg, sched, [c.speed_rad_s for c in critical])
    grid, idx, finite = loops.grid, loops.rows, loops.finite
    delays = tuple(sorted({0, v.delay_periods}))
    worst: Pole | None = None
    least: Pole | None = None
    bad = np.zeros(grid.size, dtype=bool)
    bad[idx[~finite]] = True
    for delay in delays:
        z = loop_poles(loops, cfg.Ts, delay)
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
    msg = "" if passed else _explain(cfg, sched, worst, least, bands, critical, not finite.all())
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
