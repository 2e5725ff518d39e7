"""Discrete LQR over a sequence of neighbouring plants, warm-started from each neighbour.

Anchor points of the sequence are solved by :func:`scipy.linalg.solve_discrete_are`. Every
other point starts from its nearest anchor's gain, which stabilizes a plant a few grid steps
away, and is refined by Hewer's policy iteration: every step is one Stein (discrete Lyapunov)
equation, solved for all points at once through a batched eigendecomposition; it converges
quadratically to the stabilizing DARE solution [1]_. Whenever a step does not converge, or the
start gain does not stabilize, the point falls back to ``solve_discrete_are``. Either way the
result is the unique stabilizing solution, so the gains equal scipy's to round-off.

References
----------
.. [1] G. A. Hewer, "An iterative technique for the computation of the steady state gains for
   the discrete optimal regulator", IEEE Trans. Autom. Control 16(4), 1971.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Every ANCHOR_STRIDE-th plant is solved directly and seeds its neighbours.
ANCHOR_STRIDE = 8
#: Hewer steps before falling back to the direct solver; from a neighbour's gain the
#: relative gain change is below TOL after 3-4 steps (quadratic convergence).
MAX_STEPS = 8
#: Relative change of K in the last step at which the iteration stops. Hewer's iteration is
#: quadratic with a measured constant below 10 on these plants (changes 1.4e-2, 8.4e-4,
#: 3.8e-6, 9.2e-11 on the default), so after a step of size 1e-7 the remaining error is
#: c * 1e-14 ~ 1e-13, at round-off and far below the 1e-9 agreement with scipy's solver.
TOL = 1e-7


@dataclass(frozen=True)
class LqrResult:
    """Gains ``K[k]`` (``u = -K z``) for every plant; ``ok[k]`` False where no stabilizing
    solution exists (the plant is not stabilizable there), with ``K[k]`` then NaN."""

    K: Array
    ok: NDArray[np.bool_]
    warm_steps: int
    fallbacks: int


def _gain(Phi: Array, Gamma: Array, R: Array, P: Array) -> Array:
    GtP = Gamma.T @ P
    return np.asarray(np.linalg.solve(R + GtP @ Gamma, GtP @ Phi), dtype=np.float64)


def _direct(Phi: Array, Gamma: Array, Q: Array, R: Array) -> Array | None:
    try:
        P = scipy.linalg.solve_discrete_are(Phi, Gamma, Q, R)
    except (np.linalg.LinAlgError, ValueError):
        return None
    K = _gain(Phi, Gamma, R, P)
    if not np.all(np.isfinite(K)) or _spectral_radius(Phi - Gamma @ K) >= 1.0:
        return None
    return K


def _spectral_radius(A: Array) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def stein_batch(A: Array, W: Array) -> Array:
    """Solve ``P = A^T P A + W`` for a stack of matrices at once.

    With the eigendecomposition ``A = V L V^-1`` (batched LAPACK ``geev``), ``X = V^T P V``
    solves ``X = L X L + V^T W V`` entry by entry: ``X_ij = (V^T W V)_ij / (1 - l_i l_j)``.
    The closed loops here are diagonalizable with well-conditioned eigenvectors; a point whose
    iteration does not settle to TOL, or whose result does not stabilize, falls back to the
    direct solver, and the tests hold every gain to scipy's to 1e-9.
    """
    lam, V = np.linalg.eig(A)
    Vt = np.swapaxes(V, 1, 2)
    Wt = Vt @ W @ V
    X = Wt / (1.0 - lam[:, :, None] * lam[:, None, :])
    Vi = np.linalg.inv(V)
    P = np.swapaxes(Vi, 1, 2) @ X @ Vi
    return np.asarray(P.real, dtype=np.float64)


def _gains_batch(Phi: Array, Gamma: Array, R: Array, P: Array) -> Array:
    GtP = np.swapaxes(Gamma, 1, 2) @ P
    return np.asarray(np.linalg.solve(R[None] + GtP @ Gamma, GtP @ Phi), dtype=np.float64)


def _radius_batch(A: Array) -> Array:
    return np.asarray(np.max(np.abs(np.linalg.eigvals(A)), axis=1), dtype=np.float64)


def dlqr_sequence(
    Phi: Array, Gamma: Array, Q: Array, R: Array, stride: int = ANCHOR_STRIDE
) -> LqrResult:
    """Solve the discrete LQR for a stack of plants ordered so that neighbours are close.

    Every ``stride``-th plant (and the last) is an anchor solved directly; every other plant
    starts from its nearest anchor's gain and all of them are refined together by batched
    Hewer steps. Points that do not converge, or whose start gain does not stabilize, are
    solved directly.

    Parameters
    ----------
    Phi : ndarray, shape (N, n, n)
        State matrices.
    Gamma : ndarray, shape (N, n, m)
        Input matrices.
    Q : ndarray, shape (n, n)
        State weight (symmetric, positive semi-definite).
    R : ndarray, shape (m, m)
        Input weight (symmetric, positive definite).
    stride : int
        Anchor spacing.

    Returns
    -------
    LqrResult
        ``K`` of shape (N, m, n) minimizing ``sum z'Qz + u'Ru`` with ``u = -K z``.
    """
    N, n, _ = Phi.shape
    m = Gamma.shape[2]
    K = np.full((N, m, n), np.nan)
    ok = np.zeros(N, dtype=bool)
    anchor_set = set(range(0, N, stride)) | {N - 1}
    anchors = sorted(anchor_set)
    for k in anchors:
        Kk = _direct(Phi[k], Gamma[k], Q, R)
        if Kk is not None:
            K[k] = Kk
            ok[k] = True
    good = [k for k in anchors if ok[k]]
    todo = np.array([k for k in range(N) if not ok[k] and k not in anchor_set], dtype=int)
    steps = 0
    if good and todo.size:
        nearest = np.asarray(good)[np.argmin(np.abs(todo[:, None] - np.asarray(good)[None]), 1)]
        Kw = K[nearest]
        stable = _radius_batch(Phi[todo] - Gamma[todo] @ Kw) < 1.0
        idx, Kw = todo[stable], Kw[stable]
        for _ in range(MAX_STEPS):
            if idx.size == 0:
                break
            steps += int(idx.size)
            Acl = Phi[idx] - Gamma[idx] @ Kw
            W = Q[None] + np.swapaxes(Kw, 1, 2) @ R[None] @ Kw
            P = stein_batch(Acl, W)
            Kn = _gains_batch(Phi[idx], Gamma[idx], R, P)
            change = np.linalg.norm(Kn - Kw, axis=(1, 2)) / np.linalg.norm(Kn, axis=(1, 2))
            done = change <= TOL
            K[idx[done]] = Kn[done]
            ok[idx[done]] = True
            idx, Kw = idx[~done], Kn[~done]
        fin = np.flatnonzero(ok)
        if fin.size:
            bad = fin[_radius_batch(Phi[fin] - Gamma[fin] @ K[fin]) >= 1.0]
            ok[bad] = False
    fallbacks = 0
    for k in range(N):
        if not ok[k] and k not in anchor_set:
            fallbacks += 1
            Kk = _direct(Phi[k], Gamma[k], Q, R)
            if Kk is not None:
                K[k] = Kk
                ok[k] = True
    K[~ok] = np.nan
    return LqrResult(K=K, ok=ok, warm_steps=steps, fallbacks=fallbacks)
