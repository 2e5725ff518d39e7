"""The naming and literal policy of the generated C.

Names from the configuration and the interface become C identifiers (:func:`c_ident`) and
macro names (:func:`c_macro`); an int32 is printed as ``INT32_C(v)`` (:func:`i32`) and a table
entry as its literal with its physical value in a comment (:func:`entry`).
"""

from __future__ import annotations

import re

_C_RESERVED = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while".split()
)


def c_ident(name: str) -> str:
    """A lower-case C identifier for ``name`` (``fault_A`` -> ``fault_a``)."""
    ident = re.sub(r"[^0-9a-zA-Z_]", "_", name).lower()
    if not ident or ident[0].isdigit() or ident in _C_RESERVED:
        ident = "amb_" + ident
    return ident


def c_macro(name: str, prefix: str = "") -> str:
    """An upper-case macro name ``prefix + NAME`` (``OUTPUT_SAT`` -> ``AMB_FLAG_OUTPUT_SAT``)."""
    return prefix + re.sub(r"[^0-9A-Z_]", "_", name.upper())


def i32(v: int) -> str:
    """The int32 literal of ``v`` (``INT32_C(v)``: no dependence on the width of int)."""
    return f"INT32_C({v})"


def entry(v: int, comment: str) -> dict[str, str]:
    """One array entry: its literal and its comment."""
    return {"literal": str(v), "comment": comment}
