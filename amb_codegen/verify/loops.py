"""The loop as the firmware implements it: its gain sets on the fine grid and its matrices.

Shared by verification (:mod:`amb_codegen.verify`, which judges the eigenvalues) and the design
report (:mod:`amb_codegen.report`, which draws them and computes the sensitivity): both see the
same grid, the same gain sets in force and the same law.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.law.description import ModeLaw, configured
from amb_codegen.law.scheduler import Scheduler, fine_grid
from amb_codegen.law.statespace import (
    ClosedLoop,
    Controller,
    closed_loop,
    closed_loop_io,
    controller,
)
from amb_codegen.model import discretize, loop_plant
from amb_codegen.threads import cores

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Matrices per chunk of :func:`eigvals` below which a thread costs more than it saves.
MIN_CHUNK = 1024


@dataclass(frozen=True)
class Loops:
    """Every loop the verification closes for one mode: a gain set in force at a grid speed.

    Attributes
    ----------
    grid : ndarray, shape (S,)
        The fine speed grid [rad/s] (:func:`amb_codegen.law.scheduler.fine_grid` plus the critical
        speeds).
    rows : ndarray of int, shape (L,)
        Grid index of each loop (one or two loops per speed, see
        :meth:`amb_codegen.law.scheduler.Scheduler.gain_sets`).
    Phi, Gamma, Gd : ndarray, shapes (L, n, n), (L, n, nu) and (L, n, 4)
        ZOH plant at each loop's speed (:func:`amb_codegen.model.loop_plant`: the rotor's 8
        states and, with amplifiers, the nu coil currents): state, current references, COG load.
    C : ndarray, shape (4, n)
        Sensor matrix.
    gains : dict
        The gains in force by block of :attr:`law` (``"P"``: shape (L, nu, 4), ...; NaN
        where no stabilizing LQR exists).
    finite : ndarray of bool, shape (L,)
        All gains of the loop are finite.
    law : ModeLaw
        The mode's law (:func:`amb_codegen.law.description.configured`).
    Gw : ndarray, shape (L, n, nu), optional
        ZOH input of the noise on the coil currents (``Gamma`` when omitted).
    """

    grid: Array
    rows: NDArray[np.intp]
    Phi: Array
    Gamma: Array
    Gd: Array
    C: Array
    gains: dict[str, Array]
    finite: NDArray[np.bool_]
    law: ModeLaw
    Gw: Array | None = None

    def controller(self, Ts: float) -> Controller:
        """The law of every loop as a state-space controller."""
        return controller(self.law, self.gains, Ts)

    @property
    def speeds(self) -> Array:
        """Speed of each loop [rad/s]."""
        return self.grid[self.rows]


def mode_loops(cfg: Config, sched: ModeSchedule, extra: Sequence[float] = ()) -> Loops:
    """Every gain set in force on the fine grid (plus the ``extra`` speeds) of one mode.

    The loops :func:`amb_codegen.verify.verify_mode` closes, with the critical speeds of the
    analysis as ``extra``.
    """
    v = cfg.verify
    scheduler = Scheduler(sched.speeds, cfg.schedule.method, cfg.schedule.hysteresis)
    grid = fine_grid(sched.speeds, v.grid_factor, tuple(extra))
    plants = discretize(loop_plant(cfg, sched.name), grid, cfg.Ts)
    law = configured(cfg, sched.mode)
    blocks = [np.asarray(getattr(sched, str(b.block))) for b in law.blocks]
    flat = np.concatenate([g.reshape(g.shape[0], -1) for g in blocks], axis=1)
    idx, G = scheduler.gain_sets(flat, grid)
    gains: dict[str, Array] = {}
    col = 0
    for b, g in zip(law.blocks, blocks, strict=True):
        width = g.shape[1] * g.shape[2]
        gains[str(b.block)] = G[:, col : col + width].reshape(-1, *g.shape[1:])
        col += width
    return Loops(
        grid=grid,
        rows=idx,
        Phi=plants.Phi[idx],
        Gamma=plants.Gamma[idx],
        Gd=plants.Gd[idx],
        C=plants.C,
        gains=gains,
        finite=np.all(np.isfinite(G), axis=1),
        law=law,
        Gw=plants.Gw[idx],
    )


def loop_matrices(loops: Loops, Ts: float, delay: int) -> Array:
    """:func:`closed_loop` of every loop in ``loops`` (rows without finite gains zeroed)."""
    A = closed_loop(loops.Phi, loops.Gamma, loops.C, loops.controller(Ts), delay)
    A[~loops.finite] = 0.0
    return A


def loop_io(loops: Loops, Ts: float, delay: int) -> ClosedLoop:
    """:func:`closed_loop_io` of every loop: with its load, noise inputs and outputs."""
    return closed_loop_io(
        loops.Phi, loops.Gamma, loops.Gd, loops.C, loops.controller(Ts), delay, loops.Gw
    )


def loop_poles(loops: Loops, Ts: float, delay: int) -> CArray:
    """Eigenvalues of every :func:`loop_matrices` of ``loops``, shape (L, size), complex."""
    return eigvals(loop_matrices(loops, Ts, delay))


def eigvals(A: Array) -> CArray:
    """``np.linalg.eigvals`` of a stack ``A`` (shape (L, n, n)), in one chunk per core.

    numpy releases the GIL inside LAPACK, so the chunks run in parallel; each matrix is solved
    exactly as ``np.linalg.eigvals`` solves it alone or in the whole stack, so the eigenvalues
    are equal to the bit. Returned as complex.
    """
    n = min(cores(), A.shape[0] // MIN_CHUNK)
    if n <= 1:
        return np.asarray(np.linalg.eigvals(A), dtype=np.complex128)
    with ThreadPoolExecutor(n) as pool:
        parts = list(pool.map(np.linalg.eigvals, np.array_split(A, n)))
    return np.concatenate([np.asarray(z, dtype=np.complex128) for z in parts])
