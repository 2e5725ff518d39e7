"""External tools of the target-semantics tests: present, or skipped (failed on CI).

gcc and clang are required everywhere (:func:`tests.cbuild.require`). The tools here come from
Debian packages that ``.ci/run`` installs; on a developer's machine without them the tests that
need them are skipped with the install command in the reason, and with ``CI=true`` they fail,
so a CI run cannot pass by skipping them.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from rigs import avr_sim

#: Debian package of each tool (or file) the tests use: the AVR rig's and these.
PACKAGES: dict[str, str] = {
    **avr_sim.PACKAGES,
    "simavr": "simavr",
    "cppcheck": "cppcheck",
    "clang": "clang",
}


def on_ci() -> bool:
    """True when running under CI (``CI=true``), where a missing tool is an error."""
    return os.environ.get("CI", "").lower() == "true"


def missing(what: str) -> None:
    """Skip the test (fail it on CI): ``what`` is not installed."""
    reason = f"{what} is not installed: apt-get install -y {PACKAGES[what]}"
    if on_ci():
        pytest.fail(reason + " (CI=true: .ci/run installs it)")
    pytest.skip(reason)


def tool(name: str) -> str:
    """Path of the program ``name`` (a key of :data:`PACKAGES`), or skip / fail."""
    path = shutil.which(name)
    if path is None:
        missing(name)
        raise AssertionError("unreachable")  # pragma: no cover
    return path


def simavr_include() -> Path:
    """The folder of simavr's headers (``sim_avr.h``), or skip / fail."""
    if not (avr_sim.SIMAVR_INCLUDE / "sim_avr.h").is_file():
        missing("sim_avr.h")
    return avr_sim.SIMAVR_INCLUDE
