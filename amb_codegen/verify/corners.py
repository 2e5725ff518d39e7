"""Verification at the corners of the tolerance box: the implemented loop on a perturbed rotor.

The gains are designed for the configured (nominal) rotor; the machine's parameters are only
known to ``[tolerance]``: mass, I_e, I_p, and k_i and k_x of each bearing, each within +- its
relative error (a bearing's k_x error scales both its directions, keeping its anisotropy);
with bending modes (``[[bending]]``) their natural frequencies too, all alike, within
``tolerance.bending_frequency``. Every corner of that box (each nonzero tolerance at + and -,
2^k corners) and the nominal point are checked for every mode like the nominal verification
(:mod:`amb_codegen.verify`): the same gain sets in force on the same fine grid
(:func:`~amb_codegen.verify.loops.mode_loops`), at the firmware's delay
``verify.delay_periods`` (the nominal verification also closes them at delay 0), the same
margins. A corner's plant is the configuration with the perturbed values (:func:`perturb`)
through the plant builders of :mod:`amb_codegen.model`, so anything those model is perturbed
too. A parameter that does not enter a mode's plant (the dead actuator's k_i) is not varied
for that mode: its corners would repeat.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config, VerifyConfig
from amb_codegen.design import ModeSchedule
from amb_codegen.model import (
    ContinuousPlant,
    DiscretePlants,
    discretize,
    flexible_plant,
    gain_free_key,
    loop_plant,
    rescaled,
)
from amb_codegen.verify.bending import bending_poles
from amb_codegen.verify.loops import (
    Loops,
    eigvals_each,
    loop_matrix_stacks,
    mode_loops,
    same_loops_on,
)
from amb_codegen.verify.poles import pole_metrics

Array = NDArray[np.float64]


def _scale_rotor(field: str) -> Callable[[Config, float], Config]:
    def apply(cfg: Config, f: float) -> Config:
        r = cfg.rotor
        return replace(cfg, rotor=replace(r, **{field: getattr(r, field) * f}))

    return apply


def _scale_bearing(which: str, field: str) -> Callable[[Config, float], Config]:
    attr = f"bearing_{which.lower()}"

    def apply(cfg: Config, f: float) -> Config:
        b = getattr(cfg, attr)
        v = getattr(b, field)
        new = tuple(x * f for x in v) if isinstance(v, tuple) else v * f
        return replace(cfg, **{attr: replace(b, **{field: new})})

    return apply


def _scale_bending(cfg: Config, f: float) -> Config:
    modes = tuple(replace(b, frequency_hz=b.frequency_hz * f) for b in cfg.bending)
    return replace(cfg, bending=modes)


#: Each toleranced parameter: its tolerance in ``[tolerance]`` and how it perturbs a Config
#: (the configured value times ``1 + error``).
PARAMETERS: dict[str, tuple[Callable[[Config], float], Callable[[Config, float], Config]]] = {
    "mass": (lambda c: c.tolerance.mass, _scale_rotor("mass")),
    "Ie": (lambda c: c.tolerance.Ie, _scale_rotor("Ie")),
    "Ip": (lambda c: c.tolerance.Ip, _scale_rotor("Ip")),
    "ki_A": (lambda c: c.tolerance.ki[0], _scale_bearing("A", "ki")),
    "ki_B": (lambda c: c.tolerance.ki[1], _scale_bearing("B", "ki")),
    "kx_A": (lambda c: c.tolerance.kx[0], _scale_bearing("A", "kx")),
    "kx_B": (lambda c: c.tolerance.kx[1], _scale_bearing("B", "kx")),
    "bending_frequency": (lambda c: c.tolerance.bending_frequency, _scale_bending),
}


def perturb(cfg: Config, errors: Mapping[str, float]) -> Config:
    """``cfg`` with each parameter of ``errors`` (a :data:`PARAMETERS` name) times 1 + error."""
    for name, e in errors.items():
        cfg = PARAMETERS[name][1](cfg, 1.0 + e)
    return cfg


@dataclass(frozen=True)
class Corner:
    """One point of the tolerance box: the signed relative error of each varied parameter."""

    errors: tuple[tuple[str, float], ...]
    cfg: Config

    @property
    def label(self) -> str:
        """``"mass +10 %, Ie -10 %, ..."``; ``"nominal"`` for the configured values."""
        if all(e == 0.0 for _, e in self.errors):
            return "nominal"
        return ", ".join(f"{n} {100 * e:+.3g} %" for n, e in self.errors)


def _same_plant(a: object, b: object) -> bool:
    for f in fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        same = np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
        if not same:
            return False
    return True


def varied(cfg: Config, mode: str) -> tuple[tuple[str, float], ...]:
    """The parameters varied for ``mode``: nonzero tolerance, and entering the mode's plant."""
    nominal = flexible_plant(cfg, mode)
    out = []
    for name, (tol, _) in PARAMETERS.items():
        t = tol(cfg)
        if t > 0.0 and not _same_plant(flexible_plant(perturb(cfg, {name: t}), mode), nominal):
            out.append((name, t))
    return tuple(out)


def corners(cfg: Config, mode: str) -> tuple[Corner, ...]:
    """The nominal point, then every corner of the tolerance box of ``mode`` (2^k)."""
    params = varied(cfg, mode)
    out = [Corner(tuple((n, 0.0) for n, _ in params), cfg)]
    # every corner runs the nominal rotor's law, its filter: cfg's cutoff is resolved (pinned)
    for signs in itertools.product((-1.0, 1.0), repeat=len(params)):
        errors = tuple((n, s * t) for (n, t), s in zip(params, signs, strict=True))
        out.append(Corner(errors, perturb(cfg, dict(errors))))
    return tuple(out)


def corner_loops(
    cfg: Config, sched: ModeSchedule, extra: Sequence[float], box: Sequence[Corner]
) -> Iterator[Loops]:
    """The loops of :func:`~amb_codegen.verify.loops.mode_loops` at every corner of ``box``:
    ``sched``'s gain sets in force on the plant of the corner's rotor, made one corner at a
    time as they are asked for.

    A corner differs from the configuration only in its rotor and bearings (the law's cutoff
    is ``cfg``'s, resolved: :func:`~amb_codegen.search.cutoff.pinned`): the grid and the gain sets
    are the first corner's, the very arrays (one controller closes every corner's plants), and
    a corner's plants, met once, are not kept by the zero-order hold's cache. The corners that
    differ only in the bearings' k_i share one ``expm`` per speed: the others' zero-order
    holds are the first's with the coil currents rescaled (:func:`amb_codegen.model.rescaled`).
    """
    first: Loops | None = None
    held: dict[bytes, list[tuple[ContinuousPlant, DiscretePlants]]] = {}
    for c in box:
        if first is None:
            first = mode_loops(c.cfg, sched, extra)
            yield first
        elif _same_grid(c.cfg, box[0].cfg):
            plant = loop_plant(c.cfg, sched.name)
            same = held.setdefault(gain_free_key(plant), [])
            zoh = next((z for p, h in same if (z := rescaled(p, h, plant)) is not None), None)
            if zoh is None:
                zoh = discretize(plant, first.grid, c.cfg.Ts, cache=c.cfg == cfg)
                same.append((plant, zoh))
            yield same_loops_on(c.cfg, first, sched, plants=zoh)
        else:
            yield mode_loops(c.cfg, sched, extra)


def _same_grid(a: Config, b: Config) -> bool:
    """``a`` and ``b`` put the same gain sets on the same fine grid, sampled alike."""
    return a.Ts == b.Ts and a.verify == b.verify and a.schedule == b.schedule


def margin(decay: Array, damping: Array, v: VerifyConfig) -> Array:
    """The verification's two margins on one scale: ``min(decay / decay_min, damping /
    damping_min)``, >= 1 exactly where both are met (a zero minimum counts only the sign)."""

    def ratio(x: Array, lo: float) -> Array:
        if lo > 0.0:
            return np.asarray(x / lo, dtype=np.float64)
        return np.where(x >= 0.0, np.inf, -np.inf)

    return np.minimum(ratio(decay, v.decay_rate_min), ratio(damping, v.damping_min))


def bending_margin(damping: Array, v: VerifyConfig) -> Array:
    """The bending modes' damping (L, m) on :func:`margin`'s scale: ``min(damping /
    bending_damping_min)`` over the modes, >= 1 exactly where every mode keeps its minimum
    (``inf`` without bending modes)."""
    if damping.shape[1] == 0:
        return np.full(damping.shape[0], np.inf)
    if v.bending_damping_min > 0.0:
        return np.asarray(damping.min(axis=1) / v.bending_damping_min, dtype=np.float64)
    return np.where(damping.min(axis=1) >= 0.0, np.inf, -np.inf)


@dataclass(frozen=True)
class Judged:
    """Per loop of each (loops, delay) item: the slowest decay and least damping of its poles
    but the bending modes', their normalized :func:`margin`, the poles, and the least damping
    of each bending mode's poles (shape (L, m), :mod:`amb_codegen.verify.bending`)."""

    decay: list[Array]
    damping: list[Array]
    score: list[Array]
    z: list[NDArray[np.complex128]]
    bending: list[Array]


def judge(items: Iterable[tuple[Loops, int]], cfg: Config, nominal: Iterable[bool] = ()) -> Judged:
    """Close every loop of every ``(loops, delay)`` item and judge it. The items are taken as
    they come (a generator may make them): each item's loops are closed
    (:func:`~amb_codegen.verify.loops.loop_matrix_stacks`) and solved in the worker threads
    (:func:`~amb_codegen.verify.loops.eigvals_each`) while the next item is made. Loops
    without finite gains score ``-inf``.

    ``nominal``: per item (False past its end), whether its loops are the nominal point's,
    which the nominal verification and the noise close too: their eigenvalues are kept
    (:func:`~amb_codegen.verify.loops.eigvals_kept`)."""
    taken: list[tuple[Loops, int]] = []

    def take() -> Iterator[tuple[Loops, int]]:
        for item in items:
            taken.append(item)
            yield item

    zs = eigvals_each(loop_matrix_stacks(take(), cfg.Ts), nominal)
    dec: list[Array] = []
    dam: list[Array] = []
    score: list[Array] = []
    bend: list[Array] = []
    for (lp, delay), z in zip(taken, zs, strict=True):
        decay, damping, _ = pole_metrics(z, cfg.Ts)
        bp = bending_poles(cfg, lp, delay, z)
        dmin = np.where(bp.mask, np.inf, decay).min(axis=1)
        mmin = np.where(bp.mask, 1.0, damping).min(axis=1)
        smin = margin(dmin, mmin, cfg.verify)
        dec.append(np.where(lp.finite, dmin, -np.inf))
        dam.append(np.where(lp.finite, mmin, -np.inf))
        score.append(np.where(lp.finite, smin, -np.inf))
        bend.append(np.where(lp.finite[:, None], bp.damping, -np.inf))
    return Judged(dec, dam, score, list(zs), bend)


@dataclass(frozen=True)
class Screen:
    """One mode's schedule judged at every corner: the loops per corner and, per ``(corner,
    delay)`` item (corner-major), the :class:`Judged` figures of every loop.

    A later schedule of the same table reuses it (:func:`rescreen`): a loop whose gains are
    equal has equal poles, so only the loops whose gains changed are closed again.
    """

    box: tuple[Corner, ...]
    delays: tuple[int, ...]
    loops: tuple[Loops, ...]
    judged: Judged

    @property
    def items(self) -> list[tuple[Loops, int]]:
        """The ``(loops, delay)`` items in the order of :attr:`judged`."""
        return [(lp, d) for lp in self.loops for d in self.delays]


def delays(cfg: Config) -> tuple[int, ...]:
    """The delay the corners' loops are closed with: ``verify.delay_periods``, the firmware's.

    The machine whose parameters are off is the one on the target; the host timing (delay 0)
    of the nominal rotor is the nominal verification's. One delay halves the corners' work.
    """
    return (cfg.verify.delay_periods,)


def screen(cfg: Config, sched: ModeSchedule, extra: Sequence[float] = ()) -> Screen:
    """Judge ``sched`` at the nominal point and every corner of its mode's box.

    Each corner's plants are made while the last corner's loops are solved
    (:func:`corner_loops`, :func:`judge`)."""
    box = corners(cfg, sched.name)
    ds = delays(cfg)
    loops: list[Loops] = []

    def items() -> Iterator[tuple[Loops, int]]:
        for lp in corner_loops(cfg, sched, extra, box):
            loops.append(lp)
            for d in ds:
                yield lp, d

    judged = judge(items(), cfg, [True] * len(ds))  # box[0] is the nominal point
    return Screen(box, ds, tuple(loops), judged)


def _changed(a: Loops, b: Loops) -> NDArray[np.bool_]:
    """Loops whose gain sets differ between ``a`` and ``b`` (NaN equal to NaN)."""
    out = a.finite != b.finite
    for k, g in a.gains.items():
        h = b.gains[k]
        same = (g == h) | (np.isnan(g) & np.isnan(h))
        out |= ~same.reshape(same.shape[0], -1).all(axis=1)
    return np.asarray(out)


def rescreen(
    cfg: Config, prior: Screen, sched: ModeSchedule, known: Judged | None = None
) -> Screen:
    """:func:`screen` of ``sched``, a schedule of the same table as ``prior``'s, closing again
    only the loops whose gain sets changed.

    ``known``: the figures of loops already closed with ``sched``'s gains (every item's arrays
    over all of ``prior``'s loops, NaN where not known); used when they cover every changed
    loop.
    """
    g = prior.loops[0].with_gains(cfg, sched)
    loops = tuple(replace(lp, gains=g.gains, finite=g.finite) for lp in prior.loops)
    changed = _changed(prior.loops[0], g)
    if not changed.any():
        return replace(prior, loops=loops)
    if known is not None and not any(np.isnan(x[changed]).any() for x in known.score):
        part = Judged(
            [x[changed] for x in known.decay],
            [x[changed] for x in known.damping],
            [x[changed] for x in known.score],
            [x[changed] for x in known.z],
            [x[changed] for x in known.bending],
        )
    else:
        sub = loops[0].take(changed)  # the changed gain sets, one stack for every corner
        part = judge(
            [
                (replace(lp.take(changed), gains=sub.gains, finite=sub.finite), d)
                for lp in loops
                for d in prior.delays
            ],
            cfg,
            [True] * len(prior.delays),
        )
    old, merged = prior.judged, []
    for name in ("decay", "damping", "score", "z", "bending"):
        rows = []
        for a, b in zip(getattr(old, name), getattr(part, name), strict=True):
            a = a.copy()
            a[changed] = b
            rows.append(a)
        merged.append(rows)
    return Screen(prior.box, prior.delays, loops, Judged(*merged))


def plants_at(scr: Screen, at: NDArray[np.intp], gains: dict[str, Array]) -> tuple[Loops, ...]:
    """Per corner of ``scr``, loops closing that corner's plants at the grid speeds ``at``
    (indices into the screen's grid) with the per-loop ``gains`` (loops first): other gain sets
    than the schedule's on the plants the screen already made (the speed-validity checks,
    :mod:`amb_codegen.verify.fallback`). Every corner's loops share the one ``gains`` dict, so
    :func:`~amb_codegen.verify.loops.loop_matrix_stacks` closes them with one controller."""
    first = scr.loops[0]
    row = np.full(first.grid.size, -1, dtype=np.intp)
    row[first.rows[::-1]] = np.arange(first.rows.size, dtype=np.intp)[::-1]  # first loop per speed
    pick = row[at]
    finite = np.all(
        np.stack([np.isfinite(g.reshape(g.shape[0], -1)).all(axis=1) for g in gains.values()]),
        axis=0,
    )
    return tuple(replace(lp.take(pick), gains=gains, finite=finite) for lp in scr.loops)
