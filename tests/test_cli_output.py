"""Command line output handling: which folders are written, what a failure leaves, JSON, errors.

The design stages are replaced by stubs where only the writing is under test (a real build
takes seconds); the commands, the configuration loader and the file layer are the real ones.
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import pytest
from click.testing import CliRunner, Result

from amb_codegen import config, pipeline
from amb_codegen.cli import main
from amb_codegen.errors import DesignRejected
from amb_codegen.files import check_json_file
from tests import helpers
from tests.helpers import TABLE_I

#: The files of a first and a second stub build (the second drops old.h and adds new.h).
FIRST = {"amb.c": b"first", "old.h": b"old", "manifest.json": b"{}"}
SECOND = {"amb.c": b"second", "new.h": b"new", "manifest.json": b"{}"}


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


@pytest.fixture()
def stub(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, object]]:
    """The commands' runs (``remedies.run``) and ``report.build_report`` return
    ``stub["files"]`` or raise it."""
    from amb_codegen import cli, remedies, report

    state: dict[str, object] = {"files": FIRST}

    def run(cfg: config.Config, *args: object, **kw: object) -> object:
        if "until" in kw:  # design: the real pipeline up to its stage, shared across tests
            return helpers.command_run(cfg, *args, **kw)  # type: ignore[arg-type]
        files = state["files"]
        if isinstance(files, Exception):
            raise files
        return SimpleNamespace(files=files, summary="summary", rejection=None)

    monkeypatch.setattr(remedies, "run", run)
    monkeypatch.setattr(cli, "build_summary", lambda r: r.summary)
    monkeypatch.setattr(report, "build_report", run)
    yield state


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` (relative path -> content)."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def one_error_line(res: Result, where: Path | str) -> str:
    """Assert exit 2 and a single ``error: <where>: ...`` line on stderr; return it."""
    assert res.exit_code == 2, res.output
    lines = res.stderr.splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"error: {where}: "), lines[0]
    assert "Traceback" not in res.output
    return lines[0]


@pytest.mark.parametrize("cmd", ["build", "report"])
def test_refuses_a_folder_it_did_not_write(
    runner: CliRunner, stub: dict[str, object], tmp_path: Path, cmd: str
) -> None:
    d = tmp_path / "d"
    d.mkdir()
    (d / "precious.txt").write_text("x\n")
    (d / "my.toml").write_text(config.default_text())
    before = snapshot(d)
    res = runner.invoke(main, [cmd, str(d / "my.toml"), "-o", str(d)])
    line = one_error_line(res, d)
    assert "not empty" in line and "-o" in line
    assert snapshot(d) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_earlier_output_replaces_only_its_own_files(
    runner: CliRunner, stub: dict[str, object], tmp_path: Path
) -> None:
    out = tmp_path / "amb"
    assert runner.invoke(main, ["build", "-o", str(out)]).exit_code == 0
    assert {k: v for k, v in snapshot(out).items() if not k.startswith(".")} == FIRST
    (out / "notes.txt").write_text("mine")
    (out / "sub").mkdir()
    (out / "sub" / "x.c").write_text("my own file")
    stub["files"] = SECOND
    res = runner.invoke(main, ["build", "-o", str(out)])
    assert res.exit_code == 0, res.output
    now = {k: v for k, v in snapshot(out).items() if not k.startswith(".")}
    assert now == {**SECOND, "notes.txt": b"mine", "sub/x.c": b"my own file"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["amb"]


def test_a_generated_file_the_user_changed_is_never_overwritten(
    runner: CliRunner, stub: dict[str, object], tmp_path: Path
) -> None:
    out = tmp_path / "amb"
    assert runner.invoke(main, ["build", "-o", str(out)]).exit_code == 0
    (out / "amb.c").write_bytes(b"first, adapted to my board")
    before = snapshot(out)
    stub["files"] = SECOND
    line = one_error_line(runner.invoke(main, ["build", "-o", str(out)]), out)
    assert "amb.c was changed since amb-codegen wrote it" in line
    assert snapshot(out) == before
    # deleting the changed file hands it back to the tool
    (out / "amb.c").unlink()
    assert runner.invoke(main, ["build", "-o", str(out)]).exit_code == 0
    assert (out / "amb.c").read_bytes() == SECOND["amb.c"]


def test_json_into_a_missing_folder_is_refused_before_the_design(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_design(*_args: object, **_kw: object) -> None:
        raise AssertionError("the design ran although the output cannot be written")

    monkeypatch.setattr(pipeline, "run", no_design)
    target = tmp_path / "typo" / "d.json"
    line = one_error_line(runner.invoke(main, ["design", "--json", str(target)]), target)
    assert "does not exist" in line
    assert not (tmp_path / "typo").exists()


def test_json_over_a_configuration_is_refused_before_the_design(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``design --json my.toml`` (the configuration given where the JSON goes) wrote the
    embedded default's design over the user's configuration; an existing file is replaced
    only if it holds a JSON document (an earlier --json output)."""

    def no_design(*_args: object, **_kw: object) -> None:
        raise AssertionError("the design ran although the output would replace a configuration")

    monkeypatch.setattr(pipeline, "run", no_design)
    mine = tmp_path / "my.toml"
    mine.write_text(config.default_text())
    line = one_error_line(runner.invoke(main, ["design", "--json", str(mine)]), mine)
    assert "not a JSON document" in line and "design CONFIG --json FILE" in line
    assert mine.read_text() == config.default_text()
    earlier = tmp_path / "d.json"
    earlier.write_text('{"modes": {}}\n')
    check_json_file(earlier)  # an earlier output may be replaced


def _no_design_and_a_file(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """Make the design fail the test if it runs; a regular file to put an output under."""

    def no_design(*_args: object, **_kw: object) -> None:
        raise AssertionError("the design ran although the output cannot be written")

    monkeypatch.setattr(pipeline, "run", no_design)
    f = tmp_path / "file"
    f.write_text("x")
    return f


def _refuse(*_args: object, **_kw: object) -> str:
    """A file system that refuses a new folder (like /sys)."""
    raise PermissionError(1, "Operation not permitted")


def test_json_that_cannot_be_written_is_refused_before_the_design(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """design --json under a regular file says "not a folder" (it said the folder does not
    exist), and where no file can be made it is refused before the design (it ran first)."""

    f = _no_design_and_a_file(monkeypatch, tmp_path)
    target = f / "d.json"
    line = one_error_line(runner.invoke(main, ["design", "--json", str(target)]), target)
    assert f"cannot write: {f} is not a folder" in line
    monkeypatch.setattr("amb_codegen.files.tempfile.mkdtemp", _refuse)
    target = tmp_path / "d.json"
    line = one_error_line(runner.invoke(main, ["design", "--json", str(target)]), target)
    assert "cannot write: Operation not permitted" in line
    assert not target.exists()


@pytest.mark.parametrize("cmd", ["build", "report"])
def test_an_output_that_cannot_be_made_is_refused_before_the_design(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cmd: str
) -> None:
    """DIR under a regular file (like /dev/null/x), or where the file system refuses a new
    folder (like /sys/x): refused before the design runs (it used to run the whole design
    and print its summary first), nothing left behind."""

    f = _no_design_and_a_file(monkeypatch, tmp_path)
    target = f / "out"
    line = one_error_line(runner.invoke(main, [cmd, "-o", str(target)]), target)
    assert f"cannot write: {f} is not a folder" in line
    locked = tmp_path / "locked"
    locked.mkdir()

    monkeypatch.setattr("amb_codegen.files.tempfile.mkdtemp", _refuse)
    target = locked / "out"
    line = one_error_line(runner.invoke(main, [cmd, "-o", str(target)]), target)
    assert "cannot write: Operation not permitted" in line
    assert list(locked.iterdir()) == [] and f.read_text() == "x"


@pytest.mark.parametrize(
    "args", [["--bogus"], ["frobnicate"], ["design", "--json"], ["build", "-o"]]
)
def test_usage_errors_are_one_error_line(runner: CliRunner, args: list[str]) -> None:
    res = runner.invoke(main, args)
    assert res.exit_code == 2
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.output


def test_empty_folder_and_dot(
    runner: CliRunner, stub: dict[str, object], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "empty"
    out.mkdir()
    assert runner.invoke(main, ["build", "-o", str(out)]).exit_code == 0
    assert (out / "amb.c").read_bytes() == FIRST["amb.c"]
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    res = runner.invoke(main, ["build", "-o", "."])
    assert res.exit_code == 0, res.output
    assert (here / "amb.c").read_bytes() == FIRST["amb.c"]
    # the current folder with something else in it is refused
    other = tmp_path / "other"
    other.mkdir()
    (other / "x.txt").write_text("x")
    monkeypatch.chdir(other)
    line = one_error_line(runner.invoke(main, ["build", "-o", "."]), ".")
    assert "not empty" in line
    assert sorted(p.name for p in other.iterdir()) == ["x.txt"]


def test_output_of_another_command_or_a_file_in_the_way(
    runner: CliRunner, stub: dict[str, object], tmp_path: Path
) -> None:
    rep = tmp_path / "rep"
    assert runner.invoke(main, ["report", "-o", str(rep)]).exit_code == 0
    before = snapshot(rep)
    line = one_error_line(runner.invoke(main, ["build", "-o", str(rep)]), rep)
    assert "report output" in line
    assert snapshot(rep) == before
    # a user's file where the new build wants one of its own
    out = tmp_path / "amb"
    assert runner.invoke(main, ["build", "-o", str(out)]).exit_code == 0
    (out / "new.h").write_text("the user's")
    before = snapshot(out)
    stub["files"] = SECOND
    line = one_error_line(runner.invoke(main, ["build", "-o", str(out)]), out)
    assert "new.h" in line
    assert snapshot(out) == before


def test_output_is_a_file(runner: CliRunner, stub: dict[str, object], tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    for cmd in ("build", "report"):
        line = one_error_line(runner.invoke(main, [cmd, "-o", str(f)]), f)
        assert "not a folder" in line
    assert f.read_text() == "x"


def test_failed_command_leaves_an_earlier_output_as_it_was(
    runner: CliRunner, stub: dict[str, object], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "amb"
    assert runner.invoke(main, ["build", "-o", str(out)]).exit_code == 0
    (out / "notes.txt").write_text("mine")
    before = snapshot(out)
    stub["files"] = DesignRejected("x.toml: design rejected: because")
    res = runner.invoke(main, ["build", "-o", str(out)])
    assert res.exit_code == 1
    assert snapshot(out) == before
    # a failure half-way through replacing the files is undone
    stub["files"] = SECOND
    real = os.replace
    calls = []

    def flaky(src: object, dst: object) -> None:
        calls.append(dst)
        if len(calls) == 6:  # the second file moved into place (after 4 moved aside)
            raise OSError(28, "No space left on device")
        real(src, dst)  # type: ignore[arg-type]

    monkeypatch.setattr(os, "replace", flaky)
    line = one_error_line(runner.invoke(main, ["build", "-o", str(out)]), out)
    assert "No space left" in line
    assert len(calls) > 6  # the undo renamed the moved files back
    assert snapshot(out) == before
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".amb-codegen.")) == [
        ".amb-codegen.json"
    ]


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_permissions_follow_the_umask(
    runner: CliRunner, stub: dict[str, object], tmp_path: Path, mask: int
) -> None:
    old = os.umask(mask)
    try:
        out = tmp_path / "amb"
        assert runner.invoke(main, ["build", "-o", str(out)]).exit_code == 0
        cfg = tmp_path / "amb.toml"
        assert runner.invoke(main, ["init", str(cfg)]).exit_code == 0
        js = tmp_path / "d.json"
        assert runner.invoke(main, ["design", "--json", str(js)]).exit_code == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~mask
    for p in [*out.iterdir(), cfg, js]:
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask, p


def test_config_a_folder_or_unreadable(runner: CliRunner, tmp_path: Path) -> None:
    for cmd in ("analyze", "design", "build", "report"):
        line = one_error_line(runner.invoke(main, [cmd, str(tmp_path)]), tmp_path)
        assert "cannot read" in line
    if os.geteuid() != 0:  # root reads any file
        f = tmp_path / "locked.toml"
        f.write_text(config.default_text())
        f.chmod(0)
        one_error_line(runner.invoke(main, ["analyze", str(f)]), f)
    line = one_error_line(runner.invoke(main, ["design", "--json", str(tmp_path)]), tmp_path)
    assert "folder" in line
    line = one_error_line(runner.invoke(main, ["init", str(tmp_path), "--force"]), tmp_path)
    assert "folder" in line
    line = one_error_line(runner.invoke(main, ["init", str(tmp_path)]), tmp_path)
    assert "folder" in line


def _strict(text: str) -> object:
    """Parse JSON refusing the non-standard Infinity and NaN."""

    def bad(name: str) -> object:
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=bad)


def no_negative_stiffness(tmp_path: Path) -> Path:
    """Both bearings without negative stiffness: neither fault mode has a stabilizing LQR."""
    cfg = tmp_path / "kx0.toml"
    text = config.default_text()
    text = text.replace("kx = [36600.0, 30500.0]", "kx = 0.0").replace("kx = 67000.0", "kx = 0.0")
    cfg.write_text(text)
    return cfg


def test_design_json_without_a_stabilizing_lqr(runner: CliRunner, tmp_path: Path) -> None:
    cfg = no_negative_stiffness(tmp_path)
    out = tmp_path / "d.json"
    res = runner.invoke(main, ["design", str(cfg), "--json", str(out)])
    assert res.exit_code == 1, res.output
    assert "Traceback" not in res.output
    doc = _strict(out.read_text())
    assert isinstance(doc, dict)
    fa = doc["modes"]["fault_A"]
    assert fa["stabilizable"] == [False] * len(fa["speeds_rad_s"])
    assert all(x is None for row in fa["P"][0] for x in row)
    assert doc["verification"]["modes"]["fault_A"]["passed"] is False
    res = runner.invoke(main, ["design", str(cfg), "--json", "-"])
    assert res.exit_code == 1
    _strict(res.stdout)


def test_rejected_design_is_one_error_line(runner: CliRunner, tmp_path: Path) -> None:
    """Two modes rejected: one ``error:`` line naming both, the reasons indented below."""
    cfg = no_negative_stiffness(tmp_path)
    res = runner.invoke(main, ["design", str(cfg)])
    assert res.exit_code == 1
    lines = res.stderr.splitlines()
    assert lines[0].startswith(f"error: {cfg}: design rejected: ")
    assert sum(line.startswith("error:") for line in lines) == 1
    assert "fault_A" in lines[0] and "fault_B" in lines[0]
    assert all(line.startswith("  ") for line in lines[1:]) and len(lines) >= 3


def test_analyze_ends_with_a_verdict_and_documents_exit_0(
    runner: CliRunner, tmp_path: Path
) -> None:
    cfg = tmp_path / "iso.toml"
    cfg.write_text(TABLE_I)
    res = runner.invoke(main, ["analyze", str(cfg)])
    assert res.exit_code == 0
    last = res.output.rstrip("\n").splitlines()[-1]
    assert last.startswith("verdict: fault_A NOT reachable at 611.4"), last
    res = runner.invoke(main, ["analyze"])
    last = res.output.rstrip("\n").splitlines()[-1]
    assert last == "verdict: every mode reachable and observable over the whole speed range"
    helptext = " ".join(runner.invoke(main, ["analyze", "--help"]).output.split())
    assert "Exit status 0" in helptext


def test_integral_gain_is_labelled_per_period(
    runner: CliRunner, default_build: pipeline.Run, shared_runs: None
) -> None:
    from amb_codegen.report import rows

    res = runner.invoke(main, ["design"])
    (line,) = [x for x in res.output.splitlines() if "|I| <=" in x][:1]
    assert line.endswith("A/m per period"), line
    fa = default_build.design.modes["fault_A"]
    header = rows.gains(fa, quantized=False).header
    assert [h for h in header if h.startswith("I ")] == [
        "I x_seB [A/m per period]",
        "I y_seB [A/m per period]",
    ]
    for t in default_build.quantized.modes.values():
        assert t.i.unit == "A/m per period" and t.p.unit == "A/m"
    tables = default_build.files["amb_tables.c"].decode()
    i_comments = [x for x in tables.splitlines() if "/* I[" in x]
    assert i_comments and all("A/m per period" in x for x in i_comments)


def test_an_index_without_checksums_is_not_taken_as_ours(
    runner: CliRunner, stub: dict[str, object], tmp_path: Path
) -> None:
    """An index listing file names only cannot tell a changed file: the folder is refused."""
    out = tmp_path / "amb"
    out.mkdir()
    (out / "amb.c").write_text("my edit")
    index = {"written_by": "amb-codegen", "command": "build", "files": ["amb.c"]}
    (out / ".amb-codegen.json").write_text(json.dumps(index))
    before = snapshot(out)
    line = one_error_line(runner.invoke(main, ["build", "-o", str(out)]), out)
    assert "not an earlier amb-codegen build output" in line
    assert snapshot(out) == before
