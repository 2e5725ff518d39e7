"""Fault timing: the touchdown budget of a dead coil, detected by the current residual or by the
amplifier's flag.

:func:`timing` simulates the detection phase of each of the four coils at each speed of the
normal mode's fine grid (:mod:`amb_codegen.verify.detection`: the loop that runs while the
detector gathers evidence, from every state of the operating envelope), takes the worst
initial state of each coil and speed (:mod:`amb_codegen.verify.touchdown_cases`) and compares
its time to half of ``fault.touchdown_clearance`` with the time detection plus switch take.

The build refuses a configuration whose worst case has ``time_to_touchdown / (detection +
switch) < TOUCHDOWN_MARGIN``, with a checked remedy (:mod:`amb_codegen.verify.touchdown_remedy`)
in its texts (:mod:`amb_codegen.verify.touchdown_text`). The amplifier-flag path
(``fault.amp_fault_periods``) is budgeted against the shortest time to touchdown of any case. A
second failure in a fault mode leaves no working bearing (mode OFF): the touchdown bearings
take the rotor, and no budget applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from amb_codegen.config import Config
from amb_codegen.design import Design
from amb_codegen.quantize.detector import detector
from amb_codegen.verify.detection import (
    DECLARE_PERIODS,
    HORIZON_S,
    Cusum,
    Phase,
    controller_at_rest,
    ctl_size,
    declared,
    detection_phase,
    envelope,
    phases,
)
from amb_codegen.verify.loops import mode_loops
from amb_codegen.verify.touchdown_cases import TOUCHDOWN_MARGIN, Case, cases
from amb_codegen.verify.touchdown_remedy import REMEDY_FLOOR, REMEDY_STEP, REMEDY_TRIALS, remedy
from amb_codegen.verify.touchdown_text import paragraph, refusal

__all__ = [
    "DECLARE_PERIODS",
    "HORIZON_S",
    "REMEDY_FLOOR",
    "REMEDY_STEP",
    "REMEDY_TRIALS",
    "TOUCHDOWN_MARGIN",
    "Case",
    "Cusum",
    "Phase",
    "Timing",
    "cases",
    "controller_at_rest",
    "ctl_size",
    "declared",
    "detection_phase",
    "envelope",
    "mode_loops",
    "phases",
    "timing",
]


@dataclass(frozen=True)
class Timing:
    """The fault-timing budget of one configuration.

    Attributes
    ----------
    worst : Case
        The case of least margin (normal mode, a dead coil, a speed).
    time_to_touchdown_s : float
        The worst case's time from the failure to half the clearance [s].
    detection_time_s : float
        The worst case's detection time ``(k_d + DECLARE_PERIODS) Ts`` [s].
    worst_detection_s : float
        The longest detection time of any coil, speed and initial state that is declared [s]
        (one that is not never touched down within :data:`HORIZON_S`, else its margin is 0).
    flag_detection_time_s : float
        Through the amplifier's fault flag, ``(amp_fault_periods + DECLARE_PERIODS) Ts``.
    switch_time_s : float
        From the first fault-mode period until its references drive the coil,
        ``delay_periods * Ts``.
    shortest_touchdown_s : float
        The shortest time to touchdown of any case [s] (the flag path's budget).
    margin : float
        ``time_to_touchdown_s / (detection_time_s + switch_time_s)`` of the worst case.
    flag_margin : float
        ``shortest_touchdown_s / (flag_detection_time_s + switch_time_s)``.
    ok : bool
        Both margins at least ``TOUCHDOWN_MARGIN``.
    text : str
        One paragraph for the build summary (with the checked remedy when not ok).
    refusal : str
        One line for a refusal (empty when ok): mode, coil, speed, figures, checked remedy.
    cases : tuple of Case
        The worst initial state of every coil and speed.
    """

    worst: Case
    time_to_touchdown_s: float
    detection_time_s: float
    worst_detection_s: float
    flag_detection_time_s: float
    switch_time_s: float
    shortest_touchdown_s: float
    margin: float
    flag_margin: float
    ok: bool
    text: str
    refusal: str
    cases: tuple[Case, ...]


def timing(cfg: Config, des: Design) -> Timing:
    """The fault-timing budget of ``cfg`` with the normal mode of ``des`` (module docstring).

    Parameters
    ----------
    cfg : Config
        Uses the rotor and bearings, the amplifier, ``sampling.Ts``, ``fault.*``,
        ``noise.current_rms`` and ``verify.delay_periods``.
    des : Design
        Its normal-mode schedule is the law of the detection phase.

    Returns
    -------
    Timing
        With ``ok`` False the controller cannot be trusted to switch before touchdown.
    """
    det = detector(cfg)
    ph = phases(cfg, des, det)
    cs = cases(cfg, ph)
    kd = np.concatenate([p.declared for p in ph])
    # rows never declared did not touch down either (else their margin is 0): not counted
    longest = (int(kd.max()) + DECLARE_PERIODS) * cfg.Ts if np.any(kd >= 0) else math.inf
    worst = min(cs, key=lambda c: c.margin)
    Ts = cfg.Ts
    t_sw = cfg.verify.delay_periods * Ts
    t_flag = (det.amp_periods + DECLARE_PERIODS) * Ts
    # the flag path's budget: the first touchdown of any row (no row stops before the first
    # touchdown, see detection_phase); a case is only the worst row of its speed, which may
    # have been stopped once declared, so its own time can be unknown
    tds = np.concatenate([p.touchdown for p in ph])
    shortest = float(tds[tds >= 0].min()) * Ts if np.any(tds >= 0) else math.inf
    flag_margin = shortest / (t_flag + t_sw)
    ok = worst.margin >= TOUCHDOWN_MARGIN and flag_margin >= TOUCHDOWN_MARGIN
    advice = "" if ok else remedy(cfg, des, det, worst, flag_margin)
    text = paragraph(cfg, det, worst, cs, longest, t_flag, t_sw, shortest, flag_margin, ok, advice)
    return Timing(
        worst=worst,
        time_to_touchdown_s=worst.touchdown_s,
        detection_time_s=worst.detection_s,
        worst_detection_s=longest,
        flag_detection_time_s=t_flag,
        switch_time_s=t_sw,
        shortest_touchdown_s=shortest,
        margin=worst.margin,
        flag_margin=flag_margin,
        ok=ok,
        text=text,
        refusal="" if ok else refusal(worst, t_flag, t_sw, flag_margin, advice, cfg),
        cases=tuple(cs),
    )
