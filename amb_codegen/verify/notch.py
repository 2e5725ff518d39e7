"""Unbalance rejection (``[unbalance_rejection]``): the notch's gain table and its verification.

The generalized notch (:mod:`amb_codegen.law.notch`) needs at every table speed Herzog's ``T =
L(z0)^-1``, ``z0 = e^(j Omega Ts)``, from the loop as the notch sees it: the implemented loop
without the notch, with the firmware's delay (``verify.delay_periods``), its sensitivity at the
law's input ``S(z) = I + Cy (zI - A)^-1 Bv`` (:func:`sensitivity`; ``Bv`` adds to the signals
the law reads, the notch's output). The table ``T`` is held by the scheduler like the gains
(:func:`~amb_codegen.verify.loops.influence`: it steps with them, consistently); the output
factor ``1 / (1 - e^(-j theta))``, the rotation and the fade follow the exact speed of each
loop.

The verification closes the loop with the notch on every fine-grid speed where it runs (fade
weight > 0), at delays 0 and ``verify.delay_periods``, nominal and at every tolerance corner
(the nominal table). A pole within ``eps/2`` of the designed notch pole ``+-j Omega - eps/2``
is a notch pole and must decay at least at :data:`NOTCH_DECAY_SHARE` of ``eps/2``; every other
pole keeps the verification's margins (``verify.decay_rate_min``, ``verify.damping_min``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design, ModeSchedule
from amb_codegen.interface import SENSORS
from amb_codegen.law.notch import (
    Notch,
    fade_weight,
    gain_matrix,
    reads_position,
    table_points,
    with_notch,
)
from amb_codegen.verify.corners import Screen, corner_loops, corners
from amb_codegen.verify.loops import (
    Loops,
    eigvals_each,
    influence,
    loop_io,
    loop_matrix_stacks,
    mode_loops,
    table_loops,
)
from amb_codegen.verify.poles import bands, fmt_bands, pole_metrics

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Share of the designed decay ``eps/2`` that every notch pole must keep (the loop's T is the
#: table's, scheduled, and the loop a corner's: the poles move off ``-eps/2``).
NOTCH_DECAY_SHARE = 0.5


@dataclass(frozen=True)
class NotchTable:
    """One mode's notch gains: Herzog's ``T`` (N, 4, 4) complex at the table ``speeds`` (N,),
    as the firmware tabulates it, for the notch reading the measured position on the channels
    ``reads_y`` (:func:`~amb_codegen.law.notch.reads_position`) and the law's input on the
    others."""

    mode: str
    speeds: Array
    T: CArray
    reads_y: tuple[int, ...]


def sensitivity(cfg: Config, loops: Loops, delay: int) -> CArray:
    """``S(e^(j Omega Ts))`` (L, 4, 4) of every loop at its own speed: law input per signal
    added to it."""
    cl = loop_io(loops, cfg.Ts, delay)
    z = np.exp(1j * loops.speeds * cfg.Ts)
    n = cl.A.shape[1]
    M = z[:, None, None] * np.eye(n)[None] - cl.A
    X = np.linalg.solve(M, cl.Bv.astype(np.complex128))
    return np.asarray(np.eye(4) + cl.Cy @ X, dtype=np.complex128)


def table(cfg: Config, sched: ModeSchedule) -> NotchTable:
    """Herzog's ``T`` at every table speed of ``sched`` (the loop of the table point's own
    gains, the firmware's delay); 0 at the points the scheduler cannot hold where the notch
    runs (below the fade by more than one spacing: near standstill ``S -> 0``, the
    integrators', and ``T`` would be huge)."""
    lp = table_loops(cfg, sched)
    r = cfg.unbalance_rejection
    speeds = np.asarray(sched.speeds, dtype=float)
    used = lp.finite & table_points(speeds, r.band, r.fade)
    S = sensitivity(cfg, lp, cfg.verify.delay_periods)
    on_y = reads_position(r.objective, sched.mode.actuators)
    T = np.zeros((speeds.size, 4, 4), dtype=np.complex128)
    T[used] = gain_matrix(S[used], r.objective, on_y)  # elsewhere 0: not used
    return NotchTable(sched.name, np.asarray(sched.speeds, dtype=float), T, on_y)


def on(cfg: Config, loops: Loops, sched: ModeSchedule, tab: NotchTable) -> Loops:
    """The loops of ``loops`` where the notch runs (weight > 0), with the notch in their law:
    the table's ``T`` of the gain set in force (the gains' scheduler), the exact speed's
    rotation, output factor and fade. ``loops`` must be a whole stack of its grid (as
    :func:`~amb_codegen.verify.loops.mode_loops` or a corner makes it): the scheduler's weights
    are per gain set of the grid, so a subset would take other sets' ``T``."""
    r = cfg.unbalance_rejection
    w = fade_weight(loops.speeds, r.band, r.fade)
    keep = np.flatnonzero(w > 0.0)
    W = influence(cfg, sched, loops.grid)[keep]
    lp = loops.take(keep)
    T = np.einsum("ln,nij->lij", W, tab.T)
    notch = Notch(
        objective=r.objective,
        mu=r.epsilon * cfg.Ts,
        theta=lp.speeds * cfg.Ts,
        weight=w[keep],
        T=np.asarray(T, dtype=np.complex128),
        reads_y=tab.reads_y,
    )
    return replace(lp, law=with_notch(lp.law, notch))


@dataclass(frozen=True)
class NotchJudged:
    """One mode's loops with the notch judged: per loop (nominal first, then the corners',
    each at every delay) the slowest notch pole's decay [1/s], the other poles' margin
    (>= 1: kept) and their count."""

    speeds: Array
    notch_decay: Array
    margin: Array
    notch_count: NDArray[np.intp]
    corner: NDArray[np.intp]
    delay: NDArray[np.intp]


def _judge(cfg: Config, items: Iterable[tuple[Loops, int, int]]) -> NotchJudged:
    taken: list[tuple[Loops, int, int]] = []

    def pairs() -> Iterator[tuple[Loops, int]]:
        for lp, d, k in items:
            taken.append((lp, d, k))
            yield lp, d

    zs = eigvals_each(loop_matrix_stacks(pairs(), cfg.Ts))
    eps, v = cfg.unbalance_rejection.epsilon, cfg.verify
    out: dict[str, list[Array]] = {k: [] for k in ("s", "nd", "m", "nc", "c", "d")}
    for (lp, d, k), z in zip(taken, zs, strict=True):
        decay, damping, freq = pole_metrics(z, cfg.Ts)
        omega = lp.speeds[:, None]
        near = np.hypot(freq - omega, decay - eps / 2.0) < eps / 2.0
        nd = np.where(near, decay, np.inf).min(axis=1)
        ratio = np.minimum(
            decay / max(v.decay_rate_min, 1e-300), damping / max(v.damping_min, 1e-300)
        )
        m = np.where(near, np.inf, ratio).min(axis=1)
        out["s"].append(lp.speeds)
        out["nd"].append(np.where(lp.finite, nd, -np.inf))
        out["m"].append(np.where(lp.finite, m, -np.inf))
        out["nc"].append(near.sum(axis=1))
        out["c"].append(np.full(lp.speeds.size, k))
        out["d"].append(np.full(lp.speeds.size, d))
    cat = {k: np.concatenate(x) if x else np.zeros(0) for k, x in out.items()}
    return NotchJudged(
        cat["s"],
        cat["nd"],
        cat["m"],
        cat["nc"].astype(np.intp),
        cat["c"].astype(np.intp),
        cat["d"].astype(np.intp),
    )


@dataclass(frozen=True)
class NotchModeCheck:
    """One mode's verdict: the table, the judged loops, the corners' labels and the bands
    where a loop fails (a slow notch pole or a lost margin)."""

    mode: str
    table: NotchTable
    judged: NotchJudged
    corner_labels: tuple[str, ...]
    required_decay: float
    bad_bands: tuple[tuple[float, float], ...]

    @property
    def passed(self) -> bool:
        """Every loop keeps its margins and its notch's decay."""
        return not self.bad_bands

    @property
    def notch_decay_min(self) -> float:
        """The slowest notch pole's decay over every loop [1/s]."""
        return float(self.judged.notch_decay.min())

    def refusal(self, band: tuple[float, float]) -> str:
        """One line: the mode, the failing speeds, the worst loop."""
        j = self.judged
        bad = (j.notch_decay < self.required_decay) | (j.margin < 1.0)
        k = int(np.argmin(np.where(bad, np.minimum(j.notch_decay, j.margin), np.inf)))
        return (
            f"{self.mode}: the notch of unbalance_rejection.band [{band[0]:g}, {band[1]:g}] "
            f"rad/s fails at {fmt_bands(self.bad_bands)} (worst at {j.speeds[k]:.1f} "
            f"rad/s, delay {j.delay[k]}, {self.corner_labels[j.corner[k]]}: slowest notch pole "
            f"{j.notch_decay[k]:.2f} 1/s (>= {self.required_decay:.2f} needed), other poles' "
            f"margin {j.margin[k]:.2f} (>= 1 needed)); the keys that set it: "
            "unbalance_rejection.epsilon and unbalance_rejection.band"
        )


def check_mode(
    cfg: Config,
    sched: ModeSchedule,
    extra: Sequence[float] = (),
    tolerance: bool = True,
    tab: NotchTable | None = None,
    screen: Screen | None = None,
) -> NotchModeCheck:
    """The notch of one mode verified on the fine grid, nominal and (``tolerance``) at every
    corner of the mode's tolerance box, at delays 0 and ``verify.delay_periods``; ``tab``: the
    gain table to verify (default: :func:`table`'s); ``screen``: the tolerance verification's
    screen of ``sched`` (:mod:`amb_codegen.verify.tolerance`), whose corner loops are closed
    with the notch instead of made anew (their plants are the expensive part)."""
    tab = table(cfg, sched) if tab is None else tab
    box = (screen.box if screen is not None else corners(cfg, sched.name)) if tolerance else ()
    ds = tuple(sorted({0, cfg.verify.delay_periods}))

    def items() -> Iterator[tuple[Loops, int, int]]:
        source: Iterable[Loops]
        if not box:
            source = [mode_loops(cfg, sched, extra)]
        elif screen is not None:
            source = screen.loops
        else:
            source = corner_loops(cfg, sched, extra, box)
        for k, lp in enumerate(source):
            with_n = on(cfg, lp, sched, tab)
            for d in ds if k == 0 else (cfg.verify.delay_periods,):
                yield with_n, d, k

    j = _judge(cfg, items())
    need = NOTCH_DECAY_SHARE * cfg.unbalance_rejection.epsilon / 2.0
    bad = (j.notch_decay < need) | (j.margin < 1.0)
    grid = np.unique(j.speeds)
    bad_at = np.zeros(grid.size, dtype=bool)
    np.logical_or.at(bad_at, np.searchsorted(grid, j.speeds), bad)
    labels = tuple(c.label for c in box) if box else ("nominal",)
    return NotchModeCheck(sched.name, tab, j, labels, need, bands(grid, bad_at))


@dataclass(frozen=True)
class NotchCheck:
    """Every mode's :class:`NotchModeCheck` and the band they were verified for."""

    band: tuple[float, float]
    modes: Mapping[str, NotchModeCheck]
    objective: str = "force"
    epsilon: float = 20.0

    def refusals(self) -> tuple[str, ...]:
        """One line per mode whose notch the verification refuses."""
        return tuple(m.refusal(self.band) for m in self.modes.values() if not m.passed)

    @property
    def ok(self) -> bool:
        """Every mode's notch verified."""
        return not self.refusals()


def narrowed_band(cfg: Config, nc: NotchCheck) -> tuple[float, float] | None:
    """The longest band inside the configured one whose notch, fades included, runs at none of
    the speeds where ``nc`` failed (one fine-grid step clear of them), or None (none is left,
    or its fade-in would start at or below 0). Only a candidate: its own fades run at speeds
    where the notch ran at full weight, so it must be verified anew."""
    lo, hi = cfg.unbalance_rejection.band
    fade = cfg.unbalance_rejection.fade
    bad = sorted(b for m in nc.modes.values() for b in m.bad_bands)
    if not bad:
        return None
    steps = [float(np.diff(np.unique(m.judged.speeds)).max()) for m in nc.modes.values()]
    d = max(steps)
    edges = [(-np.inf, bad[0][0])]
    edges += [(a[1], b[0]) for a, b in pairwise(bad)]
    edges.append((bad[-1][1], np.inf))
    best: tuple[float, float] | None = None
    for g_lo, g_hi in edges:
        a, b = max(lo, g_lo + fade + d), min(hi, g_hi - fade - d)
        if a < b and a - fade > 0 and (best is None or b - a > best[1] - best[0]):
            best = (round(float(a), 1), round(float(b), 1))
    return best


def check(
    cfg: Config,
    design: Design,
    extra: Mapping[str, Sequence[float]],
    screens: Mapping[str, Screen] | None = None,
) -> NotchCheck:
    """:func:`check_mode` of every mode of ``design`` at every corner (``screens``: the
    tolerance verification's, by mode, when it has them)."""
    got = screens or {}
    r = cfg.unbalance_rejection
    return NotchCheck(
        r.band,
        {
            n: check_mode(cfg, ms, tuple(extra.get(n, ())), screen=got.get(n))
            for n, ms in design.modes.items()
        },
        r.objective,
        r.epsilon,
    )


def _reading(reads_y: tuple[int, ...]) -> str:
    """What the notch nulls: the law's input (the synchronous current), or the measured
    positions of some sensors (the synchronous orbit there)."""
    if not reads_y:
        return "nulls the law's input (the synchronous current)"
    if len(reads_y) == 4:
        return "nulls the orbit at every sensor"
    named = ", ".join(SENSORS[k] for k in reads_y)
    return f"nulls the orbit at {named}, the law's input at the others"


def text(nc: NotchCheck) -> str:
    """The build summary's lines: per mode the notch poles' decay (nominal, every corner), the
    convergence to 10 % they bound, and the other poles' least margin (the verification's
    decay and damping: 1 is the limit)."""
    lines = [
        f"unbalance rejection ({nc.objective}, epsilon {nc.epsilon:g} 1/s), band "
        f"[{nc.band[0]:g}, {nc.band[1]:g}] rad/s (the unbalance lines above are the loop "
        "without it): slowest notch pole (nominal; every corner), the time to 10 % it bounds, "
        "the other poles' least margin"
    ]
    for m in nc.modes.values():
        j = m.judged
        nom = j.notch_decay[j.corner == 0]
        lines.append(
            f"  {m.mode:8s} {'PASS' if m.passed else 'FAIL'} {nom.min():.2f} 1/s "
            f"({np.log(10.0) / nom.min():.3f} s); {m.notch_decay_min:.2f} 1/s "
            f"({np.log(10.0) / m.notch_decay_min:.3f} s) over {len(m.corner_labels)} points; "
            f"margin {float(j.margin.min()):.2f}; {_reading(m.table.reads_y)}"
        )
    return "\n".join(lines)


__all__ = [
    "NOTCH_DECAY_SHARE",
    "NotchCheck",
    "NotchJudged",
    "NotchModeCheck",
    "NotchTable",
    "check",
    "check_mode",
    "narrowed_band",
    "on",
    "sensitivity",
    "table",
    "text",
]
