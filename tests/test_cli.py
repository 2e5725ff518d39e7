"""Command line: the contract's commands, JSON shapes, exit codes and error lines."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from amb_codegen import __version__, admit, config
from amb_codegen.cli import main
from amb_codegen.files import STAMP, write_output
from tests.helpers import SUMMARY_CHARS_MAX, TABLE_I

#: The unreachable speed and its whirl in ``analyze --json`` against the paper's printed
#: figures (611.44 and 163.62 rad/s) [rad/s]: the contract's 0.1 rad/s on the speed; the
#: frequency to one unit of its last digit (the JSON's 2-decimal rounding is half of that).
PAPER_SPEED_TOL, PAPER_FREQ_TOL = 0.1, 0.01


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def test_version_and_help(runner: CliRunner) -> None:
    res = runner.invoke(main, ["--version"])
    assert res.exit_code == 0 and __version__ in res.output
    for cmd in ("build", "analyze", "design", "init"):
        res = runner.invoke(main, [cmd, "--help"])
        assert res.exit_code == 0, cmd
        assert "Usage:" in res.output


def test_python_dash_m_runs_the_cli() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "amb_codegen", "--version"],
        check=True,
        capture_output=True,
        text=True,
    )
    assert __version__ in out.stdout


def test_analyze_json_matches_contract(runner: CliRunner, tmp_path: Path) -> None:
    cfg = tmp_path / "iso.toml"
    cfg.write_text(TABLE_I)
    res = runner.invoke(main, ["analyze", str(cfg), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    fa = doc["modes"]["fault_A"]
    assert fa["working_bearing"] == "B"
    (u,) = fa["unreachable"]
    assert abs(u["speed_rad_s"] - 611.44) < PAPER_SPEED_TOL
    assert abs(u["mode_rad_s"] - 163.62) < PAPER_FREQ_TOL
    assert doc["modes"]["fault_B"]["working_bearing"] == "A"
    assert doc["modes"]["fault_B"]["unreachable"] == []
    assert doc["modes"]["normal"]["unreachable"] == []


def test_analyze_text_default(runner: CliRunner) -> None:
    res = runner.invoke(main, ["analyze"])
    assert res.exit_code == 0, res.output
    assert "fault_A" in res.output and "fault_B" in res.output


def test_design_json_to_file_and_stdout(
    runner: CliRunner, tmp_path: Path, shared_runs: None
) -> None:
    out = tmp_path / "d.json"
    res = runner.invoke(main, ["design", "--json", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["Ts"] == 1e-4
    assert len(doc["modes"]["fault_A"]["K"][0]) == 2
    assert len(doc["modes"]["fault_A"]["K"][0][0]) == 10
    assert doc["verification"]["passed"] is True and doc["refused"] == []
    res = runner.invoke(main, ["design", "--json", "-"])
    assert res.exit_code == 0
    assert json.loads(res.output)["modes"].keys() == doc["modes"].keys()


def test_design_rejected_exits_1_and_still_writes_json(runner: CliRunner, tmp_path: Path) -> None:
    cfg = tmp_path / "iso.toml"
    cfg.write_text(TABLE_I)
    out = tmp_path / "d.json"
    res = runner.invoke(main, ["design", str(cfg), "--json", str(out)])
    assert res.exit_code == 1
    assert "error:" in res.stderr and "fault_A" in res.stderr and "rad/s" in res.stderr
    assert "Traceback" not in res.output + res.stderr
    doc = json.loads(out.read_text())
    assert doc["verification"]["modes"]["fault_A"]["passed"] is False
    assert [r["stage"] for r in doc["refused"]][:1] == ["verification"]


def test_design_refused_by_its_own_stage_exits_1(runner: CliRunner, tmp_path: Path) -> None:
    """No derivative cutoff meets the noise target: the design stage refuses, there is no
    verification; one error line and exit 1 (it used to end in an AssertionError traceback),
    and the JSON says so."""
    from amb_codegen.config import default_text

    cfg = tmp_path / "quiet.toml"
    text = default_text()
    assert "reference_rms_max = 0.5 " in text
    cfg.write_text(text.replace("reference_rms_max = 0.5 ", "reference_rms_max = 0.001 "))
    out = tmp_path / "d.json"
    res = runner.invoke(main, ["design", str(cfg), "--json", str(out)])
    assert res.exit_code == 1, res.output
    assert "Traceback" not in res.output + res.stderr
    errors = [line for line in res.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1
    assert errors[0].startswith(f"error: {cfg}: design rejected: no derivative cutoff")
    doc = json.loads(out.read_text())
    assert doc["verification"] is None
    assert [r["stage"] for r in doc["refused"]] == ["design"]


def test_build_rejected_leaves_output_as_it_was(runner: CliRunner, tmp_path: Path) -> None:
    cfg = tmp_path / "iso.toml"
    cfg.write_text(TABLE_I)
    out = tmp_path / "out"
    write_output(out, {"amb.c": b"earlier"}, "build")  # an earlier build's output
    (out / "keep.txt").write_text("old")  # and a file the user added
    res = runner.invoke(main, ["build", str(cfg), "-o", str(out)])
    assert res.exit_code == 1
    # a short first line (mode, band, worst |z|), the details on indented lines
    first, *rest = res.stderr.splitlines()
    assert first.startswith(f"error: {cfg}: design rejected: fault_A: ")
    assert len(first) - len(str(cfg)) < SUMMARY_CHARS_MAX
    assert rest and all(line.startswith("  ") for line in rest)
    assert any(line.startswith("  remedy (checked") for line in rest)
    assert sorted(p.name for p in out.iterdir()) == [STAMP, "amb.c", "keep.txt"]
    assert (out / "keep.txt").read_text() == "old"
    assert (out / "amb.c").read_bytes() == b"earlier"


@pytest.mark.parametrize("cmd", ["build", "analyze", "design"])
def test_config_error_is_one_line_exit_2(runner: CliRunner, tmp_path: Path, cmd: str) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(TABLE_I.replace("mass = 4.5", "mass = -4.5"))
    out = tmp_path / "out"
    args = [cmd, str(bad)] + (["-o", str(out)] if cmd == "build" else [])
    res = runner.invoke(main, args)
    assert res.exit_code == 2
    first = res.stderr.splitlines()[0]
    assert first == f"error: {bad}: rotor.mass: must be in (0, 10000], got -4.5"
    assert "Traceback" not in res.stderr
    assert not out.exists()


def test_numbers_out_of_range_are_a_config_error(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A value the checks let through that still breaks the numerics: one error line naming the
    file, exit 2, no traceback."""
    import numpy as np

    from amb_codegen import analysis

    def broken(*_: object, **__: object) -> None:
        raise np.linalg.LinAlgError("Array must not contain infs or NaNs")

    monkeypatch.setattr(analysis, "analyze", broken)
    good = tmp_path / "good.toml"
    good.write_text(TABLE_I)
    res = runner.invoke(main, ["analyze", str(good)])
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith(f"error: {good}: the model's numbers are out of range")
    assert "Traceback" not in res.stderr and len(res.stderr.splitlines()) == 1


def test_a_key_typo_names_the_nearest_key(runner: CliRunner, tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(config.default_text().replace("hysteresis = ", "hysterisis = "))
    res = runner.invoke(main, ["analyze", str(bad)])
    assert res.exit_code == 2
    assert res.stderr == (
        f"error: {bad}: schedule.hysterisis: unknown key; did you mean schedule.hysteresis?\n"
    )


def test_unknown_key_and_missing_file(runner: CliRunner, tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(TABLE_I.replace("current_max = 4.0", "curent_max = 3.0"))
    res = runner.invoke(main, ["analyze", str(bad)])
    assert res.exit_code == 2
    assert res.stderr.startswith(f"error: {bad}: limits.curent_max: unknown key")
    res = runner.invoke(main, ["analyze", str(tmp_path / "nope.toml")])
    assert res.exit_code == 2 and "cannot read" in res.stderr


def test_usage_error_exit_2(runner: CliRunner) -> None:
    assert runner.invoke(main, ["frobnicate"]).exit_code == 2
    assert runner.invoke(main, ["build", "--bogus"]).exit_code == 2


def test_init_writes_commented_default_and_refuses_overwrite(
    runner: CliRunner, tmp_path: Path
) -> None:
    target = tmp_path / "amb.toml"
    res = runner.invoke(main, ["init", str(target)])
    assert res.exit_code == 0
    text = target.read_text()
    assert text == admit.default_text()
    assert admit.parse(text, "x").digest == admit.load(None).digest
    assert "# " in text
    target.write_text("mine")
    res = runner.invoke(main, ["init", str(target)])
    assert res.exit_code == 2 and "exists" in res.stderr
    assert target.read_text() == "mine"
    assert runner.invoke(main, ["init", str(target), "--force"]).exit_code == 0
    res = runner.invoke(main, ["init"])
    assert res.output == admit.default_text()
