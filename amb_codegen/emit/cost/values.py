"""What the walk knows of the C's values, and its state inside one function activation.

A value the walk knows is an integer, a pointer into a known object (:class:`Ptr`) or an
integer of which only some set bits are known (:class:`Ones`); :data:`FOLD` and :func:`wrap`
fold an operator on known integers at the width of the result's type. :class:`Env` is one
activation's scope, known values and flags; the known value of an lvalue is kept under its
C text (:func:`c_text`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from pycparser import c_ast, c_generator

from amb_codegen.emit.csyntax import CType, Function


@dataclass(frozen=True)
class Ptr:
    """A pointer value: the object it points into (``"stack"``: a local array) and, for the
    address of an element of a const array of structs, the element's index; ``fixed``: the
    address is a constant of the compiled code (a global's or a local array's, directly or
    through inline calls and locals), which cl2000's constant propagation (SPRU514, "Invoking
    Optimization": -O1 and above) folds into a direct access, not one that arrived through
    a call's argument."""

    root: str
    index: int | None = None
    fixed: bool = False


@dataclass(frozen=True)
class Ones:
    """An integer the walk does not know but for bits it knows are set (``x | 1u`` with x
    unknown): enough to decide a test ``(v & m) != 0u`` whose mask m lies inside them."""

    bits: int


Value = int | Ptr | Ones | None


def known_ones(v: Value) -> int:
    """The bits known to be set in v."""
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, int):
        return v
    return v.bits if isinstance(v, Ones) else 0


def is_pow2(v: Value) -> bool:
    """``v`` is a known positive power of two."""
    return isinstance(v, int) and v > 0 and (v & (v - 1)) == 0


def wrap(v: int, t: CType) -> int:
    """``v`` converted to the integer type ``t`` (modulo its width, two's complement)."""
    if t.kind != "int":
        return v
    v &= (1 << t.bits) - 1
    return v - (1 << t.bits) if t.signed and v >> (t.bits - 1) else v


#: The C operators the walk folds on known integers (before :func:`wrap` to the result type).
FOLD: dict[str, Callable[[int, int], int]] = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "&": lambda a, b: a & b,
    "|": lambda a, b: a | b,
    "^": lambda a, b: a ^ b,
    "<<": lambda a, b: a << b,
    ">>": lambda a, b: a >> b,
    "<": lambda a, b: int(a < b),
    ">": lambda a, b: int(a > b),
    "<=": lambda a, b: int(a <= b),
    ">=": lambda a, b: int(a >= b),
    "==": lambda a, b: int(a == b),
    "!=": lambda a, b: int(a != b),
    "&&": lambda a, b: int(bool(a) and bool(b)),
    "||": lambda a, b: int(bool(a) or bool(b)),
}

_GEN = c_generator.CGenerator()


def c_text(e: c_ast.Node) -> str:
    """The C text of ``e``: the key of an lvalue's known value, and the C an error quotes."""
    return str(_GEN.visit(e))


@dataclass
class Env:
    """The walk's state inside one function activation."""

    func: Function
    scope: dict[str, CType]
    values: dict[str, Value]
    flash: bool
    pins: Mapping[tuple[str, str], int]
    ret: list[Value] = field(default_factory=list)
    #: every way through the statements walked so far has returned: the rest is not reached
    done: bool = False
    #: the object whose 64-word data page DP holds (None: not known, the next direct access
    #: sets it up), and the base of the indirect access an XARn holds
    page: str | None = None
    xar: str | None = None

    def copy(self) -> Env:
        """A copy whose known values may change apart from this one's."""
        return Env(
            self.func,
            self.scope,
            dict(self.values),
            self.flash,
            self.pins,
            self.ret,
            self.done,
            self.page,
            self.xar,
        )

    def forget_registers(self) -> None:
        """After a call or where ways join: neither DP nor any XARn is known."""
        self.page = None
        self.xar = None


def merge(a: dict[str, Value], b: dict[str, Value]) -> dict[str, Value]:
    """The values known after either of two ways: those both know alike."""
    return {k: v for k, v in a.items() if k in b and b[k] == v}
