"""Everything the report shows, derived from one pipeline run (no plotting here).

:func:`collect` runs :func:`amb_codegen.pipeline.run` once (``keep_going``: past a refusal, as
far as the artifacts allow) and :func:`derive` turns its artifacts into plotting data. When
``build`` accepts the configuration, the report uses the gains the integer tables implement,
their re-verification, the timing, costs and rendered C. When it refuses, the report keeps the
refusal's message, the floating-point gains and the verification that refused them, the fault
timing and, if the gains still quantize, the C rendered for the report's simulations of the
modes that pass.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen import __version__, pipeline, quantize, remedies
from amb_codegen.analysis import Unreachable
from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.emit import cost
from amb_codegen.interface import CURRENTS
from amb_codegen.report import noise as report_noise
from amb_codegen.report.loci import ModeLocus, mode_locus
from amb_codegen.report.noise import Tradeoff
from amb_codegen.report.notch import NotchReport, notch_report
from amb_codegen.report.responses import Response, simulate
from amb_codegen.verify import ModeVerification, Verification, bands, fmt_bands, touchdown
from amb_codegen.verify import sensitivity as sens
from amb_codegen.verify.fallback import FallbackCheck
from amb_codegen.verify.liftoff import LiftCheck
from amb_codegen.verify.load import LoadCheck
from amb_codegen.verify.loops import Loops, mode_loops
from amb_codegen.verify.noise import ModeNoise
from amb_codegen.verify.unbalance import UnbalanceCheck

Array = NDArray[np.float64]

#: The slow steps, in order, as :func:`collect` reports them to its ``progress`` callback.
STEPS: tuple[str, ...] = (
    "design, verification, build",
    "root loci",
    "sensitivity",
    "noise",
    "C in the loop",
)

Progress = Callable[[str], None]
"""Called with the name of each step (:data:`STEPS`, then the page's) as it starts."""


@dataclass(frozen=True)
class Options:
    """Resolution of the report's numerics (the defaults are the product's).

    Attributes
    ----------
    freq_points : int
        Points of the log frequency grid up to Nyquist.
    refine_passes : int
        Local refinements of every sensitivity maximum.
    simulate : bool
        Run the C-in-the-loop time responses.
    tradeoff_points : int
        Cutoffs of the derivative's trade-off (:func:`amb_codegen.report.noise.tradeoff`).
    """

    freq_points: int = sens.FREQ_POINTS
    refine_passes: int = sens.REFINE_PASSES
    simulate: bool = True
    tradeoff_points: int = report_noise.TRADEOFF_POINTS


@dataclass(frozen=True)
class AxisPeak:
    """The worst sensitivity peak of one actuator axis over the speeds where it is meaningful.

    ``zone`` is ``"-"`` and the numbers NaN when the loop is unstable at every speed.
    """

    axis: str
    value: float
    speed_rad_s: float
    freq_hz: float
    zone: str


@dataclass(frozen=True)
class ModeSensitivity:
    """Sensitivity peaks of one mode per grid speed and axis (worst gain set in force).

    ``peak`` and ``peak_hz`` are NaN where some loop at that speed is unstable (the sensitivity
    is meaningless there). ``standstill`` and ``top`` are ``|S_jj|`` on ``freqs_hz`` at the ends
    of the range (NaN if unstable).
    """

    axes: tuple[str, ...]
    speeds: Array
    peak: Array
    peak_hz: Array
    stable: NDArray[np.bool_]
    freqs_hz: Array
    standstill: Array
    top: Array
    worst: tuple[AxisPeak, ...]
    unstable_bands: tuple[tuple[float, float], ...]

    @property
    def zone(self) -> str:
        """The worst zone any axis reaches (``"-"`` if no speed is stable)."""
        zones = [p.zone for p in self.worst if p.zone in sens.ZONES]
        return max(zones, key=sens.ZONES.index) if zones else "-"


@dataclass(frozen=True)
class ModeReport:
    """One mode: its gains, verdict, unreachable speeds, poles and sensitivity; ``corner`` /
    ``corner_locus``: the tolerance corner of the smallest margin and the poles there (the
    same gain sets and grid on that corner's rotor), empty / None without a corner verdict."""

    name: str
    schedule: ModeSchedule
    verification: ModeVerification
    unreachable: tuple[Unreachable, ...]
    locus: ModeLocus
    sensitivity: ModeSensitivity
    corner: str = ""
    corner_locus: ModeLocus | None = None


@dataclass(frozen=True)
class ReportData:
    """The whole report's content.

    ``accepted`` is True when ``build`` accepts the configuration; otherwise ``rejection`` is
    its message. ``quantized`` / ``costs`` are None when the gains do not quantize
    (``quantize_error``). ``gains_quantized``: the modes' gains are read back from the integer
    tables (else the floating-point design). ``notch``: with ``unbalance_rejection.enabled``
    and its verification run, the notch's section (:mod:`amb_codegen.report.notch`).
    """

    cfg: Config
    version: str
    accepted: bool
    rejection: str
    verification: Verification
    modes: dict[str, ModeReport]
    quantized: quantize.Quantized | None
    quantize_error: str
    timing: touchdown.Timing
    costs: cost.IsrCost | None
    responses: tuple[Response, ...]
    gains_quantized: bool
    delay: int
    noise: dict[str, ModeNoise | None]
    tradeoff: Tradeoff
    load: LoadCheck | None = None
    unbalance: UnbalanceCheck | None = None
    liftoff: LiftCheck | None = None
    fallback: FallbackCheck | None = None
    notch: NotchReport | None = None


def mode_sensitivity(
    cfg: Config, sched: ModeSchedule, loops: Loops, locus: ModeLocus, opts: Options
) -> ModeSensitivity:
    """Sweep every loop of the mode and reduce to the worst gain set per grid speed."""
    loop = sens.ImplementedLoop(loops, cfg.Ts, cfg.verify.delay_periods)
    f = sens.frequency_grid(cfg.Ts, opts.freq_points)
    sw = sens.sweep(loop, cfg.Ts, f, refine_passes=opts.refine_passes)
    S, nu = loops.grid.size, loop.n_axes
    peak = np.full((S, nu), -np.inf)
    peak_hz = np.full((S, nu), np.nan)
    stable = np.ones(S, dtype=bool)
    np.logical_and.at(stable, loops.rows, locus.stable)
    for li, g in enumerate(loops.rows):
        better = sw.peak[li] > peak[g]
        peak[g] = np.where(better, sw.peak[li], peak[g])
        peak_hz[g] = np.where(better, sw.peak_hz[li], peak_hz[g])
    peak[~stable] = np.nan
    peak_hz[~stable] = np.nan

    def curve(g: int) -> Array:
        m = np.asarray(sw.mag[loops.rows == g].max(axis=0), dtype=np.float64)
        return m if stable[g] else np.full_like(m, np.nan)

    axes = tuple(CURRENTS[a] for a in sched.mode.actuators)
    worst = []
    for a, name in enumerate(axes):
        col = np.where(stable, peak[:, a], -np.inf)
        if not stable.any():
            worst.append(AxisPeak(name, float("nan"), float("nan"), float("nan"), "-"))
            continue
        g = int(np.argmax(col))
        v = float(peak[g, a])
        worst.append(
            AxisPeak(name, v, float(loops.grid[g]), float(peak_hz[g, a]), sens.iso_zone(v))
        )
    return ModeSensitivity(
        axes=axes,
        speeds=loops.grid,
        peak=peak,
        peak_hz=peak_hz,
        stable=stable,
        freqs_hz=f,
        standstill=curve(0),
        top=curve(S - 1),
        worst=tuple(worst),
        unstable_bands=bands(loops.grid, ~stable),
    )


def collect(
    cfg: Config, opts: Options | None = None, progress: Progress | None = None
) -> ReportData:
    """Run the pipeline and every computation of the report (see the module docstring)."""
    opts = opts or Options()
    step = progress or (lambda _label: None)
    step(STEPS[0])
    run = remedies.run(cfg, keep_going=True)
    return derive(run, opts, step)


def derive(
    run: pipeline.Run, opts: Options | None = None, progress: Progress | None = None
) -> ReportData:
    """The report's content from the artifacts of ``run`` (no pipeline stage is run again)."""
    opts = opts or Options()
    step = progress or (lambda _label: None)
    assert run.analysis is not None and run.design is not None and run.verification is not None
    assert run.timing is not None and run.critical is not None
    accepted = run.rejection is None
    if accepted:
        assert run.implemented is not None and run.requantized is not None
        ver, schedules = run.requantized, run.implemented
    else:
        ver, schedules = run.verification, dict(run.design.modes)
    q_err = next(
        (r.summary for r in run.rejections if r.stage == "quantization" and run.quantized is None),
        "",
    )
    crit = run.critical
    cfg = run.pinned  # the loops' law: the resolved cutoff, as the pipeline's stages took it
    step(STEPS[1])
    d = cfg.verify.delay_periods
    loops = {
        n: mode_loops(cfg, ms, [c.speed_rad_s for c in crit.get(n, ())])
        for n, ms in schedules.items()
    }
    loci = {n: mode_locus(n, lp, cfg.Ts, d) for n, lp in loops.items()}
    worst = {
        n: m.worst_corner
        for n, m in (run.corners or {}).items()
        if m.worst_corner is not None and n in schedules
    }
    corner_loci = {
        n: mode_locus(
            n,
            mode_loops(c.cfg, schedules[n], [x.speed_rad_s for x in crit.get(n, ())]),
            cfg.Ts,
            d,
        )
        for n, c in worst.items()
    }
    step(STEPS[2])
    modes = {
        n: ModeReport(
            name=n,
            schedule=ms,
            verification=ver.modes[n],
            unreachable=run.analysis.modes[n].unreachable,
            locus=loci[n],
            sensitivity=mode_sensitivity(cfg, ms, loops[n], loci[n], opts),
            corner=worst[n].label if n in worst else "",
            corner_locus=corner_loci.get(n),
        )
        for n, ms in schedules.items()
    }
    step(STEPS[3])
    noise = {n: report_noise.mode_noise(cfg, lp) for n, lp in loops.items()}
    assert run.cutoff is not None
    trade = report_noise.tradeoff(
        cfg,
        loops,
        run.cutoff.cutoff_hz,
        opts.tradeoff_points,
        min(opts.freq_points, report_noise.TRADEOFF_FREQ_POINTS),
    )
    step(STEPS[4])
    refused = {
        n: fmt_bands(m.verification.bands) or "some speeds"
        for n, m in modes.items()
        if not m.verification.passed
    }
    why = q_err and f"the gains do not quantize: {q_err}"
    responses = tuple(simulate(cfg, run.files, refused, why)) if opts.simulate else ()
    notch = None if run.notch is None else notch_report(cfg, run.notch, schedules, loops, responses)
    return ReportData(
        cfg=run.cfg,
        version=__version__,
        accepted=accepted,
        rejection="" if run.rejection is None else run.rejection.text,
        verification=ver,
        modes=modes,
        quantized=run.quantized,
        quantize_error=q_err,
        timing=run.timing,
        costs=run.costs,
        responses=responses,
        gains_quantized=accepted,
        delay=d,
        noise=noise,
        tradeoff=trade,
        load=run.load,
        unbalance=run.unbalance,
        liftoff=run.liftoff,
        fallback=run.fallback,
        notch=notch,
    )
