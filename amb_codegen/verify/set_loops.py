"""Loops of chosen gain sets at chosen speeds, and whether each meets the margins.

The speed-validity checks (:mod:`amb_codegen.verify.fallback`, :mod:`amb_codegen.verify.hold`)
close a mode's plant at some speeds with a gain set that is not the one the schedule has there:
:func:`gain_sets` picks table sets, :func:`set_loops` closes the loops (the verified loop of
:mod:`amb_codegen.verify.loops`) and :func:`judge` tells which miss ``verify.decay_rate_min``
or ``verify.damping_min`` at delay 0 or ``verify.delay_periods``; :func:`screen` ranks a
table's sets held at every speed (:func:`constant`) on a few table speeds.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.law.description import describe
from amb_codegen.model import discretize, loop_plant
from amb_codegen.quantize.filter import configured
from amb_codegen.verify import pole_metrics
from amb_codegen.verify.bending import bending_poles
from amb_codegen.verify.loops import Loops, loop_poles

__all__ = [
    "MAX_CANDIDATES",
    "SCREEN_STRIDE",
    "constant",
    "gain_sets",
    "judge",
    "screen",
    "screen_points",
    "set_loops",
]

Array = NDArray[np.float64]

#: Most candidate sets verified on the fine grid per mode (the screen ranks them; each costs
#: one fine-grid verification).
MAX_CANDIDATES = 4
#: The screen closes every set at every this many table speeds (and both ends): a cheap
#: ranking, not a verdict.
SCREEN_STRIDE = 4


def gain_sets(ms: ModeSchedule, index: NDArray[np.intp]) -> dict[str, Array]:
    """Per gain block, the table sets ``index`` of ``ms`` (loops first)."""
    law = describe(ms.mode)
    return {str(b.block): np.asarray(getattr(ms, str(b.block)))[index] for b in law.blocks}


def set_loops(
    cfg: Config, ms: ModeSchedule, grid: Array, at: NDArray[np.intp], gains: dict[str, Array]
) -> Loops:
    """Loops closing the plants at ``grid[at]`` with the per-loop ``gains``.

    Parameters
    ----------
    cfg : Config
    ms : ModeSchedule
        The mode whose plant and law the loops close.
    grid : ndarray
        Speeds [rad/s].
    at : ndarray of int
        Per loop, its speed's index into ``grid``.
    gains : dict of str to ndarray
        Per gain block, the loops' gains (loops first).

    Returns
    -------
    Loops
    """
    speeds, inv = np.unique(at, return_inverse=True)  # each plant discretized once
    zoh = discretize(loop_plant(cfg, ms.name), grid[speeds], cfg.Ts)
    plants = replace(
        zoh, speeds=grid[at], Phi=zoh.Phi[inv], Gamma=zoh.Gamma[inv], Gd=zoh.Gd[inv], Gw=zoh.Gw[inv]
    )
    finite = np.all(
        np.stack([np.isfinite(g.reshape(g.shape[0], -1)).all(axis=1) for g in gains.values()]),
        axis=0,
    )
    return Loops(
        grid=grid,
        rows=at,
        Phi=plants.Phi,
        Gamma=plants.Gamma,
        Gd=plants.Gd,
        C=plants.C,
        gains=gains,
        finite=finite,
        law=configured(cfg, ms.mode),
        Gw=plants.Gw,
    )


def judge(cfg: Config, loops: Loops) -> tuple[NDArray[np.bool_], Array]:
    """Per loop: misses the margins at some delay (a bending mode's poles
    ``verify.bending_damping_min``, :mod:`amb_codegen.verify.bending`), and its largest |z|."""
    v = cfg.verify
    bad = ~loops.finite.copy()
    rho = np.zeros(loops.rows.size)
    for delay in sorted({0, v.delay_periods}):
        z = loop_poles(loops, cfg.Ts, delay)
        decay, damping, _ = pole_metrics(z, cfg.Ts)
        bp = bending_poles(cfg, loops, delay, z)
        rigid = (decay < v.decay_rate_min) | (damping < v.damping_min)
        bad |= (rigid & ~bp.mask).any(axis=1)
        bad |= (bp.damping < v.bending_damping_min).any(axis=1)
        rho = np.maximum(rho, np.abs(z).max(axis=1))
    return bad, rho


def constant(ms: ModeSchedule, k: int) -> ModeSchedule:
    """``ms`` with its set ``k`` in force at every table speed."""
    law = describe(ms.mode)
    n = ms.speeds.size
    blocks: dict[str, Any] = {
        str(b.block): np.repeat(getattr(ms, str(b.block))[k : k + 1], n, 0) for b in law.blocks
    }
    return replace(ms, ok=np.repeat(ms.ok[k : k + 1], n, 0), **blocks)


def screen_points(n: int) -> NDArray[np.intp]:
    """Table indices the screen closes each set at: both ends and every
    :data:`SCREEN_STRIDE`-th point between (the fine-grid verification follows)."""
    return np.unique(np.r_[np.arange(0, n, SCREEN_STRIDE), n - 1]).astype(np.intp)


def screen(cfg: Config, ms: ModeSchedule) -> tuple[tuple[int, ...], Array]:
    """Table sets meeting the margins at the :func:`screen_points` speeds, best first, and
    each set's largest |z| there (shape (N,))."""
    n = ms.speeds.size
    grid = np.asarray(ms.speeds, dtype=np.float64)[screen_points(n)]
    at = np.tile(np.arange(grid.size, dtype=np.intp), n)
    which = np.repeat(np.arange(n, dtype=np.intp), grid.size)
    bad, rho = judge(cfg, set_loops(cfg, ms, grid, at, gain_sets(ms, which)))
    fails = np.zeros(n, dtype=bool)
    worst = np.zeros(n)
    np.logical_or.at(fails, which, bad)
    np.maximum.at(worst, which, rho)
    order = [int(k) for k in np.argsort(worst, kind="stable") if not fails[k] and ms.ok[k]]
    return tuple(order), worst
