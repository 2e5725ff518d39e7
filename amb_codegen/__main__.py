"""``python -m amb_codegen`` runs the command-line interface."""

from amb_codegen.cli import main

main()
