"""The touchdown budget's texts: the build summary's paragraph and the refusal's line."""

from __future__ import annotations

import math

from amb_codegen.config import Config
from amb_codegen.quantize.detector import Detector
from amb_codegen.verify.detection import DECLARE_PERIODS, HORIZON_S
from amb_codegen.verify.load import CLEARANCE_SHARE
from amb_codegen.verify.touchdown_cases import TOUCHDOWN_MARGIN, Case

__all__ = ["paragraph", "refusal"]


def refusal(
    worst: Case, t_flag: float, t_sw: float, flag_margin: float, remedy: str, cfg: Config
) -> str:
    """The refusal's line: mode, coil, speed, the failing path's figures and the remedy.

    Parameters
    ----------
    worst : Case
        The case of least margin.
    t_flag, t_sw : float
        The amplifier flag's detection time and the switch time [s].
    flag_margin : float
        The amplifier flag path's margin.
    remedy : str
        The checked remedy's text (:func:`amb_codegen.verify.touchdown_remedy.remedy`).
    cfg : Config

    Returns
    -------
    str
    """
    lim = CLEARANCE_SHARE * cfg.fault.touchdown_clearance
    if worst.margin >= TOUCHDOWN_MARGIN:  # the flag path fails
        what = (
            f"amplifier flag {(t_flag + t_sw) * 1e3:.2f} ms, margin {flag_margin:.2f} < "
            f"{TOUCHDOWN_MARGIN:g}"
        )
    else:
        det = "never" if math.isinf(worst.detection_s) else f"{worst.detection_s * 1e3:.2f} ms"
        what = (
            f"declared {det} + switch {t_sw * 1e3:.2f} ms against {worst.touchdown_s * 1e3:.2f} "
            f"ms to {lim * 1e6:g} um, margin {worst.margin:.2f} < {TOUCHDOWN_MARGIN:g}"
        )
    return (
        f"fault timing too late: mode NORMAL, dead coil {worst.coil} at "
        f"{worst.speed_rad_s:.1f} rad/s: {what}; {remedy}"
    )


def paragraph(
    cfg: Config,
    det: Detector,
    worst: Case,
    cs: list[Case],
    det_worst: float,
    t_flag: float,
    t_sw: float,
    shortest: float,
    flag_margin: float,
    ok: bool,
    remedy: str,
) -> str:
    """The build summary's paragraph of the fault timing (with the remedy when not ``ok``).

    Parameters
    ----------
    cfg : Config
    det : Detector
        The quantized detector (allowance, threshold, false-alarm bound).
    worst : Case
        The case of least margin.
    cs : list of Case
        Every case (their speeds are counted).
    det_worst : float
        The longest detection time of any declared row [s].
    t_flag, t_sw : float
        The amplifier flag's detection time and the switch time [s].
    shortest : float
        The shortest time to touchdown of any row [s].
    flag_margin : float
        The amplifier flag path's margin.
    ok : bool
        Both margins at least :data:`TOUCHDOWN_MARGIN`.
    remedy : str
        The checked remedy's text ("" when ``ok``).

    Returns
    -------
    str
    """
    f = cfg.fault
    lim = CLEARANCE_SHARE * f.touchdown_clearance
    head = (
        f"fault timing: a dead coil while the normal law still runs, from the rotor at rest at "
        f"{f.initial_offset * 1e6:g} um on every sensor, every sign and every coil, over "
        f"{len({c.speed_rad_s for c in cs})} speeds; the current-residual CUSUM (allowance "
        f"{det.allowance_a:g} A, threshold {det.limit_a:.3g} A periods, false alarm <= "
        f"{det.false_alarm_bound:.1g} in {f.false_alarm_periods} periods) declares within "
        f"{det_worst * 1e3:.2f} ms at worst; "
    )
    if math.isinf(worst.margin):
        body = f"no case reaches {lim * 1e6:g} um within {HORIZON_S:g} s"
    else:
        body = (
            f"tightest margin: coil {worst.coil} at {worst.speed_rad_s:.1f} rad/s, declared and "
            f"switched in {(worst.detection_s + t_sw) * 1e3:.2f} ms (incl. {DECLARE_PERIODS} "
            f"period to switch and {t_sw * 1e3:.2f} ms until the fault-mode references reach "
            f"the coils) against {worst.touchdown_s * 1e3:.2f} ms to {lim * 1e6:g} um (half the "
            f"touchdown clearance)"
        )
    flag = (
        f"; by amplifier flag ({f.amp_fault_periods} periods) {(t_flag + t_sw) * 1e3:.2f} ms "
        f"against the shortest {shortest * 1e3:.2f} ms (margin {flag_margin:.2f})"
    )
    verdict = (
        f"; margin {worst.margin:.2f} >= {TOUCHDOWN_MARGIN:g}: ok"
        if ok
        else f"; margin {min(worst.margin, flag_margin):.2f} < {TOUCHDOWN_MARGIN:g}: the fault "
        f"mode would come too late (mode NORMAL, coil {worst.coil}, {worst.speed_rad_s:.1f} "
        f"rad/s); {remedy}"
    )
    return head + body + flag + verdict + "."
