"""The margins of the loop *as implemented* on the fine grid, and the verdict per mode: every
eigenvalue of every loop decays at least at ``decay_rate_min`` and every oscillatory one is
damped at least ``damping_min`` (the method: :mod:`amb_codegen.verify`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design, ModeSchedule
from amb_codegen.verify.bending import BendingVerdict, bending_poles, remedy, verdicts
from amb_codegen.verify.loops import loop_poles, mode_loops
from amb_codegen.verify.poles import DEADBEAT as DEADBEAT
from amb_codegen.verify.poles import REAL_POLE as REAL_POLE
from amb_codegen.verify.poles import alternating as alternating
from amb_codegen.verify.poles import bands as bands
from amb_codegen.verify.poles import fmt_bands as fmt_bands
from amb_codegen.verify.poles import pole_metrics as pole_metrics

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


@dataclass(frozen=True)
class Critical:
    """A speed the analysis flags (reachability lost), its cause and the analysis's remedy."""

    speed_rad_s: float
    mode_rad_s: float
    cause: str
    remedy: str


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

    ``worst`` is the pole of largest |z| over grid, gain sets and delays among the loops with
    gains (None when no table speed has a stabilizing LQR); ``least_damped`` the oscillatory
    pole of smallest damping ratio; ``bands`` the failing speed intervals; ``no_lqr`` the
    intervals of table speeds without a stabilizing LQR. A failed mode has a one-line
    ``summary`` (mode, band, worst figure) and ``details`` (every pole, cause, remedy).
    """

    mode: str
    passed: bool
    n_speeds: int
    n_loops: int
    worst: Pole | None
    least_damped: Pole | None
    bands: tuple[tuple[float, float], ...]
    no_lqr: tuple[tuple[float, float], ...] = ()
    summary: str = ""
    details: tuple[str, ...] = ()
    bending: tuple[BendingVerdict, ...] = ()
    rigid_passed: bool = True

    @property
    def message(self) -> str:
        """The summary, then the details on indented lines (empty when passed)."""
        return self.summary + "".join(f"\n  {d}" for d in self.details)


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
    flexible = []
    for delay in delays:
        z = loop_poles(loops, cfg.Ts, delay)
        decay, damping, freq = pole_metrics(z, cfg.Ts)
        bp = bending_poles(cfg, loops, delay, z)
        flexible.append((loops, delay, z, bp.damping))
        rigid = finite[:, None] & ~bp.mask  # the bending modes' poles: verify.bending
        fails = (decay < v.decay_rate_min) | (damping < v.damping_min)
        fails &= rigid
        np.logical_or.at(bad, idx, fails.any(axis=1))

        # rows without finite gains (no LQR there) are already failures; rank them last
        mag = np.where(rigid, np.abs(z), -1.0)
        metrics = (z, decay, damping, freq)
        cand = _pole(grid[idx], delay, metrics, int(np.argmax(mag)))
        if worst is None or cand.abs_z > worst.abs_z:
            worst = cand
        osc = np.where((freq >= REAL_POLE) & rigid, damping, np.inf)
        if np.isfinite(osc).any():
            cand = _pole(grid[idx], delay, metrics, int(np.argmin(osc)))
            if least is None or cand.damping < least.damping:
                least = cand
    if not finite.any():
        worst = None  # no loop has gains: its "poles" are those of a zeroed matrix
    rigid_bad = bad.any()
    bend, bend_bad = verdicts(cfg, grid, flexible)
    bad |= bend_bad
    bad_bands = bands(grid, bad)
    no_lqr = bands(sched.speeds, ~sched.ok)
    passed = not bad.any()
    m = ModeVerification(
        sched.name,
        passed,
        int(grid.size),
        int(idx.size) * len(delays),
        worst,
        least,
        bad_bands,
        no_lqr,
        bending=bend,
        rigid_passed=not rigid_bad,
    )
    if passed:
        return m
    summary, details = _explain(cfg, m, critical) if rigid_bad else ("", ())
    failing = [b for b in bend if not b.passed]
    if failing:  # a bending mode's spillover: named first, the rigid verdict follows
        head = f"{m.mode}: " + "; ".join(b.text for b in failing)
        details = (*(f"{b.name}: remedy: {remedy(cfg)}" for b in failing[:1]), summary, *details)
        summary, details = head, tuple(d for d in details if d)
    return replace(m, summary=summary, details=details)


def worst_text(m: ModeVerification) -> str:
    """``worst |z| = ... at ... rad/s (decay ... 1/s)``, or where no stabilizing LQR exists."""
    w = m.worst
    if w is None and not m.no_lqr:  # gains the design found, but none gives a finite loop
        return f"the gains give no finite closed loop at {fmt_bands(m.bands)} (they overflow)"
    if w is None:
        return f"no stabilizing LQR at {fmt_bands(m.no_lqr)}"
    return f"worst |z| = {w.abs_z:.7f} at {w.speed_rad_s:.1f} rad/s (decay {w.decay_rate:.3g} 1/s)"


def pole_text(p: Pole) -> str:
    """One pole: |z|, where, decay rate, frequency (or real / alternating) and damping."""
    kind = (
        "real, alternating (z < 0)"
        if p.z.real < 0.0 and p.freq_rad_s == 0.0
        else ("real" if p.freq_rad_s == 0.0 else f"{p.freq_rad_s:.2f} rad/s")
    )
    return (
        f"|z| = {p.abs_z:.7f} at {p.speed_rad_s:.2f} rad/s (delay {p.delay}): decay "
        f"{p.decay_rate:.3g} 1/s, {kind}, damping {p.damping:.3f}"
    )


def generic_remedy(cfg: Config, m: ModeVerification) -> str:
    """The remedy when the loop fails away from any speed the analysis flags, as a direction
    (the pipeline checks the concrete changes, :mod:`amb_codegen.remedies`): relaxed margins
    only when every pole is stable, the amplifier only when it lags."""
    unstable = m.worst is not None and m.worst.abs_z >= 1.0
    parts = [
        'more table points (schedule.points) or schedule.method = "interpolate" if the loop '
        "fails between table speeds",
        "a slower design (design.normal.natural_frequency_hz)"
        if m.mode == "normal"
        else "other state weights (design.fault.*)",
    ]
    if cfg.amplifier.bandwidth_hz > 0.0:
        parts.append(
            f"faster amplifiers than amplifier.bandwidth_hz = {cfg.amplifier.bandwidth_hz:g} Hz"
        )
    if not unstable:
        parts.append("relaxed verify.decay_rate_min / verify.damping_min")
    head = "the loop is unstable there; may help: " if unstable else "may help: "
    return head + "; ".join(parts)


def _explain(
    cfg: Config, m: ModeVerification, critical: Sequence[Critical]
) -> tuple[str, tuple[str, ...]]:
    """The one-line summary of a failed mode and its detail lines."""
    v = cfg.verify
    w = m.worst
    if w is None:
        figure = worst_text(m)
    else:
        figure = (
            f"worst |z| = {w.abs_z:.4f} at {w.speed_rad_s:.1f} rad/s "
            f"(decay {w.decay_rate:.3g} 1/s, min {v.decay_rate_min:g})"
        )
    summary = f"{m.mode}: the implemented loop misses its margins at {fmt_bands(m.bands)}; {figure}"
    details: list[str] = []
    if w is not None:
        details.append(f"worst pole: {pole_text(w)} (decay min {v.decay_rate_min:g})")
    if m.least_damped is not None and m.least_damped.damping < v.damping_min:
        same = m.least_damped == w
        details.append(
            f"the worst pole is also the least damped (damping min {v.damping_min:g})"
            if same
            else f"least damped pole: {pole_text(m.least_damped)} (damping min {v.damping_min:g})"
        )
    if m.no_lqr and w is not None:
        details.append(f"no stabilizing LQR at {fmt_bands(m.no_lqr)}")
    hits = [
        c for c in critical if any(lo - 1e-9 <= c.speed_rad_s <= hi + 1e-9 for lo, hi in m.bands)
    ]
    for c in hits:
        details.append(
            f"cause: reachability is lost at {c.speed_rad_s:.2f} rad/s (a mode at "
            f"{c.mode_rad_s:.2f} rad/s): {c.cause}"
        )
        details.append(f"remedy for reachability (analysis): {c.remedy}")
    if not hits and m.no_lqr:
        details.append(
            "cause: no stabilizing LQR exists at some table speed: the plant is not "
            "stabilizable there; see `amb-codegen analyze`"
        )
    elif not hits:
        details.append(f"remedy: {generic_remedy(cfg, m)}")
    return summary, tuple(details)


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
