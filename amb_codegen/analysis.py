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

#: Grid points over [0, speed.max] for the scan (both ends included). The scaled A(Omega) moves
#: by ~(Ip/Ie)/w0 ~ 2e-3 per rad/s, so a dip of the margin from its background (~0.1) down to a
#: rank drop is ~50 rad/s wide or more: far wider than the ~1 rad/s spacing of the default.
GRID_POINTS = 1000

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

#: The refinement locates a minimum to within REFINE_FRACTION * RANK_TOL / slope, the slope of
#: the margin estimated from the grid: near a rank drop (slope ~1e-3 per rad/s) that is ~1e-8
#: rad/s, so the refined margin of a true drop ends far below RANK_TOL; at a smooth minimum the
#: tolerance is capped at REFINE_FRACTION grid spacings.
REFINE_FRACTION = 1e-3

#: Grid margins (Gram matrix, resolution ~sqrt(eps) ~ 1e-8) below this are re-evaluated with the
#: exact SVD, to tell a band of lost reachability from an isolated drop.
SUSPECT_LEVEL = 1e-6

#: Scaled eigenvalues smaller than this are exactly zero. A rigid-body mode without stiffness
#: (a bearing with kx = 0) is a defective zero eigenvalue, computed with an error ~sqrt(eps); at
#: the exact 0 its PBH test is exact instead of noise at the level of RANK_TOL.
ZERO_EIG = 1e-7

#: Remedy trials (three re-scans each) are run for at most this many unreachable entries of a
#: mode; later entries refer to them.
MAX_TRIAL_ENTRIES = 4

#: A grid minimum is refined when its margin is below DIP_FACTOR times the rise to its higher
#: neighbour: a dip through zero has at most 1/2 of it, so 2 leaves a factor 4 for curvature.
DIP_FACTOR = 2.0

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
        Bearings whose anisotropy (ANISOTROPY_STEP more in one direction) restores
        reachability.
    trials : tuple of RemedyTrial
        The trial changes behind ``remedy`` (empty when ``remedy`` refers to an earlier entry).
    until_rad_s : float or None
        For a band of lost reachability (a degenerate rotor, e.g. a dead bearing without
        negative stiffness): its upper end; ``speed_rad_s`` is then the lower end.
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
    until_rad_s: float | None = None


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
        ``|Im lambda|`` of eq. (34) (0 when lambda is real); None when not applicable or when
        eq. (29) has no root (eq. 34 describes the unreachable mode only).
    eq34_eigenvalue : complex or None
        The eigenvalue of eq. (34) with Im >= 0 and Re >= 0 (its partner is its negative).
    """

    applies: bool
    working_between: bool
    eq29_speed_rad_s: float | None
    eq29_in_range: bool
    eq34_mode_rad_s: float | None
    eq34_eigenvalue: complex | None = None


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
def _eigvals(A: Array) -> CArray:
    """Eigenvalues of stacked matrices, complex, with |lambda| < ZERO_EIG set to exactly 0."""
    lam: CArray = np.linalg.eigvals(A).astype(np.complex128)
    lam[np.abs(lam) < ZERO_EIG] = 0.0
    return lam


@dataclass(frozen=True)
class _Problem:
    """A scaled PBH test: ``A_s(Omega) = As0 + Omega As1`` and the normalized B_s or C_s."""

    As0: Array
    As1: Array
    X: Array
    kind: Kind
    w0: float

    def exact_many(self, speeds: Array) -> tuple[Array, CArray]:
        """Exact (SVD) margin of every eigenvalue at each speed, and the (scaled) eigenvalues."""
        A = self.As0[None] + speeds[:, None, None] * self.As1[None]
        n = A.shape[-1]
        lam = _eigvals(A)
        P = A[:, None] - lam[:, :, None, None] * np.eye(n)
        Xb = np.broadcast_to(self.X, (*lam.shape, *self.X.shape))
        M = np.concatenate([P, Xb], axis=-1 if self.kind == "reach" else -2)
        sv: Array = np.linalg.svd(M, compute_uv=False)[..., -1]
        return sv, lam

    def exact_all(self, speed: float) -> tuple[Array, CArray]:
        """Exact (SVD) margin of every eigenvalue at one speed, and the (scaled) eigenvalues."""
        sv, lam = self.exact_many(np.array([speed]))
        return sv[0], lam[0]

    def exact(self, speed: float) -> tuple[float, complex]:
        """Exact (SVD) margin at one speed and the (scaled) eigenvalue where it occurs."""
        sv, lam = self.exact_all(speed)
        k = int(np.argmin(sv))
        return float(sv[k]), complex(lam[k])


class _Spectrum:
    """Eigenvalues of the scaled ``A_s(Omega)`` on a speed grid, shared by every mode.

    The grid margins use the Gram matrices ``(A - l I)(A - l I)^H + X X^T`` (reachability) and
    ``(A - l I)^H (A - l I) + X^T X`` (observability), whose smallest eigenvalue is the squared
    PBH margin. Their resolution is ~sqrt(eps), enough to locate the minima that the exact SVD
    then refines. Conjugate eigenvalues share a margin (A and X are real), so only
    ``Im(lambda) >= 0`` is evaluated. The ``(A - l I)``-part of the Gram matrix does not depend
    on the mode and is computed once.
    """

    def __init__(self, As0: Array, As1: Array, speeds: Array) -> None:
        self.speeds = speeds
        self.A = As0[None] + speeds[:, None, None] * As1[None]
        self.lam = _eigvals(self.A)
        self.si, self.ei = np.nonzero(self.lam.imag >= 0.0)
        self._base: dict[Kind, CArray] = {}

    def _gram_base(self, kind: Kind) -> CArray:
        if kind not in self._base:
            Ak = self.A[self.si]
            At = np.swapaxes(Ak, -1, -2)
            lk = self.lam[self.si, self.ei][:, None, None]
            if kind == "reach":
                base = Ak @ At - np.conj(lk) * Ak - lk * At
            else:
                base = At @ Ak - lk * At - np.conj(lk) * Ak
            self._base[kind] = base + (np.abs(lk) ** 2) * np.eye(Ak.shape[-1])
        return self._base[kind]

    def margins(self, prob: _Problem) -> Array:
        """Grid margin (minimum over the eigenvalues) at every speed."""
        X = prob.X
        extra = X @ X.T if prob.kind == "reach" else X.T @ X
        low = np.linalg.eigvalsh(self._gram_base(prob.kind) + extra)[:, 0]
        per = np.full(self.lam.shape, np.inf)
        per[self.si, self.ei] = np.sqrt(np.maximum(low, 0.0))
        result: Array = np.min(per, axis=1)
        return result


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


@dataclass(frozen=True)
class _Band:
    """A speed interval over which the exact margin stays below RANK_TOL."""

    lo: float
    hi: float
    worst: _Point


@dataclass(frozen=True)
class _Scan:
    """Refined isolated minima and bands of lost rank of one scan."""

    points: tuple[_Point, ...]
    bands: tuple[_Band, ...]

    def minimum(self) -> _Point:
        return min([*self.points, *(b.worst for b in self.bands)], key=lambda p: p.margin)

    def drops(self) -> list[_Point | _Band]:
        """Bands and isolated points below RANK_TOL (merged within MERGE_RAD_S), ascending."""
        low = sorted((p for p in self.points if p.margin < RANK_TOL), key=lambda p: p.speed)
        merged: list[_Point] = []
        for p in low:
            if any(b.lo - MERGE_RAD_S <= p.speed <= b.hi + MERGE_RAD_S for b in self.bands):
                continue
            if merged and p.speed - merged[-1].speed < MERGE_RAD_S:
                if p.margin < merged[-1].margin:
                    merged[-1] = p
            else:
                merged.append(p)
        out: list[_Point | _Band] = [*merged, *self.bands]
        return sorted(out, key=lambda d: d.speed if isinstance(d, _Point) else d.lo)


def _point(prob: _Problem, speed: float) -> _Point:
    val, mu = prob.exact(speed)
    return _Point(speed, val, mu * prob.w0)


def _refine(prob: _Problem, c: float, lo: float, hi: float, xatol: float) -> _Point:
    """Minimize the exact margin over [lo, hi] around the grid point c.

    The bounded Brent search stops at ``sqrt(eps) |t| + xatol / 3`` in its variable t, so it
    runs on the offset t from a centre that is moved to each result (the bracket shrinking),
    until the relative part no longer dominates ``xatol``.
    """
    best = _point(prob, c)  # the grid point itself (covers the ends, e.g. Omega = 0)
    centre, a, b = c, lo - c, hi - c
    sqrt_eps = math.sqrt(np.finfo(float).eps)
    for _ in range(4):
        if b <= a:
            break

        def f(t: float, centre: float = centre) -> float:
            return prob.exact(centre + t)[0]

        res: Any = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": xatol})
        if float(res.fun) < best.margin:
            best = _point(prob, centre + float(res.x))
        rel = sqrt_eps * max(abs(a), abs(b))
        if rel <= xatol:
            break
        centre = best.speed
        half = 3.0 * (rel + xatol)
        a, b = max(-half, lo - centre), min(half, hi - centre)
    return best


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """(first, last) index of every run of True of length >= 2."""
    out: list[tuple[int, int]] = []
    i, n = 0, mask.size
    while i < n:
        if mask[i]:
            j = i
            while j + 1 < n and mask[j + 1]:
                j += 1
            if j > i:
                out.append((i, j))
            i = j + 1
        else:
            i += 1
    return out


def _edge(prob: _Problem, inside: float, outside: float) -> float:
    """Bisect to 0.01 rad/s the edge of a band between an inside and an outside speed."""
    while abs(outside - inside) > 0.01:
        mid = 0.5 * (inside + outside)
        if prob.exact(mid)[0] < RANK_TOL:
            inside = mid
        else:
            outside = mid
    return inside


def _search(prob: _Problem, spec: _Spectrum) -> _Scan:
    """Bands of lost rank and refined local minima of the margin over the grid (ends incl.)."""
    speeds = spec.speeds
    m = spec.margins(prob)
    n = m.size
    if n == 1:
        return _Scan((_point(prob, float(speeds[0])),), ())
    # exact margins where the grid margin is near its resolution: bands of lost rank
    low = np.zeros(n, dtype=bool)
    sus = np.nonzero(m < SUSPECT_LEVEL)[0]
    if sus.size:
        sv, _ = prob.exact_many(speeds[sus])
        low[sus] = np.min(sv, axis=1) < RANK_TOL
    bands: list[_Band] = []
    in_band = np.zeros(n, dtype=bool)
    for i, j in _runs(low):
        in_band[max(i - 1, 0) : j + 2] = True
        lo = float(speeds[i]) if i == 0 else _edge(prob, float(speeds[i]), float(speeds[i - 1]))
        hi = float(speeds[j]) if j == n - 1 else _edge(prob, float(speeds[j]), float(speeds[j + 1]))
        k = i + int(np.argmin(m[i : j + 1]))
        bands.append(_Band(lo, hi, _point(prob, float(speeds[k]))))
    left = np.concatenate([[np.inf], m[:-1]])
    right = np.concatenate([m[1:], [np.inf]])
    idx = np.nonzero((m <= left) & (m <= right) & ~in_band)[0]
    idx = idx[np.argsort(m[idx])][:MAX_CANDIDATES]
    lowest = int(idx[0]) if idx.size else -1
    points: list[_Point] = []
    for i in sorted(int(j) for j in idx):
        c = float(speeds[i])
        lo = float(speeds[max(i - 1, 0)])
        hi = float(speeds[min(i + 1, n - 1)])
        h = hi - lo
        rise = max(
            m[i - 1] - m[i] if i > 0 else 0.0,
            m[i + 1] - m[i] if i < n - 1 else 0.0,
        )
        # A V-shaped dip that reaches zero between the neighbours has m[i] <= rise / 2; a smooth
        # minimum (or a crossing of two eigenvalues' margins) far above zero has m[i] >> rise.
        # Only the former, and the lowest minimum (for min_reachability), need the refinement.
        if i != lowest and m[i] > DIP_FACTOR * rise:
            continue
        slope = 2.0 * float(rise) / h if h > 0.0 else 0.0
        cap = REFINE_FRACTION * h
        xatol = min(REFINE_FRACTION * RANK_TOL / slope, cap) if slope > 0.0 else cap
        xatol = max(xatol, 1e-14 * max(abs(c), 1.0))
        points.append(_refine(prob, c, lo, hi, xatol))
    if not points and not bands:  # a flat margin: the whole grid is one plateau
        points.append(_point(prob, float(speeds[int(np.argmin(m))])))
    return _Scan(tuple(points), tuple(bands))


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


def _kx_step(cfg: Config, which: str) -> tuple[Config, float, str]:
    """Bearing ``which`` made (more) anisotropic by ANISOTROPY_STEP.

    The stiffer direction (x when isotropic) is raised, so that an anisotropic bearing never
    becomes isotropic; the step is relative to the bearing's own stiffness (to the other
    bearing's when it has none). Returns the changed configuration, the step [N/m] and the
    raised direction.
    """
    brg = cfg.bearing_a if which == "A" else cfg.bearing_b
    ref = max(brg.kx) or max(*cfg.bearing_a.kx, *cfg.bearing_b.kx) or 1.0
    step = ANISOTROPY_STEP * ref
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


def _window_min(cfg: Config, mode: str, lo: float, hi: float, n: int) -> _Point:
    L, w0 = _scales(cfg)
    prob = _problem(cfg, mode, "reach", L, w0)
    spec = _Spectrum(prob.As0, prob.As1, _grid(lo, hi, n))
    return _search(prob, spec).minimum()


def _fmt_kx(kx: tuple[float, float]) -> str:
    return f"[{kx[0]:.0f}, {kx[1]:.0f}] N/m"


def _trials(cfg: Config, mode: str, start: float, end: float) -> tuple[RemedyTrial, ...]:
    half = REMEDY_WINDOW * cfg.speed_max
    lo, hi = max(0.0, start - half), min(cfg.speed_max, end + half)
    out: list[RemedyTrial] = []
    for which in ("A", "B"):
        c2, step, axis = _kx_step(cfg, which)
        kx = c2.bearing_a.kx if which == "A" else c2.bearing_b.kx
        p = _window_min(c2, mode, lo, hi, REMEDY_GRID_POINTS)
        desc = (
            f"kx_{which} = {_fmt_kx(kx)} ({axis} raised by {step:.0f} N/m, "
            f"{100 * ANISOTROPY_STEP:.0f} %), smallest margin within {lo:.1f} ... {hi:.1f} rad/s"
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


def _describe(lam: complex) -> str:
    """'163.62 rad/s (26.04 Hz) whirl mode' or 'real mode (lambda = +-311.1 1/s)'."""
    freq = abs(lam.imag)
    if freq > 1e-6 * max(abs(lam), 1.0):
        return f"{freq:.2f} rad/s ({freq / (2 * math.pi):.2f} Hz) whirl mode"
    return f"real mode (lambda = {lam.real:+.1f} 1/s)"


def _cause(
    cfg: Config,
    mode: str,
    p: _Point,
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


def _unreachable(
    cfg: Config,
    mode: str,
    prob: _Problem,
    drop: _Point | _Band,
    L: float,
    cf: ClosedForm | None,
    earlier: Unreachable | None,
) -> Unreachable:
    """Describe one drop; ``earlier`` (an entry with trials) saves re-running the trials."""
    working = MODES[mode].working
    if isinstance(drop, _Band):
        p, start, until = drop.worst, drop.lo, drop.hi
    else:
        p, start, until = drop, drop.speed, None
    # every eigenvalue that is unreachable at this speed (a conjugate pair, or +-lambda at rest)
    sv, mu = prob.exact_all(p.speed)
    lost = mu[sv < RANK_TOL] * prob.w0 if np.any(sv < RANK_TOL) else np.array([p.lam])
    stabilizable = bool(np.all(lost.real < -1e-9 * np.maximum(np.abs(lost), 1.0)))
    # report the member with Im >= 0 and the largest real part (the unstable one, if any)
    lam = complex(max(lost, key=lambda z: (z.imag >= -1e-12 * max(abs(z), 1.0), z.real)))
    p = _Point(p.speed, p.margin, lam)
    node = _node(cfg, mode, p) if mode != "normal" else None
    wpos = {"A": cfg.bearing_a.position, "B": cfg.bearing_b.position}
    at_working = (
        node is not None
        and len(working) == 1
        and abs(node - wpos[working]) <= NODE_RTOL * max(L, 1e-12)
    )
    if mode == "normal":
        trials: tuple[RemedyTrial, ...] = ()
        bearings: tuple[str, ...] = ()
        remedy = _remedy_text(cfg, mode, trials, bearings, cf)
    elif earlier is None:
        trials = _trials(cfg, mode, start, p.speed if until is None else until)
        bearings = tuple(t.change[-1] for t in trials if t.change[:5] == "aniso" and t.restores)
        remedy = _remedy_text(cfg, mode, trials, bearings, cf)
    else:
        trials, bearings = (), earlier.remedy_bearings
        remedy = f"As at {earlier.speed_rad_s:.2f} rad/s: {earlier.remedy}"
    applies = cf is not None and cf.applies
    return Unreachable(
        speed_rad_s=start,
        mode_rad_s=abs(lam.imag),
        node_position_m=node,
        cause=_cause(cfg, mode, p, node, at_working, start, until),
        remedy=remedy,
        eq29_speed_rad_s=cf.eq29_speed_rad_s if cf is not None and applies else None,
        eq34_mode_rad_s=cf.eq34_mode_rad_s if cf is not None and applies else None,
        margin=p.margin,
        eigenvalue=lam,
        node_at_working_bearing=at_working,
        stabilizable=stabilizable,
        remedy_bearings=bearings,
        trials=trials,
        until_rad_s=until,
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
    for which in (dead, working):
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
        kx_dead = cfg.bearing_a.kx if dead == "A" else cfg.bearing_b.kx
        if min(kx_dead) == 0.0:
            parts.append(
                f"The dead bearing {dead} needs a negative stiffness (bias flux) in both "
                f"directions (kx_{dead} = {_fmt_kx(kx_dead)} now): without it the tilt about "
                f"bearing {working} cannot be reached at any speed."
            )
        else:
            parts.append("Change the bearing geometry: none of these trials restores reachability.")
    return " ".join(parts)


# ---------------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------------
def analyze(
    cfg: Config,
    *,
    modes: tuple[str, ...] = MODE_NAMES,
    grid_points: int = GRID_POINTS,
) -> Analysis:
    """Reachability and observability of every mode over [0, speed.max].

    Parameters
    ----------
    cfg : Config
        The validated configuration.
    modes : tuple of str, optional
        The modes to analyse (default: all three, in firmware order).
    grid_points : int, optional
        Points of the speed scan over [0, speed.max], both ends included.

    Returns
    -------
    Analysis
        One :class:`ModeAnalysis` per requested mode (``normal``, ``fault_A``, ``fault_B``).
    """
    for mode in modes:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}")
    L, w0 = _scales(cfg)
    speeds = _grid(0.0, cfg.speed_max, max(grid_points, 2))
    spectrum: _Spectrum | None = None
    obs_cache: dict[bytes, _Scan] = {}
    result: dict[str, ModeAnalysis] = {}
    for mode in modes:
        spec = MODES[mode]
        reach = _problem(cfg, mode, "reach", L, w0)
        obs = _problem(cfg, mode, "obs", L, w0)
        if spectrum is None:  # A(Omega) and its scaling are the same in every mode
            spectrum = _Spectrum(reach.As0, reach.As1, speeds)
        rscan = _search(reach, spectrum)
        key = obs.X.tobytes()
        if key not in obs_cache:  # C is the same in every mode (all four sensors)
            obs_cache[key] = _search(obs, spectrum)
        oscan = obs_cache[key]
        cf = _closed_form(cfg, mode)
        entries: list[Unreachable] = []
        for k, drop in enumerate(rscan.drops()):
            # beyond MAX_TRIAL_ENTRIES, refer to the last entry with trials (the nearest below)
            earlier = entries[MAX_TRIAL_ENTRIES - 1] if k >= MAX_TRIAL_ENTRIES else None
            entries.append(_unreachable(cfg, mode, reach, drop, L, cf, earlier))
        unreachable = tuple(entries)
        r0, _ = reach.exact(0.0)
        o0, _ = obs.exact(0.0)
        result[mode] = ModeAnalysis(
            mode=mode,
            working_bearing=spec.working,
            dead_bearing=None if mode == "normal" else ("A" if spec.working == "B" else "B"),
            unreachable=unreachable,
            observable=not oscan.drops(),
            min_reachability=_margin(rscan.minimum()),
            min_observability=_margin(oscan.minimum()),
            unobservable_speeds_rad_s=tuple(
                d.speed if isinstance(d, _Point) else d.lo for d in oscan.drops()
            ),
            standstill=_standstill(cfg, mode, r0, o0),
            closed_form=cf,
        )
    return Analysis(
        modes=result,
        speed_max_rad_s=cfg.speed_max,
        source=cfg.source,
        length_scale_m=L,
        frequency_scale_rad_s=w0,
        grid_points=speeds.size,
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
                    "until_rad_s": _r(u.until_rad_s, 2),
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
                "eq34_eigenvalue": None
                if cf.eq34_eigenvalue is None
                else [round(cf.eq34_eigenvalue.real, 4), round(cf.eq34_eigenvalue.imag, 4)],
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
            speeds = ", ".join(_span(u) for u in ma.unreachable)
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
                f"  - {_span(u)} rad/s: unreachable mode lambda = "
                f"{u.eigenvalue.real:.3g} {u.eigenvalue.imag:+.2f}j 1/s, |Im| = "
                f"{u.mode_rad_s:.2f} rad/s (margin {u.margin:.2g})"
                + ("" if u.stabilizable else ", not stabilizable")
            )
            cf = ma.closed_form
            if cf is not None and cf.applies:
                e29 = (
                    "imaginary"
                    if cf.eq29_speed_rad_s is None
                    else (f"{cf.eq29_speed_rad_s:.2f} rad/s")
                )
                lam34 = cf.eq34_eigenvalue or 0j
                if lam34.imag > 0.0:
                    e34 = f"mode {lam34.imag:.2f} rad/s (numeric {u.mode_rad_s:.2f})"
                else:
                    e34 = f"lambda = +-{lam34.real:.2f} 1/s (numeric {abs(u.eigenvalue):.2f})"
                lines.append(
                    f"    cross-check: eq. 29 speed {e29} (numeric {u.speed_rad_s:.2f}), "
                    f"eq. 34 {e34}"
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


def _span(u: Unreachable) -> str:
    if u.until_rad_s is None:
        return f"{u.speed_rad_s:.2f}"
    return f"{u.speed_rad_s:.2f} ... {u.until_rad_s:.2f}"


def _yn(flag: bool | None) -> str:
    return "holds" if flag else "does not hold"
