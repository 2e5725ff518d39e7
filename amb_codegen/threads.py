"""One BLAS thread for the command line.

Every matrix amb-codegen factors or multiplies is small (at most 20 x 20: the normal mode's
closed loop with one period of delay), and numpy and scipy go through the stacks of them one
matrix at a time. A threaded BLAS gains nothing on such sizes and adds a hand-over between its
threads to every call; on a busy machine those threads wait for a core. Measured on a shared
2-core machine: the zero-order hold of the 10 231 fine-grid plants of a 1024-point table took
5.0 s with two OpenBLAS threads and 0.49 s with one, with results equal to the bit.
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
