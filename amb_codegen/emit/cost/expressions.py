"""The price of a C expression on the C28x, and its value where the walk knows it.

:class:`ExprPricer` prices every expression of the generated C by the operation classes of
:data:`~amb_codegen.emit.cost.prices.PRICES` at the C28x widths (:mod:`amb_codegen.emit.csyntax`):
a 32x32->64 product, a 64-bit add or shift, a library call for a 64-bit compare, every load and
store with its memory's wait states (:class:`~amb_codegen.emit.cost.memory.Memory`). It folds
what the walk knows (constants, the path's pins) so that a decided condition prices only its
way. Calls are priced by the statement walker (:class:`~amb_codegen.emit.cost.walker.Walker`),
which implements :meth:`ExprPricer.call`.
"""

from __future__ import annotations

from collections import Counter

from pycparser import c_ast

from amb_codegen.emit import csyntax
from amb_codegen.emit.cost import rules
from amb_codegen.emit.cost.base import PricerBase
from amb_codegen.emit.cost.prices import cycles
from amb_codegen.emit.cost.results import CostError
from amb_codegen.emit.cost.values import (
    FOLD,
    Env,
    Ones,
    Ptr,
    Value,
    is_pow2,
    known_ones,
    wrap,
)


class ExprPricer(PricerBase):
    """Prices expressions of a :class:`Program` with a :class:`Placement` under ``pins``
    (:class:`~amb_codegen.emit.cost.base.PricerBase` holds them and the operand prices)."""

    # -- expressions --------------------------------------------------------------------
    def expr(self, e: c_ast.Node, env: Env) -> tuple[Counter[str], Value]:
        """Cost and (if the walk knows it) value of expression ``e`` as an rvalue."""
        c: Counter[str] = Counter()
        if isinstance(e, c_ast.Constant):
            return c, csyntax.literal_value(e)
        if isinstance(e, c_ast.ID):
            if e.name in env.scope:
                t = env.scope[e.name]
                if t.kind == "array":
                    return c, Ptr("stack", fixed=True)
                v = self.pin(e.name, env)
                return self.local(e.name, t, v, env), v
            g = self.prog.globals.get(e.name)
            if g is not None and g.type.kind == "array":
                return c, Ptr(e.name, fixed=True)
            if e.name in self.prog.functions:
                return c, None
            t = self.facts.type_of(e, env.scope)
            c = self.addr(e, env)
            c += self.access(self.memory.kind_of_global(e.name), t.words, "load", env)
            return c, self.pin(e.name, env)
        if isinstance(e, (c_ast.ArrayRef, c_ast.StructRef)) or (
            isinstance(e, c_ast.UnaryOp) and e.op == "*"
        ):
            t = self.facts.type_of(e, env.scope)
            c += self._address(e, env)
            if t.kind in ("array", "struct"):
                root = self.memory.root(e, env)
                return c, Ptr(root) if root else None
            c += self.addr(e, env)
            c += self.access(self.memory.kind(e, env), t.words, "load", env)
            known = self.pin(self.facts.text(e), env)
            if known is None and isinstance(e, c_ast.StructRef) and e.type == "->":
                known = self._const_field(e, env)
            return c, known
        if isinstance(e, c_ast.Cast):
            ci, v = self.expr(e.expr, env)
            to = self.facts.type_of(e, env.scope)
            frm = self.facts.type_of(e.expr, env.scope)
            if isinstance(v, int):
                return ci, wrap(v, to)
            if to.wide and frm.kind == "int" and not frm.wide and not self._in_product(e, env):
                ci += self.op("widen", env)
            if isinstance(v, (Ptr, Ones)):
                return ci, v
            return ci, None
        if isinstance(e, c_ast.UnaryOp):
            return self._unary(e, env)
        if isinstance(e, c_ast.BinaryOp):
            return self._binary(e, env)
        if isinstance(e, c_ast.TernaryOp):
            return self._ternary(e, env)
        if isinstance(e, c_ast.Assignment):
            return self._assign(e, env)
        if isinstance(e, c_ast.FuncCall):
            return self.call(e, env)
        if isinstance(e, c_ast.ExprList):
            last: Value = None
            for x in e.exprs:
                cx, last = self.expr(x, env)
                c += cx
            return c, last
        if isinstance(e, c_ast.InitList):
            for x in e.exprs:
                cx, _ = self.expr(x, env)
                c += cx + self.op("store", env)
            return c, None
        raise CostError(f"{env.func.name}: cannot price {type(e).__name__}")

    def _ternary(self, e: c_ast.TernaryOp, env: Env) -> tuple[Counter[str], Value]:
        """``?:`` as cl2000 emits it: MINL/MAXL when the arms are the compared int32
        operands, else a branch: the true arm after the conditional branch not taken and an
        unconditional branch over the false arm, the false arm after the branch taken."""
        self.conditions.add(id(e.cond))
        cc, cv = self.expr(e.cond, env)
        if isinstance(cv, int):
            ct, tv = self.expr(e.iftrue if cv else e.iffalse, env)
            way = e.iftrue if cv else e.iffalse
            return cc + self.test(e.cond, bool(cv), True, env) + ct + self.imm(way, tv, env), tv
        t = self.facts.type_of(e, env.scope)
        if rules.is_minmax(e, self.facts) and t.kind == "int" and t.bits == 32:
            # the compared operands, already priced in the condition, and one MINL/MAXL in
            # place of its compare
            return cc + self.op("minmax", env) - self.op("alu", env), None
        (ct, tv), pt = self.apart(lambda: self.expr(e.iftrue, env.copy()))
        (cf, fv), pf = self.apart(lambda: self.expr(e.iffalse, env.copy()))
        ct += self.imm(e.iftrue, tv, env) + self.op("branch_not", env) + self.op("branch", env)
        cf += self.imm(e.iffalse, fv, env) + self.op("branch", env)
        worst, parts = (ct, pt) if cycles(ct) >= cycles(cf) else (cf, pf)
        self.parts += parts
        env.forget_registers()
        return cc + worst, tv if tv == fv else None

    def _address(self, e: c_ast.Node, env: Env) -> Counter[str]:
        """Cost of forming the address of lvalue ``e`` (index arithmetic, pointer loads)."""
        c: Counter[str] = Counter()
        if isinstance(e, c_ast.ArrayRef):
            base_t = self.facts.type_of(e.name, env.scope)
            if base_t.kind == "array":
                c += self._address(e.name, env)
            else:
                cb, _ = self.expr(e.name, env)
                c += cb
            ci, iv = self.expr(e.subscript, env)
            c += ci
            if not isinstance(iv, int):
                c += self.op("alu", env)
            return c
        if isinstance(e, c_ast.StructRef):
            if e.type == ".":
                return self._address(e.name, env)
            cb, _ = self.expr(e.name, env)
            return c + cb
        if isinstance(e, c_ast.UnaryOp) and e.op == "*":
            cb, _ = self.expr(e.expr, env)
            return c + cb
        return c

    def _unary(self, e: c_ast.UnaryOp, env: Env) -> tuple[Counter[str], Value]:
        if e.op == "&":
            root = self.memory.root(e.expr, env)
            index = None
            if isinstance(e.expr, c_ast.ArrayRef) and isinstance(e.expr.name, c_ast.ID):
                _, iv = self.expr(e.expr.subscript, env)
                index = iv if isinstance(iv, int) else None
            # the address of an object accessed directly is a constant of the code
            fixed = not self.indirect(e.expr, env)
            return self._address(e.expr, env), Ptr(root, index, fixed) if root else None
        if e.op == "sizeof":
            return Counter(), None
        if e.op in ("++", "--", "p++", "p--"):
            c, v = self._lvalue_update(e.expr, env)
            t = self.facts.type_of(e.expr, env.scope)
            c += self.op("add64" if t.wide else "alu", env)
            key = self.facts.text(e.expr)
            if isinstance(v, int):
                env.values[key] = v + (1 if "+" in e.op else -1)
            else:
                env.values.pop(key, None)
            return c, None
        c, v = self.expr(e.expr, env)
        t = self.facts.type_of(e, env.scope)
        if isinstance(v, int):
            folded = {"-": -v, "+": v, "~": ~v, "!": int(not v)}[e.op]
            return c, wrap(folded, t) if e.op != "!" else folded
        c += self.op(
            "add64"
            if (t.wide and e.op == "-")
            else ("logic64" if t.wide and e.op == "~" else "alu"),
            env,
        )
        return c, None

    def _binary(self, e: c_ast.BinaryOp, env: Env) -> tuple[Counter[str], Value]:
        if e.op in ("&&", "||"):
            self.conditions |= {id(e.left), id(e.right)}
            ca, av = self.expr(e.left, env)
            if isinstance(av, int) and (bool(av) == (e.op == "||")):
                return ca, int(bool(av))
            cb, bv = self.expr(e.right, env)
            c = ca + cb
            if isinstance(av, int) and isinstance(bv, int):
                return c, FOLD[e.op](av, bv)
            if isinstance(bv, int) and (bool(bv) == (e.op == "||")):
                # the right operand decides alone (x && 0, x || 1): its value, the left's cost
                return c + self.op("branch", env), int(bool(bv))
            return c + self.op("branch", env), None
        if e.op == "*":
            self._product_operands |= {id(e.left), id(e.right)}
        ca, av = self.expr(e.left, env)
        cb, bv = self.expr(e.right, env)
        c = ca + cb
        ta = self.facts.type_of(e.left, env.scope)
        tb = self.facts.type_of(e.right, env.scope)
        t = self.facts.type_of(e, env.scope)
        if isinstance(av, int) and isinstance(bv, int) and e.op in FOLD:
            return c, wrap(FOLD[e.op](av, bv), t)
        if isinstance(av, int) and isinstance(bv, int) and e.op in ("/", "%") and bv:
            return c, wrap(int(av / bv) if e.op == "/" else av % bv, t)
        c += self.imm(e.left, av, env) + self.imm(e.right, bv, env)
        c = self.operands(e, c, env)
        operand = csyntax.usual(ta, tb)
        wide = operand.wide
        if e.op in ("<", ">", "<=", ">=", "==", "!="):
            c += self.op("cmp64" if wide else "alu", env)
            if id(e) not in self.conditions:
                # a compare's value: MOVB ACC,#0 and MOVB AL,#1,COND (SPRU430 6 MOVB)
                c += self.op("alu", env, 2)
            return c, None
        if e.op == "*":
            if not t.wide:
                if is_pow2(av) or is_pow2(bv):
                    # by a power of two: LSL ACC,#n / LSLL (SPRU430 6 LSL, LSLL)
                    return c + self.op("alu", env), None
                return c + self.op("mul32" if t.bits == 32 else "mul16", env), None
            if is_pow2(av) or is_pow2(bv):
                return c + self.op("shift64", env), None
            narrow = all(rules.narrow(x, env.scope, self.facts) for x in (e.left, e.right))
            return c + self.op("mul64" if narrow else "mul64x64", env), None
        if e.op in ("/", "%"):
            if is_pow2(bv):
                return c + self.op("shift64" if wide else "alu", env), None
            return c + self.op("div", env), None
        if e.op in ("+", "-"):
            return c + self.op("add64" if t.wide else "alu", env), (
                av if isinstance(av, Ptr) else None
            )
        if e.op in ("<<", ">>"):
            return c + self.op("shift64" if t.wide else "alu", env), None
        if e.op in ("&", "|", "^"):
            known: Value = None
            if e.op == "|" and not wide and (known_ones(av) | known_ones(bv)) != 0:
                known = Ones(known_ones(av) | known_ones(bv))
            if e.op == "&" and not wide:
                # a constant mask whose bits the other operand is known to have set
                for m, o in ((av, bv), (bv, av)):
                    if isinstance(m, int) and m > 0 and (known_ones(o) & m) == m:
                        known = m
            return c + self.op("logic64" if wide else "alu", env), known
        raise CostError(f"{env.func.name}: cannot price operator {e.op}")

    def _const_field(self, e: c_ast.StructRef, env: Env) -> Value:
        """``p->field`` where ``p`` points to a known element of a const array of structs
        with an initializer (the gain-table descriptors): the initializer's value."""
        if not isinstance(e.name, c_ast.ID):
            return None
        p = env.values.get(e.name.name)
        if not isinstance(p, Ptr) or p.index is None:
            return None
        g = self.prog.globals.get(p.root)
        if g is None or not g.const or not isinstance(g.init, c_ast.InitList):
            return None
        if g.type.inner is None or not 0 <= p.index < len(g.init.exprs):
            return None
        item = g.init.exprs[p.index]
        fields = [n for n, _ in self.prog.structs.get(g.type.inner.name, [])]
        if not isinstance(item, c_ast.InitList) or e.field.name not in fields:
            return None
        _, v = self.expr(item.exprs[fields.index(e.field.name)], env)
        return v if isinstance(v, int) else None

    def _in_product(self, e: c_ast.Node, env: Env) -> bool:
        """``e`` (a cast to int64) is an operand of a widening product: IMPYL/QMPYL take the
        32-bit operand as it is, the cast costs nothing."""
        return id(e) in self._product_operands

    def _lvalue_update(self, lv: c_ast.Node, env: Env) -> tuple[Counter[str], Value]:
        """Read-modify-write of ``lv``: its load and store (nothing for a local scalar)."""
        if isinstance(lv, c_ast.ID) and lv.name in env.scope:
            t = self.facts.type_of(lv, env.scope)
            v = self.pin(lv.name, env)
            return self.local(lv.name, t, v, env) + self.reg(t, env), v
        c, v = self.expr(lv, env)
        t = self.facts.type_of(lv, env.scope)
        return c + self.access(self.memory.kind(lv, env), t.words, "store", env), v

    def _assign(self, e: c_ast.Assignment, env: Env) -> tuple[Counter[str], Value]:
        cr, rv = self.expr(e.rvalue, env)
        lv = e.lvalue
        t = self.facts.type_of(lv, env.scope)
        key = self.facts.text(lv)
        c = cr
        if e.op != "=":
            cu, old = self._lvalue_update(lv, env)
            # the operation reads its right operand in place (ADDL ACC,loc32)
            c = c - self.leaf(e.rvalue, env) + cu
            op = e.op[:-1]
            wide = t.wide
            cls = {"+": "add64", "-": "add64", "<<": "shift64", ">>": "shift64"}.get(op, "alu")
            c += self.op(cls if wide else ("mul32" if op == "*" else "alu"), env)
            rv = (
                wrap(FOLD[op](old, rv), t) if isinstance(old, int) and isinstance(rv, int) else None
            )
        elif isinstance(lv, c_ast.ID) and lv.name in env.scope:
            c += self.local(lv.name, t, rv, env) + self.imm(e.rvalue, rv, env)
        else:
            c += self._address(lv, env) + self.addr(lv, env) + self.imm(e.rvalue, rv, env)
            kind = self.memory.kind(lv, env)
            c += self.access(kind, t.words, "store", env)
            if kind == "periph" and ".bit." in f".{key}.":
                c += self.access(kind, 1, "load", env) + self.op("alu", env)
        if isinstance(rv, int):
            rv = wrap(rv, t)
        if rv is None:
            env.values.pop(key, None)
        else:
            env.values[key] = rv
        return c, rv
