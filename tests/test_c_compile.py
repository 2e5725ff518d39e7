"""The generated C compiles cleanly: gcc and clang, -O0 and -O2, strict warnings, and with a
16-bit ``int`` (the C28x's width) through clang's MSP430 target."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from tests import cbuild

COMPILERS = ("gcc", "clang")
LEVELS = ("-O0", "-O2")


def compile_objects(b: cbuild.CBuild, cc: str, flags: list[str], tmp: Path) -> str:
    """Compile every manifest source to an object file; returns the compiler's stderr."""
    incs = [f"-I{b.out_dir / d}" for d in b.manifest["include_dirs"]]
    err = ""
    for src in b.manifest["sources"]:
        cmd = [cbuild.require(cc), *flags, *incs, "-c", str(b.out_dir / src)]
        res = subprocess.run(
            [*cmd, "-o", str(tmp / f"{src}.o")], check=True, capture_output=True, text=True
        )
        err += res.stderr
    return err


@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("opt", LEVELS)
def test_strict_compile(default_c: cbuild.CBuild, cc: str, opt: str, tmp_path: Path) -> None:
    assert compile_objects(default_c, cc, [*cbuild.STRICT, opt], tmp_path) == ""


@pytest.mark.parametrize("cc", COMPILERS)
def test_strict_compile_interpolating(
    interpolating: cbuild.CBuild, cc: str, tmp_path: Path
) -> None:
    assert compile_objects(interpolating, cc, [*cbuild.STRICT, "-O2"], tmp_path) == ""


@pytest.mark.parametrize("which", ["default", "interpolating"])
def test_sixteen_bit_int_target(
    default_c: cbuild.CBuild, interpolating: cbuild.CBuild, which: str, tmp_path: Path
) -> None:
    """int 16 bit, long 32 (C28x, SPRU514): -Wconversion flags arithmetic that relied on int."""
    b = default_c if which == "default" else interpolating
    flags = ["--target=msp430", "-ffreestanding", "-fsyntax-only", *cbuild.STRICT]
    incs = [f"-I{b.out_dir / d}" for d in b.manifest["include_dirs"]]
    srcs = [str(b.out_dir / s) for s in b.manifest["sources"]]
    res = subprocess.run(
        [cbuild.require("clang"), *flags, *incs, *srcs], check=True, capture_output=True, text=True
    )
    assert res.stderr == ""


def test_static_asserts_and_generation_guard(default_c: cbuild.CBuild, tmp_path: Path) -> None:
    """C11 checks the type widths; a header of another generation is an #error."""
    c11 = [a if a != "-std=c99" else "-std=c11" for a in cbuild.STRICT]
    assert compile_objects(default_c, "clang", c11, tmp_path) == ""
    stale = tmp_path / "stale"
    stale.mkdir()
    for p in default_c.out_dir.iterdir():
        (stale / p.name).write_bytes(p.read_bytes())
    header = stale / "amb_controller.h"
    text = header.read_text()
    digest = default_c.manifest["config_sha256"]
    header.write_text(text.replace(f"0x{digest[:8]}UL", "0x00000000UL", 1))
    res = subprocess.run(
        [
            cbuild.require("gcc"),
            "-std=c99",
            f"-I{stale}",
            "-fsyntax-only",
            str(stale / "amb_controller.c"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode != 0 and "another generation" in res.stderr
