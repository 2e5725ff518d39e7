"""Time-response figures of the C-in-the-loop runs (matplotlib Agg, object API)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from amb_codegen.interface import CURRENTS, SENSORS
from amb_codegen.report import canvas
from amb_codegen.report.canvas import png
from amb_codegen.report.responses import Response, peak_text
from amb_codegen.verify.touchdown import Timing

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: Where the radial displacement is measured (the columns of ``Result.radial``).
PLACES = ("bearing A", "bearing B", "sensor A", "sensor B")


def _marks(r: Response, timing: Timing) -> list[tuple[float, str, str, str]]:
    """Vertical lines ``(t [ms], colour, style, label)`` of the run's events."""
    ev = r.event_t * 1e3
    if not r.key.startswith("fault"):
        return [(ev, "black", "-", "force step")]
    out = [(ev, "black", "-", "actuator A dies")]
    if r.residual_t is not None:
        tr = r.residual_t * 1e3
        out.append((tr, "purple", "--", f"first evidence against A ({tr - ev:.2f} ms)"))
    out.append(
        (
            ev + timing.worst_detection_s * 1e3,
            "green",
            ":",
            f"worst-case detection budget ({timing.worst_detection_s * 1e3:.2f} ms)",
        )
    )
    if r.declared_t is not None:
        out.append(
            (r.declared_t * 1e3, "green", "-", f"FAULT_A from {r.declared_t * 1e3 - ev:.2f} ms")
        )
    out.append(
        (
            ev + timing.time_to_touchdown_s * 1e3,
            "red",
            ":",
            f"worst case at half the clearance ({timing.time_to_touchdown_s * 1e3:.1f} ms)",
        )
    )
    return out


#: The zoom of a fault response: from this long before the death to this long after the
#: latest event line [ms] (the events lie within a millisecond on a run of 150 ms).
ZOOM_BEFORE_MS = 0.5
ZOOM_AFTER_MS = 1.5


def _zoom(
    ax: Axes,
    r: Response,
    t_ms: NDArray[np.float64],
    cur: NDArray[np.float64],
    marks: list[tuple[float, str, str, str]],
) -> None:
    """An inset on the currents from just before the death to just after its last event
    (a fault response only), where the event lines are apart."""
    if not r.key.startswith("fault") or len(marks) < 2:
        return
    lo = marks[0][0] - ZOOM_BEFORE_MS
    hi = max(x for x, *_ in marks[:-1]) + ZOOM_AFTER_MS  # the last: the touchdown budget
    sel = (t_ms >= lo) & (t_ms <= hi)
    if sel.sum() < 2:
        return
    ins = ax.inset_axes((0.55, 0.08, 0.42, 0.55))
    for j in range(cur.shape[1]):
        ins.plot(t_ms[sel], cur[sel, j], lw=1.0)
    for x, col, ls, _ in marks:
        if lo <= x <= hi:
            ins.axvline(x, color=col, ls=ls, lw=1.1)
    ins.set_xlim(lo, hi)
    ins.set_title(f"zoom: the coil currents from {lo:.1f} to {hi:.1f} ms", fontsize=8)
    ins.tick_params(labelsize=7)
    ins.grid(True, alpha=0.3)


def response_figure(r: Response, timing: Timing) -> bytes:
    """Radial displacement against the clearance, sensor signals and coil currents."""
    res = r.result
    if res is None:
        raise ValueError(f"{r.key}: not simulated ({r.skipped})")
    t_ms = res.t * 1e3
    fig = canvas.figure(figsize=(11, 9.0), layout="constrained")
    ax_r, ax_y, ax_i = fig.subplots(3, 1, sharex=True)
    for j, place in enumerate(PLACES):
        ax_r.plot(t_ms, res.radial[:, j] * 1e6, lw=1.1, label=place)
    ax_r.axhline(
        res.clearance * 1e6,
        color="red",
        lw=1.8,
        label=f"touchdown clearance {res.clearance * 1e6:g} um",
    )
    ax_r.set_ylim(0.0, 1.1 * res.clearance * 1e6)
    ax_r.set_ylabel("radial displacement [um]")
    ax_r.legend(loc="center right", fontsize=8)
    for j, name in enumerate(SENSORS):
        ax_y.plot(t_ms, res.y[:, j] * 1e6, lw=1.0, label=name)
    ax_y.set_ylabel("sensor signal [um]")
    ax_y.legend(loc="upper right", fontsize=8, ncol=4)
    for j, name in enumerate(CURRENTS):
        ax_i.plot(t_ms, res.current[:, j], lw=1.0, label=name)
    ax_i.set_ylabel("coil current [A]")
    ax_i.set_xlabel("time [ms]")
    ax_i.legend(loc="upper right", fontsize=8, ncol=4)
    marks = _marks(r, timing)
    for ax in (ax_r, ax_y, ax_i):
        for x, col, ls, _ in marks:
            ax.axvline(x, color=col, ls=ls, lw=1.1)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(float(t_ms[0]), float(t_ms[-1]))
    _zoom(ax_i, r, t_ms, res.current, marks)
    # the event lines get their own legend below the figure
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, ls=ls, lw=1.1) for _, c, ls, _ in marks]
    fig.legend(handles, [m[3] for m in marks], loc="outside lower center", ncol=3, fontsize=8)
    where = PLACES[int(np.argmax(res.radial.max(axis=0)))]
    fig.suptitle(
        f"{r.title}: peak {peak_text(res)} at {where} "
        f"({'TOUCHDOWN' if res.touched_down else 'no touchdown'}); generated C in the loop"
    )
    return png(fig)
