"""The admitted configuration: the loader's keys, then every rule."""

from __future__ import annotations

from pathlib import Path

from amb_codegen import config
from amb_codegen.admit.rules import check, conditions
from amb_codegen.config import Config


def load(path: str | Path | None) -> Config:
    """:func:`amb_codegen.config.load`, then every rule (:func:`check`).

    Raises
    ------
    ConfigError
        What the loader refuses, or the first rule that fails.
    """
    cfg = config.load(path)
    check(cfg)
    return cfg


def parse(text: str, name: str = config.DEFAULT_NAME) -> Config:
    """:func:`amb_codegen.config.parse`, then every rule (:func:`check`)."""
    cfg = config.parse(text, name)
    check(cfg)
    return cfg


def default_text() -> str:
    """The commented default configuration with each key's full range (``amb-codegen init``)."""
    return config.default_text(conditions)
