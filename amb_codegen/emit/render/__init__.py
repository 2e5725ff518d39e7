"""Render stage: quantized controller -> the output folder's files (C sources, manifest.json).

Templates hold layout only: every number arrives here as a finished C literal with its
physical value in a comment (computed by :mod:`amb_codegen.quantize`). The output is a pure
function of the configuration: sorted, without timestamps or paths, so two builds are byte for
byte identical.

The modules, one job each: :mod:`.output` (the templates and the files they render, the Jinja
environment, :func:`render`), :mod:`.context` (the one dictionary every template renders from),
:mod:`.names` (the naming and literal policy), and the context of each generated file:
:mod:`.api` (the banner and ``amb_controller.h``), :mod:`.constants` (``amb_config.h``),
:mod:`.tables` (``amb_tables.c/.h``), :mod:`.law` (``amb_controller.c``), :mod:`.scheduler`
(``amb_scheduler.c/.h``), :mod:`.fault` (``amb_fault.c/.h``); the firmware shell's
``amb_board.h``: :mod:`amb_codegen.emit.shell`.
"""

from amb_codegen.emit.render.context import context
from amb_codegen.emit.render.names import c_ident, c_macro
from amb_codegen.emit.render.output import SOURCES, TEMPLATES, environment, render
from amb_codegen.emit.render.tables import gain_expr
from amb_codegen.emit.shell import FIRMWARE, firmware_dir

__all__ = [
    "FIRMWARE",
    "SOURCES",
    "TEMPLATES",
    "c_ident",
    "c_macro",
    "context",
    "environment",
    "firmware_dir",
    "gain_expr",
    "render",
]
