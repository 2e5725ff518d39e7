"""The design report (issue 5): built for the default and for the refused isotropic Table I rotor.

Both reports use a coarse frequency grid (:data:`COARSE`, a parameter, not the product default);
the CLI test runs the product's defaults once on the refused configuration.
"""

from __future__ import annotations

import base64
import dataclasses
import io
import re
from collections import Counter
from collections.abc import Callable
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib import image as mpimg

from amb_codegen import (
    admit,
    analysis,
    config,
    design,
    pipeline,
    quantize,
    remedies,
    report,
    verify,
)
from amb_codegen.cli import main
from amb_codegen.emit import cost, render
from amb_codegen.errors import DesignRejected
from amb_codegen.files import write_tree
from amb_codegen.host.simulate import Result
from amb_codegen.quantize.recovery import LIFT_RAMP_TIME
from amb_codegen.report import content, guide
from amb_codegen.report.data import Options
from amb_codegen.report.responses import peak_text
from amb_codegen.verify import sensitivity as sens
from amb_codegen.verify import touchdown
from tests.helpers import TABLE_I
from tests.shared import across_workers

#: Coarse numerics for the tests: 150 log points (5.6 % apart) and one refinement pass.
COARSE = Options(freq_points=150, refine_passes=1, tradeoff_points=3)
#: The figures every report has (besides the time responses).
FIGURES = (
    "campbell.png",
    "noise.png",
    "noise_tradeoff.png",
    "root_locus_fault_A.png",
    "root_locus_fault_B.png",
    "root_locus_normal.png",
    "sensitivity_functions.png",
    "sensitivity_peaks.png",
    "static_load.png",
    "unbalance.png",
    "worst_corner_loci.png",
)
#: A figure is "non-empty" if this share of its pixels is not background white (axes, text and
#: data of the sparsest figure cover ~10 %).
INK_MIN = 0.02
#: Smallest plausible figure size [pixels].
MIN_PIXELS = 400


#: The pipeline's stage functions, by the module that owns each (the pipeline calls them
#: through these attributes, so patching them counts every call).
STAGE_FUNCTIONS = (
    (analysis, "analyze"),
    (design, "design"),
    (verify, "verify"),
    (pipeline, "verify_implemented"),
    (touchdown, "timing"),
    (quantize, "quantize"),
    (render, "render"),
    (cost, "isr_costs"),
)


def counted_report(cfg: config.Config) -> tuple[report.Report, Counter[str]]:
    """The report of ``cfg`` and how often each of :data:`STAGE_FUNCTIONS` ran for ``cfg``.

    Calls on another configuration (the modified ones a refusal's remedies are checked on)
    are not counted; ``cfg`` with its derivative cutoff resolved (what the stages after the
    design take) is ``cfg``; ``isr_costs`` takes the rendered files, not a configuration.
    """
    calls: Counter[str] = Counter()

    def ours(c: config.Config) -> bool:
        return c is cfg or dataclasses.replace(c, law=cfg.law) == cfg

    def counting(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if not isinstance(args[0], config.Config) or ours(args[0]):
                calls[name] += 1
            return fn(*args, **kwargs)

        return wrapper

    with pytest.MonkeyPatch.context() as mp:
        for module, attr in STAGE_FUNCTIONS:
            mp.setattr(module, attr, counting(attr, getattr(module, attr)))
        rep = report.build_report(cfg, COARSE)
    return rep, calls


@pytest.fixture(scope="module")
def default_counted(tmp_path_factory: pytest.TempPathFactory) -> tuple[report.Report, Counter[str]]:
    # once per run, not once per worker that runs a test of this module
    return across_workers(
        tmp_path_factory, "report-default", lambda: counted_report(admit.load(None))
    )


@pytest.fixture(scope="module")
def refused_counted(tmp_path_factory: pytest.TempPathFactory) -> tuple[report.Report, Counter[str]]:
    return across_workers(
        tmp_path_factory,
        "report-refused",
        lambda: counted_report(admit.parse(TABLE_I, "table_i.toml")),
    )


@pytest.fixture(scope="module")
def default_report(default_counted: tuple[report.Report, Counter[str]]) -> report.Report:
    return default_counted[0]


@pytest.fixture(scope="module")
def refused_report(refused_counted: tuple[report.Report, Counter[str]]) -> report.Report:
    return refused_counted[0]


@pytest.mark.slow
def test_report_runs_every_stage_once(
    default_counted: tuple[report.Report, Counter[str]],
    refused_counted: tuple[report.Report, Counter[str]],
) -> None:
    """The report draws one pipeline run: no stage is run again, accepted or refused."""
    every = {attr: 1 for _, attr in STAGE_FUNCTIONS}
    assert dict(default_counted[1]) == every
    # refused by the verification: the quantized gains are not re-verified, the rest is shown
    assert dict(refused_counted[1]) == {k: v for k, v in every.items() if k != "verify_implemented"}


@pytest.fixture(scope="module", params=["default", "refused"])
def any_report(
    request: pytest.FixtureRequest, default_report: report.Report, refused_report: report.Report
) -> report.Report:
    return default_report if request.param == "default" else refused_report


class References(HTMLParser):
    """Every ``src``/``href`` and every ``id`` of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[tuple[str, str, str]] = []
        self.ids: set[str] = set()
        self.duplicate_ids: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        for name, value in attrs:
            if name == "id" and value:
                if value in self.ids:
                    self.duplicate_ids.append(value)
                self.ids.add(value)
            if name in ("src", "href") and value is not None:
                self.refs.append((tag, name, value))


def check_png(data: bytes, what: str) -> None:
    """A decodable PNG of plausible size with something drawn on it."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", what
    img = mpimg.imread(io.BytesIO(data), format="png")
    assert img.ndim == 3 and min(img.shape[:2]) >= MIN_PIXELS, (what, img.shape)
    ink = np.any(img[..., :3] < 0.95, axis=2).mean()
    assert ink >= INK_MIN, (what, ink)


def test_report_files(any_report: report.Report) -> None:
    files = any_report.files
    assert {"report.html", "report.md", *FIGURES} <= set(files)
    assert {f"gains_{m}.csv" for m in ("normal", "fault_A", "fault_B")} <= set(files)
    assert "response_disturbance.png" in files


def test_every_plot_is_a_valid_nonempty_image(any_report: report.Report) -> None:
    pngs = [n for n in any_report.files if n.endswith(".png")]
    assert len(pngs) >= len(FIGURES) + 1
    for name in pngs:
        check_png(any_report.files[name], name)


def test_html_is_self_contained_without_broken_references(any_report: report.Report) -> None:
    page = any_report.files["report.html"].decode()
    parser = References()
    parser.feed(page)
    images = 0
    for tag, attr, value in parser.refs:
        if value.startswith("data:"):
            head, _, payload = value.partition(",")
            assert head == "data:image/png;base64", head
            check_png(base64.b64decode(payload, validate=True), f"<{tag} {attr}>")
            images += 1
        elif value.startswith("#"):
            assert value[1:] in parser.ids, value
        else:
            assert "://" not in value and not value.startswith("/"), value
            assert value in any_report.files, value
    assert images == sum(n.endswith(".png") for n in any_report.files)
    assert "script" not in parser.tags and "link" not in parser.tags
    assert not parser.duplicate_ids


def test_markdown_links_exist(any_report: report.Report) -> None:
    md = any_report.files["report.md"].decode()
    links = re.findall(r"\]\(([^)]+)\)", md)
    assert links
    for link in links:
        assert link in any_report.files, link
    for name in any_report.files:
        if name.endswith(".png"):
            assert f"]({name})" in md, name


def test_default_report_passes_with_zones(default_report: report.Report) -> None:
    d = default_report.data
    assert d.accepted and d.gains_quantized
    html = default_report.files["report.html"].decode()
    assert "PASS: amb-codegen build accepts" in html
    for m in d.modes.values():
        sv = m.sensitivity
        assert not sv.unstable_bands
        assert np.all(np.isfinite(sv.peak))
        assert sv.zone in sens.ZONES
        for p in m.sensitivity.worst:
            assert p.value == pytest.approx(np.nanmax(sv.peak[:, sv.axes.index(p.axis)]))
            assert p.zone == sens.iso_zone(p.value)
            assert f"<td>{p.value:.3f}</td>" in html


def test_default_report_responses(default_report: report.Report) -> None:
    """The C in the loop: the step stays inside the clearance, the fault is found in time."""
    d = default_report.data
    runs = {r.key: r for r in d.responses}
    step = runs["disturbance"].result
    assert step is not None and not step.touched_down
    fault = runs["fault_A"]
    assert fault.result is not None and not fault.result.touched_down
    assert fault.residual_t is not None and fault.declared_t is not None
    # the report's scenario starts from rest at the initial offset with a bearing dead: the
    # controller starts with its lift-off from there, whose reference begins at the rest
    # position, so the law asks the dead coils for little at first and the detection is slower
    # than the budget's (a levitated rotor displaced by the offset, the full law acting on it);
    # it is declared within the lift-off's ramp and the rotor stays inside half the clearance
    assert fault.residual_t <= fault.declared_t
    assert fault.declared_t - fault.event_t <= LIFT_RAMP_TIME
    assert fault.result.radial.max() < 0.5 * d.cfg.fault.touchdown_clearance
    assert "response_fault_A.png" in default_report.files


def test_refused_report_shows_why(refused_report: report.Report) -> None:
    d = refused_report.data
    assert not d.accepted
    with pytest.raises(DesignRejected) as exc:
        remedies.build(d.cfg)
    assert d.rejection == str(exc.value)
    fa = d.modes["fault_A"]
    assert not fa.verification.passed and fa.verification.bands
    (u,) = fa.unreachable
    html = refused_report.files["report.html"].decode()
    assert "REFUSED: amb-codegen build refuses" in html
    lo, hi = fa.verification.bands[0]
    assert f"fault_A at {lo:.1f}-{hi:.1f} rad/s" in html
    for text in (f"{u.speed_rad_s:.2f}", f"{u.mode_rad_s:.2f}", u.cause, u.remedy):
        assert text.replace("'", "&#x27;") in html
    # the loop goes unstable inside the refused band: no sensitivity there, marked
    assert fa.sensitivity.unstable_bands
    for a, b in fa.sensitivity.unstable_bands:
        assert lo - 1e-9 <= a <= b <= hi + 1e-9
    assert np.isnan(fa.sensitivity.peak[~fa.sensitivity.stable]).all()
    # the fault-A run goes through the refused mode: skipped with the reason, no figure
    runs = {r.key: r for r in d.responses}
    assert runs["fault_A"].result is None and "fault_A is refused" in runs["fault_A"].skipped
    # it says why the run is skipped, not a band that excludes the run's own speed
    assert "misses its margins at" in runs["fault_A"].skipped
    assert "build emits no controller" in runs["fault_A"].skipped
    assert "response_fault_A.png" not in refused_report.files
    assert runs["disturbance"].result is not None
    assert d.modes["normal"].verification.passed and d.modes["fault_B"].verification.passed
    # the summary and the Markdown page carry the whole refusal, the checked remedy included
    md = refused_report.files["report.md"].decode()
    remedy = next(x for x in d.rejection.splitlines() if "remedy (checked" in x)
    assert remedy.strip() in md
    assert "is skipped too" in refused_report.summary


@pytest.mark.slow
def test_cli_report_of_a_refused_design(tmp_path: Path) -> None:
    """Exit 0 with the report written and the verdict printed (product numerics)."""
    cfg_file = tmp_path / "table_i.toml"
    cfg_file.write_text(TABLE_I, encoding="utf-8")
    out = tmp_path / "rep"
    res = CliRunner().invoke(main, ["report", str(cfg_file), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "verdict: REFUSED" in res.output
    assert "fault_A" in res.output and "REFUSED" in res.output
    assert (out / "report.html").is_file() and (out / "report.md").is_file()
    for name in FIGURES:
        check_png((out / name).read_bytes(), name)


def test_cli_report_leaves_output_on_config_error(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    write_tree(out, {"keep.txt": b"old"})
    bad = tmp_path / "bad.toml"
    bad.write_text("[rotor]\nmass = -1\n", encoding="utf-8")
    res = CliRunner().invoke(main, ["report", str(bad), "-o", str(out)])
    assert res.exit_code == 2
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


class GuideText(HTMLParser):
    """The inner HTML of every ``<aside class="guide">``, by the section that holds it."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=False)
        self.section = ""
        self.depth = 0
        self.found: dict[str, str] = {}

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "section":
            self.section = a.get("id") or ""
        if tag == "aside" and a.get("class") == "guide":
            self.depth, self.found[self.section] = 1, ""
        elif self.depth and tag not in ("p",):
            self.found[self.section] += self.get_starttag_text() or ""

    def handle_endtag(self, tag: str) -> None:
        if self.depth and tag == "aside":
            self.depth = 0
        elif self.depth and tag not in ("p",):
            self.found[self.section] += f"</{tag}>"

    def handle_data(self, data: str) -> None:
        if self.depth:
            self.found[self.section] += data

    def handle_entityref(self, name: str) -> None:
        self.handle_data(f"&{name};")

    def handle_charref(self, name: str) -> None:
        self.handle_data(f"&#{name};")


def test_every_section_opens_with_its_guide(any_report: report.Report) -> None:
    """The page and the summary show each section's guide paragraph at the section's top."""
    page = any_report.files["report.html"].decode()
    parser = GuideText()
    parser.feed(page)
    # the notch's section only with unbalance_rejection.enabled (tests/test_notch_report.py)
    assert any_report.data.notch is None
    shown = {k: p for k, p in guide.PARAGRAPHS.items() if k != "notch"}
    assert set(parser.found) == set(shown) | {""}
    for key, paragraph in shown.items():
        assert parser.found[key] == guide.inline_html(paragraph), key
        top = re.search(rf'<section id="{key}"><h2>[^<]*</h2>\s*<aside class="guide"[^>]*>', page)
        assert top, key
    assert parser.found[""] == guide.inline_html(guide.INTRO)
    md = any_report.files["report.md"].decode()
    for key, paragraph in shown.items():
        title = next(s.title for s in content.sections(any_report.data) if s.key == key)
        assert f"## {title}\n\n> {paragraph}\n" in md, key
    assert f"> {guide.INTRO}\n" in md


def test_a_touchdown_is_reported_by_its_time_not_its_peak() -> None:
    """A response that reaches the clearance is reported as the touchdown's time: a rotor
    that ran away has left the plant model, its 1e30 m "peak" means nothing."""

    def result(radial_um: list[float]) -> Result:
        n = len(radial_um)
        radial = np.repeat(np.asarray(radial_um)[:, None] * 1e-6, 4, axis=1)
        z = np.zeros((n, 4))
        return Result(
            t=np.arange(n) * 1e-4, y=z, radial=radial, i_ref=z, current=z,
            mode=np.zeros(n, dtype=np.int64), flags=np.zeros(n, dtype=np.int64),
            clearance=250e-6,
        )  # fmt: skip

    held = result([10.0, 32.31, 20.0])
    assert held.touchdown_t is None and peak_text(held) == "32.3 um"
    away = result([10.0, 200.0, 251.0, 1e36])
    assert away.touchdown_t == pytest.approx(2e-4)
    assert peak_text(away) == "touchdown at 0.20 ms"
