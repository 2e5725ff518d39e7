"""The paper's closed forms and the physics of one unreachable point.

* eq. (20) at standstill (:func:`standstill_conditions`) and the closed forms of eqs. (29) and (34)
  (:func:`closed_form_check`);
* the node of the unreachable mode's shape (eq. 35, :func:`mode_node`);
* the remedy trials (anisotropy of either bearing, the COG between the bearings), re-scanned
  with the PBH margin (:func:`remedy_trials`), and the cause and remedy in words
  (:func:`cause_text`, :func:`remedy_text`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from amb_codegen.analysis.pbh import (
    MERGE_RAD_S,
    ScanPoint,
    Spectrum,
    pbh_margin,
    pbh_problem,
    refine_minimum,
    scan_grid,
    state_scales,
)
from amb_codegen.analysis.results import RANK_TOL, ClosedForm, RemedyTrial, StandstillConditions
from amb_codegen.config import Config
from amb_codegen.model import MODES, continuous_plant

#: Points of the local re-scan used to test a remedy (anisotropy) around an unreachable speed.
REMEDY_GRID_POINTS = 101

#: Half-width of that re-scan as a fraction of speed.max: the perturbed minimum moves by a few
#: rad/s for a few per cent of anisotropy (the default's 20 % moves it by ~30 rad/s).
REMEDY_WINDOW = 0.1

#: Grid points of the full-range re-scan of the "COG between the bearings" remedy.
COG_GRID_POINTS = 250

#: Relative anisotropy applied to one bearing (its stiffer direction, x when isotropic) to test
#: which bearing's anisotropy restores reachability.
ANISOTROPY_STEP = 0.05

#: Relative tolerance of the equalities of eq. (20) (a = b, a = -Ie/(b m), c = d). The margin
#: scales with the relative violation, so 1e-9 is consistent with RANK_TOL.
EQ20_RTOL = 1e-9

#: A mode node counts as "at" a bearing when within this fraction of the rotor length L.
NODE_RTOL = 1e-3


# ---------------------------------------------------------------------------------------------
# Closed forms (eqs. 20, 29, 34)
# ---------------------------------------------------------------------------------------------
def _positions(cfg: Config, mode: str) -> tuple[float, float, float, str]:
    """Working position w, dead position d, dead bearing's kx (x) and the dead bearing's name."""
    a, b = cfg.bearing_a.position, cfg.bearing_b.position
    if mode == "fault_A":
        return b, a, cfg.bearing_a.kx[0], "A"
    return a, b, cfg.bearing_b.kx[0], "B"


def _close(x: float, y: float, rtol: float) -> bool:
    return abs(x - y) <= rtol * max(abs(x), abs(y))


def standstill_conditions(
    cfg: Config, mode: str, reach0: float, obs0: float
) -> StandstillConditions:
    a, b = cfg.bearing_a.position, cfg.bearing_b.position
    ab = _close(a, b, EQ20_RTOL)
    cd = _close(cfg.sensor_a, cfg.sensor_b, EQ20_RTOL)
    node: bool | None = None
    dead: float | None = None
    rhs: float | None = None
    if mode != "normal":
        w, d, _, _ = _positions(cfg, mode)
        dead = d
        if w != 0.0:
            rhs = -cfg.rotor.Ie / (w * cfg.rotor.mass)
            node = _close(d, rhs, EQ20_RTOL)
        else:
            node = False
    return StandstillConditions(
        a_equals_b=ab,
        node_condition=node,
        dead_position_m=dead,
        node_condition_position_m=rhs,
        c_equals_d=cd,
        reachable_by_eq20=not (ab or bool(node)),
        observable_by_eq20=not cd,
        reach_margin=reach0,
        obs_margin=obs0,
    )


def closed_form_check(cfg: Config, mode: str) -> ClosedForm | None:
    if mode == "normal":
        return None
    w, d, kd, dead = _positions(cfg, mode)
    kx = cfg.bearing_a.kx if dead == "A" else cfg.bearing_b.kx
    between = w * (d - w) > 0.0
    if kx[0] != kx[1] or w == 0.0 or kd == 0.0:
        return ClosedForm(False, between, None, False, None, None)
    m, Ie, Ip = cfg.rotor.mass, cfg.rotor.Ie, cfg.rotor.Ip
    rad29 = w * kd * m * (d - w)
    speed: float | None = None
    if _close(Ie, -w * m * d, EQ20_RTOL):
        speed = 0.0
    elif rad29 > 0.0:
        speed = abs((Ie + w * m * d) * math.sqrt(rad29) / (Ip * w * m))
    if speed is None:  # eq. 34 describes the unreachable mode only: none without eq. 29
        return ClosedForm(True, between, None, False, None, None)
    rad34 = -w * m * kd * (d - w)
    root = math.sqrt(abs(rad34)) / abs(w * m)
    lam34 = complex(0.0, root) if rad34 < 0.0 else complex(root, 0.0)
    return ClosedForm(True, between, speed, speed <= cfg.speed_max, lam34.imag, lam34)


# ---------------------------------------------------------------------------------------------
# Cause and remedy of one unreachable point
# ---------------------------------------------------------------------------------------------
def mode_node(cfg: Config, mode: str, p: ScanPoint) -> float | None:
    """Node of the x-z shape of the right eigenvector at ``p.lam`` (None if not a real node)."""
    plant = continuous_plant(cfg, mode)
    lam, V = np.linalg.eig(plant.A(p.speed))
    v = V[:4, int(np.argmin(np.abs(lam - p.lam)))]
    beta, xs, alpha, ys = v
    scale = max(abs(cfg.bearing_a.position), abs(cfg.bearing_b.position), 1e-12)
    # use the plane with the larger tilt; both give the same node for a circular whirl
    tilt, shift = (beta, xs) if abs(beta) >= abs(alpha) else (alpha, ys)
    if abs(tilt) * scale <= 1e-9 * abs(shift):
        return None  # pure translation: no node
    z0 = complex(-shift / tilt)
    if abs(z0.imag) > NODE_RTOL * max(scale, abs(z0.real)):
        return None  # travelling shape, no fixed node
    return z0.real


def kx_step(
    cfg: Config, which: str, fraction: float = ANISOTROPY_STEP
) -> tuple[Config, float, str]:
    """Bearing ``which`` made (more) anisotropic by ``fraction`` (default ANISOTROPY_STEP).

    The stiffer direction (x when isotropic) is raised, so that an anisotropic bearing never
    becomes isotropic; the step is relative to the bearing's own stiffness (to the other
    bearing's when it has none). Returns the changed configuration, the step [N/m] and the
    raised direction.
    """
    brg = cfg.bearing_a if which == "A" else cfg.bearing_b
    ref = max(brg.kx) or max(*cfg.bearing_a.kx, *cfg.bearing_b.kx) or 1.0
    step = fraction * ref
    if brg.kx[0] >= brg.kx[1]:
        new, axis = replace(brg, kx=(brg.kx[0] + step, brg.kx[1])), "x"
    else:
        new, axis = replace(brg, kx=(brg.kx[0], brg.kx[1] + step)), "y"
    changed = replace(cfg, bearing_a=new) if which == "A" else replace(cfg, bearing_b=new)
    return changed, step, axis


def _cog_between(cfg: Config) -> tuple[Config, float]:
    """The same rotor with the COG midway between the bearings (inertia kept)."""
    shift = -(cfg.bearing_a.position + cfg.bearing_b.position) / 2.0
    return (
        replace(
            cfg,
            bearing_a=replace(cfg.bearing_a, position=cfg.bearing_a.position + shift),
            bearing_b=replace(cfg.bearing_b, position=cfg.bearing_b.position + shift),
            sensor_a=cfg.sensor_a + shift,
            sensor_b=cfg.sensor_b + shift,
        ),
        shift,
    )


def _window_min(cfg: Config, mode: str, lo: float, hi: float, n: int) -> ScanPoint:
    L, w0 = state_scales(cfg)
    prob = pbh_problem(cfg, mode, "reach", L, w0)
    spec = Spectrum(prob.As0, prob.As1, scan_grid(lo, hi, n))
    return refine_minimum(prob, spec).minimum()


def _fmt_kx(kx: tuple[float, float]) -> str:
    return f"[{kx[0]:.0f}, {kx[1]:.0f}] N/m"


def remedy_trials(cfg: Config, mode: str, start: float, end: float) -> tuple[RemedyTrial, ...]:
    half = REMEDY_WINDOW * cfg.speed_max
    lo, hi = max(0.0, start - half), min(cfg.speed_max, end + half)
    out: list[RemedyTrial] = []
    for which in ("A", "B"):
        c2, step, axis = kx_step(cfg, which)
        kx = c2.bearing_a.kx if which == "A" else c2.bearing_b.kx
        p = _window_min(c2, mode, lo, hi, REMEDY_GRID_POINTS)
        desc = (
            f"kx_{which} = {_fmt_kx(kx)} ({axis} raised by {step:.0f} N/m, "
            f"{100 * ANISOTROPY_STEP:.0f} %), smallest margin within {lo:.1f} ... {hi:.1f} rad/s"
        )
        out.append(RemedyTrial(f"anisotropy_{which}", desc, pbh_margin(p), p.margin >= RANK_TOL))
    c3, shift = _cog_between(cfg)
    p = _window_min(c3, mode, 0.0, cfg.speed_max, COG_GRID_POINTS)
    desc = (
        f"COG midway between the bearings (every position shifted by {1e3 * shift:+.2f} mm, "
        f"a = {1e3 * c3.bearing_a.position:.2f} mm, b = {1e3 * c3.bearing_b.position:.2f} mm, "
        f"inertia kept), smallest margin over 0 ... {cfg.speed_max:.1f} rad/s"
    )
    out.append(RemedyTrial("cog_between", desc, pbh_margin(p), p.margin >= RANK_TOL))
    return tuple(out)


def _describe(lam: complex) -> str:
    """'163.62 rad/s (26.04 Hz) whirl mode' or 'real mode (lambda = +-311.1 1/s)'."""
    freq = abs(lam.imag)
    if freq > 1e-6 * max(abs(lam), 1.0):
        return f"{freq:.2f} rad/s ({freq / (2 * math.pi):.2f} Hz) whirl mode"
    return f"real mode (lambda = {lam.real:+.1f} 1/s)"


def cause_text(
    cfg: Config,
    mode: str,
    p: ScanPoint,
    node: float | None,
    at_working: bool,
    start: float,
    until: float | None,
) -> str:
    working = MODES[mode].working
    what = _describe(p.lam)
    where = f"at {p.speed:.2f} rad/s" if until is None else f"from {start:.2f} to {until:.2f} rad/s"
    if mode == "normal":
        return f"The {what} {where} is orthogonal to every actuator direction."
    dead = "A" if working == "B" else "B"
    wpos = cfg.bearing_b.position if working == "B" else cfg.bearing_a.position
    kx_dead = cfg.bearing_a.kx if dead == "A" else cfg.bearing_b.kx
    if until is not None:
        lead = f"{where[0].upper()}{where[1:]} the {what} has a shape"
    elif p.speed < MERGE_RAD_S:
        lead = f"At standstill the {what} has a shape"
    else:
        lead = f"At {p.speed:.2f} rad/s the gyroscopic coupling gives the {what} a shape"
    if node is None:
        return f"{lead} that is orthogonal to bearing {working}'s force directions."
    if not at_working:
        return (
            f"{lead} (node at z = {1e3 * node:.2f} mm) that is orthogonal to bearing "
            f"{working}'s force directions."
        )
    head = (
        f"{lead} whose node lies at z = {1e3 * node:.2f} mm, at the working bearing {working} "
        f"(z = {1e3 * wpos:.2f} mm). Bearing {working}'s forces act at the node: they do no "
        f"work on the mode and cannot move it."
    )
    if p.lam == 0 and min(kx_dead) == 0.0:
        return (
            f"{head} The dead bearing {dead} has no stiffness in one direction "
            f"(kx_{dead} = {_fmt_kx(kx_dead)}), so the tilt about bearing {working} is a free "
            f"rigid-body motion (lambda = 0) at every speed."
        )
    sets = "frequency" if abs(p.lam.imag) > 1e-6 * max(abs(p.lam), 1.0) else "rate"
    return (
        f"{lead} whose node lies at z = {1e3 * node:.2f} mm, at the working bearing {working} "
        f"(z = {1e3 * wpos:.2f} mm). Bearing {working}'s forces act at the node: they do no "
        f"work on the mode and cannot move it. Its own stiffness acts at the node too, so the "
        f"mode is a free motion of the rotor on the dead bearing {dead}'s negative stiffness "
        f"(kx_{dead} = {_fmt_kx(kx_dead)}), which sets its {sets}."
    )


def remedy_text(
    cfg: Config,
    mode: str,
    trials: tuple[RemedyTrial, ...],
    bearings: tuple[str, ...],
    cf: ClosedForm | None,
) -> str:
    if mode == "normal":
        return "Check the actuator geometry (a != b)."
    working = MODES[mode].working
    dead = "A" if working == "B" else "B"
    by = {t.change: t for t in trials}
    parts: list[str] = []
    kx_dead = cfg.bearing_a.kx if dead == "A" else cfg.bearing_b.kx
    # without stiffness in the dead bearing, anisotropy cannot apply: only bias flux helps
    for which in () if min(kx_dead) == 0.0 else (dead, working):
        t = by[f"anisotropy_{which}"]
        role = "dead" if which == dead else "working"
        if t.restores:
            parts.append(
                f"Make the {role} bearing {which} anisotropic: with {t.description} rises to "
                f"{t.margin.value:.2g} (reachable)."
            )
        else:
            why = f", because bearing {which} acts at the node" if which == working else ""
            parts.append(
                f"Anisotropy of the {role} bearing {which} does not help: with {t.description} "
                f"stays {t.margin.value:.2g} (unreachable at {t.margin.speed_rad_s:.2f} rad/s)"
                f"{why}."
            )
    t = by["cog_between"]
    if t.restores:
        lead = "Or move" if bearings else "Move"
        parts.append(
            f"{lead} the COG between the bearings: with the {t.description} is "
            f"{t.margin.value:.2g} (reachable everywhere)."
        )
    else:
        parts.append(
            f"Moving the COG between the bearings does not help: with the {t.description} is "
            f"{t.margin.value:.2g} at {t.margin.speed_rad_s:.2f} rad/s."
        )
    w, d, _, _ = _positions(cfg, mode)
    wn, dn = working.lower(), dead.lower()
    if cf is not None and cf.applies and cf.working_between and cf.eq29_speed_rad_s:
        parts.append(
            f"(Eq. 29 has a real root only while the working bearing {working} lies between the "
            f"COG and the dead bearing {dead}: here {wn} = {1e3 * w:.2f} mm, "
            f"{dn} = {1e3 * d:.2f} mm.)"
        )
    if w != 0.0 and _close(d, -cfg.rotor.Ie / (w * cfg.rotor.mass), EQ20_RTOL):
        parts.append(
            f"At standstill eq. 20 holds ({dn} = -Ie/({wn} m) = {1e3 * d:.2f} mm): any change of "
            f"a, b, m or Ie that breaks the equality restores reachability at rest; anisotropy "
            f"cannot, because the x-z and y-z planes are decoupled at rest."
        )
    elif not bearings and not t.restores:
        if min(kx_dead) == 0.0:
            parts.append(
                f"The dead bearing {dead} needs a negative stiffness (bias flux) in both "
                f"directions (kx_{dead} = {_fmt_kx(kx_dead)} now): without it the tilt about "
                f"bearing {working} cannot be reached at any speed."
            )
        else:
            parts.append("Change the bearing geometry: none of these trials restores reachability.")
    if bearings or t.restores:
        parts.append(
            "These changes restore reachability only; `design` and `build` check which change "
            "also meets the verification margins."
        )
    return " ".join(parts)
