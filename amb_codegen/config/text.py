"""The commented default configuration (``amb-codegen init``), generated from the schema.

Every key of :data:`~amb_codegen.config.schema.SCHEMA` is written with its default (or, for a
required key, the default configuration's value), one comment line of help, unit and range;
the embedded default configuration is this text, so it always loads.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from typing import Any

from amb_codegen.config.keys import Key
from amb_codegen.config.schema import HEADER, SCHEMA

#: The documented conditions of the checks across keys that report a dotted key
#: (:func:`amb_codegen.admit.rules.conditions`, one floor up: the rules need the quantizer).
Conditions = Callable[[str], Sequence[str]]


def no_conditions(dotted: str) -> tuple[str, ...]:
    """No conditions beyond the key's own kind (the text the loader parses)."""
    return ()


#: Column of the ``#`` of a key's comment.
COMMENT_COLUMN = 27
#: Plain decimal spelling for magnitudes in [PLAIN_MIN, PLAIN_MAX); outside, engineering
#: notation where the mantissa is a whole number (``100e-6`` rather than ``0.0001``), else
#: scientific (``2.44140625e-7``).
PLAIN_MIN = 1e-3
PLAIN_MAX = 1e5


def _float(v: float) -> str:
    if v == 0.0 or PLAIN_MIN <= abs(v) < PLAIN_MAX or not math.isfinite(v):
        return repr(v)
    exp = 3 * math.floor(math.log10(abs(v)) / 3)
    text = f"{round(v / 10.0**exp)}e{exp}"
    if float(text) == v:
        return text
    mantissa, e, power = f"{v!r}".partition("e")
    return f"{mantissa}e{int(power)}" if e else mantissa


def literal(v: Any) -> str:
    """``v`` as a TOML literal that reads back as exactly ``v``."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return _float(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(literal(x) for x in v) + "]"
    raise TypeError(f"no TOML literal for {v!r}")


def range_text(dotted: str, key: Key, conditions: Conditions = no_conditions) -> str:
    """The accepted range of key ``dotted``: its kind's condition and ``conditions``'."""
    return "; ".join(r for r in (key.check.text, *conditions(dotted)) if r)


def describe(dotted: str, key: Key, conditions: Conditions = no_conditions) -> str:
    """Help, unit and range of key ``dotted`` in one line."""
    unit = f" [{key.unit}]" if key.unit else ""
    ranges = range_text(dotted, key, conditions)
    return f"{key.help}{unit}" + (f" ({ranges})" if ranges else "")


def default_text(conditions: Conditions = no_conditions) -> str:
    """The embedded default configuration: commented TOML written from the schema.

    ``conditions`` adds the checks across keys to each key's range comment (``amb-codegen
    init`` writes them, :func:`amb_codegen.admit.default_text`); the values, all the loader
    reads, do not depend on it.
    """
    lines = [f"# {line}" if line else "#" for line in HEADER.splitlines()]
    for section, sec in SCHEMA.items():
        head = f"[{section}]"
        lines += ["", f"{head:<{COMMENT_COLUMN}}# {sec.help}" if sec.help else head]
        for name, key in sec.keys.items():
            lhs = f"{name} = {literal(key.value)}"
            pad = " " * max(COMMENT_COLUMN - len(lhs), 2)
            lines.append(f"{lhs}{pad}# {describe(f'{section}.{name}', key, conditions)}")
    return "\n".join(lines) + "\n"
