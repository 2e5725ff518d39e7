"""The report's HTML page (self-contained: images as data URIs) and its Markdown summary.

Layout only: the content is the list of :class:`~amb_codegen.report.content.Section` that
:func:`amb_codegen.report.content.sections` builds (each section opening with its paragraph of
:mod:`amb_codegen.report.guide`, in HTML a muted "how to read this" box), the PNGs of
:mod:`amb_codegen.report.figures` and the tables of :mod:`amb_codegen.report.rows`.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping

from amb_codegen.report import guide
from amb_codegen.report.content import Block, header_lines, rejection_text, sections, verdict_text
from amb_codegen.report.data import ReportData
from amb_codegen.report.rows import Table

# ---------------------------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------------------------
STYLE = """
body { font-family: sans-serif; max-width: 1250px; margin: 1em auto; padding: 0 1em; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 2px 6px; text-align: left; vertical-align: top; }
th { background: #eee; }
.verdict { padding: 0.6em 1em; border-radius: 4px; font-size: 1.1em; }
.pass { background: #e3f5e1; border: 2px solid #2ca02c; }
.refused { background: #fbe3e3; border: 2px solid #d62728; }
.warn { background: #fff4d6; padding: 0.4em 0.8em; }
figure { margin: 1em 0; } img { max-width: 100%; } figcaption { font-size: 0.9em; }
.note { font-size: 0.85em; color: #444; }
.guide { background: #f3f4f6; border-left: 4px solid #9aa0a6; color: #333; font-size: 0.9em;
  padding: 0.1em 0.9em; margin: 0.5em 0 1em; }
.guide code { background: #e4e6e9; padding: 0 0.2em; border-radius: 2px; }
"""


def _e(s: str) -> str:
    return html.escape(s, quote=True)


def html_table(t: Table) -> str:
    """A :class:`Table` as an HTML table with its caption and note."""
    head = "".join(f"<th>{_e(h)}</th>" for h in t.header)
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in t.rows)
    note = f'<p class="note">{_e(t.note)}</p>' if t.note else ""
    return (
        f'<table id="table-{_e(t.key)}"><caption>{_e(t.title)}</caption><thead><tr>{head}</tr>'
        f"</thead><tbody>{body}</tbody></table>{note}"
    )


def html_guide(markdown: str) -> str:
    """A "how to read this" box: one paragraph of :mod:`amb_codegen.report.guide` as HTML."""
    return (
        '<aside class="guide" aria-label="How to read this">'
        f"<p>{guide.inline_html(markdown)}</p></aside>"
    )


def _html_block(b: Block, figures: Mapping[str, bytes]) -> str:
    if b.kind == "guide":
        return html_guide(b.text)
    if b.kind == "figure":
        data = base64.b64encode(figures[b.image]).decode("ascii")
        return (
            f'<figure><img src="data:image/png;base64,{data}" alt="{_e(b.image)}">'
            f"<figcaption>{_e(b.text)}</figcaption></figure>"
        )
    if b.kind in ("table", "details") and b.table is not None:
        inner = html_table(b.table)
        if b.kind == "details":
            link = f'<a href="{_e(b.table.key)}.csv">{_e(b.table.key)}.csv</a>'
            return f"<details><summary>{_e(b.table.title)} ({link})</summary>{inner}</details>"
        return inner
    cls = ' class="warn"' if b.kind == "warn" else ""
    return f"<p{cls}>{_e(b.text)}</p>"


def to_html(d: ReportData, figures: Mapping[str, bytes]) -> str:
    """The self-contained page."""
    secs = sections(d)
    cls = "pass" if d.accepted else "refused"
    nav = " | ".join(f'<a href="#{s.key}">{_e(s.title)}</a>' for s in secs)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>amb-codegen design report: {_e(d.cfg.source)}</title>",
        f"<style>{STYLE}</style></head><body>",
        "<h1>amb-codegen design report</h1>",
        *(f'<p class="note">{_e(line)}</p>' for line in header_lines(d)),
        f'<div class="verdict {cls}" id="verdict"><strong>{_e(verdict_text(d))}</strong>',
        # the refusal's summary line, then its details one per line
        "<p>"
        + "<br>\n".join(_e(line.strip()) for line in rejection_text(d).split("\n"))
        + "</p></div>"
        if d.rejection
        else "</div>",
        f"<nav><p>{nav}</p></nav>",
        html_guide(guide.INTRO),
    ]
    for s in secs:
        parts.append(f'<section id="{_e(s.key)}"><h2>{_e(s.title)}</h2>')
        parts += [_html_block(b, figures) for b in s.blocks]
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


# ---------------------------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------------------------
def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def md_table(t: Table) -> str:
    """A :class:`Table` as a GitHub-flavoured Markdown table with caption and note."""
    lines = [
        f"**{t.title}**",
        "",
        "| " + " | ".join(map(_md_cell, t.header)) + " |",
        "|" + "---|" * len(t.header),
    ]
    lines += ["| " + " | ".join(map(_md_cell, r)) + " |" for r in t.rows]
    if t.note:
        lines += ["", f"_{_md_cell(t.note)}_"]
    return "\n".join(lines)


def _md_block(b: Block) -> str:
    if b.kind == "guide":
        return f"> {b.text}"
    if b.kind == "figure":
        return f"![{b.image}]({b.image})\n\n{b.text}"
    if b.kind == "details" and b.table is not None:
        return f"- {b.table.title}: [{b.table.key}.csv]({b.table.key}.csv)"
    if b.kind == "table" and b.table is not None:
        return md_table(b.table)
    return f"> **Note:** {b.text}" if b.kind == "warn" else b.text


def to_markdown(d: ReportData) -> str:
    """The summary: the same sections, images by file name, gains as links to CSV."""
    out = [
        "# amb-codegen design report",
        "",
        *(f"{line}  " for line in header_lines(d)),
        "",
        f"**Verdict: {verdict_text(d)}**",
        "",
        *(
            ["```", *(line.rstrip() for line in rejection_text(d).split("\n")), "```", ""]
            if d.rejection
            else []
        ),
        "The full page with every table: [report.html](report.html).",
        "",
        f"> {guide.INTRO}",
        "",
    ]
    for s in sections(d):
        out += [f"## {s.title}", ""]
        for b in s.blocks:
            out += [_md_block(b), ""]
    return "\n".join(out)
