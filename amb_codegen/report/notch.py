"""The notch in the report (``unbalance_rejection.enabled``): the data of its section.

Plotting and layout are elsewhere (:mod:`amb_codegen.report.figures_notch`,
:mod:`amb_codegen.report.notch_content`). Per mode: the synchronous current and orbit against
speed with and without the notch (:func:`amb_codegen.verify.notch_response.mode_sync`, the
linear loop), the notch poles against speed from the build's notch verification
(:class:`amb_codegen.verify.notch.NotchModeCheck`: the slowest notch pole's decay, nominal and
the worst over the tolerance corners, and the other poles' margin), and the C-in-the-loop
run-up (:func:`amb_codegen.report.responses.runup`) demodulated at the rotor's angle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.host.scenario import Scenario
from amb_codegen.host.simulate import Result
from amb_codegen.law.notch import fade_weight
from amb_codegen.report.responses import RUNUP, Response, runup
from amb_codegen.verify.loops import Loops
from amb_codegen.verify.notch import NotchCheck, NotchModeCheck
from amb_codegen.verify.notch_response import NotchSync, mode_sync

Array = NDArray[np.float64]

#: Revolutions of the demodulation window of the run-up (whole revolutions at the speed in
#: force: the constant and the negative-frequency parts average out).
REVOLUTIONS = 2
#: The run-up's demodulated samples are this many periods apart.
SAMPLE_PERIODS = 50


@dataclass(frozen=True)
class NotchPoles:
    """One mode's notch poles per fine-grid speed (``speeds``): the slowest notch pole's
    decay [1/s] nominal (worst over delays) and worst over the tolerance corners (NaN: none),
    and the other poles' margin likewise (>= 1: kept); ``required``: the decay each notch pole
    must keep; ``worst_corner``: the label of the loop of the slowest notch pole."""

    speeds: Array
    nominal: Array
    corners: Array
    margin_nominal: Array
    margin_corners: Array
    required: float
    corner_count: int
    worst_corner: str
    worst_speed: float


@dataclass(frozen=True)
class NotchMode:
    """One mode's notch: its verdict, its synchronous response and its poles."""

    mode: str
    passed: bool
    sync: NotchSync
    poles: NotchPoles


@dataclass(frozen=True)
class RunUp:
    """The run-up's synchronous references, demodulated (C in the loop): at the times ``t``
    [s] the speed [rad/s], the notch's fade weight and the largest coil's synchronous
    reference amplitude [A] over the last :data:`REVOLUTIONS` revolutions; ``without``: the
    linear loop's without the notch at that speed (worst relative phase of static and couple,
    the normal mode's :class:`NotchSync`)."""

    t: Array
    speed: Array
    weight: Array
    current: Array
    without: Array


@dataclass(frozen=True)
class NotchReport:
    """The notch's section: its configuration, every mode's :class:`NotchMode` and the
    run-up (None: not simulated); ``speed_max`` the top of the speed range [rad/s]."""

    objective: str
    band: tuple[float, float]
    fade: float
    epsilon: float
    modes: dict[str, NotchMode]
    runup: RunUp | None
    speed_max: float = float("inf")


def _reduce(
    speeds: Array, values: Array, select: NDArray[np.bool_]
) -> tuple[Array, NDArray[np.bool_]]:
    """The grid ``speeds``' minimum of ``values`` over the loops ``select`` (inf: none)."""
    grid = np.unique(speeds)
    out = np.full(grid.size, np.inf)
    np.minimum.at(out, np.searchsorted(grid, speeds[select]), values[select])
    return out, np.isfinite(out)


def poles(mc: NotchModeCheck) -> NotchPoles:
    """:class:`NotchPoles` of one mode's notch verification."""
    j = mc.judged
    grid = np.unique(j.speeds)
    nominal = j.corner == 0
    out = []
    for v in (j.notch_decay, j.margin):
        nom, _ = _reduce(j.speeds, v, nominal)
        cor, has = _reduce(j.speeds, v, ~nominal)
        out += [nom, np.where(has, cor, np.nan)]
    k = int(np.argmin(j.notch_decay))
    return NotchPoles(
        speeds=grid,
        nominal=out[0],
        corners=out[1],
        margin_nominal=out[2],
        margin_corners=out[3],
        required=mc.required_decay,
        corner_count=len(mc.corner_labels) - 1,
        worst_corner=mc.corner_labels[int(j.corner[k])],
        worst_speed=float(j.speeds[k]),
    )


def demodulate(cfg: Config, res: Result, scen: Scenario) -> tuple[Array, Array]:
    """The sample times and the largest coil's synchronous reference amplitude [A] there,
    each over the last :data:`REVOLUTIONS` revolutions at the speed in force."""
    phi = scen.angle_at(res.t)
    z = np.cumsum(res.i_ref * np.exp(-1j * phi)[:, None], axis=0)
    z = np.concatenate([np.zeros((1, z.shape[1]), dtype=z.dtype), z])
    w = np.maximum(scen.speed_at(res.t), 1e-9)
    n = np.rint(REVOLUTIONS * 2.0 * np.pi / (w * cfg.Ts)).astype(np.intp)
    k = np.arange(res.t.size)
    pick = k[(k + 1 >= n) & (k % SAMPLE_PERIODS == 0)]
    mean = (z[pick + 1] - z[pick + 1 - n[pick]]) / n[pick][:, None]
    return res.t[pick], np.asarray(2.0 * np.abs(mean).max(axis=1), dtype=np.float64)


def run_up(cfg: Config, resp: Response, normal: NotchSync) -> RunUp | None:
    """:class:`RunUp` of the run-up response ``resp`` (None: not simulated)."""
    if resp.result is None:
        return None
    scen = runup(cfg)[0][-1]
    t, amp = demodulate(cfg, resp.result, scen)
    r = cfg.unbalance_rejection
    speed = scen.speed_at(t)
    order = np.argsort(normal.off.speeds, kind="stable")
    without = np.interp(speed, normal.off.speeds[order], normal.off.current[order])
    return RunUp(t, speed, fade_weight(speed, r.band, r.fade), amp, without)


def notch_report(
    cfg: Config,
    nc: NotchCheck,
    schedules: Mapping[str, ModeSchedule],
    loops: Mapping[str, Loops],
    responses: Sequence[Response],
) -> NotchReport:
    """The notch's section data from the build's notch verification ``nc``, the report's
    schedules and loops (by mode) and its C-in-the-loop ``responses``."""
    modes = {
        n: NotchMode(
            n,
            mc.passed,
            mode_sync(cfg, schedules[n], mc.table, loops[n]),
            poles(mc),
        )
        for n, mc in nc.modes.items()
        if n in schedules
    }
    resp = next((x for x in responses if x.key == RUNUP), None)
    r = cfg.unbalance_rejection
    up = None if resp is None or "normal" not in modes else run_up(cfg, resp, modes["normal"].sync)
    return NotchReport(r.objective, r.band, r.fade, r.epsilon, modes, up, cfg.speed_max)


__all__ = [
    "NotchMode",
    "NotchPoles",
    "NotchReport",
    "RunUp",
    "demodulate",
    "notch_report",
    "poles",
    "run_up",
]
