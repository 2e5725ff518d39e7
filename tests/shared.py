"""Results computed once per test run, shared by pytest-xdist's workers through files.

A module-scoped fixture is made once per *worker* that runs one of the module's tests: with
two workers stealing each other's tests, an expensive one (a whole report) was made twice.
:func:`across_workers` makes it once per run: the first worker to ask computes it under a lock
and pickles it into the run's temporary directory (the workers' common parent); the others
wait for the lock and load it. Without workers it just computes.
"""

from __future__ import annotations

import fcntl
import os
import pickle
from collections.abc import Callable
from typing import TypeVar

import pytest

T = TypeVar("T")


def across_workers(factory: pytest.TempPathFactory, key: str, compute: Callable[[], T]) -> T:
    """``compute()``, once per test run under the name ``key`` (a file name), shared by every
    worker of the run. The value must pickle; the workers only read it (frozen results)."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        return compute()
    root = factory.getbasetemp().parent  # the run's directory: popen-gw0, popen-gw1, ... in it
    path = root / f"shared-{key}.pickle"
    with open(root / f"shared-{key}.lock", "w", encoding="utf-8") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if path.exists():
            value: T = pickle.loads(path.read_bytes())
            return value
        value = compute()
        part = path.with_suffix(".part")
        part.write_bytes(pickle.dumps(value))
        part.replace(path)
        return value
