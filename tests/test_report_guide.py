"""How to read the report: one text, shown by the page, the summary and the README."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from amb_codegen.report import guide

README = Path(__file__).resolve().parents[1] / "README.md"
#: The sections the report has, by anchor, in the page's order.
SECTION_KEYS = (
    "verification",
    "root-locus",
    "tolerance",
    "campbell",
    "sensitivity",
    "noise",
    "static-load",
    "unbalance",
    "notch",
    "speed-validity",
    "responses",
    "tables",
)


def test_readme_guide_is_the_generated_text() -> None:
    readme = README.read_text(encoding="utf-8")
    match = re.search(
        r"## How to read the report\n\n"
        + re.escape(guide.BEGIN)
        + r"\n(.*?)"
        + re.escape(guide.END),
        readme,
        re.S,
    )
    assert match, "README lacks the generated guide under '## How to read the report'"
    assert match.group(1) == guide.readme_markdown()


def test_every_section_has_one_paragraph() -> None:
    assert tuple(guide.PARAGRAPHS) == SECTION_KEYS
    with pytest.raises(KeyError):
        guide.text("no-such-section")


@pytest.mark.parametrize(
    ("markdown", "expected"),
    [
        ("plain & <simple>", "plain &amp; &lt;simple&gt;"),
        ("`gains_<mode>.csv`", "<code>gains_&lt;mode&gt;.csv</code>"),
        ("exits **0** whenever", "exits <strong>0</strong> whenever"),
        ("the *uncontrolled* rotor", "the <em>uncontrolled</em> rotor"),
        ('**A < 3.0** "q"', "<strong>A &lt; 3.0</strong> &quot;q&quot;"),
        # no emphasis inside a code span; a lone star is text
        ("`a *b* **c**` and 2 * 3", "<code>a *b* **c**</code> and 2 * 3"),
        ("**bold *and italic***", "<strong>bold <em>and italic</em></strong>"),
    ],
)
def test_inline_markup_to_html(markdown: str, expected: str) -> None:
    assert guide.inline_html(markdown) == expected


def test_guide_html_has_no_markup_left() -> None:
    """Every paragraph converts fully: no backtick or star outside code, no raw < or &."""
    for paragraph in (guide.INTRO, *guide.PARAGRAPHS.values()):
        out = re.sub(r"<code>.*?</code>", "", guide.inline_html(paragraph))
        text = re.sub(r"</?(strong|em)>", "", out)
        assert "`" not in text and "*" not in text, text
        assert "<" not in text and ">" not in text, text
        assert re.fullmatch(r"([^&]|&(amp|lt|gt|quot|#x27);)*", text), text


def test_readme_wrap_starts_no_markdown_block() -> None:
    """The wrapped README text stays paragraphs: no line opens a list, quote or heading."""
    lines = guide.readme_markdown().splitlines()
    assert max(map(len, lines)) <= guide.README_WIDTH + 20
    for line in lines:
        assert not re.match(r"([-+*>|]|#+|\d+[.)])(\s|$)", line), line
    # a paragraph whose wrapping would put a list marker first keeps it on the line before
    assert "\n- " not in guide._wrap("word " * 19 + "- x", width=100)
