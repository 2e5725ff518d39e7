"""The report's files from one pipeline run: :func:`build_report` (``report.html`` with every
image embedded, ``report.md`` with the PNGs beside it, the gain tables as CSV)."""

from __future__ import annotations

from dataclasses import dataclass

from amb_codegen.config import Config
from amb_codegen.report import content, figures, page, responses
from amb_codegen.report.data import STEPS as DATA_STEPS
from amb_codegen.report.data import Options, Progress, ReportData, collect

#: Every step :func:`build_report` announces to its ``progress`` callback, in order.
STEPS: tuple[str, ...] = (*DATA_STEPS, "figures", "page")


@dataclass(frozen=True)
class Report:
    """The report's files and what they say.

    Attributes
    ----------
    data : ReportData
        Everything computed.
    files : dict of str to bytes
        Relative path -> content: ``report.html``, ``report.md``, the PNGs, the gain CSVs.
    """

    data: ReportData
    files: dict[str, bytes]

    @property
    def accepted(self) -> bool:
        """True when ``build`` accepts the configuration."""
        return self.data.accepted

    @property
    def summary(self) -> str:
        """The lines ``amb-codegen report`` prints."""
        d = self.data
        lines = [f"verdict: {content.verdict_text(d)}"]
        for n, m in d.modes.items():
            sv = m.sensitivity
            worst = max((p for p in sv.worst if p.zone != "-"), key=lambda p: p.value, default=None)
            state = "PASS" if m.verification.passed else "REFUSED"
            peak = (
                "unstable everywhere"
                if worst is None
                else f"worst sensitivity {worst.value:.2f} on {worst.axis} at "
                f"{worst.speed_rad_s:.1f} rad/s ({worst.freq_hz:.0f} Hz): zone {sv.zone}"
            )
            lines.append(f"  {n:8s} {state:8s} {peak}")
        for r in d.responses:
            res = r.result
            lines.append(
                f"  {r.key}: "
                + (
                    f"peak radial {responses.peak_text(res)} (clearance {res.clearance * 1e6:g} um)"
                    if res is not None
                    else f"skipped ({r.skipped.split(';')[0]})"
                )
            )
        return "\n".join(lines)


def build_report(
    cfg: Config, options: Options | None = None, progress: Progress | None = None
) -> Report:
    """Compute the report of ``cfg`` and lay it out; never raises for a refused design.

    Parameters
    ----------
    cfg : Config
        The configuration (``build`` may refuse it: the report then shows why).
    options : Options, optional
        Numerical resolution (defaults: the product's).
    progress : callable, optional
        Called with the name of each of :data:`STEPS` as it starts.

    Returns
    -------
    Report

    Raises
    ------
    amb_codegen.host.library.CompileError
        The host compiler is missing or fails on the generated C.
    """
    step = progress or (lambda _label: None)
    data = collect(cfg, options, step)
    step("figures")
    pngs = figures.render_all(data)
    step("page")
    files = dict(pngs)
    files.update(content.gain_files(data))
    files["report.html"] = page.to_html(data, pngs).encode()
    files["report.md"] = page.to_markdown(data).encode()
    return Report(data=data, files=dict(sorted(files.items())))
