"""The design report: pictures and ISO 14839-3 sensitivity from the pipeline ``build`` uses.

:func:`build_report` returns the report's files (``report.html`` with every image embedded,
``report.md`` with the PNGs beside it, the gain tables as CSV); the CLI writes them atomically.

Modules
-------
``build``
    :func:`~amb_codegen.report.build.build_report`: the files from a run.
``data``
    :func:`~amb_codegen.report.data.collect`: the pipeline, the poles, the sensitivity and the
    time responses, as one frozen :class:`~amb_codegen.report.data.ReportData`.
``loci``
    Root-locus and Campbell numbers (closed-loop poles, the open-loop nutation/precession).
``responses``
    The generated C compiled and run in closed loop with the rotor plant.
``tables``, ``content``
    Text tables; the sections the page and the summary share.
``guide``
    How to read the report: the paragraph at the top of each section (and the README's copy).
``canvas``, ``figures``, ``figures_time``, ``page``
    Matplotlib figures (Agg, object API), HTML and Markdown.
"""

from __future__ import annotations

from amb_codegen.report.build import STEPS, Report, build_report
from amb_codegen.report.data import Options, Progress, ReportData, collect

__all__ = [
    "STEPS",
    "Options",
    "Progress",
    "Report",
    "ReportData",
    "build_report",
    "collect",
]
