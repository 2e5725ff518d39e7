"""Check factories for :data:`~amb_codegen.config.schema.SCHEMA`.

A :data:`Check` takes a raw TOML value and returns ``None`` if it is acceptable, else the
message that follows the dotted key in the :class:`~amb_codegen.errors.ConfigError`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

Check = Callable[[Any], str | None]


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def number(cond: Callable[[float], bool] | None = None, what: str = "") -> Check:
    """A finite number (not a boolean), optionally with ``cond`` (described as ``what``)."""

    def check(v: Any) -> str | None:
        if not _is_number(v):
            return f"expected a number, got {_typename(v)}"
        if not math.isfinite(v):
            return "must be finite"
        if cond is not None and not cond(float(v)):
            return f"must be {what}, got {v}"
        return None

    return check


def integer(lo: int, hi: int) -> Check:
    """An integer (not a boolean) in ``[lo, hi]``."""

    def check(v: Any) -> str | None:
        if not isinstance(v, int) or isinstance(v, bool):
            return f"expected an integer, got {_typename(v)}"
        if not lo <= v <= hi:
            return f"must be between {lo} and {hi}, got {v}"
        return None

    return check


def kx(v: Any) -> str | None:
    """``bearing.*.kx``: a number >= 0 or a pair ``[x, y]`` of them."""
    items = v if isinstance(v, list) else [v]
    if isinstance(v, list) and len(v) != 2:
        return f"expected a number or a pair [x, y], got a list of {len(v)}"
    for item in items:
        msg = number(lambda x: x >= 0.0, ">= 0")(item)
        if msg:
            return msg
    return None


def vector(n: int, cond: Callable[[float], bool], what: str) -> Check:
    """A list of exactly ``n`` numbers, each meeting ``cond``."""

    def check(v: Any) -> str | None:
        if not isinstance(v, list) or len(v) != n:
            return f"expected a list of {n} numbers"
        for item in v:
            msg = number(cond, what)(item)
            if msg:
                return msg
        return None

    return check


def four(cond: Callable[[float], bool], what: str) -> Check:
    """A number (the same for the four channels) or a list of four numbers."""

    def check(v: Any) -> str | None:
        if isinstance(v, list) and len(v) != 4:
            return f"expected a number or a list of 4 numbers, got a list of {len(v)}"
        for item in v if isinstance(v, list) else [v]:
            msg = number(cond, what)(item)
            if msg:
                return msg
        return None

    return check


def choice(*options: str) -> Check:
    """One of the strings ``options``."""

    def check(v: Any) -> str | None:
        if v not in options:
            return "must be one of " + ", ".join(f'"{o}"' for o in options) + f", got {v!r}"
        return None

    return check


def _typename(v: Any) -> str:
    return {str: "a string", bool: "a boolean", list: "a list", dict: "a table"}.get(
        type(v), type(v).__name__
    )
