"""The verdict at the corners of the tolerance box (:mod:`amb_codegen.verify.corners`).

For every mode, the implemented loop at the nominal point and every corner of the box, with the
same gain sets on the same fine grid at the firmware's delay, must meet the verification's
margins; a failure names the speed band and the corner.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design, ModeSchedule
from amb_codegen.verify import REAL_POLE, Critical, Pole, bands, fmt_bands, pole_metrics, pole_text
from amb_codegen.verify.bending import BendingVerdict, remedy, verdicts
from amb_codegen.verify.corners import (
    Corner,
    Screen,
    corners,
    delays,
    margin,
    rescreen,
    screen,
    varied,
)
from amb_codegen.verify.loops import Loops

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CornerVerification:
    """Verdict for one mode at the nominal point and every corner of its tolerance box.

    ``worst`` is the pole of the smallest :func:`margin` (the one that names a failure) and
    ``worst_corner`` its corner; ``slowest`` the slowest-decaying pole and ``least_damped`` the
    least damped one, each with its corner; ``bands`` the speeds failing at some corner;
    ``screen`` the corners' loops.
    """

    mode: str
    passed: bool
    varied: tuple[tuple[str, float], ...]
    n_corners: int
    n_loops: int
    worst: Pole | None
    worst_corner: Corner | None
    slowest: Pole | None
    slowest_corner: Corner | None
    least_damped: Pole | None
    least_corner: Corner | None
    bands: tuple[tuple[float, float], ...]
    summary: str = ""
    details: tuple[str, ...] = ()
    #: the corners' loops and figures (the speed-validity checks close other gain sets on the
    #: same plants: :func:`amb_codegen.verify.corners.plants_at`)
    screen: Screen | None = field(default=None, compare=False, repr=False)
    #: every bending mode's least closed-loop damping over the corners
    #: (:mod:`amb_codegen.verify.bending`)
    bending: tuple[BendingVerdict, ...] = ()
    #: the rigid margins hold at every corner (a failure is the bending modes' alone)
    rigid_passed: bool = True

    @property
    def message(self) -> str:
        """The summary, then the details on indented lines (empty when passed)."""
        return self.summary + "".join(f"\n  {d}" for d in self.details)


def _pole_at(
    lp: Loops, delay: int, z: NDArray[np.complex128], row: int, cfg: Config, by: str
) -> Pole:
    """The pole of loop ``row`` that is worst by ``by`` (``margin``, ``decay``, ``damping``)."""
    zr = z[row : row + 1]
    decay, damping, freq = pole_metrics(zr, cfg.Ts)
    key = {
        "margin": margin(decay, damping, cfg.verify),
        "decay": decay,
        "damping": np.where(freq >= REAL_POLE, damping, np.inf),
    }[by]
    c = int(np.argmin(key[0]))
    return Pole(
        float(lp.speeds[row]),
        delay,
        complex(zr[0, c]),
        float(decay[0, c]),
        float(damping[0, c]),
        float(freq[0, c]),
    )


def verify_mode_corners(
    cfg: Config,
    sched: ModeSchedule,
    critical: Sequence[Critical] = (),
    prior: Screen | None = None,
) -> CornerVerification:
    """Close the implemented loop of one mode at every corner and judge it.

    ``prior``: the :func:`screen` of an earlier schedule of the same table and grid (the
    design's, :mod:`amb_codegen.search.robust`); its loops with equal gains are reused.
    """
    extra = [c.speed_rad_s for c in critical]
    same = prior is not None and prior.delays == delays(cfg)
    same = same and prior.box == corners(cfg, sched.name)  # type: ignore[union-attr]
    scr = rescreen(cfg, prior, sched) if same and prior else screen(cfg, sched, extra)
    box, loops, items, J, nd = scr.box, scr.loops, scr.items, scr.judged, len(scr.delays)
    grid = loops[0].grid
    bad = np.zeros(grid.size, dtype=bool)
    for (lp, _), s in zip(items, J.score, strict=True):
        np.logical_or.at(bad, lp.rows, s < 1.0)
    rigid_bad = bool(bad.any())
    flexible = [(lp, d, z, b) for (lp, d), z, b in zip(items, J.z, J.bending, strict=True)]
    bend, bend_bad = verdicts(cfg, grid, flexible, [box[k // nd].label for k in range(len(items))])
    bad |= bend_bad

    def pick(values: list[Array], by: str) -> tuple[Pole | None, Corner | None]:
        k = int(np.argmin([v.min() for v in values]))
        if not np.isfinite(values[k].min()) or not loops[k // nd].finite.any():
            return None, None
        row = int(np.argmin(values[k]))
        lp, d = items[k]
        return _pole_at(lp, d, J.z[k], row, cfg, by), box[k // nd]

    worst, wc = pick(J.score, "margin")
    slowest, sc = pick(J.decay, "decay")
    osc = [np.where(d < 1.0, d, np.inf) for d in J.damping]  # damping 1: real poles only
    least, lc = pick(osc, "damping") if any(np.isfinite(o).any() for o in osc) else (None, None)
    out = CornerVerification(
        mode=sched.name,
        passed=not bad.any(),
        varied=varied(cfg, sched.name),
        n_corners=len(box),
        n_loops=sum(lp.rows.size for lp, _ in items),
        worst=worst,
        worst_corner=wc,
        slowest=slowest,
        slowest_corner=sc,
        least_damped=least,
        least_corner=lc,
        bands=bands(grid, bad),
        screen=scr,
        bending=bend,
        rigid_passed=not rigid_bad,
    )
    if out.passed:
        return out
    summary, details = (_summary(cfg, out), _details(cfg, out)) if rigid_bad else ("", ())
    failing = [b for b in bend if not b.passed]
    if failing:  # a bending mode's spillover at a corner: named first
        head = f"{out.mode}: at the tolerance corners, " + "; ".join(b.text for b in failing)
        details = (f"{failing[0].name}: remedy: {remedy(cfg)}", summary, *details)
        summary, details = head, tuple(d for d in details if d)
    return replace(out, summary=summary, details=details)


def _summary(cfg: Config, m: CornerVerification) -> str:
    where = f"at {fmt_bands(m.bands)}"
    if m.worst is None or m.worst_corner is None:
        return f"{m.mode}: no gains to verify at the tolerance corners {where}"
    w = m.worst
    return (
        f"{m.mode}: the implemented loop misses its margins at a tolerance corner {where}; "
        f"worst at {w.speed_rad_s:.1f} rad/s with {m.worst_corner.label} "
        f"(decay {w.decay_rate:.3g} 1/s, damping {w.damping:.3f})"
    )


def corner_remedy(m: CornerVerification) -> str:
    """What to change when a mode fails at a corner (relaxed margins only when the corner's
    loop is stable)."""
    first = (
        "a slower design (design.normal.natural_frequency_hz)"
        if m.mode == "normal"
        else "anisotropy of the dead bearing (see `amb-codegen analyze`)"
    )
    text = f"may help: {first}, smaller [tolerance] errors (measure the rotor)"
    if m.worst is not None and m.worst.abs_z >= 1.0:
        return "the loop is unstable at that corner; " + text
    return text + ", or relaxed verify.decay_rate_min / verify.damping_min"


def _details(cfg: Config, m: CornerVerification) -> tuple[str, ...]:
    v = cfg.verify
    out = []
    if m.worst is not None:
        out.append(
            f"worst pole: {pole_text(m.worst)} (decay min {v.decay_rate_min:g}, damping min "
            f"{v.damping_min:g})"
        )
    out.append(f"at the corner: {m.worst_corner.label if m.worst_corner else '-'}")
    out.append(f"remedy: {corner_remedy(m)}")
    return tuple(out)


def verify_corners(
    cfg: Config,
    design: Design,
    critical: Mapping[str, Sequence[Critical]] | None = None,
    prior: Mapping[str, Screen] | None = None,
    modes: Collection[str] | None = None,
) -> dict[str, CornerVerification]:
    """:func:`verify_mode_corners` of every mode of ``design`` (``prior`` screens by mode;
    ``modes``: only these)."""
    crit, pr = critical or {}, prior or {}
    return {
        n: verify_mode_corners(cfg, ms, crit.get(n, ()), pr.get(n))
        for n, ms in design.modes.items()
        if modes is None or n in modes
    }
