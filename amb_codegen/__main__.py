"""``python -m amb_codegen`` runs the command-line interface."""

from .cli import main

main()
