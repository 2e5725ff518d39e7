"""Loops of chosen gain sets at chosen speeds, and whether each meets the margins.

The speed-validity checks (:mod:`amb_codegen.verify.fallback`, :mod:`amb_codegen.verify.hold`)
close a mode's plant at some speeds with a gain set that is not the one the schedule has there:
:func:`gain_sets` picks table sets, :func:`set_loops` closes the loops (the verified loop of
:mod:`amb_codegen.verify.loops`) and :func:`judge` tells which miss ``verify.decay_rate_min``
or ``verify.damping_min`` at delay 0 or ``verify.delay_periods``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.law.description import describe
from amb_codegen.model import discretize, loop_plant
from amb_codegen.quantize.filter import configured
from amb_codegen.verify import pole_metrics
from amb_codegen.verify.loops import Loops, loop_poles

__all__ = ["gain_sets", "judge", "set_loops"]

Array = NDArray[np.float64]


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
    plants = discretize(loop_plant(cfg, ms.name), grid[at], cfg.Ts)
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
    """Per loop: misses the margins at some delay, and its largest |z|."""
    v = cfg.verify
    bad = ~loops.finite.copy()
    rho = np.zeros(loops.rows.size)
    for delay in sorted({0, v.delay_periods}):
        z = loop_poles(loops, cfg.Ts, delay)
        decay, damping, _ = pole_metrics(z, cfg.Ts)
        bad |= ((decay < v.decay_rate_min) | (damping < v.damping_min)).any(axis=1)
        rho = np.maximum(rho, np.abs(z).max(axis=1))
    return bad, rho
