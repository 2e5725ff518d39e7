"""Static-load and unbalance figures (matplotlib Agg, object API)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from amb_codegen.report import canvas
from amb_codegen.report.canvas import png, rpm_axis
from amb_codegen.verify.load import LoadCheck
from amb_codegen.verify.points import POINTS
from amb_codegen.verify.unbalance import UnbalanceCheck

if TYPE_CHECKING:
    pass

#: The team's measurement with the generated C in the loop, shown beside the computed orbit:
#: 2 um + 20 urad gives orbits of at most 10.2 um in the normal mode over the speed range.
MEASURED_NORMAL_ORBIT_UM = 10.2


def compliance_figure(lc: LoadCheck) -> bytes:
    """Step response at standstill per mode (um/N at every point) and the peak over speed."""
    fig = canvas.figure(figsize=(14, 4.5))
    n = len(lc.modes)
    axes = fig.subplots(1, n + 1)
    for ax, c in zip(axes[:n], lc.modes.values(), strict=True):
        for k, p in enumerate(POINTS):
            ax.plot(c.step_t * 1e3, c.step[:, k] * 1e6, label=p)
            ax.axhline(c.final[k] * 1e6, color=f"C{k}", ls=":", lw=0.8)
        ax.set_title(f"{c.mode}: 1 N step at standstill", fontsize=9)
        ax.set_xlabel("t [ms]")
        ax.set_ylabel("radial offset [um/N]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    ax = axes[n]
    for c in lc.modes.values():
        ax.plot(c.speeds, c.peak_by_speed * 1e6, ".", ms=2, label=f"{c.mode} peak")
        ax.plot(c.speeds, c.final_by_speed * 1e6, "-", lw=0.8, label=f"{c.mode} final")
    if lc.force > 0:
        ax.axhline(lc.limit / lc.force * 1e6, color="red", ls="--", label="limit / force")
    ax.set_xlabel("speed [rad/s]")
    ax.set_ylabel("largest offset [um/N]")
    ax.set_title("worst point over speed", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    rpm_axis(ax)
    fig.tight_layout()
    return png(fig)


def unbalance_figure(uc: UnbalanceCheck) -> bytes:
    """Orbit radius (worst point) and synchronous current amplitude per mode over speed."""
    fig = canvas.figure(figsize=(11, 4.5))
    ax1, ax2 = fig.subplots(1, 2)
    for r in uc.modes.values():
        ax1.plot(r.speeds, r.orbit.max(axis=1) * 1e6, ".", ms=2, label=r.mode)
        ax2.plot(r.speeds, r.current, ".", ms=2, label=r.mode)
    ax1.axhline(MEASURED_NORMAL_ORBIT_UM, color="grey", ls=":", label="normal, measured bound")
    ax1.axhline(uc.limit * 1e6, color="red", ls="--", label="half the clearance")
    ax2.axhline(uc.current_max, color="red", ls="--", label="limits.current_max")
    ax1.set_ylabel("orbit radius, worst point [um]")
    ax2.set_ylabel("synchronous current amplitude [A]")
    for ax in (ax1, ax2):
        ax.set_xlabel("speed [rad/s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        rpm_axis(ax)
    fig.tight_layout()
    return png(fig)
