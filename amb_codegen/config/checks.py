"""Value kinds of :data:`~amb_codegen.config.schema.SCHEMA`: validation, conversion, type, text.

A :class:`Check` validates one raw TOML value (``None`` if acceptable, else the message that
follows the dotted key in the :class:`~amb_codegen.errors.ConfigError`), converts it to the
value the frozen dataclass holds, names that value's type (the dataclass field's annotation,
compared by a test) and describes the accepted range for the generated documentation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Check:
    """How one key's value is checked, converted, typed and documented.

    Attributes
    ----------
    validate : callable
        Raw TOML value -> ``None`` or the reason it is refused.
    convert : callable
        Accepted raw value -> the dataclass field's value.
    annotation : object
        The dataclass field's type, e.g. ``float`` or ``tuple[float, float]``.
    text : str
        The accepted range in words (empty when any value of the type is accepted).
    """

    validate: Callable[[Any], str | None]
    convert: Callable[[Any], Any]
    annotation: object
    text: str

    def __call__(self, v: Any) -> str | None:
        """The reason ``v`` is refused, or ``None``."""
        return self.validate(v)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _number_problem(v: Any, cond: Callable[[float], bool] | None, what: str) -> str | None:
    if not _is_number(v):
        return f"expected a number, got {_typename(v)}"
    if not math.isfinite(v):
        return "must be finite"
    if cond is not None and not cond(float(v)):
        return f"must be {what}, got {v}"
    return None


def number(cond: Callable[[float], bool] | None = None, what: str = "") -> Check:
    """A finite number (not a boolean), optionally with ``cond`` (described as ``what``)."""
    return Check(lambda v: _number_problem(v, cond, what), float, float, what)


def boolean() -> Check:
    """``true`` or ``false``."""

    def check(v: Any) -> str | None:
        return None if isinstance(v, bool) else f"expected true or false, got {_typename(v)}"

    return Check(check, bool, bool, "true or false")


def integer(lo: int, hi: int) -> Check:
    """An integer (not a boolean) in ``[lo, hi]``."""

    def check(v: Any) -> str | None:
        if not isinstance(v, int) or isinstance(v, bool):
            shown = f" {v!r}" if isinstance(v, float | str) else ""
            return f"expected an integer, got {_typename(v)}{shown}"
        if not lo <= v <= hi:
            return f"must be between {lo} and {hi}, got {v}"
        return None

    return Check(check, int, int, f"integer, {lo} ... {hi}")


def _pair(v: Any) -> tuple[float, float]:
    if isinstance(v, list):
        return (float(v[0]), float(v[1]))
    return (float(v), float(v))


def _kx(v: Any) -> str | None:
    if isinstance(v, list) and len(v) != 2:
        return f"expected a number or a pair [x, y], got a list of {len(v)}"
    for item in v if isinstance(v, list) else [v]:
        msg = _number_problem(item, lambda x: x >= 0.0, ">= 0")
        if msg:
            return msg
    return None


#: ``bearing.*.kx``: a number >= 0 (isotropic) or a pair ``[x, y]`` of them.
kx = Check(_kx, _pair, tuple[float, float], "a number or [x, y], each >= 0")


def vector(n: int, cond: Callable[[float], bool], what: str, sized: bool = True) -> Check:
    """A list of exactly ``n`` numbers, each meeting ``cond``, held as a tuple of floats.

    The tuple's annotation is ``tuple[float, ..., float]`` (``n`` of them) if ``sized``, else
    ``tuple[float, ...]``.
    """

    def check(v: Any) -> str | None:
        if not isinstance(v, list) or len(v) != n:
            return f"expected a list of {n} numbers"
        for item in v:
            msg = _number_problem(item, cond, what)
            if msg:
                return msg
        return None

    return Check(
        check,
        lambda v: tuple(float(x) for x in v),
        tuple.__class_getitem__((float,) * n) if sized else tuple[float, ...],
        f"{n} numbers, each {what}",
    )


def interval(cond: Callable[[float], bool], what: str) -> Check:
    """A list ``[lo, hi]`` of two numbers, each meeting ``cond``, with ``lo < hi``."""
    pair = vector(2, cond, what)

    def check(v: Any) -> str | None:
        msg = pair(v)
        if msg is None and not float(v[0]) < float(v[1]):
            return f"must be [lo, hi] with lo < hi, got {v}"
        return msg

    return Check(check, pair.convert, pair.annotation, f"[lo, hi], lo < hi, each {what}")


def _quad(v: Any) -> tuple[float, float, float, float]:
    items = [float(x) for x in v] if isinstance(v, list) else [float(v)] * 4
    return (items[0], items[1], items[2], items[3])


def four(cond: Callable[[float], bool], what: str) -> Check:
    """A number (the same for the four channels) or a list of four numbers."""

    def check(v: Any) -> str | None:
        if isinstance(v, list) and len(v) != 4:
            return f"expected a number or a list of 4 numbers, got a list of {len(v)}"
        for item in v if isinstance(v, list) else [v]:
            msg = _number_problem(item, cond, what)
            if msg:
                return msg
        return None

    return Check(
        check, _quad, tuple[float, float, float, float], f"a number or a list of 4, each {what}"
    )


def _triple(v: Any) -> tuple[float, float, float]:
    items = [float(x) for x in v] if isinstance(v, list) else [float(v)] * 3
    return (items[0], items[1], items[2])


def per_mode(cond: Callable[[float], bool], what: str) -> Check:
    """A number (the same for the three modes with a law) or a list of three: normal,
    fault_A, fault_B."""

    def check(v: Any) -> str | None:
        if isinstance(v, list) and len(v) != 3:
            return f"expected a number or a list of 3 (normal, fault_A, fault_B), got {len(v)}"
        for item in v if isinstance(v, list) else [v]:
            msg = _number_problem(item, cond, what)
            if msg:
                return msg
        return None

    text = f"a number or a list of 3 (normal, fault_A, fault_B), each {what}"
    return Check(check, _triple, tuple[float, float, float], text)


def choice(*options: str) -> Check:
    """One of the strings ``options``."""

    def check(v: Any) -> str | None:
        if v not in options:
            return "must be one of " + ", ".join(f'"{o}"' for o in options) + f", got {v!r}"
        return None

    return Check(check, str, str, " or ".join(f'"{o}"' for o in options))


def _typename(v: Any) -> str:
    names = {str: "a string", bool: "a boolean", list: "a list", dict: "a table"}
    names |= {int: "an integer", float: "a number"}
    return names.get(type(v), type(v).__name__)
