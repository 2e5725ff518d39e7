"""The synchronous response with and without the notch: each mode's unbalance current and orbit
over its fine grid, from the linear loop.

Without the notch it is :func:`amb_codegen.verify.unbalance.mode_response` (the build's
unbalance check); with it the same steady state of the loops with the notch in their law
(:func:`amb_codegen.verify.notch.on`: the table's ``T`` of the gain set in force, the exact
speed's rotation, output factor and fade weight). Where the notch is faded out (weight 0) its
output is 0 and the response is the one without it. Static and couple parts are added (their
relative phase is unknown), worst over delays 0 and ``verify.delay_periods``, as in the
unbalance check.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.law.notch import fade_weight
from amb_codegen.verify.loops import Loops
from amb_codegen.verify.notch import NotchTable, on
from amb_codegen.verify.unbalance import SyncResponse, mode_response

Array = NDArray[np.float64]


@dataclass(frozen=True)
class NotchSync:
    """One mode's synchronous response per loop of its fine grid (``off.speeds``): without
    (``off``) and with the notch (``on``, the same loops), and the fade weight of each."""

    mode: str
    weight: Array
    off: SyncResponse
    on: SyncResponse

    @property
    def band(self) -> NDArray[np.bool_]:
        """The loops at full rejection (weight 1)."""
        return np.asarray(self.weight >= 1.0, dtype=np.bool_)

    @property
    def reduction_db(self) -> Array:
        """The synchronous current's reduction by the notch per loop [dB] (0 where the notch
        is faded out; capped at 200 dB where the current with it is 0)."""
        ratio = self.on.current / np.maximum(self.off.current, 1e-300)
        return np.asarray(-20.0 * np.log10(np.maximum(ratio, 1e-10)), dtype=np.float64)


def mode_sync(cfg: Config, sched: ModeSchedule, tab: NotchTable, loops: Loops) -> NotchSync:
    """:class:`NotchSync` of one mode on ``loops`` (its finite loops; the notch's table
    ``tab``)."""
    lp = loops.take(np.flatnonzero(loops.finite))
    r = cfg.unbalance_rejection
    off = mode_response(cfg, sched.name, lp)
    w = fade_weight(lp.speeds, r.band, r.fade)
    runs = np.flatnonzero(w > 0.0)
    orbit, current = off.orbit.copy(), off.current.copy()
    if runs.size:
        part = mode_response(cfg, sched.name, on(cfg, lp, sched, tab))
        orbit[runs], current[runs] = part.orbit, part.current
    return NotchSync(sched.name, w, off, replace(off, orbit=orbit, current=current))


__all__ = ["NotchSync", "mode_sync"]
