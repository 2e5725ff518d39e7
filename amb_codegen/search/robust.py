"""Fault-mode weights that hold the tolerances: where eq. 47 misses the margins at a corner.

The configured weights ([design.fault], the paper's eq. 47 by default) are kept at every table
point whose gain sets pass the verification's margins at every corner of the tolerance box
(:mod:`amb_codegen.verify.corners`). At a point where they do not, the LQR is designed again
with the Q weights of the four rates (beta', x_s', alpha', y_s') multiplied by each of
:data:`RATE_SCALES`; of the weights whose gains meet both margins at every corner
(:func:`amb_codegen.verify.corners.margin` >= 1), those with the largest worst-corner decay
rate are used there. Where none holds, the configured weights stay (the verification then
refuses the band and names the corner). A candidate is judged on the loops
its gains enter: every fine-grid speed the scheduler can hold that point at (with the
hysteresis band), at every corner, both delays.

Why the rates: what fails at the corners is the weakly reachable whirl of the dead bearing
(2020 paper, Sec. VI-B), whose damping the rate weights set; measured on the default rotor,
the worst corner (mass -10 %, I_e +10 %, k_iB -10 %, k_x +20 % at both bearings) grows at
21.2 1/s at 652 rad/s with eq. 47, at 34 1/s with the radius r = 0.999 and 18 1/s with r = 1
(a smaller or larger radius does not help), and every corner holds with the rate weights 300 to
3000 times eq. 47's (10^4 times is too fast for the delay).

With ``interpolate`` a loop between two table points has both points' gains: a candidate is
judged with every failing point at the same candidate weights (the band switched together),
each point keeps its best, and the verification judges the result.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design, LqrWeights, ModeSchedule, design_fault_mode
from amb_codegen.verify import Critical
from amb_codegen.verify.corners import Judged, Screen, judge, rescreen, screen
from amb_codegen.verify.loops import Loops, influence

Array = NDArray[np.float64]

#: Multipliers of the configured Q weights of the rates tried at a failing point, in half
#: decades up to where every corner of the default holds (3000 holds too, 10^4 is too fast for
#: the delay); the finer the ladder, the smaller the gain step to a neighbour at eq. 47.
RATE_SCALES: tuple[float, ...] = (3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)
#: The rates in the Q diagonal (eq. 44 layout: beta, x_s, alpha, y_s, their rates, z_I1, z_I2).
RATE_STATES = slice(4, 8)


@dataclass(frozen=True)
class PointChoice:
    """The search at one table point where the configured weights miss a corner.

    ``before`` / ``after``: worst-corner margin (>= 1 holds) with the configured and with the
    chosen weights; ``decay_*`` the worst-corner decay rate [1/s]; ``corner_*`` the corner of
    the smallest margin.
    """

    index: int
    speed_rad_s: float
    before: float
    after: float
    decay_before: float
    decay_after: float
    corner_before: str
    corner_after: str
    weights: LqrWeights

    @property
    def holds(self) -> bool:
        """The chosen weights meet the margins at every corner."""
        return self.after >= 1.0


@dataclass(frozen=True)
class ModeSearch:
    """The weight search of one fault mode: the points searched and the final :class:`Screen`
    (the verification reuses its loops)."""

    mode: str
    points: tuple[PointChoice, ...]
    screen: Screen

    @property
    def holds(self) -> bool:
        """Every searched point holds the tolerances."""
        return all(p.holds for p in self.points)


def scaled(cfg: Config, scale: float) -> Config:
    """``cfg`` with the Q weights of the rates times ``scale``."""
    fd = cfg.fault_design
    q = list(fd.q)
    q[RATE_STATES] = [x * scale for x in q[RATE_STATES]]
    return replace(cfg, fault_design=replace(fd, q=tuple(q)))


def _with_point(sched: ModeSchedule, j: int, other: ModeSchedule, k: int) -> ModeSchedule:
    """``sched`` with table point ``j`` taken from point ``k`` of ``other``."""
    arrays: dict[str, Array] = {}
    for name in ("K", "P", "D", "I", "ok"):
        a = np.array(getattr(sched, name), copy=True)
        a[j] = getattr(other, name)[k]
        arrays[name] = a
    assert sched.weights is not None and other.weights is not None
    weights = list(sched.weights)
    weights[j] = other.weights[k]
    return replace(
        sched,
        K=arrays["K"],
        P=arrays["P"],
        D=arrays["D"],
        I=arrays["I"],
        ok=arrays["ok"].astype(bool),
        weights=tuple(weights),
    )


def _worst(values: Sequence[Array], n_delays: int) -> tuple[float, int]:
    """Smallest value over the items and the corner it belongs to."""
    mins = [float(v.min()) if v.size else np.inf for v in values]
    k = int(np.argmin(mins))
    return mins[k], k // n_delays


def harden_mode(
    cfg: Config, sched: ModeSchedule, extra: Sequence[float] = ()
) -> tuple[ModeSchedule, ModeSearch]:
    """The schedule with weights that hold the tolerances where the configured ones do not.

    The maximum over the candidates is found by bounding: a candidate's decay and margin at one
    corner bound its worst-corner ones from above, so every candidate is first judged at the
    corner where the configured weights are worst; those with a margin >= 1 there are judged
    at every corner in the order of their decay there, until no remaining one's bound beats
    the best worst-corner decay found. The result is the exhaustive maximum at a fraction of
    the loops.
    """
    scr = screen(cfg, sched, extra)
    W = influence(cfg, sched, scr.loops[0].grid) > 0.0
    nd = len(scr.delays)
    labels = [c.label for c in scr.box]
    everywhere = list(range(len(scr.box)))

    def point_figures(j: int) -> tuple[float, float, int]:
        sel = W[:, j]
        s, c = _worst([v[sel] for v in scr.judged.score], nd)
        d, _ = _worst([v[sel] for v in scr.judged.decay], nd)
        return s, d, c

    figures = {j: point_figures(j) for j in range(sched.speeds.size) if sched.ok[j]}
    failing = [j for j, f in figures.items() if f[0] < 1.0]
    if not failing:
        return sched, ModeSearch(sched.name, (), scr)
    cands = [
        design_fault_mode(scaled(cfg, s), sched.name, sched.speeds[failing], "tolerance")[0]
        for s in RATE_SCALES
    ]

    # candidate c at every failing point: with ``interpolate`` a loop between two failing points
    # sees both; with ``nearest`` the loops of point j see point j alone, as in the final design
    banded = []
    for cand in cands:
        b = sched
        for i, j in enumerate(failing):
            b = _with_point(b, j, cand, i)
        banded.append(b)

    def evaluate(
        pairs: Sequence[tuple[int, int]], where: Sequence[Sequence[int]]
    ) -> list[tuple[float, float, int]]:
        """(worst margin, worst decay, its corner) of candidate ``c`` at failing point ``i``
        for each pair ``(i, c)``, over the corners ``where``; one eigenvalue batch."""
        items: list[tuple[Loops, int]] = []
        nominal: list[bool] = []  # the nominal point's loops (box[0]): the verification's too
        spans: list[tuple[int, int, Sequence[int]]] = []
        for (i, c), ks in zip(pairs, where, strict=True):
            sel = W[:, failing[i]]
            g = scr.loops[0].with_gains(cfg, banded[c]).take(sel)
            start = len(items)
            for k in ks:
                sub = replace(scr.loops[k].take(sel), gains=g.gains, finite=g.finite)
                items += [(sub, d) for d in scr.delays]
                nominal += [k == 0] * len(scr.delays)
            spans.append((start, len(items), ks))
        J = judge(items, cfg, nominal)
        out = []
        for (i, c), (start, end, ks) in zip(pairs, spans, strict=True):
            sc, k = _worst(J.score[start:end], nd)
            dc, _ = _worst(J.decay[start:end], nd)
            out.append((sc, dc, ks[k]))
            if len(ks) == len(everywhere):  # every corner, in the screen's item order
                part = slice(start, end)
                seen[i, c] = Judged(
                    J.decay[part], J.damping[part], J.score[part], J.z[part], J.bending[part]
                )
        return out

    seen: dict[tuple[int, int], Judged] = {}
    pairs = [(i, c) for i in range(len(failing)) for c in range(len(cands))]
    one = evaluate(pairs, [[figures[failing[i]][2]] for i, _ in pairs])
    # at one corner: a necessary margin and an upper bound of the worst-corner decay
    bounds = {p: (m, d) for p, (m, d, _) in zip(pairs, one, strict=True)}
    best: dict[int, tuple[float, float, int, int]] = {}
    queue = {
        i: sorted(
            (c for c in range(len(cands)) if bounds[i, c][0] >= 1.0),
            key=lambda c: -bounds[i, c][1],
        )
        for i in range(len(failing))
    }
    while True:
        batch = []
        for i, q in queue.items():
            while q and i in best and bounds[i, q[0]][1] <= best[i][1]:
                q.pop(0)
            if q:
                batch.append((i, q.pop(0)))
        if not batch:
            break
        for (i, c), (sc, dc, k) in zip(
            batch, evaluate(batch, [everywhere] * len(batch)), strict=True
        ):
            if sc >= 1.0 and (i not in best or dc > best[i][1]):
                best[i] = (sc, dc, k, c)
    choices, final = [], sched
    for i, j in enumerate(failing):
        before, decay_before, corner_before = figures[j]
        after, decay_after, corner_after, c = best.get(i, (before, decay_before, corner_before, -1))
        chosen = sched if c < 0 else _with_point(sched, j, cands[c], i)
        assert chosen.weights is not None
        final = _with_point(final, j, chosen, j)
        choices.append(
            PointChoice(
                j,
                float(sched.speeds[j]),
                before,
                after,
                decay_before,
                decay_after,
                labels[corner_before],
                labels[corner_after],
                chosen.weights[j],
            )
        )
    picked = {i: b[3] for i, b in best.items()}
    known = _known(
        scr, W, failing, [failing[i] for i in picked], [seen[i, c] for i, c in picked.items()]
    )
    return final, ModeSearch(sched.name, tuple(choices), rescreen(cfg, scr, final, known))


def _known(
    scr: Screen, W: NDArray[np.bool_], failing: list[int], points: list[int], parts: list[Judged]
) -> Judged:
    """The search's figures of the chosen candidates as full-length arrays per screen item
    (NaN elsewhere, and on loops more than one failing point enters, whose neighbour the search
    held at its own candidate: those are closed again)."""
    alone = W[:, failing].sum(axis=1) == 1
    old = scr.judged
    dec = [np.full_like(x, np.nan) for x in old.decay]
    dam = [np.full_like(x, np.nan) for x in old.damping]
    score = [np.full_like(x, np.nan) for x in old.score]
    z = [np.full_like(x, np.nan) for x in old.z]
    bend = [np.full_like(x, np.nan) for x in old.bending]
    for j, part in zip(points, parts, strict=True):
        sel = W[:, j]
        ok = alone[sel]
        rows = np.flatnonzero(sel)[ok]
        for t in range(len(score)):
            dec[t][rows] = part.decay[t][ok]
            dam[t][rows] = part.damping[t][ok]
            score[t][rows] = part.score[t][ok]
            z[t][rows] = part.z[t][ok]
            bend[t][rows] = part.bending[t][ok]
    return Judged(dec, dam, score, z, bend)


def harden(
    cfg: Config, des: Design, critical: Mapping[str, Sequence[Critical]] | None = None
) -> tuple[Design, dict[str, ModeSearch]]:
    """:func:`harden_mode` of every fault mode of ``des`` (the normal mode is kept)."""
    crit = critical or {}
    modes, searches = dict(des.modes), {}
    for name, ms in des.modes.items():
        if ms.weights is None:
            continue
        modes[name], searches[name] = harden_mode(
            cfg, ms, [c.speed_rad_s for c in crit.get(name, ())]
        )
    return replace(des, modes=modes), searches


def search_text(searches: Mapping[str, ModeSearch]) -> list[str]:
    """One line per searched point: speed, margins and decay before and after, the weights."""
    lines = []
    for name, s in searches.items():
        if not s.points:
            lines.append(f"  {name:8s} configured weights hold every tolerance corner")
            continue
        lines.append(
            f"  {name:8s} configured weights miss a tolerance corner at {len(s.points)} table "
            "points; rate weights searched (margin >= 1 holds):"
        )
        for p in s.points:
            scale = p.weights.q[RATE_STATES.start] if p.weights.source != "configured" else None
            lines.append(
                f"           {p.speed_rad_s:7.1f} rad/s: margin {p.before:.3g} -> {p.after:.3g}, "
                f"worst-corner decay {p.decay_before:.3g} -> {p.decay_after:.3g} 1/s"
                + (f", rate weight {scale:g}" if scale is not None else ", kept")
                + ("" if p.holds else f"; NO weights hold it (worst: {p.corner_after})")
            )
    return lines
