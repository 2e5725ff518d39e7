"""Session fixtures: the embedded default built once (design to shared library), for all tests.

``built_c`` is ``(out_dir, lib_path, manifest)`` of the default configuration, rendered by
:func:`amb_codegen.pipeline.build` and compiled once with gcc; ``default_build`` the
:class:`~amb_codegen.pipeline.Run` behind it; ``default_c`` the same as a
:class:`tests.cbuild.CBuild` with the integer tables. Other configurations:
:func:`tests.cbuild.build_variant`.
"""

from __future__ import annotations

import os

from amb_codegen import admit, threads

# Before numpy loads (below, through the package): one BLAS thread per test process, as the
# command line asks for (every matrix here is at most 20 x 20, where BLAS threads only wait
# for a core), and each parallel worker (pytest-xdist's, which set PYTEST_XDIST_WORKER_COUNT)
# its share of the cores for the eigenvalue stacks, so that the workers do not oversubscribe.
threads.single_threaded_blas()
_workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or "1")
os.environ.setdefault(threads.THREADS_VARIABLE, str(max(1, threads.cores() // max(1, _workers))))

from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import pytest  # noqa: E402

from amb_codegen import config, design, pipeline, quantize, remedies  # noqa: E402
from amb_codegen.emit import render  # noqa: E402
from amb_codegen.quantize import notch_term  # noqa: E402
from amb_codegen.verify import notch as notch_check  # noqa: E402
from tests import cbuild, helpers  # noqa: E402
from tests.shared import across_workers  # noqa: E402


@pytest.fixture(scope="session")
def default_build(tmp_path_factory: pytest.TempPathFactory) -> pipeline.Run:
    """The default configuration through the whole build pipeline (in memory), once per test
    run (:func:`tests.shared.across_workers`); the tests' memoized runs
    (:func:`tests.helpers.run`) hand it out for the default."""
    cfg = admit.load(None)
    r = across_workers(tmp_path_factory, "default-build", lambda: pipeline.build(cfg))
    helpers.made(cfg, r)
    return r


def _with_notch(base: pipeline.Run) -> pipeline.Run:
    """``base`` (the default) with force rejection on: the design, its verification and the
    quantized gains do not depend on the notch, so only the notch's stages are run anew: its
    verification (at the tolerance corners of :data:`NOTCH_CORNERS` only, on the tolerance
    screens; nominal elsewhere), its table attached, the C rendered. Its ISR
    costs are the default's (stale: not computed for the notch)."""
    assert base.design is not None and base.quantized is not None and base.corners is not None
    on = replace(base.cfg.unbalance_rejection, enabled=True)
    run = replace(base, cfg=replace(base.cfg, unbalance_rejection=on))
    cfg = run.pinned
    crit = base.critical or {}
    nc = notch_check.NotchCheck(
        on.band,
        {
            n: notch_check.check_mode(
                cfg,
                ms,
                tuple(c.speed_rad_s for c in crit.get(n, ())),
                tolerance=n in NOTCH_CORNERS,
                screen=base.corners[n].screen if n in NOTCH_CORNERS else None,
            )
            for n, ms in base.design.modes.items()
        },
        on.objective,
        on.epsilon,
    )
    tabs = {n: (m.table.speeds, m.table.T, m.table.reads_y) for n, m in nc.modes.items()}
    qz = notch_term.attach(cfg, base.quantized, tabs)
    return replace(run, notch=nc, quantized=qz, files=render.render(run.cfg, qz))


#: The modes whose notch ``notch_build`` verifies at every tolerance corner (on their
#: screens' loops, made already: cheaper than their nominal loops anew; normal's 64 corners
#: would cost 5 s of CPU).
NOTCH_CORNERS = ("fault_A", "fault_B")


@pytest.fixture(scope="session")
def notch_build(
    default_build: pipeline.Run, tmp_path_factory: pytest.TempPathFactory
) -> pipeline.Run:
    """The default with ``unbalance_rejection.enabled`` (force rejection, the default band) as
    :func:`amb_codegen.pipeline.build` would run it, made from ``default_build`` once per test
    run (:func:`_with_notch`)."""
    return across_workers(tmp_path_factory, "notch-build", lambda: _with_notch(default_build))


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


@pytest.fixture(scope="session")
def notch_c(notch_build: pipeline.Run, tmp_path_factory: pytest.TempPathFactory) -> cbuild.CBuild:
    """:func:`notch_build`'s files written to a folder and compiled into a shared library."""
    out = tmp_path_factory.mktemp("notch") / "amb"
    return cbuild.from_files(notch_build.files, out, notch_build.quantized)


@pytest.fixture(scope="session")
def interpolating_build() -> tuple[config.Config, dict[str, bytes], quantize.Quantized]:
    """The default with ``schedule.method = "interpolate"`` (the other scheduler template):
    its configuration, rendered files and integer tables (designed and quantized, not
    verified: for the C-level tests)."""
    cfg = helpers.from_text(
        config.default_text().replace('method = "nearest"', 'method = "interpolate"'), "interp.toml"
    )
    q = quantize.quantize(helpers.pinned(cfg), design.design(cfg))
    return cfg, render.render(cfg, q), q


@pytest.fixture(scope="session")
def interpolating(
    interpolating_build: tuple[config.Config, dict[str, bytes], quantize.Quantized],
    tmp_path_factory: pytest.TempPathFactory,
) -> cbuild.CBuild:
    """:func:`interpolating_build` written to a folder and compiled into a shared library."""
    _, files, q = interpolating_build
    return cbuild.from_files(files, tmp_path_factory.mktemp("interp") / "amb", q)


@pytest.fixture()
def shared_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """The commands' runs (``remedies.run``) memoized per ``(configuration, until,
    keep_going)`` in this test process (:func:`tests.helpers.command_run`): for the tests that
    invoke a command on a configuration another test also runs and only read its output — never
    for a test that patches a stage (it would get the unpatched run)."""
    monkeypatch.setattr(remedies, "run", helpers.command_run)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests marked ``slow`` first, the rest in their order: pytest-xdist's workers then
    start on the longest runs and share out the short ones at the end (longest first), instead
    of one worker finishing a long run alone while the other waits."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
