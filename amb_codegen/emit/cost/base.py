"""The pricer's state and its operand-level prices: what every expression's price is built of.

:class:`PricerBase` holds the program, its placement, the path's pins and the walk's records,
and prices the pieces an expression is made of: an operation class with its flash fetches
(:meth:`PricerBase.op`), an access with its memory's wait states and its addressing set-up
(:meth:`PricerBase.access`, :meth:`PricerBase.addr`), a local scalar's register move
(:meth:`PricerBase.local`), a wide constant's immediates (:meth:`PricerBase.imm`), a decided
condition the C28x still tests (:meth:`PricerBase.test`) and the operands an instruction reads
in place (:meth:`PricerBase.operands`). :class:`~amb_codegen.emit.cost.expressions.ExprPricer`
builds the expressions' prices on it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping
from typing import TypeVar

from pycparser import c_ast

from amb_codegen.emit import csyntax
from amb_codegen.emit.cost import rules
from amb_codegen.emit.cost.memo import Memo
from amb_codegen.emit.cost.prices import PRICES, RTS_HELPER
from amb_codegen.emit.cost.values import Env, Ptr, Value
from amb_codegen.emit.csyntax import Program
from amb_codegen.emit.placement import WAIT_STATES, WRITE_WAITS, Placement

_T = TypeVar("_T")


class PricerBase:
    """Prices expressions of a :class:`Program` with a :class:`Placement` under ``pins``.

    Parameters
    ----------
    prog, place
        The parsed sources and their placement.
    pins
        What the path fixes: ``(function, lvalue text)`` -> value, and ``(function,
        "return")`` -> what a call of the function returns.
    memo
        The state shared with other walks of the same program and placement (a new one if
        None).
    """

    def __init__(
        self,
        prog: Program,
        place: Placement,
        pins: Mapping[tuple[str, str], int],
        memo: Memo | None = None,
    ):
        if memo is None:
            memo = Memo(prog, place)
        elif memo.prog is not prog or memo.place is not place:
            raise ValueError("the memo is of another program or placement")
        self.prog = prog
        self.place = place
        self.pins = pins
        self.memo = memo
        self.facts = memo.facts
        self.memory = memo.memory
        #: cycles per call the functions of :attr:`part_owners` make (callees included)
        self.parts: Counter[str] = Counter()
        #: the run-time library helpers of the operations priced
        self.helpers: set[str] = set()
        #: the functions whose calls :attr:`parts` records (the ISR and amb_step)
        self.part_owners: tuple[str, ...] = ()
        self.unknown_wait = self.memory.unknown
        #: ids of the operands of every product met (their casts to int64 cost nothing)
        self._product_operands: set[int] = set()
        #: ids of the conditions met (of an if, a ?:, an && or ||): their compare sets the
        #: flags a branch reads; any other compare's value is materialized
        self.conditions: set[int] = set()

    def expr(self, e: c_ast.Node, env: Env) -> tuple[Counter[str], Value]:
        """Cost and value of an expression (the expression pricer's)."""
        raise NotImplementedError

    def call(self, e: c_ast.FuncCall, env: Env) -> tuple[Counter[str], Value]:
        """Cost and value of a call (the statement walker's)."""
        raise NotImplementedError

    # -- pricing helpers ----------------------------------------------------------------
    def apart(self, walk: Callable[[], _T]) -> tuple[_T, Counter[str]]:
        """``walk()`` with the parts it records kept apart: a branch's parts count only if the
        worst case takes that branch."""
        saved = self.parts
        self.parts = Counter()
        try:
            return walk(), self.parts
        finally:
            self.parts = saved

    def op(self, cls: str, env: Env, n: int = 1) -> Counter[str]:
        """``n`` operations of class ``cls`` (with their fetches when the code runs from
        flash); a class that is a run-time library call records its helper."""
        c: Counter[str] = Counter({cls: n})
        if env.flash and not cls.startswith("wait_"):
            c["fetch_flash"] += PRICES[cls].cycles * n
        if cls in RTS_HELPER:
            self.helpers.add(RTS_HELPER[cls])
        return c

    def pin(self, key: str, env: Env) -> Value:
        """The value the walk knows of ``key`` (an lvalue's C text), or the path's pin."""
        v = env.values.get(key)
        if isinstance(v, (int, Ptr)):
            return v
        # the path's value where the walk knows at most some set bits
        pin = env.pins.get((env.func.name, key))
        return v if pin is None else pin

    def access(self, kind: str, words: int, cls: str, env: Env) -> Counter[str]:
        """A load or store of ``words`` 16-bit words in memory ``kind``: one MOV/MOVL per
        32 bits and the memory's wait states."""
        n = max(1, (words + 1) // 2)
        c = self.op(cls, env, n)
        waits = WRITE_WAITS.get(kind, WAIT_STATES[kind]) if cls == "store" else WAIT_STATES[kind]
        if waits:
            c[f"wait_{kind}"] += n
        return c

    def addr(self, e: c_ast.Node, env: Env) -> Counter[str]:
        """The addressing set-up of an access of lvalue ``e``: DP for a direct access of
        another object than the last one, an XARn for an indirect one with another base
        (:func:`~amb_codegen.emit.cost.rules.addressing`); a local array's constant element
        is on the stack (``*-SP[n]``), without either."""
        ind, key = self._addressing(e, env)
        if ind:
            if env.xar == key:
                return Counter()
            env.xar = key
            return self.op("xar", env)
        if key.split(".")[0] in env.scope or env.page == key:
            return Counter()
        env.page = key
        return self.op("dp", env)

    def _addressing(self, e: c_ast.Node, env: Env) -> tuple[bool, str]:
        """:func:`~amb_codegen.emit.cost.rules.addressing` of ``e`` with what the walk knows:
        the locals of a constant value (not pinned) and the pointers to a fixed address."""
        consts = {
            n
            for n, v in env.values.items()
            if isinstance(v, int) and not isinstance(v, bool) and (env.func.name, n) not in env.pins
        }
        fixed = {n: v.root for n, v in env.values.items() if isinstance(v, Ptr) and v.fixed}
        return rules.addressing(e, env.scope, self.facts, consts, fixed)

    def indirect(self, e: c_ast.Node, env: Env) -> bool:
        """The access of lvalue ``e`` goes through an XARn (:meth:`_addressing`)."""
        return self._addressing(e, env)[0]

    def local(self, name: str, t: csyntax.CType, v: Value, env: Env) -> Counter[str]:
        """A local scalar read or written: a value the walk knows from constants is folded
        by cl2000 (no register); one the path pins is a run-time value."""
        if isinstance(v, (int, Ptr)) and (env.func.name, name) not in env.pins:
            return Counter()
        return self.reg(t, env)

    def reg(self, t: csyntax.CType, env: Env) -> Counter[str]:
        """A local scalar of type ``t`` read or written (one MOVL; an int64 two)."""
        return self.op("reg", env, 2 if t.wide else 1)

    def imm(self, e: c_ast.Node, v: Value, env: Env) -> Counter[str]:
        """The immediates a constant operand ``e`` with value ``v`` needs."""
        if not isinstance(v, int) or not isinstance(e, (c_ast.Constant, c_ast.Cast)):
            return Counter()
        n = rules.immediate_words(v, self.facts.type_of(e, env.scope))
        return self.op("imm32", env, n) if n else Counter()

    def test(self, cond: c_ast.Node, true: bool, other: bool, env: Env) -> Counter[str]:
        """A condition the walk decides (``true``: its value), if the C28x still tests it
        (:func:`~amb_codegen.emit.cost.rules.runtime_test`): its compare and the way taken,
        the true one after the branch not taken and, when there is an ``other`` way (an
        ``else``, a ``?:``'s false arm), the branch over it; the false one after the branch
        taken."""
        if not rules.runtime_test(cond, env.func.name, env.scope, env.pins):
            return Counter()
        c = self.op("alu", env)
        if true:
            c += self.op("branch_not", env)
            return c + self.op("branch", env) if other else c
        return c + self.op("branch", env)

    def leaf(self, x: c_ast.Node, env: Env) -> Counter[str]:
        """The move :meth:`expr` priced for ``x`` if the instruction can read it in place (under
        casts): a local scalar (its register or stack slot) or a 16/32-bit object in memory
        (its MOV/MOVL; the memory's wait states stay)."""
        while isinstance(x, c_ast.Cast):
            x = x.expr
        if isinstance(x, c_ast.ID) and x.name in env.scope:
            t = env.scope[x.name]
            if t.kind != "array":
                return self.local(x.name, t, self.pin(x.name, env), env)
            return Counter()
        if isinstance(x, (c_ast.ID, c_ast.ArrayRef, c_ast.StructRef)) or (
            isinstance(x, c_ast.UnaryOp) and x.op == "*"
        ):
            t = self.facts.type_of(x, env.scope)
            if t.kind in ("int", "reg") and not t.wide:
                return self.op("load", env)
        return Counter()

    def operands(self, e: c_ast.BinaryOp, c: Counter[str], env: Env) -> Counter[str]:
        """An accumulator machine's binary operation reads one operand in place (ADDL
        ACC,loc32: a local's register or stack slot, or the object in memory): the right one,
        or the left one of a commutative operator; a widening product reads both in place
        (MOVL XT,loc32; IMPYL P,XT,loc32; QMPYL ACC,XT,loc32)."""
        t = self.facts.type_of(e, env.scope)
        if e.op == "*" and t.wide:
            free = self.leaf(e.left, env) + self.leaf(e.right, env)
        else:
            free = self.leaf(e.right, env)
            # the left one when the right one is in ACC (computed, or a wide immediate
            # loaded there); a 16-bit immediate is the instruction's own operand
            short = isinstance(e.right, c_ast.Constant) and not self.imm(
                e.right, csyntax.literal_value(e.right), env
            )
            if not free and not short and e.op in ("+", "*", "&", "|", "^", "==", "!="):
                free = self.leaf(e.left, env)
        return c - free if free else c
