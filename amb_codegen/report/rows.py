"""The report's tables as plain rows of text: gains, Q formats, memory, operations, timing.

Pure formatting of numbers the pipeline computed; :mod:`amb_codegen.report.page` lays them out
as HTML and Markdown, and the gain tables are also written as CSV.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amb_codegen.design import ModeSchedule
from amb_codegen.emit import cost, cycles
from amb_codegen.interface import CURRENTS
from amb_codegen.law.description import describe
from amb_codegen.quantize import TABLE_WORDS_MAX, Quantized
from amb_codegen.verify import fmt_bands
from amb_codegen.verify.fallback import FallbackCheck
from amb_codegen.verify.touchdown import Timing
from amb_codegen.verify.touchdown_cases import TOUCHDOWN_MARGIN

#: Names of the sensor signals and coil currents (the order of y and i).


@dataclass(frozen=True)
class Table:
    """A titled table of text cells.

    Attributes
    ----------
    key : str
        Anchor and file stem.
    title : str
        Caption.
    header : tuple of str
        Column names.
    rows : tuple of tuple of str
        Cells, one tuple per row.
    note : str
        A sentence under the table (units, sources).
    """

    key: str
    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""

    def csv(self) -> bytes:
        """The table as CSV (header first)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.header)
        w.writerows(self.rows)
        return buf.getvalue().encode()


def _g(x: float) -> str:
    return f"{x:.5g}"


def gains(ms: ModeSchedule, quantized: bool) -> Table:
    """The gains of one mode per table speed and driven current, in SI units."""
    law = describe(ms.mode)
    header = (
        "speed [rad/s]",
        "current",
        *(f"{b.block} {s} [{b.unit}]" for b in law.blocks for s in law.column_names(str(b.block))),
    )
    blocks = [np.asarray(getattr(ms, str(b.block))) for b in law.blocks]
    rows = []
    for k, w in enumerate(ms.speeds):
        for r, a in enumerate(ms.mode.actuators):
            vals = [v for g in blocks for v in g[k, r]]
            rows.append((f"{w:.2f}", CURRENTS[a], *(_g(float(v)) for v in vals)))
    src = (
        "read back from the integer tables the C holds"
        if quantized
        else "the floating-point design (no integer tables: the design is refused)"
    )
    return Table(
        f"gains_{ms.name}",
        f"{ms.name}: gains per table speed",
        header,
        tuple(rows),
        f"{law.formula()} every period; gains " + src + ".",
    )


def q_formats(qz: Quantized) -> Table:
    """Q format, LSB, largest entry and rounding error of every gain block."""
    rows = []
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        for f in t.formats:
            rows.append(
                (
                    f.name,
                    f"Q{f.frac_bits}",
                    f"{f.shift}",
                    f"{f.lsb:.4g} {f.unit}",
                    f"{f.max_raw}",
                    f"{f.rel_error:.1e}",
                )
            )
    lim = qz.limits
    return Table(
        "q_formats",
        "Fixed-point formats of the gain tables",
        ("block", "format", "rounding shift", "LSB", "largest |entry|", "relative error"),
        tuple(rows),
        f"int32 entries, int64 products and sums; P and D share a format per mode, and each "
        f"row's sum of their products is rounded once (the shift) to uA; I's step is rounded "
        f"to the integrators' uA Q{lim.frac_bits} (|s| <= {lim.s_max}); D tables hold D/Ts. "
        f"{len(qz.bounds)} bounds proven.",
    )


def memory(qz: Quantized) -> Table:
    """Const tables and RAM state in 16-bit words."""
    rows = [
        (t.name, t.storage.text(), f"{t.words}")
        for t in sorted(qz.modes.values(), key=lambda t: t.code)
    ]
    rows += [
        (
            "scheduler thresholds",
            f"{qz.sched.method}, {qz.sched.points} points",
            f"{qz.sched.words}",
        ),
        *(
            [
                (
                    "notch gains T (amb_nf_t)",
                    "per mode and table point 4 x 4 complex int32",
                    f"{qz.notch_words}",
                )
            ]
            if qz.notch_words
            else []
        ),
        ("all const tables", f"budget {TABLE_WORDS_MAX}", f"{qz.table_words}"),
        ("controller state (RAM)", "amb_st, C28x layout", f"{cycles.state_words(qz)}"),
    ]
    return Table(
        "memory",
        "Memory",
        ("item", "layout", "16-bit words"),
        tuple(rows),
        "C28x: int32 = 2 words. Entries 0 at every table speed are not stored, constant ones "
        "once, affine ones as two coefficients; the rest one per table speed.",
    )


def operations(costs: cost.IsrCost, Ts: float) -> Table:
    """The control ISR's worst-case C28x cycles per mode and path, with the operations of the
    worst path by class."""
    classes = [
        k for k in cost.PRICES if any(p.ops[k] for m in costs.modes for p in m.paths.values())
    ]
    rows = []
    for mc in costs.modes:
        worst = max(mc.paths.values(), key=lambda pc: pc.cycles)
        rows.append(
            (
                mc.mode,
                *(str(worst.ops[k]) for k in classes),
                *(str(mc.paths[p].cycles) for p in cost.PATHS),
            )
        )
    rows.append(
        ("cycles each", *(str(cost.PRICES[k].cycles) for k in classes), *("" for _ in cost.PATHS))
    )
    return Table(
        "operations",
        "Worst case of the control ISR on the C28x (operations of the worst path, cycles per path)",
        ("mode", *classes, *cost.PATHS),
        tuple(rows),
        f"Counted from the generated C and the shell's syntax tree, memories from "
        f"F28335_amb.cmd; target {cycles.cycle_target(Ts)} cycles, "
        f"{cycles.period_cycles(Ts)} per {1e-3 / Ts:g} kHz period. Confirm on the target: "
        "amb_fw_status.isr_cycles_max (CPU timer 2).",
    )


def timing(t: Timing) -> Table:
    """Fault detection and switch time against the time to touchdown."""
    w = t.worst
    rows = (
        ("worst case", f"coil {w.coil}", f"at {w.speed_rad_s:.1f} rad/s, normal law running"),
        (
            "time to half the clearance",
            f"{t.time_to_touchdown_s * 1e3:.2f} ms",
            "from the initial offset, dead coil",
        ),
        ("detection by current residual", f"{t.detection_time_s * 1e3:.2f} ms", "worst case"),
        ("longest detection (any case)", f"{t.worst_detection_s * 1e3:.2f} ms", ""),
        ("detection by amplifier flag", f"{t.flag_detection_time_s * 1e3:.2f} ms", "qualified"),
        ("switch (computation delay)", f"{t.switch_time_s * 1e3:.2f} ms", ""),
        (
            "margin",
            f"{t.margin:.2f}",
            f"required >= {TOUCHDOWN_MARGIN:g}: {'ok' if t.ok else 'TOO LATE'}",
        ),
        ("flag path margin", f"{t.flag_margin:.2f}", "against the shortest time to touchdown"),
    )
    return Table(
        "timing",
        "Detection time against time to touchdown",
        ("quantity", "value", "remark"),
        rows,
        t.text,
    )


def speed_validity(fb: FallbackCheck, speeds: Sequence[float]) -> Table:
    """Each mode's fallback set over the whole speed range and the hold check."""
    out = []
    for m in fb.modes.values():
        w = m.whole
        worst = w.worst if w is not None else None
        ld = w.least_damped if w is not None else None
        out.append(
            (
                m.mode,
                "none" if m.index is None else f"{m.index} ({m.speed_rad_s:.1f} rad/s)",
                "PASS" if m.passed else "REFUSED",
                "-"
                if worst is None
                else f"{worst.abs_z:.7f} at {worst.speed_rad_s:.1f} rad/s (delay {worst.delay})",
                "-" if worst is None else f"{worst.decay_rate:.3g}",
                "-" if ld is None else f"{ld.damping:.3f} at {ld.speed_rad_s:.1f} rad/s",
                ", ".join(f"{speeds[k]:.0f}" for k in m.screened) or "none",
                fmt_bands(m.hold_bands) or f"ok (worst |z| {m.hold_worst:.7f})",
            )
        )
    return Table(
        "speed-validity",
        "Speed validity: fallback set per mode over the whole speed range",
        (
            "mode",
            "fallback set (table speed)",
            "verdict",
            "worst |z| over the range",
            "decay [1/s]",
            "least damping",
            "sets passing the screen [rad/s]",
            "held sets within the drift",
        ),
        tuple(out),
        f"The quantized set held at every fine-grid speed of 0-{fb.speed_max:g} rad/s, delays "
        f"0 and verify.delay_periods; hold {fb.hold_time * 1e3:g} ms at |dOmega/dt| <= "
        f"{fb.rate_max:g} rad/s^2: drift {fb.drift_rad_s:.3g} rad/s.",
    )
