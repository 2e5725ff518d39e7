"""Discrete LQR over a sequence of neighbouring plants, warm-started from each neighbour.

The first point of a sequence is solved by :func:`scipy.linalg.solve_discrete_are`. Each
following point starts from its neighbour's gain, which stabilizes a plant a grid step away,
and refines it by Hewer's policy iteration: every step is one Stein (discrete Lyapunov)
equation solved by :func:`scipy.linalg.solve_discrete_lyapunov`, and it converges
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

#: Hewer steps before falling back to the direct solver; from a neighbour's gain the
#: relative gain change is below TOL after 3-4 steps (quadratic convergence).
MAX_STEPS = 8
#: Relative change of K in the last step at which the iteration stops. Hewer's iteration is
#: quadratic with a measured constant below 10 on these plants (changes 1.4e-2, 8.4e-4,
#: 3.8e-6, 9.2e-11 on the default), so after a step of size 1e-8 the remaining error is
#: ~1e-15, at round-off and far below the 1e-9 agreement with scipy's direct solver.
TOL = 1e-8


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


def _hewer(Phi: Array, Gamma: Array, Q: Array, R: Array, K0: Array) -> tuple[Array | None, int]:
    K = K0
    # Policy iteration keeps every iterate stabilizing once the first one is (Hewer 1971), so
    # the spectral radius is checked once, on the neighbour's gain.
    if _spectral_radius(Phi - Gamma @ K) >= 1.0:
        return None, 0
    for step in range(1, MAX_STEPS + 1):
        Acl = Phi - Gamma @ K
        P = scipy.linalg.solve_discrete_lyapunov(Acl.T, Q + K.T @ R @ K)
        K_new = _gain(Phi, Gamma, R, P)
        if np.linalg.norm(K_new - K) <= TOL * np.linalg.norm(K_new):
            if not np.all(np.isfinite(K_new)) or _spectral_radius(Phi - Gamma @ K_new) >= 1.0:
                return None, step
            return K_new, step
        K = K_new
    return None, MAX_STEPS


def dlqr_sequence(Phi: Array, Gamma: Array, Q: Array, R: Array) -> LqrResult:
    """Solve the discrete LQR for a stack of plants ordered so that neighbours are close.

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

    Returns
    -------
    LqrResult
        ``K`` of shape (N, m, n) minimizing ``sum z'Qz + u'Ru`` with ``u = -K z``.
    """
    N, n, _ = Phi.shape
    m = Gamma.shape[2]
    K = np.full((N, m, n), np.nan)
    ok = np.zeros(N, dtype=bool)
    prev: Array | None = None
    steps = 0
    fallbacks = 0
    for k in range(N):
        Kk: Array | None = None
        if prev is not None:
            Kk, used = _hewer(Phi[k], Gamma[k], Q, R, prev)
            steps += used
        if Kk is None:
            if prev is not None:
                fallbacks += 1
            Kk = _direct(Phi[k], Gamma[k], Q, R)
        if Kk is not None:
            K[k] = Kk
            ok[k] = True
        prev = Kk
    return LqrResult(K=K, ok=ok, warm_steps=steps, fallbacks=fallbacks)
