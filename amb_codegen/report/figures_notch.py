"""The notch's figures (matplotlib Agg, object API): synchronous response, poles, run-up.

Plotting only: every number comes from :mod:`amb_codegen.report.notch`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from amb_codegen.report import canvas
from amb_codegen.report.canvas import png, rpm_axis
from amb_codegen.report.notch import NotchReport, RunUp

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: Synchronous currents below this [A] are drawn at it: 1 uA, the C's current unit (the
#: linear loop with the notch converged gives ~1e-13 A in the band).
CURRENT_FLOOR = 1e-6


def _band(ax: Axes, nr: NotchReport) -> None:
    """The band (full rejection) and its fades, shaded within the speed range."""
    lo, hi = nr.band
    top = min(hi + nr.fade, nr.speed_max)
    ax.axvspan(lo - nr.fade, top, color="tab:green", alpha=0.06, label="fades")
    ax.axvspan(lo, hi, color="tab:green", alpha=0.12, label="band")


def _floor(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.maximum(x, CURRENT_FLOOR)


def sync_figure(nr: NotchReport) -> bytes:
    """Per mode: the largest coil's synchronous current and the worst point's orbit against
    speed, without and with the notch (linear loop)."""
    modes = list(nr.modes.values())
    fig = canvas.figure(figsize=(12, 3.0 * len(modes) + 0.8), layout="constrained")
    grid = fig.subplots(len(modes), 2, squeeze=False)
    for (ax_i, ax_o), m in zip(grid, modes, strict=True):
        s = m.sync
        order = np.argsort(s.off.speeds, kind="stable")
        w = s.off.speeds[order]
        for ax in (ax_i, ax_o):
            _band(ax, nr)
        ax_i.semilogy(w, _floor(s.off.current[order]), lw=1.2, label="without the notch")
        ax_i.semilogy(w, _floor(s.on.current[order]), lw=1.2, label="with the notch")
        ax_o.plot(w, s.off.orbit.max(axis=1)[order] * 1e6, lw=1.2, label="without the notch")
        ax_o.plot(w, s.on.orbit.max(axis=1)[order] * 1e6, lw=1.2, label="with the notch")
        b = s.band
        note = (
            f"; in the band <= {s.on.current[b].max():.2g} A with it, >= "
            f"{s.off.current[b].min():.2g} A without"
            if b.any()
            else ""
        )
        ax_i.set_title(f"{m.mode}: synchronous current (largest coil){note}", fontsize=9)
        ax_o.set_title(f"{m.mode}: orbit radius at the worst point", fontsize=9)
        ax_i.set_ylabel("amplitude [A]")
        ax_o.set_ylabel("orbit [um]")
        for ax in (ax_i, ax_o):
            ax.set_xlabel("speed [rad/s]")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
            rpm_axis(ax)
    fig.suptitle(
        f"Unbalance response with and without the notch ({nr.objective} rejection; currents "
        f"below {CURRENT_FLOOR * 1e6:g} uA drawn at it)",
        fontsize=10,
    )
    return png(fig)


def poles_figure(nr: NotchReport) -> bytes:
    """Per mode: the slowest notch pole's decay against speed, nominal and worst over the
    tolerance corners, with the decay it must keep."""
    modes = list(nr.modes.values())
    fig = canvas.figure(figsize=(11, 2.8 * len(modes) + 0.8), layout="constrained")
    axes = fig.subplots(len(modes), 1, sharex=True, squeeze=False)[:, 0]
    for ax, m in zip(axes, modes, strict=True):
        p = m.poles
        _band(ax, nr)
        ax.plot(p.speeds, p.nominal, ".-", ms=2, lw=1.0, label="nominal (worst delay)")
        if p.corner_count:
            ax.plot(p.speeds, p.corners, ".-", ms=2, lw=1.0, label="worst tolerance corner")
        ax.axhline(p.required, color="red", ls="--", lw=1.0, label="required decay")
        ax.axhline(nr.epsilon / 2.0, color="grey", ls=":", lw=1.0, label="designed: epsilon / 2")
        ax.set_ylabel("decay [1/s]")
        ax.set_title(
            f"{m.mode} ({'PASS' if m.passed else 'REFUSED'}): slowest notch pole "
            f"{np.nanmin(p.corners if p.corner_count else p.nominal):.2f} 1/s at "
            f"{p.worst_speed:.0f} rad/s ({p.worst_corner})",
            fontsize=9,
        )
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    axes[-1].set_xlabel("speed [rad/s]")
    rpm_axis(axes[0])
    return png(fig)


def runup_figure(up: RunUp, title: str) -> bytes:
    """The run-up: speed and fade weight, and the synchronous references with the C in the
    loop against the linear loop's without the notch."""
    fig = canvas.figure(figsize=(11, 6.5), layout="constrained")
    ax_w, ax_i = fig.subplots(2, 1, sharex=True, height_ratios=(1, 2))
    ax_w.plot(up.t, up.speed, color="tab:green", lw=1.2, label="speed")
    ax_w.set_ylabel("speed [rad/s]")
    ax_f = ax_w.twinx()
    ax_f.plot(up.t, up.weight, color="tab:purple", lw=1.2, label="fade weight")
    ax_f.set_ylabel("fade weight")
    ax_f.set_ylim(-0.05, 1.05)
    ax_w.legend(loc="upper left", fontsize=8)
    ax_f.legend(loc="lower right", fontsize=8)
    ax_i.semilogy(up.t, _floor(up.without), lw=1.2, label="linear loop without the notch")
    ax_i.semilogy(up.t, _floor(up.current), lw=1.2, label="generated C with the notch")
    ax_i.set_ylabel("synchronous reference [A]")
    ax_i.set_xlabel("time [s]")
    ax_i.legend(fontsize=8)
    for ax in (ax_w, ax_i):
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{title}: largest coil's synchronous amplitude (2 revolutions)", fontsize=10)
    return png(fig)


def notch_figures(nr: NotchReport, runup_title: str) -> dict[str, bytes]:
    """File name -> PNG of the notch's figures."""
    out = {"notch_sync.png": sync_figure(nr), "notch_poles.png": poles_figure(nr)}
    if nr.runup is not None:
        out["notch_runup.png"] = runup_figure(nr.runup, runup_title)
    return out


__all__ = ["CURRENT_FLOOR", "notch_figures", "poles_figure", "runup_figure", "sync_figure"]
