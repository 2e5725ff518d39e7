"""The implemented law as a linear system: closed-loop matrices with the discrete plant."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def closed_loop(
    Phi: Array,
    Gamma: Array,
    C: Array,
    P: Array,
    D: Array,
    I: Array,
    sensors: tuple[int, ...],
    Ts: float,
    delay: int,
) -> Array:
    """Closed-loop matrices of the implemented controller (stacked over the first axis).

    State ``[z (8), y_{k-1} (4), s (nu)]`` and, with ``delay = 1``, the pending reference
    ``u_{k-1} (nu)``. The law is ``u_k = -(P y_k + D (y_k - y_{k-1})/Ts + s_k)``,
    ``s_{k+1} = s_k - I y_int,k``.
    """
    N, n, _ = Phi.shape
    nu = Gamma.shape[2]
    ny = C.shape[0]
    E = np.eye(ny)[list(sensors)]
    size = n + ny + nu + (nu if delay else 0)
    A = np.zeros((N, size, size))
    iy, isx, iu = n, n + ny, n + ny + nu
    # u_k in terms of the state
    Uz = -np.einsum("kij,jl->kil", P + D / Ts, C)
    Uy = D / Ts
    Us = -np.broadcast_to(np.eye(nu), (N, nu, nu))
    if delay == 0:
        A[:, :n, :n] = Phi + Gamma @ Uz
        A[:, :n, iy:isx] = Gamma @ Uy
        A[:, :n, isx:iu] = Gamma @ Us
    else:
        A[:, :n, :n] = Phi
        A[:, :n, iu:] = Gamma
        A[:, iu:, :n] = Uz
        A[:, iu:, iy:isx] = Uy
        A[:, iu:, isx:iu] = Us
    A[:, iy:isx, :n] = C[None]
    A[:, isx:iu, :n] = -np.einsum("kij,jl->kil", I, E @ C)
    A[:, isx:iu, isx:iu] = np.eye(nu)[None]
    return A
