"""The touchdown budget's checked remedy: detector keys whose budget passes, found by trial.

When the residual detector declares too late, :func:`remedy` tries fewer periods to declare
(``fault.residual_min_periods``), then a smaller allowance (``fault.residual_allowance``),
simulating the detection phases (:mod:`amb_codegen.verify.detection`) with each, and names the
first that keeps :data:`~amb_codegen.verify.touchdown_cases.TOUCHDOWN_MARGIN`.
"""

from __future__ import annotations

import math
from dataclasses import replace

from amb_codegen.config import Config, FaultConfig
from amb_codegen.design import Design
from amb_codegen.quantize.detector import Detector, detector
from amb_codegen.verify.detection import phases
from amb_codegen.verify.load import CLEARANCE_SHARE
from amb_codegen.verify.touchdown_cases import TOUCHDOWN_MARGIN, Case, cases

__all__ = ["REMEDY_FLOOR", "REMEDY_STEP", "REMEDY_TRIALS", "remedy"]

#: Trials per key of the checked remedy (each simulates the detection phases once).
REMEDY_TRIALS = 6
#: Allowance candidates of the checked remedy: the configured one divided by this, in turn ...
REMEDY_STEP = 1.5
#: ... if it stays above this many times the mean current-noise magnitude.
REMEDY_FLOOR = 1.5


def remedy(cfg: Config, des: Design, det: Detector, worst: Case, flag_margin: float) -> str:
    """A checked remedy: fewer periods to declare, or a smaller allowance, whose budget passes.

    Parameters
    ----------
    cfg : Config
        The configuration whose budget fails.
    des : Design
        Its normal mode is the law of the detection phases.
    det : Detector
        The detector of ``cfg``.
    worst : Case
        The case of least margin.
    flag_margin : float
        The amplifier flag path's margin (below :data:`TOUCHDOWN_MARGIN`: no detector key helps).

    Returns
    -------
    str
        The remedy's text: the key and value and the margin then, or why there is none.
    """
    f = cfg.fault
    room = (
        f"the rotor starts at fault.initial_offset = {f.initial_offset:g} m on every sensor "
        f"({math.sqrt(2) * f.initial_offset:g} m radially) with half of "
        f"fault.touchdown_clearance = {CLEARANCE_SHARE * f.touchdown_clearance:g} m to go"
    )
    if flag_margin < TOUCHDOWN_MARGIN:
        fewer = "fault.amp_fault_periods or " if f.amp_fault_periods > 1 else ""
        return (
            f"no checked remedy: even the amplifier flag comes too late ({room}); lower "
            f"{fewer}sampling.Ts, or give the rotor more room"
        )
    tried: list[str] = []

    def attempt(key: str, value: float, fault: FaultConfig) -> tuple[float, str]:
        """The margin with ``fault``, and the remedy's text when it passes ("" if not)."""
        trial = replace(cfg, fault=fault)
        d = detector(trial)
        margin = min(c.margin for c in cases(trial, phases(trial, des, d)))
        tried.append(f"fault.{key} = {value:g}")
        ok = margin >= TOUCHDOWN_MARGIN
        text = (
            f"set fault.{key} = {value:g} (checked: margin {margin:.2f} then; CUSUM threshold "
            f"{d.limit_a:.3g} A periods)"
        )
        return margin, text if ok else ""

    # fewer periods to declare: the detection time scales with them once they dominate, so
    # each trial rescales by its own margin, until one passes or one period is left
    m, margin = f.residual_min_periods, worst.margin
    for _ in range(REMEDY_TRIALS):
        if m <= 1:
            break
        m = max(1, min(m - 1, int(m * margin / TOUCHDOWN_MARGIN) - 1))
        margin, text = attempt("residual_min_periods", m, replace(f, residual_min_periods=m))
        if text:
            return text
    # a smaller allowance, in steps, while it stays above the current noise's mean magnitude
    floor = REMEDY_FLOOR * det.sigma * math.sqrt(2.0 / math.pi)
    allowance = f.residual_allowance
    for _ in range(REMEDY_TRIALS):
        allowance = float(f"{allowance / REMEDY_STEP:.3g}")
        if allowance <= floor:
            break
        _, text = attempt("residual_allowance", allowance, replace(f, residual_allowance=allowance))
        if text:
            return text
    return (
        "no checked remedy among "
        + (", ".join(tried) or "the detector's keys")
        + f": the current residual cannot declare coil {worst.coil} in time at "
        f"{worst.speed_rad_s:.1f} rad/s ({room}); the amplifier flag's margin passes"
    )
