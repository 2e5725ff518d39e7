"""``python -m amb_codegen`` and the ``amb-codegen`` script: the command-line interface.

One BLAS thread is asked for before numpy loads (:mod:`amb_codegen.threads`): the variables
are set here, before the command line (and with it numpy) is imported.
"""

from __future__ import annotations

from amb_codegen.threads import single_threaded_blas

single_threaded_blas()

from amb_codegen.cli import main  # noqa: E402  (after the BLAS threads are set)


def run() -> None:
    """Run the command line (the ``amb-codegen`` script's entry point)."""
    main()


if __name__ == "__main__":
    run()
