"""amb_codegen.host.library: the one host compile path (the report and the C-level tests)."""

from __future__ import annotations

import ctypes
import json
from pathlib import Path

import pytest

from amb_codegen.host import library
from tests.cbuild import require


def write_sources(root: Path, body: str) -> dict[str, object]:
    """A one-file 'generated' folder with its manifest."""
    (root / "inc").mkdir(parents=True)
    (root / "inc" / "two.h").write_text("#define TWO 2\n", encoding="utf-8")
    (root / "f.c").write_text(body, encoding="utf-8")
    manifest: dict[str, object] = {"sources": ["f.c"], "include_dirs": ["inc"]}
    (root / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    return manifest


def test_compiles_the_manifest_sources_strictly(tmp_path: Path) -> None:
    require("gcc")
    src = tmp_path / "amb"
    write_sources(
        src, '#include "two.h"\nint twice(int x);\nint twice(int x) { return TWO * x; }\n'
    )
    lib = library.compile_library(src, tmp_path / "lib.so")
    f = ctypes.CDLL(str(lib)).twice
    f.argtypes, f.restype = [ctypes.c_int], ctypes.c_int
    assert f(21) == 42


def test_a_warning_is_a_compile_error(tmp_path: Path) -> None:
    require("gcc")
    src = tmp_path / "amb"
    # -Wconversion: int -> short narrows; the strict set makes it an error
    write_sources(src, "short narrow(int x);\nshort narrow(int x) { return x; }\n")
    with pytest.raises(library.CompileError, match="Werror=conversion"):
        library.compile_library(src, tmp_path / "lib.so")
    assert not (tmp_path / "lib.so").exists()


def test_missing_compiler(tmp_path: Path) -> None:
    with pytest.raises(library.CompileError, match="not found"):
        library.compile_library(
            tmp_path, tmp_path / "x.so", {"sources": [], "include_dirs": []}, cc="no-such-cc-amb"
        )
