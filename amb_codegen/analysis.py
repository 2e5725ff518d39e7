"""Analysis stage: reachability and observability of every mode over the speed range.

Implements the 2020 paper's Sections IV-V (eqs. 16-35) numerically, so that anisotropic
bearings and any geometry are covered, and cross-checks the closed forms where they apply:

* eq. (20): the standstill conditions ``a = b``, ``a = -I_e/(b m)`` (fault_A; the mirror
  ``b = -I_e/(a m)`` for fault_B) and ``c = d``;
* eq. (29): the speed ``Omega_uc`` at which an underactuated rotor with an *isotropic* dead
  bearing loses reachability, real only while the working bearing lies between the centre of
  gravity (COG) and the dead bearing;
* eq. (34): the frequency of the unreachable mode, set by the dead bearing's negative stiffness;
* eq. (35): the unreachable mode is a circular whirl whose node lies at the working bearing.

Numerics
--------
Reachability and observability are measured by the Popov-Belevitch-Hautus (PBH) test at every
eigenvalue ``lambda`` of ``A(Omega)``: the margin is the smallest singular value of
``[A - lambda I, B]`` (resp. ``[A - lambda I; C]``) of a *scaled* plant. The raw plant mixes
entries of order 1e4 (stiffness / mass) with order 1 (the identity block), so the state is
scaled by ``S = diag(L, 1, L, 1, L/w0, 1/w0, L/w0, 1/w0)`` (``L`` the largest |axial position|,
``w0`` the largest |eigenvalue| of ``A(0)``): ``A_s = S A S^-1 / w0`` is dimensionless with
entries of order one, and the columns of ``S B`` (rows of ``C S^-1``) are normalized to unit
length. The margin is then a dimensionless distance to the nearest rank drop.

The speeds of lost reachability are found without a closed form: the margin is evaluated on a
grid over ``[0, speed.max]`` (both ends included, batched eigenvalue problems), every local
minimum is refined with a bounded scalar minimization, and a refined margin below
:data:`RANK_TOL` is a rank drop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from .config import Config
from .model import MODE_NAMES, MODES, continuous_plant

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
Kind = Literal["reach", "obs"]

#: Refined PBH margin below which a mode counts as unreachable (unobservable). At a true rank
#: drop the refined margin is round-off, ~1e-13 (the scaled matrices have entries of order one);
#: a weakly anisotropic rotor (a few per cent) keeps margins of order 1e-3 to 1e-2. 1e-8 sits
#: well between the two (the refinement uses the exact SVD, resolving ~1e-15).
RANK_TOL = 1e-8

#: Grid points over [0, speed.max] for the scan (both ends included). The margin dips around a
#: rank drop over several rad/s, far wider than the ~0.5 rad/s spacing of the default.
GRID_POINTS = 2000

#: Points of the local re-scan used to test a remedy (anisotropy) around an unreachable speed.
REMEDY_GRID_POINTS = 201

#: Half-width of that re-scan as a fraction of speed.max: the perturbed minimum moves by a few
#: rad/s for a few per cent of anisotropy (the default's 20 % moves it by ~30 rad/s).
REMEDY_WINDOW = 0.1

#: Grid points of the full-range re-scan of the "COG between the bearings" remedy.
COG_GRID_POINTS = 500

#: Relative anisotropy applied to one bearing (x direction) to test which bearing's anisotropy
#: restores reachability.
ANISOTROPY_STEP = 0.05

#: Absolute tolerance of the refinement, relative to speed.max. Near a rank drop the margin
#: grows like ~1e-3 per rad/s, so the refined point must be within ~1e-6 rad/s to push the margin
#: below RANK_TOL; 1e-9 * 1047 rad/s ~ 1e-6 rad/s (float64 resolves ~1e-13 rad/s there).
REFINE_XATOL_REL = 1e-9

#: Most grid minima refined per scan (the lowest first); a smooth margin has a handful.
MAX_CANDIDATES = 64

#: Refined minima closer than this are one and the same point (the contract's 0.1 rad/s).
MERGE_RAD_S = 0.1

#: Relative tolerance of the equalities of eq. (20) (a = b, a = -Ie/(b m), c = d). The margin
#: scales with the relative violation, so 1e-9 is consistent with RANK_TOL.
EQ20_RTOL = 1e-9

#: A mode node counts as "at" a bearing when within this fraction of the rotor length L.
NODE_RTOL = 1e-3


# ---------------------------------------------------------------------------------------------
# Result dataclasses
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Margin:
    """A PBH margin and where it occurs.

    Attributes
    ----------
    value : float
        Smallest singular value of the scaled PBH matrix (dimensionless, 0 = rank drop).
    speed_rad_s : float
        Rotor speed Omega [rad/s].
    eigenvalue : complex
        The eigenvalue of ``A(Omega)`` at which it occurs [1/s].
    """

    value: float
    speed_rad_s: float
    eigenvalue: complex

    @property
    def mode_rad_s(self) -> float:
        """Angular frequency |Im lambda| of that eigenvalue [rad/s]."""
        return abs(self.eigenvalue.imag)


@dataclass(frozen=True)
class RemedyTrial:
    """The margin near an unreachable speed after one trial change of the configuration.

    Attributes
    ----------
    change : str
        ``"anisotropy_A"``, ``"anisotropy_B"`` or ``"cog_between"``.
    description : str
        The changed values, in words.
    margin : Margin
        Smallest margin found after the change (near the speed, or over the whole range for
        ``cog_between``).
    restores : bool
        ``margin.value >= RANK_TOL``.
    """

    change: str
    description: str
    margin: Margin
    restores: bool


@dataclass(frozen=True)
class Unreachable:
    """One speed at which a mode's plant ``(A(Omega), B)`` loses reachability.

    Attributes
    ----------
    speed_rad_s : float
        Omega of the rank drop [rad/s] (refined to ~1e-6 rad/s).
    mode_rad_s : float
        |Im lambda| of the unreachable eigenvalue [rad/s].
    node_position_m : float or None
        Axial position (from the COG) of the node of the unreachable mode's x-z shape
        ``x(z) = x_s + z beta`` (right eigenvector); None if the shape has no real node.
    cause : str
        The physical cause, in words.
    remedy : str
        What restores reachability, with the numbers that show it.
    eq29_speed_rad_s : float or None
        Closed-form speed of eq. (29) where it applies (isotropic dead bearing, real root).
    eq34_mode_rad_s : float or None
        Closed-form |Im lambda| of eq. (34) where it applies (isotropic dead bearing).
    margin : float
        The refined PBH margin at the point.
    eigenvalue : complex
        The unreachable eigenvalue [1/s].
    node_at_working_bearing : bool
        The node lies at the working bearing (within NODE_RTOL * L).
    stabilizable : bool
        The unreachable eigenvalue lies strictly in the left half plane (it never does for the
        undamped model: the unreachable whirl is marginally stable, eq. 33).
    remedy_bearings : tuple of str
        Bearings whose anisotropy (ANISOTROPY_STEP in x) restores reachability.
    trials : tuple of RemedyTrial
        The trial changes behind ``remedy``.
    """

    speed_rad_s: float
    mode_rad_s: float
    node_position_m: float | None
    cause: str
    remedy: str
    eq29_speed_rad_s: float | None
    eq34_mode_rad_s: float | None
    margin: float = 0.0
    eigenvalue: complex = 0j
    node_at_working_bearing: bool = False
    stabilizable: bool = False
    remedy_bearings: tuple[str, ...] = ()
    trials: tuple[RemedyTrial, ...] = ()


@dataclass(frozen=True)
class StandstillConditions:
    """The closed-form conditions of eq. (20) at Omega = 0 for one mode.

    For a fault mode the node condition is ``dead = -I_e / (working m)`` (fault_A:
    ``a = -I_e/(b m)``; fault_B: ``b = -I_e/(a m)``); the normal mode has none.

    Attributes
    ----------
    a_equals_b : bool
        Both actuators at the same place (unreachable; the configuration rejects it).
    node_condition : bool or None
        The rigid-body mode with its node at the working bearing is an eigenmode (unreachable).
    dead_position_m : float or None
        Position of the dead bearing (a or b).
    node_condition_position_m : float or None
        ``-I_e / (w m)``, w the working bearing's position; None if w = 0.
    c_equals_d : bool
        Both sensors at the same place (unobservable; the configuration rejects it).
    reachable_by_eq20 : bool
        Neither reachability condition of eq. (20) holds.
    observable_by_eq20 : bool
        ``c != d``.
    reach_margin : float
        Numerical PBH reachability margin at Omega = 0.
    obs_margin : float
        Numerical PBH observability margin at Omega = 0.
    """

    a_equals_b: bool
    node_condition: bool | None
    dead_position_m: float | None
    node_condition_position_m: float | None
    c_equals_d: bool
    reachable_by_eq20: bool
    observable_by_eq20: bool
    reach_margin: float
    obs_margin: float

    @property
    def reachable(self) -> bool:
        """Numerically reachable at standstill."""
        return self.reach_margin >= RANK_TOL

    @property
    def observable(self) -> bool:
        """Numerically observable at standstill."""
        return self.obs_margin >= RANK_TOL


@dataclass(frozen=True)
class ClosedForm:
    """Eqs. (29) and (34) for a fault mode (dead bearing d, working bearing w).

    Attributes
    ----------
    applies : bool
        The dead bearing is isotropic (the closed forms assume it).
    working_between : bool
        The working bearing lies strictly between the COG and the dead bearing,
        ``w (d - w) > 0``: only then eq. (29) has a real root.
    eq29_speed_rad_s : float or None
        ``|Omega_uc|`` of eq. (29); 0 when eq. (20) holds; None when imaginary or not
        applicable.
    eq29_in_range : bool
        ``eq29_speed_rad_s`` lies within [0, speed.max].
    eq34_mode_rad_s : float or None
        ``|Im lambda|`` of eq. (34) (0 when lambda is real); None when not applicable.
    """

    applies: bool
    working_between: bool
    eq29_speed_rad_s: float | None
    eq29_in_range: bool
    eq34_mode_rad_s: float | None


@dataclass(frozen=True)
class ModeAnalysis:
    """Reachability and observability of one mode over [0, speed.max].

    Attributes
    ----------
    mode : str
        ``normal``, ``fault_A`` or ``fault_B``.
    working_bearing : str
        ``"AB"``, ``"B"`` or ``"A"``.
    dead_bearing : str or None
        ``"A"``, ``"B"`` or None (normal).
    unreachable : tuple of Unreachable
        Every speed of lost reachability, ascending.
    observable : bool
        Observable over the whole range.
    min_reachability : Margin
        Smallest reachability margin over the range.
    min_observability : Margin
        Smallest observability margin over the range.
    unobservable_speeds_rad_s : tuple of float
        Speeds of lost observability (empty whenever c != d).
    standstill : StandstillConditions
        Eq. (20) for this mode.
    closed_form : ClosedForm or None
        Eqs. (29), (34) for a fault mode; None for normal.
    """

    mode: str
    working_bearing: str
    dead_bearing: str | None
    unreachable: tuple[Unreachable, ...]
    observable: bool
    min_reachability: Margin
    min_observability: Margin
    unobservable_speeds_rad_s: tuple[float, ...]
    standstill: StandstillConditions
    closed_form: ClosedForm | None

    @property
    def reachable(self) -> bool:
        """Reachable at every speed of the range."""
        return not self.unreachable


@dataclass(frozen=True)
class Analysis:
    """The analysis of every mode.

    Attributes
    ----------
    modes : dict of str to ModeAnalysis
        Keys ``normal``, ``fault_A``, ``fault_B``.
    speed_max_rad_s : float
        Top of the analysed range.
    source : str
        Configuration file name.
    length_scale_m : float
        ``L`` of the state scaling.
    frequency_scale_rad_s : float
        ``w0`` of the state scaling.
    grid_points : int
        Points of the speed scan.
    tolerance : float
        :data:`RANK_TOL`.
    """

    modes: dict[str, ModeAnalysis]
    speed_max_rad_s: float
    source: str
    length_scale_m: float
    frequency_scale_rad_s: float
    grid_points: int = GRID_POINTS
    tolerance: float = RANK_TOL


# ---------------------------------------------------------------------------------------------
# Scaled PBH problem
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Problem:
    """A scaled PBH test: ``A_s(Omega) = As0 + Omega As1`` and the normalized B_s or C_s."""

    As0: Array
    As1: Array
    X: Array
    kind: Kind
    w0: float

    def A(self, speeds: Array) -> Array:
        return self.As0[None] + speeds[:, None, None] * self.As1[None]

    def gram_margins(self, A: Array, lam: CArray) -> tuple[Array, CArray]:
        """Grid margins via the Gram matrix (one Hermitian 8x8 eigenproblem per eigenvalue).

        Resolution ~sqrt(eps), enough to locate minima; conjugate eigenvalues share a margin
        (A and X are real), so only Im(lambda) >= 0 is evaluated.
        """
        n = A.shape[-1]
        si, ei = np.nonzero(lam.imag >= 0.0)
        Ak = A[si]
        lk = lam[si, ei][:, None, None]
        eye = np.eye(n)
        if self.kind == "reach":
            # (A - l I)(A - l I)^H + X X^T
            base = Ak @ np.swapaxes(Ak, -1, -2) + self.X @ self.X.T
            gram = base - np.conj(lk) * Ak - lk * np.swapaxes(Ak, -1, -2)
        else:
            # (A - l I)^H (A - l I) + X^T X
            base = np.swapaxes(Ak, -1, -2) @ Ak + self.X.T @ self.X
            gram = base - lk * np.swapaxes(Ak, -1, -2) - np.conj(lk) * Ak
        gram = gram + (np.abs(lk) ** 2) * eye
        low = np.linalg.eigvalsh(gram)[:, 0]
        per = np.full(lam.shape, np.inf)
        per[si, ei] = np.sqrt(np.maximum(low, 0.0))
        k = np.argmin(per, axis=1)
        rows = np.arange(lam.shape[0])
        return per[rows, k], lam[rows, k]

    def exact(self, speed: float) -> tuple[float, complex]:
        """Exact (SVD) margin and its eigenvalue (scaled) at one speed."""
        A = self.As0 + speed * self.As1
        n = A.shape[0]
        lam = np.linalg.eigvals(A)
        P = A[None] - lam[:, None, None] * np.eye(n)[None]
        Xb = np.broadcast_to(self.X, (lam.size, *self.X.shape))
        M = np.concatenate([P, Xb], axis=2 if self.kind == "reach" else 1)
        sv = np.linalg.svd(M, compute_uv=False)[:, -1]
        k = int(np.argmin(sv))
        return float(sv[k]), complex(lam[k])


def _scales(cfg: Config) -> tuple[float, float]:
    """Length scale L [m] and frequency scale w0 [rad/s] of the state scaling."""
    L = max(
        abs(cfg.bearing_a.position),
        abs(cfg.bearing_b.position),
        abs(cfg.sensor_a),
        abs(cfg.sensor_b),
    )
    plant = continuous_plant(cfg, "normal")
    w0 = float(np.max(np.abs(np.linalg.eigvals(plant.A0))))
    if w0 <= 0.0:  # no negative stiffness at all: fall back to the gyroscopic scale
        w0 = float(np.max(np.abs(np.linalg.eigvals(plant.A(cfg.speed_max)))))
    return L, (w0 if w0 > 0.0 else 1.0)


def _problem(cfg: Config, mode: str, kind: Kind, L: float, w0: float) -> _Problem:
    plant = continuous_plant(cfg, mode)
    s = np.array([L, 1.0, L, 1.0, L / w0, 1.0 / w0, L / w0, 1.0 / w0])
    As0 = s[:, None] * plant.A0 / s[None, :] / w0
    As1 = s[:, None] * plant.A1 / s[None, :] / w0
    if kind == "reach":
        X = s[:, None] * plant.B
        X = X / np.linalg.norm(X, axis=0, keepdims=True)
    else:
        X = plant.C / s[None, :]
        X = X / np.linalg.norm(X, axis=1, keepdims=True)
    return _Problem(As0=As0, As1=As1, X=X, kind=kind, w0=w0)


@dataclass(frozen=True)
class _Point:
    speed: float
    margin: float
    lam: complex  # unscaled [1/s]


def _grid(lo: float, hi: float, n: int) -> Array:
    return np.linspace(lo, hi, n) if hi > lo else np.array([lo])


def _search(prob: _Problem, speeds: Array, speed_max: float) -> list[_Point]:
    """Refined local minima of the margin over ``speeds`` (ends included), ascending speed."""
    A = prob.A(speeds)
    lam = np.linalg.eigvals(A)
    m, _ = prob.gram_margins(A, lam)
    n = m.size
    if n == 1:
        val, mu = prob.exact(float(speeds[0]))
        return [_Point(float(speeds[0]), val, mu * prob.w0)]
    left = np.concatenate([[np.inf], m[:-1]])
    right = np.concatenate([m[1:], [np.inf]])
    idx = np.nonzero((m <= left) & (m <= right))[0]
    idx = idx[np.argsort(m[idx])][:MAX_CANDIDATES]
    xatol = REFINE_XATOL_REL * max(speed_max, 1.0)
    points: list[_Point] = []
    for i in sorted(int(j) for j in idx):
        c = float(speeds[i])
        lo = float(speeds[max(i - 1, 0)])
        hi = float(speeds[min(i + 1, n - 1)])
        val, mu = prob.exact(c)  # the grid point itself (covers the ends, e.g. Omega = 0)
        best = _Point(c, val, mu * prob.w0)

        def f(t: float, c: float = c) -> float:
            return prob.exact(c + t)[0]

        res: Any = minimize_scalar(
            f, bounds=(lo - c, hi - c), method="bounded", options={"xatol": xatol}
        )
        t = float(res.x)
        if float(res.fun) < best.margin:
            val, mu = prob.exact(c + t)
            best = _Point(c + t, val, mu * prob.w0)
        points.append(best)
    return points


def _min_point(points: list[_Point]) -> _Point:
    return min(points, key=lambda p: p.margin)


def _drops(points: list[_Point]) -> list[_Point]:
    """Points below RANK_TOL, merged within MERGE_RAD_S."""
    low = sorted((p for p in points if p.margin < RANK_TOL), key=lambda p: p.speed)
    merged: list[_Point] = []
    for p in low:
        if merged and p.speed - merged[-1].speed < MERGE_RAD_S:
            if p.margin < merged[-1].margin:
                merged[-1] = p
        else:
            merged.append(p)
    return merged


def _margin(p: _Point) -> Margin:
    return Margin(value=p.margin, speed_rad_s=p.speed, eigenvalue=p.lam)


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


def _standstill(cfg: Config, mode: str, reach0: float, obs0: float) -> StandstillConditions:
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


def _closed_form(cfg: Config, mode: str) -> ClosedForm | None:
    if mode == "normal":
        return None
    w, d, kd, dead = _positions(cfg, mode)
    kx = cfg.bearing_a.kx if dead == "A" else cfg.bearing_b.kx
    between = w * (d - w) > 0.0
    if kx[0] != kx[1] or w == 0.0:
        return ClosedForm(False, between, None, False, None)
    m, Ie, Ip = cfg.rotor.mass, cfg.rotor.Ie, cfg.rotor.Ip
    rad29 = w * kd * m * (d - w)
    speed: float | None = None
    if _close(Ie, -w * m * d, EQ20_RTOL):
        speed = 0.0
    elif rad29 > 0.0:
        speed = abs((Ie + w * m * d) * math.sqrt(rad29) / (Ip * w * m))
    rad34 = -w * m * kd * (d - w)
    eq34 = math.sqrt(-rad34) / abs(w * m) if rad34 < 0.0 else 0.0
    in_range = speed is not None and speed <= cfg.speed_max
    return ClosedForm(True, between, speed, in_range, eq34)


# ---------------------------------------------------------------------------------------------
# Cause and remedy of one unreachable point
# ---------------------------------------------------------------------------------------------
def _node(cfg: Config, mode: str, p: _Point) -> float | None:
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


def _kx_step(cfg: Config, which: str) -> Config:
    brg = cfg.bearing_a if which == "A" else cfg.bearing_b
    ref = max(brg.kx) or max(*cfg.bearing_a.kx, *cfg.bearing_b.kx) or 1.0
    new = replace(brg, kx=(brg.kx[0] + ANISOTROPY_STEP * ref, brg.kx[1]))
    return replace(cfg, bearing_a=new) if which == "A" else replace(cfg, bearing_b=new)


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


def _window_min(cfg: Config, mode: str, lo: float, hi: float, n: int) -> _Point:
    L, w0 = _scales(cfg)
    prob = _problem(cfg, mode, "reach", L, w0)
    return _min_point(_search(prob, _grid(lo, hi, n), cfg.speed_max))


def _fmt_kx(kx: tuple[float, float]) -> str:
    return f"[{kx[0]:.0f}, {kx[1]:.0f}] N/m"


def _trials(cfg: Config, mode: str, speed: float) -> tuple[RemedyTrial, ...]:
    half = REMEDY_WINDOW * cfg.speed_max
    lo, hi = max(0.0, speed - half), min(cfg.speed_max, speed + half)
    out: list[RemedyTrial] = []
    for which in ("A", "B"):
        c2 = _kx_step(cfg, which)
        kx = c2.bearing_a.kx if which == "A" else c2.bearing_b.kx
        p = _window_min(c2, mode, lo, hi, REMEDY_GRID_POINTS)
        desc = (
            f"kx_{which} = {_fmt_kx(kx)} (x raised by {100 * ANISOTROPY_STEP:.0f} %), "
            f"smallest margin within {lo:.1f} ... {hi:.1f} rad/s"
        )
        out.append(RemedyTrial(f"anisotropy_{which}", desc, _margin(p), p.margin >= RANK_TOL))
    c3, shift = _cog_between(cfg)
    p = _window_min(c3, mode, 0.0, cfg.speed_max, COG_GRID_POINTS)
    desc = (
        f"COG midway between the bearings (every position shifted by {1e3 * shift:+.2f} mm, "
        f"a = {1e3 * c3.bearing_a.position:.2f} mm, b = {1e3 * c3.bearing_b.position:.2f} mm, "
        f"inertia kept), smallest margin over 0 ... {cfg.speed_max:.1f} rad/s"
    )
    out.append(RemedyTrial("cog_between", desc, _margin(p), p.margin >= RANK_TOL))
    return tuple(out)


def _unreachable(
    cfg: Config, mode: str, p: _Point, L: float, cf: ClosedForm | None
) -> Unreachable:
    spec = MODES[mode]
    working = spec.working
    wpos = {"A": cfg.bearing_a.position, "B": cfg.bearing_b.position}
    node = _node(cfg, mode, p) if mode != "normal" else None
    at_working = (
        node is not None
        and len(working) == 1
        and abs(node - wpos[working]) <= NODE_RTOL * max(L, 1e-12)
    )
    freq = abs(p.lam.imag)
    kind = f"{freq:.2f} rad/s ({freq / (2 * math.pi):.2f} Hz) whirl" if freq > 1e-6 else "real"
    cause_parts: list[str] = []
    if mode == "normal":
        cause_parts.append(
            f"the {kind} mode at {p.speed:.2f} rad/s is orthogonal to every actuator direction"
        )
    else:
        dead = "A" if working == "B" else "B"
        kx_dead = cfg.bearing_a.kx if dead == "A" else cfg.bearing_b.kx
        if p.speed < MERGE_RAD_S:
            lead = f"At standstill the {kind} mode has a shape"
        else:
            lead = f"At {p.speed:.2f} rad/s the gyroscopic coupling gives the {kind} mode a shape"
        if at_working and node is not None:
            cause_parts.append(
                f"{lead} whose node lies at z = {1e3 * node:.2f} mm, at the working "
                f"bearing {working} (z = {1e3 * wpos[working]:.2f} mm). Bearing {working}'s "
                f"forces act at the node: they do no work on the mode and cannot move it. Its "
                f"own stiffness acts at the node too, so the mode is a free whirl of the rotor on "
                f"the dead bearing {dead}'s negative stiffness (kx_{dead} = {_fmt_kx(kx_dead)}), "
                f"which sets its frequency"
            )
        elif node is not None:
            cause_parts.append(
                f"{lead} (node at z = {1e3 * node:.2f} mm) that is orthogonal to bearing "
                f"{working}'s force directions"
            )
        else:
            cause_parts.append(f"{lead} that is orthogonal to bearing {working}'s force directions")
    if cf is not None and cf.applies:
        checks = []
        if cf.eq29_speed_rad_s is not None:
            checks.append(f"eq. 29 gives {cf.eq29_speed_rad_s:.2f} rad/s")
        if cf.eq34_mode_rad_s is not None:
            checks.append(f"eq. 34 gives {cf.eq34_mode_rad_s:.2f} rad/s")
        if checks:
            cause_parts.append("(" + ", ".join(checks) + ")")
    cause = " ".join(cause_parts) + "."

    trials = _trials(cfg, mode, p.speed) if mode != "normal" else ()
    bearings = tuple(t.change[-1] for t in trials if t.change.startswith("aniso") and t.restores)
    remedy = _remedy_text(cfg, mode, trials, bearings, cf)
    return Unreachable(
        speed_rad_s=p.speed,
        mode_rad_s=freq,
        node_position_m=node,
        cause=cause,
        remedy=remedy,
        eq29_speed_rad_s=cf.eq29_speed_rad_s if cf is not None and cf.applies else None,
        eq34_mode_rad_s=cf.eq34_mode_rad_s if cf is not None and cf.applies else None,
        margin=p.margin,
        eigenvalue=p.lam,
        node_at_working_bearing=at_working,
        stabilizable=p.lam.real < -1e-9 * max(abs(p.lam), 1.0),
        remedy_bearings=bearings,
        trials=trials,
    )


def _remedy_text(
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
    for which in bearings:
        t = by[f"anisotropy_{which}"]
        role = "dead" if which == dead else "working"
        parts.append(
            f"Make the {role} bearing {which} anisotropic: with {t.description} rises to "
            f"{t.margin.value:.2g} (reachable)."
        )
    for which in ("A", "B"):
        t = by[f"anisotropy_{which}"]
        if t.restores:
            continue
        role = "dead" if which == dead else "working"
        why = (
            f", because bearing {which} acts at the node" if which == working else ""
        )
        parts.append(
            f"Anisotropy of the {role} bearing {which} does not help: with {t.description} "
            f"stays {t.margin.value:.2g} (unreachable at {t.margin.speed_rad_s:.2f} rad/s){why}."
        )
    t = by["cog_between"]
    if t.restores:
        parts.append(
            f"Or move the COG between the bearings: with the {t.description} is "
            f"{t.margin.value:.2g} (reachable everywhere)."
        )
    else:
        parts.append(
            f"Moving the COG between the bearings alone does not help: with the "
            f"{t.description} is {t.margin.value:.2g} at {t.margin.speed_rad_s:.2f} rad/s."
        )
    if cf is not None and cf.applies and cf.working_between:
        w, d, _, _ = _positions(cfg, mode)
        parts.append(
            f"(Eq. 29 has a real root only while the working bearing {working} lies between the "
            f"COG and the dead bearing {dead}: here {working.lower()} = {1e3 * w:.2f} mm, "
            f"{dead.lower()} = {1e3 * d:.2f} mm.)"
        )
    if not bearings and not t.restores:
        parts.append(
            "Change the geometry: eq. 20 (a = -Ie/(b m)) or the node condition must no longer "
            "hold."
        )
    return " ".join(parts)


# ---------------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------------
def analyze(cfg: Config) -> Analysis:
    """Reachability and observability of every mode over [0, speed.max].

    Parameters
    ----------
    cfg : Config
        The validated configuration.

    Returns
    -------
    Analysis
        One :class:`ModeAnalysis` per mode (``normal``, ``fault_A``, ``fault_B``).
    """
    L, w0 = _scales(cfg)
    speeds = _grid(0.0, cfg.speed_max, GRID_POINTS)
    obs_cache: dict[bytes, list[_Point]] = {}
    modes: dict[str, ModeAnalysis] = {}
    for mode in MODE_NAMES:
        spec = MODES[mode]
        reach = _problem(cfg, mode, "reach", L, w0)
        obs = _problem(cfg, mode, "obs", L, w0)
        rpts = _search(reach, speeds, cfg.speed_max)
        key = obs.X.tobytes()
        if key not in obs_cache:  # C is the same in every mode (all four sensors)
            obs_cache[key] = _search(obs, speeds, cfg.speed_max)
        opts = obs_cache[key]
        cf = _closed_form(cfg, mode)
        unreachable = tuple(_unreachable(cfg, mode, p, L, cf) for p in _drops(rpts))
        r0, _ = reach.exact(0.0)
        o0, _ = obs.exact(0.0)
        modes[mode] = ModeAnalysis(
            mode=mode,
            working_bearing=spec.working,
            dead_bearing=None if mode == "normal" else ("A" if spec.working == "B" else "B"),
            unreachable=unreachable,
            observable=not _drops(opts),
            min_reachability=_margin(_min_point(rpts)),
            min_observability=_margin(_min_point(opts)),
            unobservable_speeds_rad_s=tuple(p.speed for p in _drops(opts)),
            standstill=_standstill(cfg, mode, r0, o0),
            closed_form=cf,
        )
    return Analysis(
        modes=modes,
        speed_max_rad_s=cfg.speed_max,
        source=cfg.source,
        length_scale_m=L,
        frequency_scale_rad_s=w0,
    )


def _sig(x: float, digits: int = 3) -> float:
    return float(f"{x:.{digits}g}")


def _r(x: float | None, nd: int) -> float | None:
    return None if x is None else round(x, nd)


def _margin_json(m: Margin) -> dict[str, Any]:
    return {
        "value": _sig(m.value),
        "speed_rad_s": round(m.speed_rad_s, 2),
        "mode_rad_s": round(m.mode_rad_s, 2),
    }


def to_json(an: Analysis) -> dict[str, Any]:
    """The ``analyze --json`` document (CONTRACT section 2), with extra keys.

    Parameters
    ----------
    an : Analysis
        Result of :func:`analyze`.

    Returns
    -------
    dict
        ``{"modes": {mode: {"working_bearing", "unreachable": [{"speed_rad_s",
        "mode_rad_s", ...}], ...}}, ...}``; speeds and frequencies rounded to 0.01 rad/s.
    """
    modes: dict[str, Any] = {}
    for name, ma in an.modes.items():
        st = ma.standstill
        entry: dict[str, Any] = {
            "working_bearing": ma.working_bearing,
            "unreachable": [
                {
                    "speed_rad_s": round(u.speed_rad_s, 2),
                    "mode_rad_s": round(u.mode_rad_s, 2),
                    "eigenvalue": [round(u.eigenvalue.real, 4), round(u.eigenvalue.imag, 4)],
                    "margin": _sig(u.margin),
                    "node_position_m": _r(u.node_position_m, 6),
                    "node_at_working_bearing": u.node_at_working_bearing,
                    "stabilizable": u.stabilizable,
                    "eq29_speed_rad_s": _r(u.eq29_speed_rad_s, 2),
                    "eq34_mode_rad_s": _r(u.eq34_mode_rad_s, 2),
                    "cause": u.cause,
                    "remedy": u.remedy,
                    "remedy_bearings": list(u.remedy_bearings),
                    "trials": [
                        {
                            "change": t.change,
                            "restores": t.restores,
                            "margin": _margin_json(t.margin),
                        }
                        for t in u.trials
                    ],
                }
                for u in ma.unreachable
            ],
            "reachable": ma.reachable,
            "observable": ma.observable,
            "unobservable_speeds_rad_s": [round(s, 2) for s in ma.unobservable_speeds_rad_s],
            "min_reachability": _margin_json(ma.min_reachability),
            "min_observability": _margin_json(ma.min_observability),
            "standstill": {
                "a_equals_b": st.a_equals_b,
                "node_condition": st.node_condition,
                "dead_position_m": st.dead_position_m,
                "node_condition_position_m": _r(st.node_condition_position_m, 6),
                "c_equals_d": st.c_equals_d,
                "reachable": st.reachable,
                "observable": st.observable,
                "reach_margin": _sig(st.reach_margin),
                "obs_margin": _sig(st.obs_margin),
            },
        }
        if ma.dead_bearing is not None:
            entry["dead_bearing"] = ma.dead_bearing
        cf = ma.closed_form
        if cf is not None:
            entry["closed_form"] = {
                "applies": cf.applies,
                "working_between": cf.working_between,
                "eq29_speed_rad_s": _r(cf.eq29_speed_rad_s, 2),
                "eq29_in_range": cf.eq29_in_range,
                "eq34_mode_rad_s": _r(cf.eq34_mode_rad_s, 2),
            }
        modes[name] = entry
    return {
        "modes": modes,
        "speed_max_rad_s": an.speed_max_rad_s,
        "tolerance": an.tolerance,
        "grid_points": an.grid_points,
        "config": an.source,
    }


_TITLES = {
    "normal": "normal (both bearings)",
    "fault_A": "fault_A (actuator A dead, bearing B alone)",
    "fault_B": "fault_B (actuator B dead, bearing A alone)",
}


def to_text(an: Analysis) -> str:
    """Human-readable report of :func:`analyze`.

    Parameters
    ----------
    an : Analysis
        Result of :func:`analyze`.

    Returns
    -------
    str
        Per mode: reachability and observability over [0, speed.max], every speed of lost
        reachability with its mode frequency, the eq. 29 / eq. 34 cross-check, the standstill
        conditions of eq. 20, the physical cause and the remedy. Ends with a newline.
    """
    lines = [
        f"Reachability / observability over 0 ... {an.speed_max_rad_s:.1f} rad/s "
        f"({an.source}; PBH margin, scaled, rank drop below {an.tolerance:g})",
    ]
    for name, ma in an.modes.items():
        lines.append("")
        lines.append(f"{_TITLES.get(name, name)}:")
        mr = ma.min_reachability
        if ma.reachable:
            lines.append(
                f"  reachable over the whole range (smallest margin {mr.value:.2g} at "
                f"{mr.speed_rad_s:.2f} rad/s, mode {mr.mode_rad_s:.2f} rad/s)"
            )
        else:
            speeds = ", ".join(f"{u.speed_rad_s:.2f}" for u in ma.unreachable)
            lines.append(f"  NOT reachable at {speeds} rad/s")
        mo = ma.min_observability
        if ma.observable:
            lines.append(
                f"  observable over the whole range (smallest margin {mo.value:.2g} at "
                f"{mo.speed_rad_s:.2f} rad/s)"
            )
        else:
            speeds = ", ".join(f"{s:.2f}" for s in ma.unobservable_speeds_rad_s)
            lines.append(f"  NOT observable at {speeds} rad/s")
        for u in ma.unreachable:
            lines.append(
                f"  - {u.speed_rad_s:.2f} rad/s: unreachable mode lambda = "
                f"{u.eigenvalue.real:.3g} {u.eigenvalue.imag:+.2f}j 1/s, |Im| = "
                f"{u.mode_rad_s:.2f} rad/s (margin {u.margin:.2g})"
                + ("" if u.stabilizable else ", not stabilizable")
            )
            if u.eq29_speed_rad_s is not None or u.eq34_mode_rad_s is not None:
                e29 = "-" if u.eq29_speed_rad_s is None else f"{u.eq29_speed_rad_s:.2f} rad/s"
                e34 = "-" if u.eq34_mode_rad_s is None else f"{u.eq34_mode_rad_s:.2f} rad/s"
                lines.append(
                    f"    cross-check: eq. 29 speed {e29} (numeric {u.speed_rad_s:.2f}), "
                    f"eq. 34 mode {e34} (numeric {u.mode_rad_s:.2f})"
                )
            if u.node_position_m is not None:
                lines.append(f"    node of the mode shape at z = {1e3 * u.node_position_m:.2f} mm")
            lines.append(f"    cause: {u.cause}")
            lines.append(f"    remedy: {u.remedy}")
        cf = ma.closed_form
        if cf is not None and ma.reachable:
            if not cf.applies:
                lines.append(
                    f"  eq. 29 / 34 do not apply: the dead bearing {ma.dead_bearing} is "
                    f"anisotropic, which breaks the circular whirl of eq. 35"
                )
            elif cf.eq29_speed_rad_s is None:
                lines.append(
                    f"  eq. 29 is imaginary (the working bearing {ma.working_bearing} does not "
                    f"lie between the COG and the dead bearing {ma.dead_bearing}): agrees"
                )
            elif not cf.eq29_in_range:
                lines.append(
                    f"  eq. 29 gives {cf.eq29_speed_rad_s:.2f} rad/s, above speed.max: agrees"
                )
        st = ma.standstill
        if st.node_condition is not None:
            w, d = ("b", "a") if name == "fault_A" else ("a", "b")
            rhs = st.node_condition_position_m
            rhs_s = "-" if rhs is None else f"{1e3 * rhs:.2f} mm"
            dead_s = "-" if st.dead_position_m is None else f"{1e3 * st.dead_position_m:.2f} mm"
            lines.append(
                f"  standstill (eq. 20): a = b {_yn(st.a_equals_b)}; {d} = -Ie/({w} m) "
                f"{_yn(st.node_condition)} ({d} = {dead_s}, -Ie/({w} m) = {rhs_s}); "
                f"c = d {_yn(st.c_equals_d)}"
            )
        else:
            lines.append(
                f"  standstill (eq. 20): a = b {_yn(st.a_equals_b)}; c = d {_yn(st.c_equals_d)}"
            )
        lines.append(
            f"    -> at rest {'reachable' if st.reachable else 'NOT reachable'} "
            f"(margin {st.reach_margin:.2g}) and "
            f"{'observable' if st.observable else 'NOT observable'} "
            f"(margin {st.obs_margin:.2g})"
        )
    return "\n".join(lines) + "\n"


def _yn(flag: bool | None) -> str:
    return "holds" if flag else "does not hold"
