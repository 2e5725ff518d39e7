"""The law's linear view: the controller as a state-space system, closed with the plant.

Assembled from the terms of :class:`~amb_codegen.law.description.ModeLaw`: each additive term
is a block ``xi+ = A xi + B y``, ``c = C xi + D y``; a series term (the bending filter) is a
block from ``y`` to the four signals the additive terms read instead (:func:`series`). The
controller's state is the terms' states stacked in term order, its output the accumulator
``acc = sum c`` and the law ``u = -acc`` (no saturation: the verified loop is the unsaturated
one). Every array is batched over L loops (a gain set in
force at a speed).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.law.description import ModeLaw

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


@dataclass(frozen=True)
class Controller:
    """``xi+ = A xi + B y``, ``acc = C xi + D y``, ``u = -acc``, batched over L loops.

    Shapes: A (L, n, n), B (L, n, 4), C (L, nu, n), D (L, nu, 4).
    """

    A: Array
    B: Array
    C: Array
    D: Array

    def response(self, z: CArray) -> CArray:
        """``K(z) = C (zI - A)^-1 B + D`` on frequencies ``z`` (L, F) -> (L, F, nu, 4); the
        law is ``u = -K(z) y``."""
        L, n = self.A.shape[0], self.A.shape[1]
        K = np.broadcast_to(self.D[:, None], (L, z.shape[1], *self.D.shape[1:])).astype(
            np.complex128
        )
        if n == 0:
            return np.asarray(K, dtype=np.complex128)
        M = z[:, :, None, None] * np.eye(n) - self.A[:, None]
        X = np.linalg.solve(M, np.broadcast_to(self.B[:, None], (*M.shape[:2], *self.B.shape[1:])))
        return np.asarray(K + np.einsum("lij,lfjk->lfik", self.C, X), dtype=np.complex128)


def controller(law: ModeLaw, gains: Mapping[str, Array], Ts: float) -> Controller:
    """The controller of ``law`` with the designed gains ``gains`` (block -> (L, nu, cols)).

    Parameters
    ----------
    law : ModeLaw
        The mode's terms.
    gains : mapping
        Each gain block's designed gains, SI units (:class:`amb_codegen.design.ModeSchedule`).
    Ts : float
        Sampling period [s].
    """
    L = next(iter(gains.values())).shape[0] if gains else 1
    parts = [
        t.linear(law, gains[t.block] if t.block is not None else None, Ts, L)
        for t in law.terms
        if not t.series
    ]
    n = sum(p[0].shape[1] for p in parts)
    nu = law.rows
    A = np.zeros((L, n, n))
    B = np.zeros((L, n, 4))
    C = np.zeros((L, nu, n))
    D = np.zeros((L, nu, 4))
    k = 0
    for a, b, c, d in parts:
        m = a.shape[1]
        A[:, k : k + m, k : k + m] = a
        B[:, k : k + m] = b
        C[:, :, k : k + m] = c
        D += d
        k += m
    ctl = Controller(A, B, C, D)
    # the prefilters, innermost last: each feeds the law so far (its states go first, in
    # term order, as the terms' states are stacked)
    for t in reversed([t for t in law.terms if t.series]):
        ctl = series(t.linear(law, None, Ts, L), ctl)
    return ctl


def series(pre: tuple[Array, Array, Array, Array], ctl: Controller) -> Controller:
    """``ctl`` reading the outputs of the block ``pre`` (4 in, 4 out) instead of ``y``:
    ``K(z) F(z)``, state ``[xi_pre, xi_ctl]``."""
    Af, Bf, Cf, Df = pre
    L, m, n = Af.shape[0], Af.shape[1], ctl.A.shape[1]
    A = np.zeros((L, m + n, m + n))
    A[:, :m, :m] = Af
    A[:, m:, :m] = ctl.B @ Cf
    A[:, m:, m:] = ctl.A
    B = np.concatenate([Bf, ctl.B @ Df], axis=1)
    C = np.concatenate([ctl.D @ Cf, ctl.C], axis=2)
    return Controller(A, B, C, ctl.D @ Df)


@dataclass(frozen=True)
class ClosedLoop:
    """The implemented loop with its inputs and outputs, batched over L loops.

    ``X+ = A X + Bd d + Bv v + Bi w``; the reference computed in the period is
    ``u = Cu X + Dv v`` and the sensors read ``y = Cy X + v``. ``d`` is the plant's disturbance
    input (the columns of ``Gd``, held over the period), ``v`` noise added to the four sensor
    signals the law reads, ``w`` noise added to the currents the coils carry (the working
    coils, order of ``Gamma``'s columns; input ``Gw``, which is ``Gamma`` without amplifier
    states). State ``X = [z, xi, u_{k-1} (delay 1 only)]``.
    """

    A: Array
    Bd: Array
    Bv: Array
    Bi: Array
    Cy: Array
    Cu: Array
    Dv: Array


def closed_loop_io(
    Phi: Array,
    Gamma: Array,
    Gd: Array,
    Cy: Array,
    ctl: Controller,
    delay: int,
    Gw: Array | None = None,
) -> ClosedLoop:
    """The plant closed with the controller, with disturbance, noise and output matrices.

    Parameters
    ----------
    Phi, Gamma, Gd : ndarray, shapes (L, n, n), (L, n, nu) and (L, n, nd)
        ZOH plant of each loop: state, currents, disturbance.
    Cy : ndarray, shape (4, n)
        Sensor matrix, ``y = Cy z``.
    ctl : Controller
        The law (:func:`controller`).
    delay : int
        0: the reference acts in the period it is computed; 1: in the next one (state then
        also holds the pending reference ``u_{k-1}``).
    Gw : ndarray, shape (L, n, nu), optional
        ZOH input of the current noise (:attr:`amb_codegen.model.DiscretePlants.Gw`);
        ``Gamma`` when omitted (the plant's input is the coil current itself).
    """
    Gw = Gamma if Gw is None else Gw
    L, n, _ = Phi.shape
    nu = Gamma.shape[2]
    nc = ctl.A.shape[1]
    size = n + nc + (nu if delay else 0)
    A = np.zeros((L, size, size))
    ic, iu = n, n + nc
    Cu = np.zeros((L, nu, size))
    Cu[:, :, :n] = -np.einsum("kij,jl->kil", ctl.D, Cy)  # u_k in terms of z_k
    Cu[:, :, ic:iu] = -ctl.C  # ... and of the controller's state
    Dv = -ctl.D
    Bv = np.zeros((L, size, 4))
    Bi = np.zeros((L, size, nu))
    Bd = np.zeros((L, size, Gd.shape[2]))
    Bd[:, :n] = Gd
    if delay == 0:
        A[:, :n] = _padded(Phi, size) + Gamma @ Cu
        Bv[:, :n] = Gamma @ Dv
        Bi[:, :n] = Gw
    else:
        A[:, :n, :n] = Phi
        A[:, :n, iu:] = Gamma
        A[:, iu:] = Cu
        Bv[:, iu:] = Dv
        Bi[:, :n] = Gw
    A[:, ic:iu, :n] = np.einsum("kij,jl->kil", ctl.B, Cy)
    A[:, ic:iu, ic:iu] = ctl.A
    Bv[:, ic:iu] = ctl.B
    CyX = np.zeros((Cy.shape[0], size))
    CyX[:, :n] = Cy
    return ClosedLoop(A=A, Bd=Bd, Bv=Bv, Bi=Bi, Cy=CyX, Cu=Cu, Dv=Dv)


def _padded(Phi: Array, size: int) -> Array:
    """``Phi`` padded with zero columns to the closed loop's ``size`` (the plant's rows)."""
    L, n, _ = Phi.shape
    out = np.zeros((L, n, size))
    out[:, :, :n] = Phi
    return out


@dataclass(frozen=True)
class LoopBlocks:
    """The part of :func:`closed_loop`'s matrices that the controller and the sensors give: the
    same for every plant closed with the same law, gains and sensor matrix (say, every corner
    of the tolerance box); :func:`close` adds the plant.

    ``template`` (L, N, N) is the closed loop with the plant's rows zero, ``Cu`` (L, nu, N) the
    reference's row (delay 0 adds ``Gamma @ Cu`` to the plant's rows), ``n`` the plant's states.
    """

    template: Array
    Cu: Array
    n: int
    delay: int


def loop_blocks(Cy: Array, ctl: Controller, n: int, nu: int, delay: int) -> LoopBlocks:
    """The controller's :class:`LoopBlocks` for plants of ``n`` states and ``nu`` inputs with
    sensor matrix ``Cy`` (the entries of :func:`closed_loop_io`'s ``A``, computed alike)."""
    L, nc = ctl.A.shape[0], ctl.A.shape[1]
    size = n + nc + (nu if delay else 0)
    ic, iu = n, n + nc
    A = np.zeros((L, size, size))
    Cu = np.zeros((L, nu, size))
    Cu[:, :, :n] = -np.einsum("kij,jl->kil", ctl.D, Cy)
    Cu[:, :, ic:iu] = -ctl.C
    if delay != 0:
        A[:, iu:] = Cu
    A[:, ic:iu, :n] = np.einsum("kij,jl->kil", ctl.B, Cy)
    A[:, ic:iu, ic:iu] = ctl.A
    return LoopBlocks(A, Cu, n, delay)


def close(Phi: Array, Gamma: Array, blocks: LoopBlocks) -> Array:
    """:func:`closed_loop` of the plants ``Phi``, ``Gamma`` (L, n, n), (L, n, nu) with the
    controller's ``blocks`` (equal to the bit)."""
    A = blocks.template.copy()
    n = blocks.n
    if blocks.delay == 0:
        A[:, :n] = _padded(Phi, A.shape[2]) + Gamma @ blocks.Cu
    else:
        A[:, :n, :n] = Phi
        A[:, :n, A.shape[2] - Gamma.shape[2] :] = Gamma  # u_{k-1}
    return A


def closed_loop(Phi: Array, Gamma: Array, Cy: Array, ctl: Controller, delay: int) -> Array:
    """Closed-loop matrices of the plant with the controller (stacked over the first axis).

    The ``A`` of :func:`closed_loop_io` without a disturbance input.

    Returns
    -------
    ndarray, shape (L, N, N)
        State ``[z (n), xi (controller), u_{k-1} (nu, delay 1 only)]``.
    """
    return close(Phi, Gamma, loop_blocks(Cy, ctl, Phi.shape[1], Gamma.shape[2], delay))
