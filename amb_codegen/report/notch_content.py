"""What the report says about the notch: its tables and the figures' captions (text only; the
section is assembled by :func:`amb_codegen.report.content.sections`)."""

from __future__ import annotations

import math

import numpy as np

from amb_codegen.report.notch import NotchMode, NotchReport, RunUp
from amb_codegen.report.rows import Table

#: The run-up's residual is judged from this long after the fade's end [s] (two time constants
#: of the default's notch poles, -epsilon/2 = -10 1/s).
SETTLED_S = 0.2


def _at(values: np.ndarray, speeds: np.ndarray) -> str:
    """``min at speed`` of ``values`` over ``speeds`` ("-" without a finite value)."""
    ok = np.isfinite(values)
    if not ok.any():
        return "-"
    k = int(np.argmin(np.where(ok, values, np.inf)))
    return f"{values[k]:.2f} at {speeds[k]:.0f}"


def _row(m: NotchMode) -> tuple[str, ...]:
    p, s = m.poles, m.sync
    slowest = float(np.nanmin(p.corners)) if p.corner_count else float(np.min(p.nominal))
    b = s.band
    if b.any():
        off, on = s.off.current[b], s.on.current[b]
        current = f"{off.min():.3f} ... {off.max():.3f} -> <= {on.max():.2g}"
        orbit = f"{s.off.orbit[b].max() * 1e6:.2f} -> {s.on.orbit[b].max() * 1e6:.2f}"
    else:
        current = orbit = "-"
    return (
        m.mode,
        "PASS" if m.passed else "REFUSED",
        _at(p.nominal, p.speeds),
        _at(p.corners, p.speeds) + (f" ({p.worst_corner})" if p.corner_count else ""),
        f"{p.required:.2f}",
        f"{math.log(10.0) / slowest:.3f}",
        f"{np.min(p.margin_nominal):.2f}",
        f"{np.nanmin(p.margin_corners):.2f}" if p.corner_count else "-",
        current,
        orbit,
    )


def notch_table(nr: NotchReport) -> Table:
    """Per mode: the notch poles' decay, the other poles' margin, the synchronous current and
    orbit in the band without -> with the notch."""
    return Table(
        "notch",
        "Unbalance rejection per mode",
        (
            "mode",
            "verdict",
            "slowest notch pole, nominal [1/s at rad/s]",
            "worst corner [1/s at rad/s]",
            "required [1/s]",
            "time to 10 % [s]",
            "other poles' margin, nominal",
            "... worst corner",
            "synchronous current in the band [A]",
            "largest orbit in the band [um]",
        ),
        tuple(_row(m) for m in nr.modes.values()),
        f"Band [{nr.band[0]:g}, {nr.band[1]:g}] rad/s (fades {nr.fade:g} rad/s), epsilon "
        f"{nr.epsilon:g} 1/s: the designed notch poles at -epsilon/2 = {-nr.epsilon / 2:g} "
        "1/s; each must keep the required decay at every fine-grid speed, delay and tolerance "
        "corner, every other pole the verification's margin (>= 1). Time to 10 %: ln 10 over "
        "the slowest notch pole. Currents: largest coil, linear loop, static and couple added.",
    )


def runup_text(up: RunUp) -> str:
    """The run-up in one sentence of figures."""
    end = float(up.current[-1])
    ratio = end / max(float(up.without[-1]), 1e-300)
    full = np.flatnonzero(up.weight >= 1.0)
    later = up.t >= (up.t[full[0]] if full.size else up.t[-1]) + SETTLED_S
    return (
        f"At the end of the run-up the largest synchronous reference is {end * 1e3:.3f} mA "
        f"against {up.without[-1] * 1e3:.1f} mA for the loop without the notch "
        f"({20.0 * math.log10(max(ratio, 1e-12)):.0f} dB); from {SETTLED_S:g} s after the "
        f"fade's end on, while the speed still rises through table points, it stays below "
        f"{up.current[later].max() * 1e3:.1f} mA (the notch tracking the rising frequency)."
    )


SYNC_CAPTION = (
    "Largest coil's synchronous current and the worst point's orbit radius against speed, "
    "without and with the notch in the law (linear loop, worst of delay 0 and the firmware's; "
    "static and couple unbalance added). Force rejection lets the rotor turn about its "
    "principal axis: its orbit at the sensors tends to the rotor's own unbalance."
)
POLES_CAPTION = (
    "The slowest notch pole's decay against speed from the build's notch verification: "
    "nominal (worst of the delays) and the worst tolerance corner; dashed red: the decay each "
    "notch pole must keep; dotted: the designed -epsilon/2."
)


def runup_caption(up: RunUp) -> str:
    """The run-up figure's caption."""
    return (
        "The run-up with the generated C in the loop: speed and the notch's fade weight, and "
        "the largest coil's synchronous reference (demodulated at the rotor's angle over two "
        "revolutions) against the linear loop's without the notch. " + runup_text(up)
    )


__all__ = ["POLES_CAPTION", "SYNC_CAPTION", "notch_table", "runup_caption", "runup_text"]
