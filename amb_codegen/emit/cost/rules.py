"""The rules of the cost model that look at the C's shape rather than at a price.

Each function answers one question the expression pricer and the statement walker ask of a
syntax-tree node: how an access addresses its object (:func:`addressing`: direct through DP,
or indirect through an XARn, SPRU430 chapter 5), whether a condition is decided only by the
path's assumptions and so still tested at run time (:func:`runtime_test`), whether a ``?:`` is
a MINL/MAXL (:func:`is_minmax`), how many 32-bit immediates a constant needs
(:func:`immediate_words`) and whether a product's operand is a 32-bit value (:func:`narrow`).
"""

from __future__ import annotations

from collections.abc import Mapping
from collections.abc import Set as AbstractSet

from pycparser import c_ast

from amb_codegen.emit import csyntax
from amb_codegen.emit.cost.facts import Facts
from amb_codegen.emit.csyntax import CType


def addressing(
    e: c_ast.Node,
    scope: dict[str, CType],
    facts: Facts,
    consts: AbstractSet[str] = frozenset(),
    fixed: Mapping[str, str] | None = None,
) -> tuple[bool, str]:
    """How the access of lvalue ``e`` addresses its object: ``(indirect, key)``.

    Indirect (an XARn set up, SPRU430 5.4): through a pointer (``->``, ``*``, a pointer's
    ``[]``) or by an index that is not a constant; its key is the base and the variable
    indices (accesses with the same key reuse the XARn: ``p->a`` then ``p->b``). Direct (DP,
    SPRU430 5.2): a global object's member at a constant offset; its key is the object and its
    first member (a member is taken to lie in one 64-word page). An index that is a local of a
    constant value (``consts``: an inline function's constant argument, after cl2000's
    constant propagation, SPRU514 "Invoking Optimization": -O1 and above) is a constant, and a
    pointer to a fixed address (``fixed``: the pointer's name and its object, :class:`Ptr`
    ``fixed``) is that object: a global's member at a constant offset is direct (its page key
    the pointer's target), a local array's element on the stack (``*-SP[n]``).
    """
    fixed = fixed or {}

    def through(p: c_ast.Node) -> tuple[bool, str] | None:
        """A pointer to a fixed address: the direct access of its object."""
        if isinstance(p, c_ast.ID) and p.name in fixed:
            return False, p.name if fixed[p.name] == "stack" else f"*{p.name}"
        return None

    if isinstance(e, c_ast.ID):
        return False, str(e.name)
    if isinstance(e, c_ast.StructRef):
        if e.type == "->":
            return through(e.name) or (True, facts.text(e.name))
        ind, key = addressing(e.name, scope, facts, consts, fixed)
        return ind, key if ind or "." in key or key.startswith("*") else f"{key}.{e.field.name}"
    if isinstance(e, c_ast.ArrayRef):
        base_t = facts.type_of(e.name, scope)
        ind, key = addressing(e.name, scope, facts, consts, fixed)
        sub_ = e.subscript
        constant = isinstance(sub_, c_ast.Constant) or (
            isinstance(sub_, c_ast.ID) and sub_.name in consts
        )
        if not constant:
            return True, f"{key}[{facts.text(sub_)}]"
        if base_t.kind == "ptr":
            return through(e.name) or (True, facts.text(e.name))
        return ind, key
    if isinstance(e, c_ast.UnaryOp) and e.op == "*":
        return through(e.expr) or (True, facts.text(e.expr))
    if isinstance(e, c_ast.Cast):
        return addressing(e.expr, scope, facts, consts, fixed)
    return True, facts.text(e)


def runtime_test(
    cond: c_ast.Node, func: str, scope: dict[str, CType], pins: Mapping[tuple[str, str], int]
) -> bool:
    """A condition the walk decides that the C28x still tests: it reads memory, calls, or
    reads a local the path pins (a condition of constants and locals known from constants is
    folded by cl2000 and costs nothing)."""
    for n in csyntax.walk(cond):
        if isinstance(n, (c_ast.StructRef, c_ast.ArrayRef, c_ast.FuncCall)):
            return True
        if isinstance(n, c_ast.UnaryOp) and n.op == "*":
            return True
        if isinstance(n, c_ast.ID):
            if n.name not in scope:
                return True
            if (func, n.name) in pins:
                return True
    return False


def is_minmax(e: c_ast.TernaryOp, facts: Facts) -> bool:
    """``(a < b) ? a : b`` and its kin (the arms are the compared operands): one MINL/MAXL."""
    c = e.cond
    if not (isinstance(c, c_ast.BinaryOp) and c.op in ("<", ">", "<=", ">=")):
        return False
    arms = {facts.text(e.iftrue), facts.text(e.iffalse)}
    return arms == {facts.text(c.left), facts.text(c.right)} and len(arms) == 2


def immediate_words(v: int, t: CType) -> int:
    """32-bit immediates a constant operand of type ``t`` needs: none for a 16-bit one (an
    operand of the instruction itself), else one per 32 bits of its type."""
    if -(2**15) <= v < 2**16:
        return 0
    return 2 if t.wide else 1


def narrow(e: c_ast.Node, scope: dict[str, CType], facts: Facts) -> bool:
    """``e`` is a 32-bit value: typed at most 32 bits, or such a value cast to (u)int64 (the
    operand IMPYL/QMPYL take). A constant typed 64-bit (``INT64_C(13522)``) is not: its
    product is a 64x64 one, which cl2000 may compile to the library's LL$$MPY (SPRU514)."""
    t = facts.type_of(e, scope)
    if t.kind == "int" and t.bits <= 32:
        return True
    while isinstance(e, c_ast.Cast):
        inner = facts.type_of(e.expr, scope)
        if inner.kind == "int" and inner.bits <= 32:
            return True
        e = e.expr
    return False
