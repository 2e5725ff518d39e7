"""The report's pictures of poles and sensitivity (matplotlib Agg, object API, no pyplot).

Plotting only: every number comes from :mod:`amb_codegen.report.data`. Each function returns
the PNG of one figure; :func:`render_all` returns all of them (with the time responses of
:mod:`amb_codegen.report.figures_time`) by file name.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from amb_codegen.report import canvas, figures_load
from amb_codegen.report.canvas import REFUSED, figure_legend, png, rpm_axis
from amb_codegen.report.data import ModeReport, ReportData
from amb_codegen.report.figures_notch import notch_figures
from amb_codegen.report.figures_time import response_figure
from amb_codegen.report.figures_tolerance import corner_loci
from amb_codegen.report.loci import (
    SLOW_FRACTION,
    campbell_points,
    nutation_asymptote_hz,
    open_loop_split,
)
from amb_codegen.report.noise import noise_figure, tradeoff_figure
from amb_codegen.report.responses import RUNUP
from amb_codegen.verify import sensitivity as sens

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: ISO 14839-3 zone colours (A good ... D bad).
ZONE_COLOURS = {"A": "#2ca02c", "B": "#e5c100", "C": "#ff7f0e", "D": "#d62728"}
#: Ticks of the dB axis of the sensitivity plots: 0 dB and the zone limits.
DB_TICKS = (0.0, 6.0, *(20.0 * math.log10(lim) for _, lim in sens.ZONE_LIMITS))


def _verdict(m: ModeReport) -> str:
    return "PASS" if m.verification.passed else "REFUSED"


def shade_bands(ax: Axes, m: ModeReport) -> None:
    """Shade the verification's refused speed bands and mark the unreachable speeds."""
    for j, (lo, hi) in enumerate(m.verification.bands):
        ax.axvspan(
            lo,
            max(hi, lo + 1e-3),
            color=REFUSED,
            alpha=0.18,
            label="refused band (verification)" if j == 0 else None,
        )
    for j, u in enumerate(m.unreachable):
        ax.axvline(
            u.speed_rad_s,
            color=REFUSED,
            ls="--",
            lw=1.0,
            label="unreachable speed (analysis)" if j == 0 else None,
        )


def _in_bands(speeds: NDArray[np.float64], m: ModeReport) -> NDArray[np.bool_]:
    bad = np.zeros(speeds.size, dtype=bool)
    for lo, hi in m.verification.bands:
        bad |= (speeds >= lo - 1e-9) & (speeds <= hi + 1e-9)
    return bad


def root_locus(m: ModeReport, speed_max: float, delay: int, damping_min: float) -> bytes:
    """Closed-loop poles over the speed range: the z-plane and the slow poles in s = ln(z)/Ts."""
    loc = m.locus
    fig = canvas.figure(figsize=(12, 5.6), layout="constrained")
    ax_z, ax_s = fig.subplots(1, 2, width_ratios=(0.8, 1.5))
    s = loc.s
    z = np.exp(s * (np.pi / loc.nyquist_rad_s))  # z = exp(s Ts); deadbeat poles stay NaN
    w = np.repeat(loc.speeds[:, None], s.shape[1], axis=1)
    bad = _in_bands(loc.speeds, m)[:, None]
    ends = (
        (loc.speeds == loc.speeds[0], "*", "blue", "standstill"),
        (loc.speeds == loc.speeds[-1], "x", "red", f"{speed_max:.0f} rad/s"),
    )
    sc = None
    for ax, pts, sel in ((ax_z, z, np.isfinite(s)), (ax_s, s, loc.slow)):
        sc = ax.scatter(
            pts[sel].real,
            pts[sel].imag,
            c=w[sel],
            s=4,
            cmap="viridis",
            vmin=0.0,
            vmax=speed_max,
            linewidths=0,
        )
        for rows, mk, col, lab in ends:
            pick = sel & rows[:, None]
            ax.scatter(
                pts[pick].real, pts[pick].imag, marker=mk, s=70, color=col, label=lab, zorder=3
            )
        pick = sel & bad
        if pick.any():
            ax.scatter(
                pts[pick].real,
                pts[pick].imag,
                s=22,
                facecolors="none",
                edgecolors=REFUSED,
                linewidths=0.8,
                label="loop in the refused band",
                zorder=2,
            )
        ax.grid(True, alpha=0.3)
    t = np.linspace(0.0, 2.0 * np.pi, 400)
    ax_z.plot(np.cos(t), np.sin(t), color="black", lw=0.8, label="|z| = 1")
    ax_z.set_aspect("equal")
    ax_z.set_xlabel("Re z")
    ax_z.set_ylabel("Im z")
    ax_z.set_title("z-plane: every pole but the deadbeat z = 0")
    ax_s.axvline(0.0, color="black", lw=0.8)
    ax_s.set_xlabel("Re s [1/s]")
    ax_s.set_ylabel("Im s [rad/s]")
    ax_s.set_title(f"s = ln(z)/Ts, poles with |s| < {SLOW_FRACTION:g} π/Ts")
    slow = s[loc.slow]
    if slow.size:
        re_min = float(slow.real.min())
        ext = max(float(np.abs(slow.imag).max()), 0.2 * abs(re_min), 1.0) * 1.1
        # an unstable pole (Re s > 0, the refused loop's worst) stays inside the panel
        re_max = float(slow.real.max())
        ax_s.set_xlim(1.1 * re_min, max(0.08 * abs(re_min) + 1.0, 1.15 * re_max))
        ax_s.set_ylim(-ext, ext)
        slope = damping_min / math.sqrt(1.0 - damping_min**2)
        for sign in (1.0, -1.0):
            ax_s.plot(
                [0.0, -slope * ext],
                [0.0, sign * ext],
                color="gray",
                ls=":",
                lw=1.0,
                label=f"damping {damping_min:g}" if sign > 0 else None,
            )
    for u in m.unreachable:
        for sign in (1.0, -1.0):
            ax_s.axhline(
                sign * u.mode_rad_s,
                color=REFUSED,
                ls="--",
                lw=0.8,
                label=(f"unreachable mode ±j{u.mode_rad_s:.2f} rad/s at {u.speed_rad_s:.1f} rad/s")
                if sign > 0
                else None,
            )
    if sc is not None:
        fig.colorbar(sc, ax=[ax_z, ax_s], label="speed [rad/s]", shrink=0.85)
    figure_legend(fig, [ax_z, ax_s], ncol=6)
    fig.suptitle(
        f"{m.name} ({_verdict(m)}): closed-loop poles over 0 ... {speed_max:.1f} rad/s,"
        f" every gain set in force, computation delay {delay}"
    )
    return png(fig)


def campbell(data: ReportData) -> bytes:
    """Closed-loop natural frequencies against speed per mode, with the open-loop split."""
    cfg = data.cfg
    modes = list(data.modes.values())
    fig = canvas.figure(figsize=(12, 5.0), layout="constrained")
    axes = list(fig.subplots(1, len(modes), sharey=True))
    w = np.linspace(0.0, cfg.speed_max, 200)
    nut, pre = open_loop_split(cfg, w)
    one_x = w / (2.0 * math.pi)
    f_top = float(one_x[-1])
    sc = None
    for ax, m in zip(axes, modes, strict=True):
        sp, f, zeta = campbell_points(m.locus)
        sc = ax.scatter(sp, f, c=zeta, s=5, cmap="plasma", vmin=0.0, vmax=1.0, linewidths=0)
        ax.plot(w, nut, color="gray", ls="--", lw=1.2, label="open loop: nutation")
        ax.plot(w, pre, color="gray", ls="-.", lw=1.2, label="open loop: precession")
        ax.plot(
            w,
            nutation_asymptote_hz(cfg, w),
            color="gray",
            ls=":",
            lw=0.8,
            label="free rotor nutation Ω Ip/(2π Ie)",
        )
        ax.plot(w, one_x, color="black", ls=":", lw=1.0, label="1× rotation Ω/2π")
        shade_bands(ax, m)
        f_top = max(f_top, float(f.max()) if f.size else 0.0)
        ax.set_title(f"{m.name} ({_verdict(m)})")
        ax.set_xlabel("speed [rad/s]")
        ax.grid(True, alpha=0.3)
        rpm_axis(ax)
    axes[0].set_ylabel("damped natural frequency Im s / 2π [Hz]")
    axes[0].set_ylim(0.0, 1.08 * f_top)
    if sc is not None:
        fig.colorbar(sc, ax=axes, label="damping ratio of the closed-loop pole", shrink=0.85)
    figure_legend(fig, axes, ncol=6)
    fig.suptitle(
        "Campbell diagram: closed-loop poles (|s| < 0.1 π/Ts) and the uncontrolled "
        "rotor's conical modes"
    )
    return png(fig)


def _zone_bands(ax: Axes, top: float) -> None:
    lo = 0.0
    for zone, limit in (*sens.ZONE_LIMITS, (sens.WORST_ZONE, top)):
        ax.axhspan(lo, limit, color=ZONE_COLOURS[zone], alpha=0.12, lw=0)
        ax.text(
            0.995,
            (lo + min(limit, top)) / 2,
            f"zone {zone}",
            ha="right",
            va="center",
            transform=ax.get_yaxis_transform(),
            fontsize=8,
            color=ZONE_COLOURS[zone],
        )
        lo = limit


def _to_db(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(20.0 * np.log10(np.maximum(np.asarray(x, dtype=float), 1e-3)))


def _from_db(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(10.0 ** (np.asarray(x, dtype=float) / 20.0))


def _peak_title(m: ModeReport) -> str:
    worst = [p for p in m.sensitivity.worst if math.isfinite(p.value)]
    if not worst:
        return f"{m.name} ({_verdict(m)}): closed loop unstable at every speed"
    p = max(worst, key=lambda q: q.value)
    return (
        f"{m.name} ({_verdict(m)}): worst {p.value:.2f} ({20 * math.log10(p.value):.1f} dB)"
        f" on {p.axis} at {p.speed_rad_s:.1f} rad/s, {p.freq_hz:.0f} Hz: zone "
        f"{m.sensitivity.zone}"
    )


def sensitivity_peaks(data: ReportData) -> bytes:
    """Sensitivity peak per actuator axis against speed, on the ISO 14839-3 zones."""
    modes = list(data.modes.values())
    fig = canvas.figure(figsize=(11, 2.9 * len(modes) + 0.8), layout="constrained")
    axes = list(fig.subplots(len(modes), 1, sharex=True))
    for ax, m in zip(axes, modes, strict=True):
        sv = m.sensitivity
        finite = sv.peak[np.isfinite(sv.peak)]
        top = max(sens.ZONE_LIMITS[-1][1] * 1.1, float(finite.max()) * 1.1 if finite.size else 0.0)
        _zone_bands(ax, top)
        for a, name in enumerate(sv.axes):
            ax.plot(sv.speeds, sv.peak[:, a], lw=1.3, label=f"axis {name}")
        for j, (lo, hi) in enumerate(sv.unstable_bands):
            ax.axvspan(
                lo,
                max(hi, lo + 1e-3),
                color="black",
                alpha=0.3,
                label="closed loop unstable: no sensitivity" if j == 0 else None,
            )
        shade_bands(ax, m)
        ax.set_ylim(0.0, top)
        ax.set_ylabel("peak |S| (linear)")
        db = ax.secondary_yaxis("right", functions=(_to_db, _from_db))
        db.set_yticks(DB_TICKS)
        db.yaxis.set_major_formatter(_formatter("%.1f"))
        db.set_ylabel("dB")
        ax.set_title(_peak_title(m), fontsize=10)
        ax.legend(loc="upper left", fontsize=8, ncol=4)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("speed [rad/s]")
    fig.suptitle(
        "Input sensitivity peak per actuator axis: loop broken at one current reference,"
        f" the others closed; delay {data.delay}; worst gain set in force"
    )
    return png(fig)


def sensitivity_functions(data: ReportData) -> bytes:
    """``|S_jj(f)|`` at standstill and top speed per mode, with the zone limits."""
    modes = list(data.modes.values())
    fig = canvas.figure(figsize=(12, 4.8), layout="constrained")
    axes = list(fig.subplots(1, len(modes), sharey=True))
    for ax, m in zip(axes, modes, strict=True):
        sv = m.sensitivity
        for a, name in enumerate(sv.axes):
            line = ax.semilogx(
                sv.freqs_hz, sens.db(sv.standstill[:, a]), lw=1.2, label=f"axis {name}"
            )[0]
            ax.semilogx(sv.freqs_hz, sens.db(sv.top[:, a]), lw=1.0, ls="--", color=line.get_color())
        for zone, limit in sens.ZONE_LIMITS:
            ax.axhline(
                20 * math.log10(limit),
                color=ZONE_COLOURS[zone],
                lw=1.0,
                label=f"zone {zone} upper limit {20 * math.log10(limit):.1f} dB",
            )
        ax.set_xlabel("frequency [Hz]")
        ax.set_title(f"{m.name} ({_verdict(m)})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="lower right", fontsize=7)
    axes[0].set_ylabel("|S_jj| [dB]")
    axes[0].set_ylim(-40.0, 16.0)
    fig.suptitle(
        f"Input sensitivity functions at 0 rad/s (solid) and "
        f"{data.cfg.speed_max:.1f} rad/s (dashed), 1 Hz ... Nyquist"
    )
    return png(fig)


def render_all(data: ReportData) -> dict[str, bytes]:
    """Every figure of the report, by PNG file name (sorted)."""
    cfg = data.cfg
    out = {
        f"root_locus_{n}.png": root_locus(m, cfg.speed_max, data.delay, cfg.verify.damping_min)
        for n, m in data.modes.items()
    }
    out["worst_corner_loci.png"] = corner_loci(data)
    out["campbell.png"] = campbell(data)
    out["sensitivity_peaks.png"] = sensitivity_peaks(data)
    out["sensitivity_functions.png"] = sensitivity_functions(data)
    if data.load is not None and data.unbalance is not None:
        out["static_load.png"] = figures_load.compliance_figure(data.load)
        out["unbalance.png"] = figures_load.unbalance_figure(data.unbalance)
    out["noise.png"] = noise_figure(cfg, data.noise)
    out["noise_tradeoff.png"] = tradeoff_figure(cfg, data.tradeoff)
    for r in data.responses:
        if r.result is not None:
            out[f"response_{r.key}.png"] = response_figure(r, data.timing)
    if data.notch is not None:
        up = next((r.title for r in data.responses if r.key == RUNUP), "run-up")
        out.update(notch_figures(data.notch, up))
    return dict(sorted(out.items()))


def _formatter(fmt: str) -> Any:
    """A printf-style tick formatter (matplotlib's, imported with the first figure)."""
    from matplotlib.ticker import FormatStrFormatter

    return FormatStrFormatter(fmt)
