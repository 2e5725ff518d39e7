"""The generated files: each template with the file it renders, the Jinja environment, and
:func:`render`, which writes every file of the output folder.

The output is a pure function of the configuration: sorted, without timestamps or paths, so two
builds are byte for byte identical.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import jinja2

from amb_codegen.config import Config
from amb_codegen.emit.manifest import manifest
from amb_codegen.emit.render.context import context
from amb_codegen.emit.render.names import c_ident, c_macro
from amb_codegen.emit.shell import FIRMWARE, firmware_dir
from amb_codegen.quantize import Quantized

#: (template, output file, one-line purpose), in the order they are rendered.
TEMPLATES: tuple[tuple[str, str, str], ...] = (
    ("amb_controller.h.j2", "amb_controller.h", "the controller's API (the one header to include)"),
    ("amb_config.h.j2", "amb_config.h", "declared ranges, formats and scheduler constants"),
    ("amb_fixed.h.j2", "amb_fixed.h", "fixed-point helpers: the one arithmetic shift, saturation"),
    ("amb_tables.h.j2", "amb_tables.h", "gain-table and mode-descriptor declarations"),
    ("amb_tables.c.j2", "amb_tables.c", "the gain tables and scheduler thresholds (const)"),
    ("amb_scheduler.h.j2", "amb_scheduler.h", "gain-scheduler interface"),
    ("amb_scheduler.c.j2", "amb_scheduler.c", "gain scheduler: sub-rate update into a shadow set"),
    ("amb_fault.h.j2", "amb_fault.h", "fault-detector interface"),
    ("amb_fault.c.j2", "amb_fault.c", "fault detector: amplifier flags and current residuals"),
    ("amb_controller.c.j2", "amb_controller.c", "amb_init/amb_step: inputs, switchover, law"),
    ("amb_board.h.j2", "amb_board.h", "board calibration of the firmware shell (ADC, PWM, SCI)"),
)

#: The controller's portable sources (``sources`` of manifest.json: C99, no other files).
SOURCES: tuple[str, ...] = tuple(sorted(out for _, out, _ in TEMPLATES if out.endswith(".c")))


def _template_dir() -> Path:
    """``templates/`` of a source checkout (or editable install), else the installed package."""
    repo = Path(__file__).resolve().parents[3] / "templates"
    if (repo / TEMPLATES[0][0]).is_file():
        return repo
    # installed: amb_codegen.templates is a namespace package; locate it through a template
    first = resources.files("amb_codegen.templates").joinpath(TEMPLATES[0][0])
    return Path(str(first)).parent


def environment() -> jinja2.Environment:
    """The Jinja environment: strict undefined, block trimming, the naming filters."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(_template_dir())),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["c_ident"] = c_ident
    env.filters["c_macro"] = c_macro
    return env


def render(cfg: Config, qz: Quantized) -> dict[str, bytes]:
    """Every file of the output folder: relative name -> content."""
    env = environment()
    ctx = context(cfg, qz)
    files: dict[str, bytes] = {}
    for template, out, purpose in TEMPLATES:
        text = env.get_template(template).render(ctx, file=out, purpose=purpose)
        files[out] = text.encode("utf-8")
    doc = json.dumps(manifest(cfg, qz, SOURCES), indent=2, sort_keys=True, allow_nan=False) + "\n"
    files["manifest.json"] = doc.encode("utf-8")
    shell = firmware_dir()
    for name in FIRMWARE:
        files[name] = (shell / name).read_bytes()
    return files
