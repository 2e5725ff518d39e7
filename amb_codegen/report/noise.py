"""The report's noise section: data and figures (no pipeline stage is run here).

Reference and rotor-position noise against speed per mode (:mod:`amb_codegen.verify.noise` on
the report's loops), and the trade-off of the derivative's cutoff: for cutoffs around the one
in force, each mode's worst reference noise, slowest decay rate and highest ISO 14839-3
sensitivity peak (the plants and gains fixed, only the filter changed,
:func:`amb_codegen.verify.loops.at_cutoff`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.interface import CURRENTS, SENSORS
from amb_codegen.model import MODES
from amb_codegen.report import canvas
from amb_codegen.report.canvas import png
from amb_codegen.verify import pole_metrics
from amb_codegen.verify import sensitivity as sens
from amb_codegen.verify.loops import Loops, at_cutoff, loop_poles
from amb_codegen.verify.noise import ModeNoise, loops_noise

if TYPE_CHECKING:
    pass

Array = NDArray[np.float64]

#: Cutoffs of the trade-off, log-spaced from a quarter of the cutoff in force to Nyquist.
TRADEOFF_POINTS = 7
#: Frequency points of the trade-off's sensitivity peaks (one refinement pass): coarser than
#: the sensitivity section's 600, enough to place a peak within a few per cent.
TRADEOFF_FREQ_POINTS = 150


@dataclass(frozen=True)
class Tradeoff:
    """Per mode and cutoff: worst reference rms [A], slowest decay [1/s], highest ISO peak."""

    cutoffs_hz: Array
    in_force_hz: float
    ref: dict[str, Array]
    decay: dict[str, Array]
    iso: dict[str, Array]


def mode_noise(cfg: Config, loops: Loops) -> ModeNoise | None:
    """The noise of one mode's loops at the configured noise (None: unstable somewhere)."""
    n = cfg.noise
    try:
        return loops_noise(loops, cfg.Ts, cfg.verify.delay_periods, n.sensor_rms, n.current_rms)
    except ValueError:
        return None


def tradeoff(
    cfg: Config,
    loops: dict[str, Loops],
    in_force_hz: float,
    points: int = TRADEOFF_POINTS,
    freq_points: int = TRADEOFF_FREQ_POINTS,
) -> Tradeoff:
    """The trade-off of the derivative's cutoff around ``in_force_hz`` (see the module):
    ``points`` cutoffs and the one in force, sensitivity peaks on ``freq_points``."""
    nyq = 0.5 / cfg.Ts
    lo = min(in_force_hz, nyq) / 4.0
    cuts = np.unique(np.append(np.geomspace(lo, nyq, points), min(in_force_hz, nyq)))
    d = cfg.verify.delay_periods
    grid = sens.frequency_grid(cfg.Ts, freq_points)
    ref = {n: np.full(cuts.size, np.nan) for n in loops}
    decay = {n: np.full(cuts.size, np.nan) for n in loops}
    iso = {n: np.full(cuts.size, np.nan) for n in loops}
    for k, f in enumerate(cuts):
        for name, base in loops.items():
            lp = at_cutoff(cfg, base, float(f))
            rate = pole_metrics(loop_poles(lp, cfg.Ts, d), cfg.Ts)[0][lp.finite]
            decay[name][k] = float(rate.min()) if rate.size else math.nan
            if not decay[name][k] > 0.0:
                continue  # unstable: no noise, no sensitivity
            noise = mode_noise(cfg, lp)
            ref[name][k] = noise.worst_ref if noise is not None else math.nan
            sw = sens.sweep(sens.ImplementedLoop(lp, cfg.Ts, d), cfg.Ts, grid, refine_passes=1)
            iso[name][k] = float(sw.peak[lp.finite].max())
    return Tradeoff(cuts, in_force_hz, ref, decay, iso)


def noise_figure(cfg: Config, noise: dict[str, ModeNoise | None]) -> bytes:
    """Reference rms per coil (left) and rotor rms per sensor (right) against speed."""
    fig = canvas.figure(figsize=(11, 2.6 * len(noise) + 0.8), layout="constrained")
    axes = fig.subplots(len(noise), 2, sharex=True, squeeze=False)
    target = cfg.noise.reference_rms_max
    for (ax_r, ax_p), (name, m) in zip(axes, noise.items(), strict=True):
        ax_r.set_title(f"{name}: current references", fontsize=10)
        ax_p.set_title(f"{name}: rotor at the sensors", fontsize=10)
        if m is None:
            ax_r.text(0.5, 0.5, "unstable: no noise", ha="center", transform=ax_r.transAxes)
            continue
        for j, a in enumerate(MODES[name].actuators):
            ax_r.plot(m.speeds, m.ref[:, j], lw=1.2, label=CURRENTS[a])
        ax_r.axhline(target, color="red", lw=1.0, ls="--", label="noise.reference_rms_max")
        for s in range(4):
            ax_p.plot(m.speeds, m.pos[:, s] * 1e6, lw=1.2, label=SENSORS[s])
        ax_r.set_ylabel("rms [A]")
        ax_p.set_ylabel("rms [um]")
        ax_r.set_ylim(bottom=0.0)
        ax_p.set_ylim(bottom=0.0)
        for ax in (ax_r, ax_p):
            ax.grid(True, alpha=0.3)
            ax.legend(loc="lower right", fontsize=7, ncol=3)
    for ax in axes[-1]:
        ax.set_xlabel("speed [rad/s]")
    n = cfg.noise
    fig.suptitle(
        f"Noise of the implemented loop (exact, delay {cfg.verify.delay_periods}): "
        f"{n.sensor_rms * 1e6:g} um rms on each sensor, {n.current_rms * 1e3:g} mA rms on "
        "each coil current; worst gain set in force"
    )
    return png(fig)


def tradeoff_figure(cfg: Config, t: Tradeoff) -> bytes:
    """Worst reference noise, slowest decay and highest ISO peak against the cutoff."""
    fig = canvas.figure(figsize=(9, 8), layout="constrained")
    ax_n, ax_d, ax_s = fig.subplots(3, 1, sharex=True)
    for name in t.ref:
        line = ax_n.semilogx(t.cutoffs_hz, t.ref[name], marker="o", lw=1.2, label=name)[0]
        ax_d.semilogx(t.cutoffs_hz, t.decay[name], marker="o", lw=1.2, color=line.get_color())
        ax_s.semilogx(t.cutoffs_hz, t.iso[name], marker="o", lw=1.2, color=line.get_color())
    ax_n.axhline(cfg.noise.reference_rms_max, color="red", ls="--", lw=1.0, label="target")
    ax_d.axhline(cfg.verify.decay_rate_min, color="red", ls="--", lw=1.0, label="decay min")
    for zone, limit in sens.ZONE_LIMITS:
        ax_s.axhline(limit, color="grey", ls=":", lw=1.0)
        ax_s.text(t.cutoffs_hz[0], limit, f" {zone}/{chr(ord(zone) + 1)}", va="bottom", fontsize=7)
    for ax in (ax_n, ax_d, ax_s):
        ax.axvline(t.in_force_hz, color="black", lw=1.0, ls="-.", label="in force")
        ax.grid(True, which="both", alpha=0.3)
    ax_n.set_ylabel("worst reference rms [A]")
    ax_d.set_ylabel("slowest decay [1/s]")
    ax_d.set_yscale("log")
    ax_s.set_ylabel("highest |S| peak")
    ax_s.set_xlabel("derivative cutoff [Hz] (right end: Nyquist, the raw difference)")
    ax_n.legend(fontsize=8, ncol=3)
    fig.suptitle("The derivative's cutoff: noise against decay and sensitivity (gains fixed)")
    return png(fig)
