"""``python -m amb_codegen`` and the ``amb-codegen`` script: the command-line interface."""

from __future__ import annotations

from amb_codegen.threads import single_threaded_blas


def run() -> None:
    """Ask for one BLAS thread before numpy loads (:mod:`amb_codegen.threads`), then run the CLI."""
    single_threaded_blas()
    from amb_codegen.cli import main

    main()


if __name__ == "__main__":
    run()
