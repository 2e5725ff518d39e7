"""A non-editable install carries everything the tool reads at run time."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


#: What a source tree copy leaves out: environments, caches, outputs.
SKIP = shutil.ignore_patterns(
    ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".*_cache"
)


def test_wheel_contains_templates_and_firmware(tmp_path: Path) -> None:
    """Build the wheel from a copy of the tree (setuptools writes build/ beside the sources)."""
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=SKIP)
    out = tmp_path / "wheel"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(out),
            str(src),
        ],
        check=True,
        capture_output=True,
    )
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
