"""The notch in the report (``unbalance_rejection.enabled``): its data, figures and section.

On the default with force rejection (``notch_build``, made from the default's build) and the
default report's data shared with tests/test_report.py (the same ``across_workers`` key): the
notch's section is laid out on that report's data with the notch's data put in, so that no
second report is computed.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from amb_codegen import admit, pipeline, report
from amb_codegen.report import content, guide, page
from amb_codegen.report import figures_notch as fn
from amb_codegen.report import notch as rn
from amb_codegen.report import responses as rr
from amb_codegen.report.figures_time import response_figure
from amb_codegen.verify import unbalance as vu
from amb_codegen.verify.loops import Loops, mode_loops
from amb_codegen.verify.points import axial_positions
from tests.shared import across_workers
from tests.test_report import check_png, counted_report


def _parts(run: pipeline.Run) -> tuple[rn.NotchReport, tuple[rr.Response, ...]]:
    """The notch's report data from its build ``run``: on the report's loops, with its
    C-in-the-loop runs (the default's two and the run-up) on the notch's C."""
    assert run.notch is not None and run.implemented is not None
    cfg = run.pinned
    resp = tuple(rr.simulate(cfg, run.files, {}))
    return rn.notch_report(cfg, run.notch, run.implemented, _loops(run), resp), resp


def _loops(run: pipeline.Run) -> dict[str, Loops]:
    """The report's loops of every mode (the quantized gains, the critical speeds added)."""
    assert run.implemented is not None
    crit = run.critical or {}
    return {
        n: mode_loops(run.pinned, ms, [c.speed_rad_s for c in crit.get(n, ())])
        for n, ms in run.implemented.items()
    }


@pytest.fixture(scope="module")
def parts(
    notch_build: pipeline.Run, tmp_path_factory: pytest.TempPathFactory
) -> tuple[rn.NotchReport, tuple[rr.Response, ...]]:
    """:func:`_parts` of ``notch_build``, once per test run."""
    return across_workers(tmp_path_factory, "notch-report", lambda: _parts(notch_build))


@pytest.fixture(scope="module")
def default_report(tmp_path_factory: pytest.TempPathFactory) -> report.Report:
    return across_workers(
        tmp_path_factory, "report-default", lambda: counted_report(admit.load(None))
    )[0]


def test_synchronous_response_with_and_without_the_notch(
    notch_build: pipeline.Run, parts: tuple[rn.NotchReport, tuple[rr.Response, ...]]
) -> None:
    """Without the notch the curves are the build's unbalance check (computed by the pipeline
    on the same speeds); with it, in the band, the synchronous current is >= 20 dB below (the
    issue's target; the linear loop gives ~1e-13 A: the notch's internal model nulls the
    law's synchronous input) and the rotor turns about its principal axis: at each point the
    orbit stays within the rotor's own unbalance, eccentricity + tilt x distance from the COG
    (static and couple added, as the curves add them), plus 10 % (the issue's target)."""
    nr = parts[0]
    cfg = notch_build.pinned
    assert notch_build.unbalance is not None
    own = cfg.unbalance.eccentricity + cfg.unbalance.couple * np.abs(axial_positions(cfg))
    assert set(nr.modes) == {"normal", "fault_A", "fault_B"}
    for n, m in nr.modes.items():
        s, ref = m.sync, notch_build.unbalance.modes[n]
        # the same loops and solve, the report's with the quantized gains (relative gain
        # error <= 4e-8, the build summary's figure), the build's with the design's
        assert np.allclose(s.off.current, ref.current, rtol=1e-6, atol=0.0)
        assert np.allclose(s.off.orbit, ref.orbit, rtol=1e-6, atol=0.0)
        b = s.band
        assert b.sum() > 100, n  # 300 ... 1047 rad/s of the 0 ... 1047 fine grid
        assert np.all(s.on.current[b] <= 0.1 * s.off.current[b]), n
        assert np.all(s.on.orbit[b] <= 1.1 * own), n
        # ... and tends to it where the bearings' negative stiffness no longer matters
        # (Omega^2 >> kx / m: at the band's top the orbit is 96-99 % of it)
        top = s.off.speeds == s.off.speeds.max()
        assert np.all(s.on.orbit[top] >= 0.9 * own), n
        # faded out: the notch's output is 0, the response the one without it
        out = s.weight == 0.0
        assert out.any() and np.array_equal(s.on.current[out], s.off.current[out])


def test_notch_poles_against_speed(
    notch_build: pipeline.Run, parts: tuple[rn.NotchReport, tuple[rr.Response, ...]]
) -> None:
    """The poles' curves hold the verification's verdict: every notch pole keeps the
    required decay (half of epsilon/2 = 5 1/s) at every fine-grid speed where the notch runs,
    nominal and at the corners (fault modes: 32 corners in notch_build; normal nominal only),
    and the slowest over them is the build's own figure."""
    nr = parts[0]
    assert notch_build.notch is not None
    for n, m in nr.modes.items():
        p, mc = m.poles, notch_build.notch.modes[n]
        assert p.required == pytest.approx(0.5 * 20.0 / 2.0)
        assert p.speeds.min() > 250.0 and p.speeds.max() < 1047.2 + 1e-6  # weight > 0
        assert np.all(p.nominal >= p.required) and np.all(p.margin_nominal >= 1.0)
        assert p.corner_count == (32 if n != "normal" else 0)
        slowest = np.fmin(p.nominal, p.corners).min()
        assert slowest == pytest.approx(mc.notch_decay_min, rel=1e-12)
        if p.corner_count:
            assert np.all(p.corners >= p.required) and np.all(p.margin_corners >= 1.0)
        else:
            assert np.isnan(p.corners).all()


def test_run_up_with_the_c_in_the_loop(
    notch_build: pipeline.Run,
    parts: tuple[rn.NotchReport, tuple[rr.Response, ...]],
) -> None:
    """The run-up (230 -> 400 rad/s at 100 rad/s^2, 2.4 s): before the fade the C's
    synchronous reference is the linear loop's without the notch, computed here for the
    plant's in-phase static + couple load (within 3 %: the demodulation over two whole
    revolutions of a settled orbit; the loop settles e^-4 in the 0.3 s); at the end, the fade
    whole for 1.4 s, it is >= 20 dB below the linear loop's there."""
    nr, resp = parts
    cfg = notch_build.pinned
    up = nr.runup
    assert up is not None
    assert [r.key for r in resp] == ["disturbance", "fault_A", rr.RUNUP]
    res = resp[-1].result
    assert res is not None and not res.touched_down and np.all(res.mode == 0)
    lp = _loops(notch_build)["normal"]

    def linear(w: float) -> float:
        row = int(np.argmin(np.abs(lp.speeds - w)))
        # the fine grid (3.4 rad/s apart) nearest: the current changes < 2 % over 2 rad/s here
        assert abs(lp.speeds[row] - w) < 2.0
        static, couple = vu.forcing(cfg, lp.speeds)
        _, _, u = vu.phasors(
            cfg, lp.take(np.array([row])), cfg.verify.delay_periods, (static + couple)[[row]]
        )
        return float(np.abs(u[0]).max())

    before = (up.t > 0.2) & (up.t < 0.3)
    assert np.all(up.weight[before] == 0.0) and np.allclose(up.speed[before], 230.0)
    assert np.allclose(up.current[before], linear(230.0), rtol=0.03)
    assert up.weight[-1] == 1.0 and up.speed[-1] == pytest.approx(400.0)
    assert up.current[-1] <= 0.1 * linear(400.0)


def test_notch_figures_and_section(
    parts: tuple[rn.NotchReport, tuple[rr.Response, ...]],
    default_report: report.Report,
) -> None:
    """The three figures are drawn (decodable, with ink); the section (after the unbalance
    response) opens with its guide and holds them and the table, one row per mode, in the
    page and the summary; the run-up is a row of the C-in-the-loop table."""
    nr, resp = parts
    up = next(r for r in resp if r.key == rr.RUNUP)
    figs = fn.notch_figures(nr, up.title)
    assert set(figs) == {"notch_sync.png", "notch_poles.png", "notch_runup.png"}
    shown = {**figs, "response_runup.png": response_figure(up, default_report.data.timing)}
    for name, png in shown.items():
        check_png(png, name)
    d = replace(default_report.data, notch=nr, responses=(*default_report.data.responses, up))
    keys = [s.key for s in content.sections(d)]
    assert keys.index("notch") == keys.index("unbalance") + 1
    (sec,) = (s for s in content.sections(d) if s.key == "notch")
    assert sec.blocks[0].text == guide.PARAGRAPHS["notch"]
    assert [b.image for b in sec.blocks if b.kind == "figure"] == sorted(
        figs, key=["notch_sync.png", "notch_poles.png", "notch_runup.png"].index
    )
    (table,) = (b.table for b in sec.blocks if b.kind == "table")
    assert table is not None and [r[0] for r in table.rows] == ["normal", "fault_A", "fault_B"]
    md = page.to_markdown(d)
    assert f"## {sec.title}\n\n> {guide.PARAGRAPHS['notch']}\n" in md
    assert "| normal | PASS |" in md and "Run-up through the notch's fade-in" in md
    html = page.to_html(d, {**default_report.files, **shown})
    assert '<section id="notch">' in html
