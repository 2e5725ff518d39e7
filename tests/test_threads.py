"""The command line asks for one BLAS thread before numpy loads."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from amb_codegen import threads
from amb_codegen.verify import loops


def test_one_blas_thread_unless_the_user_chose(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in threads.VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    threads.single_threaded_blas()
    assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
    assert os.environ["MKL_NUM_THREADS"] == "1"
    assert os.environ["OMP_NUM_THREADS"] == "3"


def test_the_entry_point_sets_the_threads_before_numpy_is_imported() -> None:
    """Importing the entry module sets the variables before numpy is first imported (an import
    spy reads them at numpy's first import); running it keeps them."""
    code = (
        "import os, sys\n"
        "seen = []\n"
        "class Spy:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'numpy' and not seen:\n"
        "            seen.append(os.environ.get('OPENBLAS_NUM_THREADS'))\n"
        "        return None\n"
        "sys.meta_path.insert(0, Spy())\n"
        "import amb_codegen.__main__ as entry\n"
        "print(seen)\n"
        "sys.argv = ['amb-codegen', '--version']\n"
        "try:\n"
        "    entry.run()\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(os.environ.get('OPENBLAS_NUM_THREADS'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in threads.VARIABLES}
    res = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env
    )
    lines = res.stdout.splitlines()
    assert lines[0] == "['1']"  # numpy was imported, and with one BLAS thread asked for
    assert lines[-1] == "1"


#: Seed of the random matrix stacks.
SEED = 5


@pytest.mark.parametrize("cores", [1, 2, 3])
def test_eigvals_in_chunks_equal_one_call_to_the_bit(
    monkeypatch: pytest.MonkeyPatch, cores: int
) -> None:
    rng = np.random.default_rng(SEED)
    n = 3 * loops.MIN_CHUNK + 17
    A = rng.standard_normal((n, 6, 6))
    # a block of symmetric matrices: chunks with only real eigenvalues next to complex ones
    A[: loops.MIN_CHUNK + 5] += np.swapaxes(A[: loops.MIN_CHUNK + 5], 1, 2)
    monkeypatch.setattr(loops, "cores", lambda: cores)
    z = loops.eigvals(A)
    assert z.dtype == np.complex128
    assert np.array_equal(z, np.linalg.eigvals(A).astype(np.complex128))
    # a stack whose eigenvalues are all real keeps a zero imaginary part
    S = A[: loops.MIN_CHUNK + 5]
    assert np.array_equal(loops.eigvals(S), np.linalg.eigvals(S).astype(np.complex128))
