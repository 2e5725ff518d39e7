"""Configurations used across the tests, built as TOML text so they exercise the loader."""

from __future__ import annotations

import functools

from amb_codegen import admit, config, pipeline, remedies
from amb_codegen.search import cutoff

#: The paper's Table I rotor, isotropic (2020, Table I; 30.500 N/m read as 30 500 N/m), with
#: exact parameters as the paper designs it (every ``[tolerance]`` 0: the nominal design, its
#: refusal and its remedies; the tolerance corners have their own tests).
TABLE_I = (
    config.default_text()
    .replace("kx = [36600.0, 30500.0]", "kx = 30500.0")
    .replace("mass = 0.1 ", "mass = 0.0 ")
    .replace("Ie = 0.1 ", "Ie = 0.0 ")
    .replace("ki = [0.1, 0.1] ", "ki = [0.0, 0.0] ")
    .replace("kx = [0.2, 0.2] ", "kx = [0.0, 0.0] ")
)

#: Length of the one-line summary of a refusal (mode, band, worst |z|): two terminal lines.
SUMMARY_CHARS_MAX = 200


def table_i(**replace: str) -> config.Config:
    """Table I rotor with ``old=new`` textual replacements applied (keys are ignored)."""
    text = TABLE_I
    for pair in replace.values():
        old, new = pair.split("=>")
        assert old in text, old
        text = text.replace(old, new)
    return admit.parse(text, "table_i.toml")


def from_text(text: str, name: str = "test.toml") -> config.Config:
    """Parse a configuration text."""
    return admit.parse(text, name)


#: Whole runs made elsewhere in this test process (the session's build of the default,
#: ``tests.conftest.default_build``), which :func:`run` hands out instead of running again.
_made: dict[config.Config, pipeline.Run] = {}


def made(cfg: config.Config, r: pipeline.Run) -> None:
    """Record ``r``, the whole pipeline's run of ``cfg``, for :func:`run` (and so
    :func:`command_run`) to hand out."""
    _made[cfg] = r


@functools.lru_cache(maxsize=64)
def run(
    cfg: config.Config, until: str = pipeline.STAGES[-1], keep_going: bool = False
) -> pipeline.Run:
    """:func:`amb_codegen.pipeline.run`, once per ``(cfg, until, keep_going)`` in a test process.

    A run is frozen and the tests only read it, so the tests that ask for the same run share
    one (a test that counts the stages a run executes calls the pipeline itself). A whole run
    that passed is the same run with or without ``keep_going``: one :func:`made` is used.
    """
    r = _made.get(cfg)
    if r is not None and until == pipeline.STAGES[-1] and r.rejection is None:
        return r
    return pipeline.run(cfg, until=until, keep_going=keep_going)


@functools.lru_cache(maxsize=32)
def advised(cfg: config.Config, until: str = pipeline.STAGES[-1]) -> pipeline.Run:
    """:func:`amb_codegen.remedies.advise` of :func:`run`: the refusals with their checked
    remedies (the trials are paid once per ``(cfg, until)``)."""
    return remedies.advise(run(cfg, until))


@functools.lru_cache(maxsize=32)
def command_run(
    cfg: config.Config, *, until: str = pipeline.STAGES[-1], keep_going: bool = False
) -> pipeline.Run:
    """:func:`amb_codegen.remedies.run` (what a command runs and prints), once per
    ``(cfg, until, keep_going)`` in a test process: the ``shared_runs`` fixture puts it in
    place of ``remedies.run`` for the tests that only read what a command prints or writes."""
    return remedies.advise(run(cfg, until, keep_going))


@functools.lru_cache(maxsize=32)
def pinned(cfg: config.Config) -> config.Config:
    """``cfg`` with its derivative cutoff resolved, as the pipeline's stages take it
    (:func:`amb_codegen.search.cutoff.pinned`, once per configuration)."""
    return cutoff.pinned(cfg)


def default() -> config.Config:
    """The embedded default configuration, admitted, with its cutoff resolved."""
    return pinned(admit.load(None))
