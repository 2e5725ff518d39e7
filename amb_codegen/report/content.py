"""What the report says: its sections as blocks of text, figures and tables.

:func:`sections` turns :class:`~amb_codegen.report.data.ReportData` into a list of
:class:`Section`; :mod:`amb_codegen.report.page` lays the same list out as HTML and as Markdown,
so both documents say the same thing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from amb_codegen.host.harness import MODE_CODES
from amb_codegen.report import guide, notch_content, responses, rows
from amb_codegen.report.data import ReportData
from amb_codegen.report.figures_load import MEASURED_NORMAL_ORBIT_UM
from amb_codegen.report.responses import Response
from amb_codegen.report.rows import Table
from amb_codegen.verify import fmt_bands, liftoff
from amb_codegen.verify.points import POINTS

CAMPBELL_CAPTION = (
    "Closed-loop damped natural frequencies of the slow poles against speed (colour: damping "
    "ratio); grey: the uncontrolled rotor's conical modes, which split into nutation and "
    "precession once gyroscopically stabilized; dotted: 1x rotation."
)
REFUSED_TABLES = (
    "The design is refused: the Q formats, memory and operation counts below are those of the "
    "integer tables its gains quantize to (rendered for this report's simulations only); build "
    "writes none of them."
)


@dataclass(frozen=True)
class Block:
    """One element of a section: a paragraph, a figure, a table or a link to a CSV file.

    A ``"guide"`` block holds the section's paragraph of :mod:`amb_codegen.report.guide`
    (inline Markdown); every other block's text is plain.
    """

    kind: str  # "guide", "p", "figure", "table", "details", "warn"
    text: str = ""
    image: str = ""
    table: Table | None = None


@dataclass(frozen=True)
class Section:
    """A titled section with an anchor."""

    key: str
    title: str
    blocks: tuple[Block, ...]


def verdict_text(d: ReportData) -> str:
    """The one-line verdict: what ``build`` does with this configuration."""
    if d.accepted:
        return (
            "PASS: amb-codegen build accepts this configuration; every mode meets its margins "
            "with the quantized gains and the fault timing fits the touchdown budget."
        )
    bad = [
        f"{n} at {fmt_bands(m.verification.bands)}"
        for n, m in d.modes.items()
        if not m.verification.passed
    ]
    first = d.rejection.splitlines()[0].strip() if d.rejection else ""
    what = "; ".join(bad) if bad else (first or "see the report's 'Why' line")
    return f"REFUSED: amb-codegen build refuses this configuration (exit 1): {what}."


def rejection_text(d: ReportData) -> str:
    """The refusal's full message (cause and remedy included); empty when accepted."""
    return f"Why: {d.rejection}" if d.rejection else ""


def verification_table(d: ReportData) -> Table:
    """Per-mode verdict of the verification whose loops the report draws."""
    rows = []
    for n, m in d.modes.items():
        v = m.verification
        ld = v.least_damped
        rows.append(
            (
                n,
                "PASS" if v.passed else "REFUSED",
                f"{v.n_speeds} / {v.n_loops}",
                f"no stabilizing LQR at {fmt_bands(v.no_lqr)}"
                if v.worst is None
                else f"{v.worst.abs_z:.7f} at {v.worst.speed_rad_s:.1f} rad/s "
                f"(delay {v.worst.delay})",
                "-" if ld is None else f"{ld.damping:.3f} at {ld.speed_rad_s:.1f} rad/s",
                fmt_bands(v.bands) or "none",
            )
        )
    src = "the quantized gains" if d.gains_quantized else "the floating-point design"
    return Table(
        "verification",
        "Verification of the implemented loop",
        ("mode", "verdict", "speeds / loops", "worst |z|", "least damping", "refused band"),
        tuple(rows),
        f"Loops closed with {src}, delays {', '.join(map(str, d.verification.delays))}; "
        f"decay >= {d.verification.decay_rate_min:g} 1/s, damping >= "
        f"{d.verification.damping_min:g}.",
    )


def unreachable_table(d: ReportData) -> Table | None:
    """The analysis' unreachable speeds with cause and remedy (None if there are none)."""
    rows = [
        (n, f"{u.speed_rad_s:.2f}", f"{u.mode_rad_s:.2f}", u.cause, u.remedy)
        for n, m in d.modes.items()
        for u in m.unreachable
    ]
    if not rows:
        return None
    return Table(
        "unreachable",
        "Speeds where the analysis finds reachability lost",
        ("mode", "speed [rad/s]", "unreachable mode [rad/s]", "cause", "remedy"),
        tuple(rows),
    )


def peaks_table(d: ReportData) -> Table:
    """The worst sensitivity peak of every actuator axis and the zone it reaches."""
    rows = []
    for n, m in d.modes.items():
        sv = m.sensitivity
        for p in sv.worst:
            ok = math.isfinite(p.value)
            rows.append(
                (
                    n,
                    "PASS" if m.verification.passed else "REFUSED",
                    p.axis,
                    f"{p.value:.3f}" if ok else "-",
                    f"{20 * math.log10(p.value):.2f}" if ok else "-",
                    f"{p.speed_rad_s:.1f}" if ok else "-",
                    f"{p.freq_hz:.1f}" if ok else "-",
                    p.zone,
                    fmt_bands(sv.unstable_bands) or "none",
                )
            )
    return Table(
        "worst_peaks",
        "Worst sensitivity peaks (ISO 14839-3)",
        (
            "mode",
            "verdict",
            "axis",
            "peak |S|",
            "dB",
            "speed [rad/s]",
            "frequency [Hz]",
            "zone",
            "unstable (no sensitivity)",
        ),
        tuple(rows),
        "Zones: A < 3.0 (9.5 dB) <= B < 4.0 (12 dB) <= C < 5.0 (14 dB) <= D. An unreachable mode "
        "is a pole-zero cancellation in every transfer function: the sensitivity cannot show it; "
        "the root locus and the verification do.",
    )


def _response_row(r: Response, d: ReportData) -> tuple[str, ...]:
    res = r.result
    if res is None:
        return (r.title, "skipped", "-", "-", r.skipped)
    note = "no touchdown" if not res.touched_down else "TOUCHDOWN"
    if r.key.startswith("fault"):
        k = res.first_period(MODE_CODES["FAULT_A"])
        det = "never" if k is None else f"{(res.t[k] - r.event_t) * 1e3:.2f} ms"
        note += (
            f"; FAULT_A after {det} (budget {d.timing.worst_detection_s * 1e3:.2f} ms, "
            f"worst time to half the clearance {d.timing.time_to_touchdown_s * 1e3:.2f} ms)"
        )
    if r.key == responses.RUNUP and d.notch is not None and d.notch.runup is not None:
        note += "; " + notch_content.runup_text(d.notch.runup)
    peak = f"{res.peak_radial * 1e6:.1f}" if res.touchdown_t is None else responses.peak_text(res)
    return (r.title, "simulated", peak, f"{res.clearance * 1e6:g}", note)


def responses_table(d: ReportData) -> Table:
    """What each C-in-the-loop run shows in numbers."""
    return Table(
        "responses",
        "C-in-the-loop runs",
        ("scenario", "status", "peak radial [um]", "clearance [um]", "result"),
        tuple(_response_row(r, d) for r in d.responses),
        "The generated C compiled with gcc on the host, stepped once per period by the "
        "host-test harness with the ZOH rotor plant.",
    )


def sections(d: ReportData) -> list[Section]:
    """The report's sections, shared by the HTML and the Markdown.

    Each opens with its "how to read this" paragraph (a ``"guide"`` block, from
    :mod:`amb_codegen.report.guide`); each figure keeps its caption.
    """
    cfg = d.cfg
    out: list[Section] = []
    ver: list[Block] = [Block("table", table=verification_table(d))]
    un = unreachable_table(d)
    if un is not None:
        ver.append(Block("table", table=un))
    out.append(Section("verification", "Verdict and verification", tuple(ver)))
    out.append(
        Section(
            "root-locus",
            "Root loci",
            tuple(
                Block(
                    "figure",
                    image=f"root_locus_{n}.png",
                    text=f"{n}: closed-loop poles s = ln(z)/Ts of every gain set in force on the "
                    f"verification grid, coloured by speed; blue stars standstill, red crosses "
                    f"{cfg.speed_max:.1f} rad/s; red circles: loops in the refused band.",
                )
                for n in d.modes
            ),
        )
    )
    out.append(
        Section(
            "tolerance",
            "Worst tolerance corner",
            (
                Block(
                    "figure",
                    image="worst_corner_loci.png",
                    text="Slow closed-loop poles s = ln(z)/Ts of every gain set in force, at the "
                    "tolerance corner of the smallest margin of each mode (named above each "
                    "panel), coloured by speed; grey: the nominal rotor.",
                ),
            ),
        )
    )
    out.append(
        Section(
            "campbell",
            "Campbell diagram",
            (
                Block(
                    "figure",
                    image="campbell.png",
                    text=CAMPBELL_CAPTION,
                ),
            ),
        )
    )
    sens_blocks = [
        Block(
            "figure",
            image="sensitivity_peaks.png",
            text="Peak of |S_jj| per actuator axis at every verification speed (worst gain set "
            "in force), on the ISO 14839-3 zones; grey: closed loop unstable.",
        ),
        Block(
            "figure",
            image="sensitivity_functions.png",
            text="|S_jj(f)| at standstill and top speed.",
        ),
        Block("table", table=peaks_table(d)),
    ]
    out.append(Section("sensitivity", "Sensitivity (ISO 14839-3)", tuple(sens_blocks)))
    n = cfg.noise
    out.append(
        Section(
            "noise",
            "Noise",
            (
                Block(
                    "figure",
                    image="noise.png",
                    text=f"rms of each current reference and of the rotor at each sensor "
                    f"against speed, {n.sensor_rms * 1e6:g} um on each sensor and "
                    f"{n.current_rms * 1e3:g} mA on each coil current; dashed red: "
                    "noise.reference_rms_max.",
                ),
                Block(
                    "figure",
                    image="noise_tradeoff.png",
                    text="Worst reference noise, slowest decay and highest sensitivity peak "
                    "per mode against the derivative's cutoff; dash-dot: the cutoff in force.",
                ),
            ),
        )
    )
    out += load_sections(d)
    out += notch_sections(d)
    out.append(speed_validity_section(d))
    resp: list[Block] = []
    for r in d.responses:
        if r.result is not None:
            resp.append(Block("figure", image=f"response_{r.key}.png", text=r.description))
        else:
            resp.append(Block("warn", text=f"{r.title}: not simulated: {r.skipped}"))
    if d.responses:
        resp.append(Block("table", table=responses_table(d)))
    else:
        resp.append(Block("p", text="Time responses were not requested."))
    out.append(Section("responses", "Time responses (generated C in the loop)", tuple(resp)))
    tab: list[Block] = [Block("table", table=rows.timing(d.timing))]
    if d.liftoff is not None:  # the recovery from OFF (AMB_CMD_CLEAR_FAULT)
        tab.append(Block("p", text=liftoff.text(d.liftoff)))
    if d.quantized is not None and d.costs is not None:
        if not d.accepted:
            tab.append(
                Block(
                    "warn",
                    text=(REFUSED_TABLES),
                )
            )
        tab += [
            Block("table", table=rows.memory(d.quantized)),
            Block("table", table=rows.q_formats(d.quantized)),
            Block("table", table=rows.operations(d.costs, d.cfg.Ts)),
        ]
    else:
        tab.append(Block("warn", text=f"No integer tables: {d.quantize_error}"))
    tab += [
        Block("details", table=rows.gains(m.schedule, d.gains_quantized)) for m in d.modes.values()
    ]
    out.append(Section("tables", "Tables", tuple(tab)))
    return [
        Section(s.key, s.title, (Block("guide", text=guide.text(s.key)), *s.blocks)) for s in out
    ]


def notch_sections(d: ReportData) -> list[Section]:
    """The notch's section (with ``unbalance_rejection.enabled`` and its verification run)."""
    nr = d.notch
    if nr is None:
        return []
    blocks = [
        Block("figure", image="notch_sync.png", text=notch_content.SYNC_CAPTION),
        Block("figure", image="notch_poles.png", text=notch_content.POLES_CAPTION),
    ]
    if nr.runup is not None:
        blocks.append(
            Block("figure", image="notch_runup.png", text=notch_content.runup_caption(nr.runup))
        )
    blocks.append(Block("table", table=notch_content.notch_table(nr)))
    return [Section("notch", "Unbalance rejection (the notch)", tuple(blocks))]


def speed_validity_section(d: ReportData) -> Section:
    """The fallback sets while the speed is invalid (table), or why there are none."""
    if d.fallback is None or d.quantized is None:
        why = d.quantize_error or "the pipeline stopped before the speed-validity check"
        block = Block("warn", text=f"Speed validity not checked: {why}")
    else:
        speeds = [float(w) for w in d.quantized.speeds]
        block = Block("table", table=rows.speed_validity(d.fallback, speeds))
    return Section("speed-validity", "Speed validity", (block,))


def load_sections(d: ReportData) -> list[Section]:
    """The static-load and unbalance sections (figure and table each)."""
    if d.load is None or d.unbalance is None:
        return []
    lc, uc = d.load, d.unbalance
    head = ("mode", *(f"{p} peak / final [um/N]" for p in POINTS), "final current [A/N]")
    load_rows = tuple(
        (
            c.mode,
            *(f"{p * 1e6:.1f} / {f * 1e6:.1f}" for p, f in zip(c.peak, c.final, strict=True)),
            f"{c.current:.3f}",
        )
        for c in lc.modes.values()
    )
    unb_rows = tuple(
        (r.mode, f"{r.orbit_max * 1e6:.1f}", f"{r.current_max:.3f}") for r in uc.modes.values()
    )
    return [
        Section(
            "static-load",
            "Static radial load",
            (
                Block(
                    "figure",
                    image="static_load.png",
                    text=f"1 N at the COG towards {lc.direction_deg:g} deg: step response at "
                    "standstill per point (dotted: final offset) and the worst point over speed.",
                ),
                Block(
                    "table",
                    table=Table(
                        "static-load",
                        "Static compliance per mode (worst over speed)",
                        head,
                        load_rows,
                    ),
                ),
            ),
        ),
        Section(
            "unbalance",
            "Unbalance response",
            (
                Block(
                    "figure",
                    image="unbalance.png",
                    text=f"{uc.eccentricity * 1e6:g} um + {uc.couple * 1e6:g} urad, worst "
                    "relative phase: orbit radius at the worst point and synchronous coil "
                    f"current over speed; dotted: the normal-mode orbit measured with the C in "
                    f"the loop (<= {MEASURED_NORMAL_ORBIT_UM} um).",
                ),
                Block(
                    "table",
                    table=Table(
                        "unbalance",
                        "Synchronous response per mode (worst over speed)",
                        ("mode", "largest orbit [um]", "largest current [A]"),
                        unb_rows,
                    ),
                ),
            ),
        ),
    ]


def gain_files(d: ReportData) -> dict[str, bytes]:
    """The gain tables as CSV files (linked from both documents)."""
    return {
        f"{t.key}.csv": t.csv()
        for t in (rows.gains(m.schedule, d.gains_quantized) for m in d.modes.values())
    }


def header_lines(d: ReportData) -> list[str]:
    """The configuration facts at the top of both documents."""
    cfg = d.cfg
    return [
        f"configuration {cfg.source} (sha256 {cfg.digest[:16]}), amb-codegen {d.version}",
        f"Ts = {cfg.Ts * 1e6:g} us, speed 0 ... {cfg.speed_max:g} rad/s, "
        f"{cfg.schedule.points} table points ({cfg.schedule.method}), computation delay "
        f"{d.delay} period(s)",
    ]
