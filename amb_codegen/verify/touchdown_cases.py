"""The touchdown budget's cases: the worst envelope state of each dead coil and speed, and the
margin it must keep.

A case's margin is its time to touchdown over the time detection plus switch take
(:mod:`amb_codegen.verify.detection`); the budget (:mod:`amb_codegen.verify.touchdown`) requires
:data:`TOUCHDOWN_MARGIN` of the worst.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from amb_codegen.config import Config
from amb_codegen.interface import CURRENTS
from amb_codegen.verify.detection import DECLARE_PERIODS, Phase

__all__ = ["TOUCHDOWN_MARGIN", "Case", "cases"]

#: Required ratio of the time to touchdown to the time detection plus switch take: the rotor
#: has moved at most about half the way to the limit when the fault mode takes over (for an
#: exponential drift, a deviation of sqrt(offset * limit)).
TOUCHDOWN_MARGIN = 2.0


@dataclass(frozen=True)
class Case:
    """One dead coil at one speed, the worst of the envelope's initial states.

    ``detection_s`` and ``touchdown_s`` are ``inf`` when the detector does not declare, or the
    rotor does not reach the limit, within :data:`~amb_codegen.verify.detection.HORIZON_S`.
    """

    coil: str
    speed_rad_s: float
    detection_s: float
    touchdown_s: float
    margin: float


def cases(cfg: Config, phases: list[Phase]) -> list[Case]:
    """The worst envelope state of every coil and speed."""
    Ts = cfg.Ts
    t_sw = cfg.verify.delay_periods * Ts
    out: list[Case] = []
    for ph in phases:
        kd = ph.declared
        t_det = np.where(kd >= 0, (kd + DECLARE_PERIODS) * Ts, math.inf)
        t_td = np.where(ph.touchdown >= 0, ph.touchdown * Ts, math.inf)
        with np.errstate(invalid="ignore"):
            margin = np.where(np.isinf(t_td), math.inf, t_td / (t_det + t_sw))
        for w in np.unique(ph.speeds):
            rows = np.flatnonzero(ph.speeds == w)
            j = rows[int(np.argmin(margin[rows]))]
            out.append(
                Case(CURRENTS[ph.coil], float(w), float(t_det[j]), float(t_td[j]), float(margin[j]))
            )
    return out
