"""Session fixtures: the embedded default built once (design to shared library), for all tests.

``built_c`` is ``(out_dir, lib_path, manifest)`` of the default configuration, rendered by
:func:`amb_codegen.pipeline.build` and compiled once with gcc; ``default_build`` the
:class:`~amb_codegen.pipeline.Run` behind it; ``default_c`` the same as a
:class:`tests.cbuild.CBuild` with the integer tables. Other configurations:
:func:`tests.cbuild.build_variant`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from amb_codegen import config, pipeline
from tests import cbuild


@pytest.fixture(scope="session")
def default_build() -> pipeline.Run:
    """The default configuration through the whole build pipeline (in memory)."""
    return pipeline.build(config.load(None))


@pytest.fixture(scope="session")
def default_c(
    default_build: pipeline.Run, tmp_path_factory: pytest.TempPathFactory
) -> cbuild.CBuild:
    """The default build written to a folder and compiled into a shared library."""
    out = tmp_path_factory.mktemp("default") / "amb"
    return cbuild.from_files(default_build.files, out, default_build.quantized)


@pytest.fixture(scope="session")
def built_c(default_c: cbuild.CBuild) -> tuple[Path, Path, dict[str, Any]]:
    """``(out_dir, lib_path, manifest)`` of the compiled default controller."""
    return default_c.out_dir, default_c.lib, default_c.manifest
