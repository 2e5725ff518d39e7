"""Compile the generated controller for the host: one gcc call into a shared library.

The one compile path of the project: the design report loads the library it builds here with
:class:`amb_codegen.host.harness.CController`, and the C-level tests (``tests/cbuild.py``) call the
same function. The generated sources are compiled alone (``manifest.json``'s ``sources`` and
``include_dirs``) with the strict warning set :data:`STRICT`, so a warning is an error here too.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from amb_codegen.errors import AmbError

#: The strict warning set every generated file must pass (the strict compile test).
STRICT: tuple[str, ...] = (
    "-std=c99",
    "-pedantic",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-Wconversion",
    "-Wsign-conversion",
    "-Wshadow",
)


class CompileError(AmbError):
    """The host compiler is missing or rejected the generated sources (exit 2)."""

    exit_code = 2


def find_compiler(cc: str = "gcc") -> str:
    """Path of the compiler ``cc``.

    Raises
    ------
    CompileError
        ``cc`` is not on the ``PATH``.
    """
    path = shutil.which(cc)
    if path is None:
        raise CompileError(f"{cc}: not found on PATH (needed to run the generated C on the host)")
    return path


def compile_command(
    src_dir: Path,
    manifest: Mapping[str, Any],
    out: Path,
    cc: str,
    opt: str = "-O2",
    extra: Sequence[str] = (),
) -> list[str]:
    """The argument list that compiles ``manifest``'s sources in ``src_dir`` into ``out``."""
    sources = [str(src_dir / s) for s in manifest["sources"]]
    incs = [f"-I{src_dir / d}" for d in manifest["include_dirs"]]
    return [cc, *STRICT, opt, *extra, "-fPIC", "-shared", *incs, "-o", str(out), *sources]


def compile_library(
    src_dir: Path,
    out: Path,
    manifest: Mapping[str, Any] | None = None,
    cc: str = "gcc",
    opt: str = "-O2",
) -> Path:
    """Compile the generated controller in ``src_dir`` into the shared library ``out``.

    Parameters
    ----------
    src_dir : Path
        A folder written from :func:`amb_codegen.emit.render.render`'s files.
    out : Path
        The shared library to create.
    manifest : mapping, optional
        The parsed ``manifest.json``; read from ``src_dir`` when omitted.
    cc : str
        Compiler name or path (gcc or clang).
    opt : str
        Optimization flag.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    CompileError
        The compiler is missing or fails; the message carries its first diagnostics.
    """
    src_dir, out = Path(src_dir), Path(out)
    if manifest is None:
        manifest = json.loads((src_dir / "manifest.json").read_text(encoding="utf-8"))
    cmd = compile_command(src_dir, manifest, out, find_compiler(cc), opt)
    try:
        subprocess.run(cmd, check=True, capture_output=True, text=True)
    except subprocess.CalledProcessError as exc:
        first = "\n".join(exc.stderr.splitlines()[:20])
        raise CompileError(f"{cc} failed on the generated sources in {src_dir}:\n{first}") from None
    except OSError as exc:
        raise CompileError(f"{cc}: cannot run: {exc.strerror or exc}") from None
    return out
