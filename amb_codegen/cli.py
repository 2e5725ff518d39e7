"""Command-line interface: parse arguments, call the pipeline's stages, write files.

Exit status: 0 success, 1 design rejected, 2 usage or configuration error.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any, TypeVar, cast

import click
import numpy as np
from click.exceptions import NoArgsIsHelpError

from amb_codegen import __version__, admit, analysis, design, events, fe, pipeline, remedies, report
from amb_codegen.emit.manifest import law_json
from amb_codegen.errors import AmbError, ConfigError, DesignRejected
from amb_codegen.files import check_file, check_json_file, check_output, write_file, write_output
from amb_codegen.quantize.filter import configured
from amb_codegen.report.capture import capture_figures
from amb_codegen.search import fallback as fallback_search
from amb_codegen.search import robust
from amb_codegen.summary import build_summary
from amb_codegen.verify import text as verify_text

F = TypeVar("F", bound=Callable[..., Any])

# CONFIG and DIR are checked when read or written, so that a bad one is one ``error:`` line
CONFIG_ARG = click.argument("config_file", metavar="[CONFIG]", required=False)


def output_option(default: str) -> Callable[[F], F]:
    """The ``-o/--output DIR`` option of the commands that write a folder."""
    return click.option(
        "-o",
        "--output",
        "out_dir",
        default=default,
        show_default=True,
        metavar="DIR",
        help="Output folder: new, empty, or an earlier output of this command (its files are "
        "replaced; files you added are kept).",
    )


def _errors(fn: F) -> F:
    """Turn the project's exceptions into one ``error:`` line and their exit status."""

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except AmbError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(exc.exit_code)
        except (np.linalg.LinAlgError, FloatingPointError, OverflowError) as exc:
            # a value the checks let through that still breaks the numerics: bad input, not a
            # rejected design
            src = kwargs.get("config_file") or "the embedded default"
            click.echo(
                f"error: {src}: the model's numbers are out of range ({type(exc).__name__}: "
                f"{exc}); check the physical values of [rotor], [bearing.*] and [sensor.*]",
                err=True,
            )
            sys.exit(ConfigError.exit_code)

    return wrapper  # type: ignore[return-value]


def _dumps(obj: object) -> str:
    return json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n"


def _refuse(run: pipeline.Run) -> None:
    """Raise the run's refusal, if any (printed as one ``error:`` line and its details)."""
    if run.rejection is not None:
        raise DesignRejected(run.rejection.text)


class _Group(click.Group):
    """The command group; a usage error (unknown option or command, missing argument) is one
    ``error:`` line and exit 2, like every other error of the tool."""

    def main(self, *args: Any, **kwargs: Any) -> Any:
        kwargs["standalone_mode"] = False
        try:
            code = super().main(*args, **kwargs)
        except NoArgsIsHelpError as exc:  # no command given: the help, as click prints it
            click.echo(exc.format_message(), err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            hint = " (see amb-codegen --help)" if isinstance(exc, click.UsageError) else ""
            click.echo(f"error: {exc.format_message()}{hint}", err=True)
            sys.exit(exc.exit_code)
        except click.Abort:  # Ctrl-C: the shell's convention, 128 + SIGINT
            click.echo("error: aborted", err=True)
            sys.exit(130)
        sys.exit(code if isinstance(code, int) else 0)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="amb-codegen")
def main() -> None:
    """Design, verify and emit gain-scheduled AMB controllers for the TI TMS320F28335."""


@main.command("analyze")
@CONFIG_ARG
@click.option("--json", "as_json", is_flag=True, help="Print the analysis as JSON.")
@click.option(
    "--tolerances",
    is_flag=True,
    help="Also design and verify at every [tolerance] corner; where a fault mode cannot hold "
    "them, recommend the least anisotropy of the dead bearing that does (checked).",
)
@_errors
def analyze_cmd(config_file: str | None, as_json: bool, tolerances: bool) -> None:
    """Reachability and observability of every mode over the speed range.

    The text ends with a verdict line. Exit status 0 once the analysis is printed, also when a
    mode is not reachable somewhere: analyze reports; design and build verify the loop and
    reject (exit 1) a mode that misses its margins.
    """
    cfg = admit.load(config_file)
    an = analysis.analyze(cfg)
    doc = analysis.to_json(an)
    text = analysis.to_text(an)
    if tolerances:
        holds, lines = remedies.tolerance_advice(remedies.run(cfg, until="verification"))
        doc["tolerance"] = {"holds": holds, "lines": list(lines)}
        text += "\ntolerances: " + "\n  ".join(lines) + "\n"
    click.echo(_dumps(doc) if as_json else text, nl=not as_json)


@main.command("design")
@CONFIG_ARG
@click.option(
    "--json", "json_file", metavar="FILE", help="Write the schedules as JSON ('-': stdout)."
)
@_errors
def design_cmd(config_file: str | None, json_file: str | None) -> None:
    """Design the gain schedules and verify the implemented loop."""
    cfg = admit.load(config_file)
    if json_file not in (None, "-"):
        check_json_file(Path(str(json_file)))
    # through the static load and unbalance: what build refuses before quantizing, design
    # refuses too
    run = remedies.run(cfg, until="loads")
    # the design stage itself may refuse (no derivative cutoff meets the noise target): then
    # there is no verification, and without gains no JSON either
    if json_file is not None and run.design is not None:
        doc = design.to_json(run.design)
        doc["law"] = law_json(cfg, configured(run.pinned, run.design.modes["normal"].mode))
        doc["verification"] = (
            verify_text.to_json(run.verification, run.corners)
            if run.verification is not None
            else None
        )
        # every refusal of the stages design runs (exit 1), also those after the verification
        doc["refused"] = [{"stage": r.stage, "summary": r.summary} for r in run.rejections]
        text = _dumps(doc)
        if json_file == "-":
            click.echo(text, nl=False)
        else:
            write_file(Path(json_file), text.encode())
            click.echo(f"wrote {json_file}", err=True)
    if json_file != "-":
        if run.design is not None:
            click.echo(design.to_text(run.design))
        if run.search is not None:
            click.echo("\n".join(["tolerance weight search:", *robust.search_text(run.search)]))
        if run.fallback_choice is not None:
            lines = fallback_search.choice_text(run.fallback_choice)
            click.echo("\n".join(["fallback set search (speed invalid):", *lines]))
        if run.verification is not None:
            click.echo(verify_text.to_text(run.verification, run.corners))
    _refuse(run)


@main.command("build")
@CONFIG_ARG
@output_option("build/amb")
@_errors
def build_cmd(config_file: str | None, out_dir: str) -> None:
    """Design, verify and write the controller and its firmware shell to the output folder.

    Without CONFIG the embedded default (the 2020 paper's pump). Exit status 0 once written,
    1 when the design is refused (the reason and the checked remedies on stderr, the folder
    left as it was), 2 for a configuration or usage error.
    """
    cfg = admit.load(config_file)
    check_output(Path(out_dir), "build")
    run = remedies.run(cfg)
    _refuse(run)
    assert run.files is not None
    click.echo(build_summary(run))
    write_output(Path(out_dir), run.files, "build")
    click.echo(f"wrote {len(run.files)} files to {out_dir}: {', '.join(sorted(run.files))}")


@main.command("init")
@click.argument("file", required=False)
@click.option("--force", is_flag=True, help="Overwrite an existing FILE.")
@_errors
def init_cmd(file: str | None, force: bool) -> None:
    """Write the default configuration, commented, to FILE (default: stdout)."""
    text = admit.default_text()
    if file is None or file == "-":
        click.echo(text, nl=False)
        return
    path = Path(file)
    if path.exists() and not path.is_dir() and not force:
        raise ConfigError(file, "", "exists; use --force to overwrite")
    write_file(path, text.encode())
    click.echo(f"wrote {file}")


@main.command("report")
@CONFIG_ARG
@output_option("build/report")
@_errors
def report_cmd(config_file: str | None, out_dir: str) -> None:
    """Write the design report: root loci, Campbell diagram, ISO 14839-3 sensitivity, time
    responses with the generated C in the loop, and the tables (report.html, report.md).

    Exit status 0 once the report is written, also for a design that build refuses: the verdict
    is printed and heads the report, which shows why.
    """
    cfg = admit.load(config_file)
    check_output(Path(out_dir), "report")
    if sys.stderr.isatty():
        with click.progressbar(
            length=len(report.STEPS),
            label="report",
            file=sys.stderr,
            item_show_func=lambda step: step,
        ) as progress_bar:
            bar = cast(Any, progress_bar)  # click types a bar without an iterable as of None
            seen: list[str] = []

            def tick(step: str) -> None:
                bar.update(1 if seen else 0, step)
                seen.append(step)

            rep = report.build_report(cfg, progress=tick)
            bar.update(1, "done")
    else:
        rep = report.build_report(cfg)
    write_output(Path(out_dir), rep.files, "report")
    click.echo(rep.summary)
    click.echo(
        f"wrote {len(rep.files)} files to {out_dir}: report.html (self-contained), report.md "
        "and the PNGs and CSVs it links"
    )


#: The manifest ``log`` names the flags from when --manifest is not given (if it exists).
LOG_MANIFEST = "build/amb/manifest.json"


def _log_names(manifest: str | None) -> events.Names:
    """The names of ``manifest`` (given: must be readable), else of the default build's if
    there is one, else the package's own."""
    path = Path(manifest or LOG_MANIFEST)
    if manifest is None and not path.is_file():
        return events.default_names()
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        return events.names_from_manifest(doc, str(path))
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot read it ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(str(path), "", f"not JSON (line {exc.lineno}: {exc.msg})") from None
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ConfigError(str(path), "", f"not a manifest.json of amb-codegen ({exc})") from None


@main.command("log")
@click.argument("capture", metavar="CAPTURE")
@click.option(
    "--manifest",
    default=None,
    metavar="FILE",
    help=f"manifest.json of the build the firmware runs, for the flags' names [default: "
    f"{LOG_MANIFEST} if it exists, else the package's own names]",
)
@output_option("build/log")
@_errors
def log_cmd(capture: str, manifest: str | None, out_dir: str) -> None:
    """Decode CAPTURE, the raw bytes received from the firmware's SCI-B transmitter: print the
    event log and write each fault snapshot's plots (orbit per sensor plane, currents and
    references, positions, the detector, speed) and samples (CSV) to DIR."""
    names = _log_names(manifest)
    try:
        data = Path(capture).read_bytes()
    except OSError as exc:
        raise ConfigError(capture, "", f"cannot read it ({exc.strerror or exc})") from None
    cap = events.decode(data, names)
    if cap.frames == 0:
        raise ConfigError(capture, "", f"no valid frame of the firmware in its {len(data)} bytes")
    check_output(Path(out_dir), "log")
    lines = events.event_lines(cap)
    files = {"events.txt": ("\n".join(lines) + "\n").encode()}
    files |= capture_figures(cap)
    files |= {f"snapshot_{s.id}.csv": events.snapshot_csv(s) for s in cap.snapshots}
    write_output(Path(out_dir), files, "log")
    click.echo("\n".join(lines))
    click.echo(f"wrote {len(files)} files to {out_dir}: " + ", ".join(sorted(files)))


@main.command("bending")
@click.argument("rotor_file", metavar="ROTOR_FILE")
@CONFIG_ARG
@click.option(
    "--modes",
    "count",
    type=click.IntRange(1, 20),
    default=1,
    show_default=True,
    help="Bending modes to write (the lowest first; the rigid-body modes are left out).",
)
@click.option(
    "--modal-mass",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    metavar="KG",
    help="Modal mass the shapes are normalised to [default: the rotor's mass].",
)
@click.option(
    "--flip",
    is_flag=True,
    help="The ROSS rotor's axis points against the configuration's: a plane at `position` "
    "from the COG is at z = COG - position in ROSS.",
)
@click.option(
    "-o", "--output", "out_file", default="-", metavar="FILE", help="Output file ('-': stdout)."
)
@click.option("--force", is_flag=True, help="Overwrite an existing FILE.")
@_errors
def bending_cmd(
    rotor_file: str,
    config_file: str | None,
    count: int,
    modal_mass: float | None,
    flip: bool,
    out_file: str,
    force: bool,
) -> None:
    """Write the [[bending]] entries of ROTOR_FILE, a rotor saved by ROSS (Rotor.save, .toml
    or .json), at the planes of CONFIG: its shaft and disks without bearings and seals
    (free-free), axial positions from the ROSS rotor's own COG.

    Needs ROSS, the optional extra: pip install 'amb-codegen[ross]'. Prints the TOML to paste
    into CONFIG (or writes FILE); notes on stderr.
    """
    cfg = admit.load(config_file)
    if out_file != "-":
        if Path(out_file).is_file() and not force:  # CONFIG itself, say
            raise ConfigError(out_file, "", "exists; use --force to overwrite")
        check_file(Path(out_file))
    model, notes = fe.read_ross(Path(rotor_file))
    planes = fe.Planes(
        actuator=(cfg.bearing_a.position, cfg.bearing_b.position),
        sensor=(cfg.sensor_a, cfg.sensor_b),
        source=cfg.source,
    )
    try:
        conv = fe.convert(model, planes, count, modal_mass, flip)
    except fe.ModelError as exc:
        raise ConfigError(rotor_file, "", str(exc)) from None
    differ = fe.compare(conv.rigid, cfg.rotor.mass, cfg.rotor.Ie, cfg.rotor.Ip)
    comments = (
        f"[[bending]] of {Path(rotor_file).name} (amb-codegen bending), at the planes of "
        f"{cfg.source}",
        *notes,
        *fe.describe(conv, planes),
        *(f"note: {line}" for line in differ),
    )
    text = fe.toml_text(conv.entries, comments)
    for line in differ:
        click.echo(f"note: {cfg.source}: {line}", err=True)
    if out_file == "-":
        click.echo(text, nl=False)
    else:
        write_file(Path(out_file), text.encode())
        click.echo(f"wrote {out_file}", err=True)
