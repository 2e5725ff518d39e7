"""Threads: one BLAS thread for the command line, stacks of eigenproblems over the cores.

Every matrix amb-codegen factors or multiplies is small (at most 20 x 20: the normal mode's
closed loop with one period of delay), and numpy and scipy go through the stacks of them one
matrix at a time. A threaded BLAS gains nothing on such sizes and adds a hand-over between its
threads to every call; on a busy machine those threads wait for a core. Measured on a shared
2-core machine: the zero-order hold of the 10 231 fine-grid plants of a 1024-point table took
5.0 s with two OpenBLAS threads and 0.49 s with one, with results equal to the bit.

The coarse grain is worth it: the verification's eigenvalues (one LAPACK ``geev`` per loop, tens
of thousands of loops at large tables) go in one chunk per core (:func:`cores`), see
:func:`amb_codegen.verify.loops.eigvals`; the tolerance corners' go to one worker thread per
core while the main thread makes the next corner's loops
(:func:`amb_codegen.verify.loops.eigvals_each`).

This module imports no numpy, so that the entry point can set the variables before numpy loads.
"""

from __future__ import annotations

import os

#: The thread-count variables of OpenBLAS (numpy's and scipy's wheels), OpenMP builds and MKL.
VARIABLES: tuple[str, ...] = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_blas() -> None:
    """Ask for one BLAS thread, unless the user set a number.

    Takes effect only before numpy is first imported (BLAS reads the variables when it loads).
    """
    for name in VARIABLES:
        os.environ.setdefault(name, "1")


#: Caps the threads of :func:`cores` (a whole number >= 1): a process that shares the cores
#: with others of its kind (the test suite's parallel workers) sets it to its share.
THREADS_VARIABLE = "AMB_CODEGEN_THREADS"


def cores() -> int:
    """The threads this process may use for its stacks of eigenproblems: the cores it may run
    on, at most :data:`THREADS_VARIABLE` when that is set."""
    if hasattr(os, "sched_getaffinity"):
        n = max(1, len(os.sched_getaffinity(0)))
    else:
        n = max(1, os.cpu_count() or 1)
    cap = os.environ.get(THREADS_VARIABLE, "")
    return min(n, max(1, int(cap))) if cap.strip().isdigit() else n
