"""Fixtures shared by the C-level physics tests: the default design, the plant, the C library.

``built_c`` (``tests/conftest.py``) renders the default configuration and compiles it once;
these fixtures wrap it. Import them into a test module with
``from .sim_fixtures import c_controller, ...`` so pytest registers them there.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from amb_codegen import config, design, pipeline
from amb_codegen.host import simulate
from tests import cbuild, helpers
from tests.floatref import ReferenceController


@pytest.fixture(scope="session")
def default_cfg() -> config.Config:
    """The embedded default configuration (the one ``built_c`` compiles), its derivative cutoff
    resolved as the build's stages take it (:func:`tests.helpers.default`)."""
    return helpers.default()


@pytest.fixture(scope="session")
def default_design(default_cfg: config.Config) -> design.Design:
    """Its floating-point gain schedules, as the build designs them (the pipeline's design
    stage: eq. 47, and the tolerance search's weights where eq. 47 misses a corner)."""
    des = pipeline.run(default_cfg, until="design").design
    assert des is not None
    return des


@pytest.fixture(scope="session")
def plant(default_cfg: config.Config) -> simulate.Plant:
    """The rotor plant of the default configuration (discretizations cached across tests)."""
    return simulate.Plant.from_config(default_cfg)


@pytest.fixture(scope="session")
def c_controller(built_c: tuple[Path, Path, dict[str, Any]]) -> simulate.CController:
    """The generated controller, loaded through its manifest."""
    _, lib, manifest = built_c
    return simulate.CController.load(lib, manifest)


@pytest.fixture(scope="session")
def float_controller(
    default_cfg: config.Config, default_design: design.Design, default_c: cbuild.CBuild
) -> ReferenceController:
    """The floating-point reference of the same law, with the scheduler's timing of the
    compiled default's tables."""
    return ReferenceController(default_cfg, default_design, quantized=default_c.quantized)
