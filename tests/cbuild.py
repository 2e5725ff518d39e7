"""Render and compile generated controllers for the C-level tests (see ``conftest.py``)."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from amb_codegen import config, design, quantize
from amb_codegen.emit import render
from amb_codegen.files import write_tree
from amb_codegen.host import library
from tests import helpers

#: The strict warning set every generated file must pass (the package's, one compile path).
STRICT = list(library.STRICT)


@dataclass(frozen=True)
class CBuild:
    """A rendered controller folder, its shared library, manifest and integer tables."""

    out_dir: Path
    lib: Path
    manifest: dict[str, Any]
    quantized: quantize.Quantized


def require(tool: str) -> str:
    """Path of ``tool``; a missing compiler fails the test (CI installs it, see .ci/run)."""
    path = shutil.which(tool)
    assert path is not None, f"{tool} is not installed (.ci/run installs it)"
    return path


def compile_shared(
    out_dir: Path, manifest: dict[str, Any], lib: Path, cc: str = "gcc", opt: str = "-O2"
) -> Path:
    """Compile the manifest's ``sources`` alone into the shared library ``lib``.

    The package's :func:`amb_codegen.host.library.compile_library` (the report uses it too); a
    missing compiler fails the test through :func:`require`.
    """
    return library.compile_library(out_dir, lib, manifest, require(cc), opt)


def from_files(
    files: dict[str, bytes], out_dir: Path, q: quantize.Quantized, cc: str = "gcc"
) -> CBuild:
    """Write ``files`` to ``out_dir`` and compile them."""
    write_tree(out_dir, files)
    manifest = json.loads(files["manifest.json"])
    lib = compile_shared(out_dir, manifest, out_dir.parent / f"{out_dir.name}.so", cc)
    return CBuild(out_dir, lib, manifest, q)


def build_variant(cfg: config.Config, out_dir: Path) -> CBuild:
    """Design, quantize, render and compile ``cfg`` (no verification: for C-level tests)."""
    q = quantize.quantize(helpers.pinned(cfg), design.design(cfg))
    return from_files(render.render(cfg, q), out_dir, q)
