"""The worst tolerance corner's root locus (matplotlib Agg, object API, no pyplot).

Per mode, the slow closed-loop poles ``s = ln(z)/Ts`` over the speed range at the corner of the
tolerance box with the smallest margin (:mod:`amb_codegen.verify.tolerance`), coloured by speed,
over the nominal rotor's poles in grey: how far the mismatch moves each pole, and whether the
poles stay left of the decay and damping limits.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from amb_codegen.report import canvas
from amb_codegen.report.canvas import figure_legend, png
from amb_codegen.report.data import ReportData

if TYPE_CHECKING:
    pass

#: Colour of the nominal rotor's poles behind the corner's.
NOMINAL = "#b0b0b0"


def corner_loci(data: ReportData) -> bytes:
    """One s-plane panel per mode: the worst corner's slow poles over speed, nominal in grey."""
    cfg = data.cfg
    v = cfg.verify
    modes = list(data.modes.values())
    fig = canvas.figure(figsize=(12, 4.8), layout="constrained")
    axes = fig.subplots(1, len(modes), squeeze=False)[0]
    sc = None
    for ax, m in zip(axes, modes, strict=True):
        nom = m.locus.s[m.locus.slow]
        ax.scatter(nom.real, nom.imag, s=3, color=NOMINAL, linewidths=0, label="nominal rotor")
        loc = m.corner_locus
        if loc is None:
            ax.set_title(f"{m.name}: no corner verdict")
            continue
        sel = loc.slow
        w = np.repeat(loc.speeds[:, None], loc.s.shape[1], axis=1)
        sc = ax.scatter(
            loc.s[sel].real,
            loc.s[sel].imag,
            c=w[sel],
            s=4,
            cmap="viridis",
            vmin=0.0,
            vmax=cfg.speed_max,
            linewidths=0,
        )
        pts = np.concatenate([nom, loc.s[sel]])
        if pts.size:
            re_min = float(pts.real.min())
            ext = max(float(np.abs(pts.imag).max()), 0.2 * abs(re_min), 1.0) * 1.1
            right = max(0.08 * abs(re_min), float(pts.real.max()) * 1.2, 1.0) + 1.0
            ax.set_xlim(1.1 * re_min, right)
            ax.set_ylim(-ext, ext)
            slope = v.damping_min / math.sqrt(1.0 - v.damping_min**2)
            for sign in (1.0, -1.0):
                ax.plot(
                    [0.0, -slope * ext],
                    [0.0, sign * ext],
                    color="gray",
                    ls=":",
                    lw=1.0,
                    label=f"damping {v.damping_min:g}" if sign > 0 else None,
                )
        ax.axvline(-v.decay_rate_min, color="red", ls="--", lw=0.8, label="decay min")
        ax.axvline(0.0, color="black", lw=0.8)
        ax.set_xlabel("Re s [1/s]")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{m.name}: {m.corner}", fontsize=8)
    axes[0].set_ylabel("Im s [rad/s]")
    if sc is not None:
        fig.colorbar(sc, ax=list(axes), label="speed [rad/s]", shrink=0.85)
    figure_legend(fig, list(axes), ncol=4)
    fig.suptitle(
        f"Worst tolerance corner per mode: slow closed-loop poles over 0 ... "
        f"{cfg.speed_max:.1f} rad/s, the designed gains, computation delay {data.delay}"
    )
    return png(fig)
