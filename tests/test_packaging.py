"""A non-editable install carries everything the tool reads at run time."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


#: What a source tree copy leaves out: environments, caches, outputs.
SKIP = shutil.ignore_patterns(
    ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", ".setuptools-build"
)


def test_wheel_contains_templates_firmware(tmp_path: Path) -> None:
    """Build the wheel from a copy of the tree, without a warning and without build/.

    setuptools writes its build folder beside the sources: not build/, where the CLI writes.
    """
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=SKIP)
    out = tmp_path / "wheel"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--verbose",  # shows the build backend's warnings
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(out),
            str(src),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    log = proc.stdout + proc.stderr
    assert "BuildBackendWarning" not in log and "deprecated" not in log.lower(), log
    assert not (src / "build").exists()
    (wheel,) = out.glob("amb_codegen-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    # the default configuration is generated from the schema, not shipped as a file
    assert "amb_codegen/config/text.py" in names
    templates = sorted(p.name for p in (ROOT / "templates").glob("*.j2"))
    assert templates, "the repository has templates"
    for name in templates:
        assert f"amb_codegen/templates/{name}" in names, name
    shell = sorted(
        p.name for p in (ROOT / "firmware").iterdir() if p.is_file() and p.name != "README.md"
    )
    for name in shell:
        assert f"amb_codegen/firmware/{name}" in names, name


def _make_dry_run(tmp_path: Path, target: str) -> list[str]:
    """The commands ``make TARGET`` would run in a fresh clone (``make -n``)."""
    # make runs the README's two commands (and .ci/run): it is always there when tests run
    assert shutil.which("make") is not None, "make is not installed"
    clone = tmp_path / target
    clone.mkdir()
    for name in ("Makefile", "pyproject.toml", "setup.cfg"):
        shutil.copy(ROOT / name, clone / name)
    proc = subprocess.run(
        ["make", "--no-print-directory", "-n", "-C", str(clone), target],
        check=True,
        capture_output=True,
        text=True,
    )
    return proc.stdout.splitlines()


def test_make_build_installs_the_runtime_only(tmp_path: Path) -> None:
    build = _make_dry_run(tmp_path, "build")
    installs = [line for line in build if "pip install" in line and "--upgrade pip" not in line]
    assert installs and not any("[" in line for line in installs), installs
    assert build[-1].endswith("amb-codegen build -o build/amb")
    test = _make_dry_run(tmp_path, "test")
    assert any("pip install" in line and ".[test" in line for line in test), test
    assert "-m pytest" in test[-1]  # run in parallel: -n $(JOBS) --dist worksteal


def test_the_package_imports_nothing_from_tests(tmp_path: Path) -> None:
    """Every module of the package imports outside the source tree (no ``tests`` there).

    Run from an empty folder, so that only the installed package is importable: a module that
    imports the test suite (which is not installed) fails here, as it would for a user.
    """
    code = (
        "import importlib, pkgutil, amb_codegen\n"
        "for m in pkgutil.walk_packages(amb_codegen.__path__, 'amb_codegen.'):\n"
        "    if m.name.startswith(('amb_codegen.templates', 'amb_codegen.firmware')):\n"
        "        continue\n"
        # the child process of `amb-codegen bending` imports ROSS (7 s): its own test runs it
        "    if m.name == 'amb_codegen.fe.ross_rotor':\n"
        "        continue\n"
        "    importlib.import_module(m.name)\n"
        "import sys\n"
        "assert 'tests' not in sys.modules, 'the package imported the test suite'\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True)
