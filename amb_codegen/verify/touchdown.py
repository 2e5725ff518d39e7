"""Fault timing: how long the rotor floats before it touches down, and how fast we react.

When an amplifier dies the rotor is, in the worst case, left floating: no bearing force but the
negative stiffness of both (hybrid, bias-flux) bearings, eq. (9) with ``i = 0``::

    M x'' + G(Omega) x' - B K_x B^T x = 0.

Its unstable eigenvalues set the time to touchdown; the fault detector of the generated C and
the mode switch must act well inside it. :func:`timing` computes both sides of that budget and
the verdict the ``build`` command enforces (it refuses to emit a controller that cannot switch in
time).

Assumptions (documented in the build summary):

* The deviation at the fault instant is ``fault.initial_offset`` and it grows as
  ``offset * exp(lambda_max t)`` along the fastest unstable mode of the uncontrolled rotor.
  Starting from rest the growth is ``offset * cosh(lambda t)``, which is slower, so
  ``t = ln(clearance / offset) / lambda_max`` is a lower bound of the time to touchdown for a
  deviation of that size at rest.
* ``lambda_max`` is the largest real part of the eigenvalues of ``A(Omega)`` over the whole
  speed range ``[0, speed.max]`` (a grid refined around its maximum): the gyroscopic coupling
  lowers it at speed, so the worst case is usually standstill.
* The uncontrolled rotor is the reference case because the surviving bearing keeps running the
  normal-mode law until the switch; the closed-loop simulations (``tests/test_c_closed_loop``)
  check that the rotor indeed stays inside the clearance in that interval.
* ``detection_time_s`` starts when the dead coil's residual exceeds ``fault.residual_threshold``
  (a coil whose reference is below the threshold cannot be told from a healthy one by its
  current). A coil that dies while carrying less is declared only once the drifting rotor has
  driven its reference above the threshold; in the closed-loop simulations of the default that
  happens at 40-55 um of displacement, 2-50 ms after the failure (the surviving bearing's
  normal-mode law slows the drift far below ``growth_rate``). The amplifier flag has no such
  blind spot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from amb_codegen.config import Config
from amb_codegen.law.scheduler import fine_grid
from amb_codegen.model import continuous_plant

#: Required ratio of the time to touchdown to the time detection plus switch take. With 2 the
#: deviation at the switch instant is at most sqrt(offset * clearance) (50 um for 10 um and
#: 250 um): the fault-mode controller still has a factor sqrt(clearance / offset) of room to
#: arrest a rotor that keeps accelerating away while its integrators and rates settle.
TOUCHDOWN_MARGIN = 2.0

#: Periods between the sample in which the detector declares an actuator dead and the first
#: period whose references are computed by the fault-mode law. The generated C switches within
#: the declaring call; one period is counted so that a firmware that applies the switch at the
#: next call is covered too.
DECLARE_PERIODS = 1

#: Grid points per speed range for the search of lambda_max (before the local refinement).
SPEED_GRID_POINTS = 257


@dataclass(frozen=True)
class Timing:
    """The fault-timing budget of one configuration.

    Attributes
    ----------
    growth_rate : float
        ``lambda_max`` [1/s], the fastest unstable real part of the uncontrolled rotor.
    worst_speed_rad_s : float
        The speed at which ``growth_rate`` occurs.
    time_to_touchdown_s : float
        ``ln(touchdown_clearance / initial_offset) / growth_rate`` [s].
    detection_time_s : float
        Worst-case residual detection: from the instant a coil loses its current (while its
        reference exceeds ``residual_threshold``) to the start of the first period computed in
        the fault mode, ``(residual_periods + DECLARE_PERIODS) * Ts``: up to one period until a
        sample sees the dead coil, ``residual_periods - 1`` more samples until the counter
        declares it, and ``DECLARE_PERIODS`` of switch latency in the C.
    flag_detection_time_s : float
        The same through the amplifier's fault flag, ``(1 + DECLARE_PERIODS) * Ts``.
    switch_time_s : float
        From the first fault-mode period until its references drive the coil,
        ``delay_periods * Ts`` (the firmware's computation delay, ``verify.delay_periods``); the
        gain index is shared by all modes, so the scheduler adds no latency.
    margin : float
        ``time_to_touchdown_s / (detection_time_s + switch_time_s)``.
    ok : bool
        ``margin >= TOUCHDOWN_MARGIN``.
    text : str
        One paragraph for the build summary.
    """

    growth_rate: float
    worst_speed_rad_s: float
    time_to_touchdown_s: float
    detection_time_s: float
    flag_detection_time_s: float
    switch_time_s: float
    margin: float
    ok: bool
    text: str


def max_real_eigenvalue(cfg: Config, omega: float) -> float:
    """Largest real part [1/s] of the eigenvalues of the uncontrolled rotor at speed ``omega``."""
    A = continuous_plant(cfg, "normal").A(omega)
    return float(np.max(np.linalg.eigvals(A).real))


def growth_rate(cfg: Config) -> tuple[float, float]:
    """``(lambda_max, speed)``: the fastest unstable real part over ``[0, speed.max]``.

    A grid of :data:`SPEED_GRID_POINTS` speeds, then a bounded scalar search between the
    neighbours of the best grid point (the real part is continuous in the speed).
    """
    grid = fine_grid(np.array([0.0, cfg.speed_max]), SPEED_GRID_POINTS - 1)
    rates = np.array([max_real_eigenvalue(cfg, float(w)) for w in grid])
    j = int(np.argmax(rates))
    best_w, best = float(grid[j]), float(rates[j])
    lo, hi = float(grid[max(j - 1, 0)]), float(grid[min(j + 1, grid.size - 1)])
    if hi > lo:
        res = scipy.optimize.minimize_scalar(
            lambda w: -max_real_eigenvalue(cfg, float(w)),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-6 * max(cfg.speed_max, 1.0)},
        )
        if -float(res.fun) > best:
            best_w, best = float(res.x), -float(res.fun)
    return best, best_w


def timing(cfg: Config) -> Timing:
    """The fault-timing budget of ``cfg`` (see the module docstring for the assumptions).

    Parameters
    ----------
    cfg : Config
        Uses the rotor and bearings, ``speed.max``, ``sampling.Ts``, ``fault.*`` and
        ``verify.delay_periods``.

    Returns
    -------
    Timing
        With ``ok`` False the controller cannot be trusted to switch before touchdown.

    Examples
    --------
    >>> from amb_codegen import config, touchdown
    >>> t = touchdown.timing(config.load(None))
    >>> t.ok, round(t.time_to_touchdown_s * 1e3, 1)
    (True, 17.2)
    """
    f = cfg.fault
    lam, w = growth_rate(cfg)
    ratio = f.touchdown_clearance / f.initial_offset
    if ratio <= 1.0:
        t_td = 0.0
    elif lam <= 0.0:
        t_td = math.inf
    else:
        t_td = math.log(ratio) / lam
    t_det = (f.residual_periods + DECLARE_PERIODS) * cfg.Ts
    t_flag = (1 + DECLARE_PERIODS) * cfg.Ts
    t_sw = cfg.verify.delay_periods * cfg.Ts
    margin = t_td / (t_det + t_sw)
    ok = margin >= TOUCHDOWN_MARGIN
    text = _paragraph(cfg, lam, w, t_td, t_det, t_flag, t_sw, margin, ok)
    return Timing(lam, w, t_td, t_det, t_flag, t_sw, margin, ok, text)


def _paragraph(
    cfg: Config,
    lam: float,
    w: float,
    t_td: float,
    t_det: float,
    t_flag: float,
    t_sw: float,
    margin: float,
    ok: bool,
) -> str:
    f = cfg.fault
    if math.isfinite(t_td):
        td = (
            f"the uncontrolled rotor (no bearing current, negative stiffness left) grows at "
            f"{lam:.1f} 1/s at worst ({w:.1f} rad/s), so a {f.initial_offset * 1e6:g} um "
            f"deviation reaches the {f.touchdown_clearance * 1e6:g} um touchdown clearance in "
            f"{t_td * 1e3:.2f} ms"
        )
    else:
        td = "the uncontrolled rotor does not grow, so it never reaches the touchdown clearance"
    verdict = (
        f"margin {margin:.2f} >= {TOUCHDOWN_MARGIN:g}: ok"
        if ok
        else f"margin {margin:.2f} < {TOUCHDOWN_MARGIN:g}: the fault mode would come too late; "
        "lower fault.residual_periods or sampling.Ts"
    )
    return (
        f"fault timing: {td}; a dead actuator is declared within {t_det * 1e3:.2f} ms "
        f"({f.residual_periods} consecutive residual periods above {f.residual_threshold:g} A, "
        f"the first within a period of the failure, plus {DECLARE_PERIODS} to switch; "
        f"{t_flag * 1e3:.2f} ms by amplifier flag) and "
        f"the fault-mode references reach the coil {t_sw * 1e3:.2f} ms later; {verdict}."
    )
