"""Scaled PBH margins, the speed scan and its refinement.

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
:data:`~amb_codegen.analysis.results.RANK_TOL` is a rank drop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from amb_codegen.analysis.results import RANK_TOL, Margin
from amb_codegen.config import Config
from amb_codegen.model import continuous_plant

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
Kind = Literal["reach", "obs"]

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

#: A grid minimum is refined when its margin is below DIP_FACTOR times the rise to its higher
#: neighbour: a dip through zero has at most 1/2 of it, so 2 leaves a factor 4 for curvature.
DIP_FACTOR = 2.0

#: Most grid minima refined per scan (the lowest first); a smooth margin has a handful.
MAX_CANDIDATES = 64

#: Refined minima closer than this are one and the same point (the documented 0.1 rad/s).
MERGE_RAD_S = 0.1


def _eigvals(A: Array) -> CArray:
    """Eigenvalues of stacked matrices, complex, with |lambda| < ZERO_EIG set to exactly 0."""
    lam: CArray = np.linalg.eigvals(A).astype(np.complex128)
    lam[np.abs(lam) < ZERO_EIG] = 0.0
    return lam


@dataclass(frozen=True)
class PbhProblem:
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
        sv = np.asarray(np.linalg.svd(M, compute_uv=False)[..., -1], dtype=np.float64)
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


class Spectrum:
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

    def margins(self, prob: PbhProblem) -> Array:
        """Grid margin (minimum over the eigenvalues) at every speed."""
        X = prob.X
        extra = X @ X.T if prob.kind == "reach" else X.T @ X
        low = np.linalg.eigvalsh(self._gram_base(prob.kind) + extra)[:, 0]
        per = np.full(self.lam.shape, np.inf)
        per[self.si, self.ei] = np.sqrt(np.maximum(low, 0.0))
        result: Array = np.min(per, axis=1)
        return result


def state_scales(cfg: Config) -> tuple[float, float]:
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


def pbh_problem(cfg: Config, mode: str, kind: Kind, L: float, w0: float) -> PbhProblem:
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
    return PbhProblem(As0=As0, As1=As1, X=X, kind=kind, w0=w0)


@dataclass(frozen=True)
class ScanPoint:
    speed: float
    margin: float
    lam: complex  # unscaled [1/s]


def scan_grid(lo: float, hi: float, n: int) -> Array:
    return np.linspace(lo, hi, n) if hi > lo else np.array([lo])


@dataclass(frozen=True)
class Band:
    """A speed interval over which the exact margin stays below RANK_TOL."""

    lo: float
    hi: float
    worst: ScanPoint


@dataclass(frozen=True)
class Scan:
    """Refined isolated minima and bands of lost rank of one scan."""

    points: tuple[ScanPoint, ...]
    bands: tuple[Band, ...]

    def minimum(self) -> ScanPoint:
        return min([*self.points, *(b.worst for b in self.bands)], key=lambda p: p.margin)

    def drops(self) -> list[ScanPoint | Band]:
        """Bands and isolated points below RANK_TOL (merged within MERGE_RAD_S), ascending."""
        low = sorted((p for p in self.points if p.margin < RANK_TOL), key=lambda p: p.speed)
        merged: list[ScanPoint] = []
        for p in low:
            if any(b.lo - MERGE_RAD_S <= p.speed <= b.hi + MERGE_RAD_S for b in self.bands):
                continue
            if merged and p.speed - merged[-1].speed < MERGE_RAD_S:
                if p.margin < merged[-1].margin:
                    merged[-1] = p
            else:
                merged.append(p)
        out: list[ScanPoint | Band] = [*merged, *self.bands]
        return sorted(out, key=lambda d: d.speed if isinstance(d, ScanPoint) else d.lo)


def _point(prob: PbhProblem, speed: float) -> ScanPoint:
    val, mu = prob.exact(speed)
    return ScanPoint(speed, val, mu * prob.w0)


def _refine(prob: PbhProblem, c: float, lo: float, hi: float, xatol: float) -> ScanPoint:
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


def _edge(prob: PbhProblem, inside: float, outside: float) -> float:
    """Bisect to 0.01 rad/s the edge of a band between an inside and an outside speed."""
    while abs(outside - inside) > 0.01:
        mid = 0.5 * (inside + outside)
        if prob.exact(mid)[0] < RANK_TOL:
            inside = mid
        else:
            outside = mid
    return inside


def refine_minimum(prob: PbhProblem, spec: Spectrum) -> Scan:
    """Bands of lost rank and refined local minima of the margin over the grid (ends incl.)."""
    speeds = spec.speeds
    m = spec.margins(prob)
    n = m.size
    if n == 1:
        return Scan((_point(prob, float(speeds[0])),), ())
    # exact margins where the grid margin is near its resolution: bands of lost rank
    low = np.zeros(n, dtype=bool)
    sus = np.nonzero(m < SUSPECT_LEVEL)[0]
    if sus.size:
        sv, _ = prob.exact_many(speeds[sus])
        low[sus] = np.min(sv, axis=1) < RANK_TOL
    bands: list[Band] = []
    in_band = np.zeros(n, dtype=bool)
    for i, j in _runs(low):
        in_band[max(i - 1, 0) : j + 2] = True
        lo = float(speeds[i]) if i == 0 else _edge(prob, float(speeds[i]), float(speeds[i - 1]))
        hi = float(speeds[j]) if j == n - 1 else _edge(prob, float(speeds[j]), float(speeds[j + 1]))
        k = i + int(np.argmin(m[i : j + 1]))
        bands.append(Band(lo, hi, _point(prob, float(speeds[k]))))
    left = np.concatenate([[np.inf], m[:-1]])
    right = np.concatenate([m[1:], [np.inf]])
    idx = np.nonzero((m <= left) & (m <= right) & ~in_band)[0]
    idx = idx[np.argsort(m[idx])][:MAX_CANDIDATES]
    lowest = int(idx[0]) if idx.size else -1
    points: list[ScanPoint] = []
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
    return Scan(tuple(points), tuple(bands))


def pbh_margin(p: ScanPoint) -> Margin:
    return Margin(value=p.margin, speed_rad_s=p.speed, eigenvalue=p.lam)
