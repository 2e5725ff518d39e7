"""Verification at the corners of the tolerance box: the implemented loop on a perturbed rotor.

The gains are designed for the configured (nominal) rotor; the machine's parameters are only
known to ``[tolerance]``: mass, I_e, I_p, and k_i and k_x of each bearing, each within +- its
relative error (a bearing's k_x error scales both its directions, keeping its anisotropy).
Every corner of that box (each nonzero tolerance at + and -, 2^k corners) and the nominal
point are checked for every mode like the nominal verification (:mod:`amb_codegen.verify`):
the same gain sets in force on the same fine grid (:func:`~amb_codegen.verify.loops.mode_loops`),
both delays, the same margins. A corner's plant is the configuration with the perturbed values
(:func:`perturb`) through the plant builders of :mod:`amb_codegen.model`, so anything those
model is perturbed too. A parameter that does not enter a mode's plant (the dead actuator's
k_i) is not varied for that mode: its corners would repeat.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config, VerifyConfig
from amb_codegen.design import Design, ModeSchedule
from amb_codegen.model import continuous_plant
from amb_codegen.verify import REAL_POLE, Critical, Pole, bands, fmt_bands, pole_metrics, pole_text
from amb_codegen.verify.loops import Loops, eigvals_stacks, loop_matrices, mode_loops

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
    nominal = continuous_plant(cfg, mode)
    out = []
    for name, (tol, _) in PARAMETERS.items():
        t = tol(cfg)
        if t > 0.0 and not _same_plant(continuous_plant(perturb(cfg, {name: t}), mode), nominal):
            out.append((name, t))
    return tuple(out)


def corners(cfg: Config, mode: str) -> tuple[Corner, ...]:
    """The nominal point, then every corner of the tolerance box of ``mode`` (2^k)."""
    params = varied(cfg, mode)
    out = [Corner(tuple((n, 0.0) for n, _ in params), cfg)]
    for signs in itertools.product((-1.0, 1.0), repeat=len(params)):
        errors = tuple((n, s * t) for (n, t), s in zip(params, signs, strict=True))
        out.append(Corner(errors, perturb(cfg, dict(errors))))
    return tuple(out)


def corner_loops(
    cfg: Config, sched: ModeSchedule, extra: Sequence[float], box: Sequence[Corner]
) -> list[Loops]:
    """The loops of :func:`~amb_codegen.verify.loops.mode_loops` at every corner of ``box``:
    ``sched``'s gain sets in force on the plant of the corner's rotor."""
    return [mode_loops(c.cfg, sched, extra) for c in box]


def margin(decay: Array, damping: Array, v: VerifyConfig) -> Array:
    """The verification's two margins on one scale: ``min(decay / decay_min, damping /
    damping_min)``, >= 1 exactly where both are met (a zero minimum counts only the sign)."""

    def ratio(x: Array, lo: float) -> Array:
        if lo > 0.0:
            return np.asarray(x / lo, dtype=np.float64)
        return np.where(x >= 0.0, np.inf, -np.inf)

    return np.minimum(ratio(decay, v.decay_rate_min), ratio(damping, v.damping_min))


@dataclass(frozen=True)
class Judged:
    """Per loop of each (loops, delay) item: the slowest decay and least damping of its poles,
    their normalized :func:`margin` and the poles."""

    decay: list[Array]
    damping: list[Array]
    score: list[Array]
    z: list[NDArray[np.complex128]]


def judge(items: Sequence[tuple[Loops, int]], cfg: Config) -> Judged:
    """Close every loop of every ``(loops, delay)`` item and judge it; one eigenvalue call per
    matrix size for all of them. Loops without finite gains score ``-inf``."""
    zs = eigvals_stacks([loop_matrices(lp, cfg.Ts, d) for lp, d in items])
    dec, dam, score = [], [], []
    for (lp, _), z in zip(items, zs, strict=True):
        decay, damping, _ = pole_metrics(z, cfg.Ts)
        d, m = decay.min(axis=1), damping.min(axis=1)
        s = margin(d, m, cfg.verify)
        dec.append(np.where(lp.finite, d, -np.inf))
        dam.append(np.where(lp.finite, m, -np.inf))
        score.append(np.where(lp.finite, s, -np.inf))
    return Judged(dec, dam, score, zs)


@dataclass(frozen=True)
class CornerVerification:
    """Verdict for one mode at the nominal point and every corner of its tolerance box.

    ``worst`` is the pole of the smallest :func:`margin` (the one that names a failure) and
    ``worst_corner`` its corner; ``slowest`` the slowest-decaying pole and ``least_damped`` the
    least damped one, each with its corner; ``bands`` the speeds failing at some corner.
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
    cfg: Config, sched: ModeSchedule, critical: Sequence[Critical] = ()
) -> CornerVerification:
    """Close the implemented loop of one mode at every corner and judge it (module docstring)."""
    box = corners(cfg, sched.name)
    extra = [c.speed_rad_s for c in critical]
    delays = tuple(sorted({0, cfg.verify.delay_periods}))
    loops = corner_loops(cfg, sched, extra, box)
    items = [(lp, d) for lp in loops for d in delays]
    J = judge(items, cfg)
    grid = loops[0].grid
    bad = np.zeros(grid.size, dtype=bool)
    for (lp, _), s in zip(items, J.score, strict=True):
        np.logical_or.at(bad, lp.rows, s < 1.0)

    def pick(values: list[Array], by: str) -> tuple[Pole | None, Corner | None]:
        k = int(np.argmin([v.min() for v in values]))
        if not np.isfinite(values[k].min()) or not loops[k // len(delays)].finite.any():
            return None, None
        row = int(np.argmin(values[k]))
        lp, d = items[k]
        return _pole_at(lp, d, J.z[k], row, cfg, by), box[k // len(delays)]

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
    )
    if out.passed:
        return out
    return replace(out, summary=_summary(cfg, out), details=_details(cfg, out))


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


#: What to change when a mode fails at a corner.
CORNER_REMEDY = (
    "may help: anisotropy of the dead bearing (see `amb-codegen analyze`), smaller "
    "[tolerance] errors (measure the rotor), or relaxed verify.decay_rate_min / "
    "verify.damping_min"
)


def _details(cfg: Config, m: CornerVerification) -> tuple[str, ...]:
    v = cfg.verify
    out = []
    if m.worst is not None:
        out.append(
            f"worst pole: {pole_text(m.worst)} (decay min {v.decay_rate_min:g}, damping min "
            f"{v.damping_min:g})"
        )
    out.append(f"at the corner: {m.worst_corner.label if m.worst_corner else '-'}")
    out.append(f"remedy: {CORNER_REMEDY}")
    return tuple(out)


def verify_corners(
    cfg: Config, design: Design, critical: Mapping[str, Sequence[Critical]] | None = None
) -> dict[str, CornerVerification]:
    """:func:`verify_mode_corners` of every mode of ``design``."""
    crit = critical or {}
    return {n: verify_mode_corners(cfg, ms, crit.get(n, ())) for n, ms in design.modes.items()}
