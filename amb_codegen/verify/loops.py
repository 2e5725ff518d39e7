"""The loop as the firmware implements it: its gain sets on the fine grid and its matrices.

Shared by verification (:mod:`amb_codegen.verify`, which judges the eigenvalues) and the design
report (:mod:`amb_codegen.report`, which draws them and computes the sensitivity): both see the
same grid, the same gain sets in force and the same law.
"""

from __future__ import annotations

import hashlib
import itertools
import threading
from collections import OrderedDict, deque
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.law.description import ModeLaw, describe
from amb_codegen.law.scheduler import Scheduler, fine_grid
from amb_codegen.law.statespace import (
    ClosedLoop,
    Controller,
    LoopBlocks,
    close,
    closed_loop,
    closed_loop_io,
    controller,
    loop_blocks,
)
from amb_codegen.model import DiscretePlants, discretize, loop_plant
from amb_codegen.quantize.filter import configured, derivative_term
from amb_codegen.threads import cores

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Matrices per chunk of :func:`eigvals` below which a thread costs more than it saves (192
#: matrices of 24 states are ~10 ms of LAPACK, a thread's start ~0.1 ms): the verification's
#: stacks of one mode and delay (466 loops on the default) go to two cores.
MIN_CHUNK = 192
#: Matrices per task of :func:`eigvals_each` (a few ms of LAPACK each: the workers stay busy
#: while the caller makes the next stacks).
TASK = 256
#: Tasks of :func:`eigvals_each` under way per worker at most (bounds the memory of the stacks
#: made ahead).
AHEAD = 3
#: Matrices whose eigenvalues :func:`eigvals_kept` keeps (least recently used out first; ~0.5
#: kB each at 24 states): the nominal loops, which the verification, the tolerance corners'
#: nominal point and the noise's stability check close alike.
KEPT_MATRICES = 32768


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
        The mode's law (:func:`amb_codegen.quantize.filter.configured`).
    Gw : ndarray, shape (L, n, nu)
        ZOH input of the noise on the coil currents.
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
    Gw: Array

    def controller(self, Ts: float) -> Controller:
        """The law of every loop as a state-space controller."""
        return controller(self.law, self.gains, Ts)

    @property
    def speeds(self) -> Array:
        """Speed of each loop [rad/s]."""
        return self.grid[self.rows]

    def take(self, keep: NDArray[np.intp] | NDArray[np.bool_]) -> Loops:
        """The loops ``keep`` (indices or mask) of these, on the same grid."""
        return replace(self, **{f: _index(getattr(self, f), keep) for f in _per_loop()})

    @staticmethod
    def concat(parts: Sequence[Loops]) -> Loops:
        """The loops of ``parts`` (one mode, one grid: say every corner's) as one stack."""
        return replace(parts[0], **{f: _stack([getattr(p, f) for p in parts]) for f in _per_loop()})

    def with_gains(self, cfg: Config, sched: ModeSchedule) -> Loops:
        """The same plants with the gain sets of ``sched`` in force (the same grid and rows).

        Raises ``ValueError`` if the scheduler holds a different number of sets (``sched``
        must be a table of the same speeds).
        """
        rows, gains, finite = gains_in_force(cfg, sched, self.grid)
        if not np.array_equal(rows, self.rows):
            raise ValueError("the schedule's gain sets are not those of these loops")
        return replace(self, gains=gains, finite=finite)


#: The fields of :class:`Loops` common to all its loops; every other field is per loop (its
#: arrays, or a dict of arrays, indexed by loop first).
SHARED_FIELDS = ("grid", "C", "law")


def _per_loop() -> list[str]:
    return [f.name for f in fields(Loops) if f.name not in SHARED_FIELDS]


def _index(v: Any, keep: NDArray[np.intp] | NDArray[np.bool_]) -> Any:
    return {k: g[keep] for k, g in v.items()} if isinstance(v, dict) else v[keep]


def _stack(vs: list[Any]) -> Any:
    if isinstance(vs[0], dict):
        return {k: np.concatenate([v[k] for v in vs]) for k in vs[0]}
    return np.concatenate(vs)


def mode_loops(cfg: Config, sched: ModeSchedule, extra: Sequence[float] = ()) -> Loops:
    """Every gain set in force on the fine grid (plus the ``extra`` speeds) of one mode.

    The loops :func:`amb_codegen.verify.verify_mode` closes, with the critical speeds of the
    analysis as ``extra``.
    """
    grid = fine_grid(sched.speeds, cfg.verify.grid_factor, tuple(extra))
    idx, gains, finite = gains_in_force(cfg, sched, grid)
    return _on_plant(cfg, sched.name, grid, idx, gains, finite, configured(cfg, sched.mode))


def table_loops(cfg: Config, sched: ModeSchedule) -> Loops:
    """One loop per table speed of ``sched``, closed with that table point's own gains (the
    loops a term tabulated with the gains is computed from)."""
    grid = np.asarray(sched.speeds, dtype=float)
    law = describe(sched.mode)
    gains = {str(b.block): np.asarray(getattr(sched, str(b.block))) for b in law.blocks}
    finite = np.all(
        [np.isfinite(g).reshape(g.shape[0], -1).all(axis=1) for g in gains.values()], axis=0
    )
    idx = np.arange(grid.size)
    return _on_plant(cfg, sched.name, grid, idx, gains, finite, configured(cfg, sched.mode))


def _on_plant(
    cfg: Config,
    name: str,
    grid: Array,
    idx: NDArray[np.intp],
    gains: dict[str, Array],
    finite: NDArray[np.bool_],
    law: ModeLaw,
    cache: bool = True,
) -> Loops:
    plants = discretize(loop_plant(cfg, name), grid, cfg.Ts, cache)
    return _from_plants(plants, grid, idx, gains, finite, law)


def _from_plants(
    plants: DiscretePlants,
    grid: Array,
    idx: NDArray[np.intp],
    gains: dict[str, Array],
    finite: NDArray[np.bool_],
    law: ModeLaw,
) -> Loops:
    return Loops(
        grid=grid,
        rows=idx,
        Phi=plants.Phi[idx],
        Gamma=plants.Gamma[idx],
        Gd=plants.Gd[idx],
        C=plants.C,
        gains=gains,
        finite=finite,
        law=law,
        Gw=plants.Gw[idx],
    )


def at_cutoff(cfg: Config, loops: Loops, cutoff_hz: float) -> Loops:
    """``loops`` (plants and gains of one mode) with the law of derivative cutoff
    ``cutoff_hz`` in place of its own."""
    term = derivative_term(cutoff_hz, cfg.Ts, cfg.limits.sensor_range)
    return replace(loops, law=describe(loops.law.mode, derivative=term))


def same_loops_on(
    cfg: Config,
    like: Loops,
    sched: ModeSchedule,
    cache: bool = True,
    plants: DiscretePlants | None = None,
) -> Loops:
    """:func:`mode_loops` of ``sched`` for ``cfg``, a configuration that differs from the one of
    ``like`` (that schedule's loops) only in the plant and the law: ``like``'s grid and gain sets
    (the very arrays, so :func:`loop_matrix_stacks` closes them with one controller) on
    ``cfg``'s plant. ``cache=False``: a plant met once (a tolerance corner's) is not kept;
    ``plants``: its zero-order hold on ``like.grid``, when the caller has it."""
    law = configured(cfg, sched.mode)
    if plants is None:
        plants = discretize(loop_plant(cfg, sched.name), like.grid, cfg.Ts, cache)
    return _from_plants(plants, like.grid, like.rows, like.gains, like.finite, law)


def gains_in_force(
    cfg: Config, sched: ModeSchedule, grid: Array
) -> tuple[NDArray[np.intp], dict[str, Array], NDArray[np.bool_]]:
    """Every gain set the scheduler can hold on ``grid``, by block of the mode's law.

    Returns the grid index of each set, the sets by block (``"P"``: shape (L, nu, 4), ...) and
    whether all gains of a set are finite.
    """
    scheduler = Scheduler(sched.speeds, cfg.schedule.method, cfg.schedule.hysteresis)
    law = describe(sched.mode)  # the gain blocks only: they do not depend on the cutoff
    blocks = [np.asarray(getattr(sched, str(b.block))) for b in law.blocks]
    flat = np.concatenate([g.reshape(g.shape[0], -1) for g in blocks], axis=1)
    idx, G = scheduler.gain_sets(flat, grid)
    gains: dict[str, Array] = {}
    col = 0
    for b, g in zip(law.blocks, blocks, strict=True):
        width = g.shape[1] * g.shape[2]
        gains[str(b.block)] = G[:, col : col + width].reshape(-1, *g.shape[1:])
        col += width
    return idx, gains, np.all(np.isfinite(G), axis=1)


def influence(cfg: Config, sched: ModeSchedule, grid: Array) -> Array:
    """How much each table point's gains enter each gain set on ``grid``: shape (L, N).

    Row ``l`` is the weight of every table point in the ``l``-th set of :func:`gains_in_force`
    (one 1 for ``nearest``; ``1 - t`` and ``t`` for ``interpolate``), so the sets a table
    point can change are the rows where its column is nonzero.
    """
    scheduler = Scheduler(sched.speeds, cfg.schedule.method, cfg.schedule.hysteresis)
    _, W = scheduler.gain_sets(np.eye(sched.speeds.size), grid)
    return np.asarray(W, dtype=np.float64)


def loop_matrices(loops: Loops, Ts: float, delay: int) -> Array:
    """:func:`closed_loop` of every loop in ``loops`` (rows without finite gains zeroed)."""
    A = closed_loop(loops.Phi, loops.Gamma, loops.C, loops.controller(Ts), delay)
    A[~loops.finite] = 0.0
    return A


def loop_matrix_stacks(items: Iterable[tuple[Loops, int]], Ts: float) -> Iterator[Array]:
    """:func:`loop_matrices` of every ``(loops, delay)`` item, in order, made as they are asked
    for. Items with the same gains (the same arrays, as :meth:`Loops.take` of one stack or
    :func:`same_loops_on` give), law and sensor matrix share the controller's blocks
    (:func:`~amb_codegen.law.statespace.loop_blocks`): only the plants are new."""
    shared: dict[tuple[int, int], tuple[Loops, LoopBlocks]] = {}
    for lp, delay in items:
        key = (id(lp.gains), delay)
        hit = shared.get(key)
        if hit is None or not _same_law(hit[0], lp):
            ctl = lp.controller(Ts)
            hit = (lp, loop_blocks(lp.C, ctl, lp.Phi.shape[1], lp.Gamma.shape[2], delay))
            shared[key] = hit
        A = close(lp.Phi, lp.Gamma, hit[1])
        A[~lp.finite] = 0.0
        yield A


def _same_law(a: Loops, b: Loops) -> bool:
    """``a`` and ``b`` close their plants with the same controller."""
    return (
        a.gains is b.gains
        and a.rows.size == b.rows.size
        and (a.law is b.law or a.law == b.law)
        and np.array_equal(a.C, b.C)
    )


def loop_io(loops: Loops, Ts: float, delay: int) -> ClosedLoop:
    """:func:`closed_loop_io` of every loop: with its load, noise inputs and outputs."""
    return closed_loop_io(
        loops.Phi, loops.Gamma, loops.Gd, loops.C, loops.controller(Ts), delay, loops.Gw
    )


def loop_poles(loops: Loops, Ts: float, delay: int) -> CArray:
    """Eigenvalues of every :func:`loop_matrices` of ``loops``, shape (L, size), complex
    (:func:`eigvals_kept`: a loop closed before is not solved again)."""
    return eigvals_kept(loop_matrices(loops, Ts, delay))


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


def eigvals_stacks(stacks: Sequence[Array]) -> list[CArray]:
    """:func:`eigvals` of several stacks at once, the eigenvalues split as given
    (:func:`eigvals_each`)."""
    return eigvals_each(stacks)


def _eig(A: Array) -> CArray:
    if A.shape[0] == 0:
        return np.empty(A.shape[:2], dtype=np.complex128)
    return np.asarray(np.linalg.eigvals(A), dtype=np.complex128)


_kept: OrderedDict[bytes, CArray] = OrderedDict()
_kept_lock = threading.Lock()


def _digest(a: Array) -> bytes:
    head = f"{a.dtype.str}{a.shape}".encode()
    return hashlib.blake2b(head + a.tobytes(), digest_size=20).digest()


def eigvals_kept(A: Array) -> CArray:
    """:func:`eigvals` of the stack ``A`` (L, n, n), each matrix's eigenvalues kept by a digest
    of its content: a matrix met before (the same loop closed by another stage) is not solved
    again. The eigenvalues of a matrix are the same alone or in any stack, so the result is
    equal to the bit to :func:`eigvals`'s. Thread-safe (the workers of :func:`eigvals_each`)."""
    A = np.ascontiguousarray(A)
    keys = [_digest(a) for a in A]
    out = np.empty(A.shape[:2], dtype=np.complex128)
    todo = []
    with _kept_lock:
        for i, k in enumerate(keys):
            z = _kept.get(k)
            if z is None:
                todo.append(i)
            else:
                _kept.move_to_end(k)
                out[i] = z
    if todo:
        new = eigvals(A[todo]) if len(todo) < len(keys) else eigvals(A)
        out[todo] = new
        with _kept_lock:
            for i, z in zip(todo, new, strict=True):
                _kept[keys[i]] = z
            while len(_kept) > KEPT_MATRICES:
                _kept.popitem(last=False)
    return out


def eigvals_each(stacks: Iterable[Array], kept: Iterable[bool] = ()) -> list[CArray]:
    """``np.linalg.eigvals`` of every stack of ``stacks`` (each shape (L, n, n)), in order.

    The stacks go in tasks of :data:`TASK` matrices to one worker thread per core
    (:func:`~amb_codegen.threads.cores`; numpy releases the GIL inside LAPACK) as ``stacks``
    yields them, so that a generator makes the next stacks (their plants, their closed loops)
    while the workers solve the last ones; at most :data:`AHEAD` tasks per worker wait. Each
    matrix is solved exactly as ``np.linalg.eigvals`` solves it alone or in any stack, so the
    eigenvalues are equal to the bit. Returned as complex.

    ``kept``: per stack (False past its end), whether its matrices go through
    :func:`eigvals_kept` (the loops another stage closes too).
    """
    n = cores()
    flags = itertools.chain(kept, itertools.repeat(False))
    if n <= 1:
        return [eigvals_kept(A) if k else _eig(A) for A, k in zip(stacks, flags, strict=False)]
    parts: list[list[Future[CArray]]] = []
    waiting: deque[Future[CArray]] = deque()
    with ThreadPoolExecutor(n) as pool:
        for A, k in zip(stacks, flags, strict=False):
            solve = eigvals_kept if k else _eig
            tasks = [pool.submit(solve, A[i : i + TASK]) for i in range(0, A.shape[0], TASK)]
            parts.append(tasks or [pool.submit(_eig, A)])
            waiting.extend(tasks)
            while len(waiting) > AHEAD * n:
                waiting.popleft().result()
        return [
            np.concatenate([t.result() for t in tasks]) if len(tasks) > 1 else tasks[0].result()
            for tasks in parts
        ]
