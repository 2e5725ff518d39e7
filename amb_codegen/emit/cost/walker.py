"""The walk of a function's statements and calls: its worst-case cost on one path.

:class:`Walker` extends the expression pricer
(:class:`~amb_codegen.emit.cost.expressions.ExprPricer`) with statements and calls. A condition
whose value the path does not fix costs its dearer branch (and only that branch's calls count as
parts); loops run their constant trip counts; ``static inline`` functions are walked inline in
their caller, every other function as a call in the memory its code runs from; a ``return`` the
path reaches ends the walk of its function.
"""

from __future__ import annotations

from collections import Counter

from pycparser import c_ast

from amb_codegen.emit import csyntax
from amb_codegen.emit.cost.expressions import ExprPricer
from amb_codegen.emit.cost.memo import Activation
from amb_codegen.emit.cost.prices import cycles
from amb_codegen.emit.cost.results import CostError
from amb_codegen.emit.cost.values import Env, Ptr, Value, c_text, merge
from amb_codegen.emit.csyntax import Function


class Walker(ExprPricer):
    """Prices functions of a :class:`~amb_codegen.emit.csyntax.Program` with a
    :class:`~amb_codegen.emit.placement.Placement` under ``pins`` (:class:`ExprPricer`)."""

    # -- calls --------------------------------------------------------------------------
    def call(self, e: c_ast.FuncCall, env: Env) -> tuple[Counter[str], Value]:
        """A call: the arguments, then the callee inline or as a call (with its placement)."""
        name = e.name.name if isinstance(e.name, c_ast.ID) else ""
        args = list(e.args.exprs) if e.args is not None else []
        c: Counter[str] = Counter()
        if name == "__asm":
            return self.op("asm", env), None
        if name in csyntax.INTRINSICS:
            for a in args:
                ca, _ = self.expr(a, env)
                c += ca
            cls = csyntax.INTRINSICS[name][1]
            if cls == "minmax" and len(args) == 2:
                # MINL/MAXL ACC,loc32 read one operand in place (SPRU430 6 MINL, MAXL), as
                # the ?: they stand for (ExprPricer._ternary): the right one, or the left
                # one, the operation being commutative
                c -= self.leaf(args[1], env) or self.leaf(args[0], env)
            return c + self.op(cls, env), None
        f = self.prog.functions.get(name)
        if f is None:
            raise CostError(
                f"{env.func.name}: calls {name or c_text(e.name)}, which is not defined"
            )
        values: dict[str, Value] = {}
        for (pname, ptype), a in zip(f.params, args, strict=True):
            ca, av = self.expr(a, env)
            if f.inline and self._bound(a, env):
                ca = Counter()
            # the argument into its register (SPRU514 calling conventions: ACC, XAR4, XAR5,
            # the stack), or into the inline body's local
            c += ca + self.imm(a, av, env)
            if not f.inline or (self._computed(a, av, ptype) and self._reads(f, pname) > 1):
                c += self.reg(ptype if ptype.kind == "int" else csyntax.INT32, env)
            if ptype.kind in ("ptr", "array") and not isinstance(av, Ptr):
                root = self.memory.pointee(a, env)
                av = Ptr(root) if root else None
            if isinstance(av, Ptr) and not f.inline:
                # a called function receives the address at run time (XAR4, XAR5 or the
                # stack, SPRU514 calling conventions): no constant of its code
                av = Ptr(av.root, av.index)
            if av is not None:
                values[pname] = av
        if f.inline:
            cc, rv = self.function(f, values, env.flash)
            return c + cc, rv
        flash = self.place.section_kind(self.place.code_section(f.name)) != "ram"
        cc, rv = self.function(f, values, flash)
        # a path may fix what a function returns (its verdict), pinned as "return"
        rv = self.pins.get((f.name, "return"), rv)
        total = c + self.op("call", env) + cc
        # the callee may change DP and the save-on-call XAR4-XAR7
        env.forget_registers()
        if env.func.name in self.part_owners:
            self.parts[f.name] += cycles(total)
        return total, rv

    def _bound(self, a: c_ast.Node, env: Env) -> bool:
        """An inline call's argument that is a local scalar: after inlining, the parameter is
        a copy of it that copy propagation (SPRU514 "Invoking Optimization": -O1 and above
        perform local copy propagation; the build compiles at -O2) replaces by the local
        itself: no move at the call, each read of the parameter is a read of the local."""
        while isinstance(a, c_ast.Cast):
            a = a.expr
        if not isinstance(a, c_ast.ID) or a.name not in env.scope:
            return False
        return env.scope[a.name].kind in ("int", "ptr")

    def _computed(self, a: c_ast.Node, av: Value, ptype: csyntax.CType) -> bool:
        """An inline call's argument that is computed (not a local, not a constant, not an
        object read): its value is formed in ACC (ACC:P); a body that reads the parameter more
        than once has it written to the parameter's register or slot first (one move, two for
        an int64), one that reads it once takes it from ACC or its one move."""
        while isinstance(a, c_ast.Cast):
            a = a.expr
        if isinstance(av, (int, Ptr)) or ptype.kind not in ("int",):
            return False
        return not isinstance(a, (c_ast.ID, c_ast.Constant, c_ast.ArrayRef, c_ast.StructRef))

    @staticmethod
    def _reads(f: Function, name: str) -> int:
        """How many times the body of ``f`` names its parameter ``name``."""
        return sum(isinstance(n, c_ast.ID) and n.name == name for n in csyntax.walk(f.node.body))

    def function(
        self, f: Function, values: dict[str, Value], flash: bool
    ) -> tuple[Counter[str], Value]:
        """Cost of one activation of ``f`` with the known argument ``values`` (priced once per
        :class:`~amb_codegen.emit.cost.memo.Memo`: an activation priced before hands out its
        result and records its parts and helpers again)."""
        key = self.memo.key(f, values, flash, self.pins, self.part_owners)
        done = self.memo.get(key)
        if done is None:
            done = self._activation(f, values, flash)
            self.memo.put(key, done)
        self.parts.update(done.parts)
        self.helpers |= done.helpers
        return Counter(done.ops), done.ret

    def _activation(self, f: Function, values: dict[str, Value], flash: bool) -> Activation:
        """The walk of one activation of ``f``, with the parts and helpers it records."""
        saved = self.parts, self.helpers
        self.parts, self.helpers = Counter(), set()
        try:
            env = Env(f, self.facts.scope(f), dict(values), flash, self.pins)
            c = self.stmt(f.node.body, env)
            rets = set(env.ret)
            ret = next(iter(rets)) if len(rets) == 1 else None
            return Activation(c, ret, self.parts, frozenset(self.helpers))
        finally:
            self.parts, self.helpers = saved

    # -- statements ---------------------------------------------------------------------
    def stmt(self, s: c_ast.Node | None, env: Env) -> Counter[str]:
        """Worst-case cost of statement ``s``."""
        c: Counter[str] = Counter()
        if s is None:
            return c
        if isinstance(s, c_ast.Compound):
            for item in s.block_items or []:
                if env.done:
                    break
                c += self.stmt(item, env)
            return c
        if isinstance(s, c_ast.Decl):
            if s.init is None:
                return c
            t = env.scope.get(s.name or "", csyntax.INT16)
            ci, v = self.expr(s.init, env)
            if t.kind in ("int", "ptr"):
                lt = t if t.kind == "int" else csyntax.INT32
                ci += self.local(s.name or "", lt, v, env) + self.imm(s.init, v, env)
            if t.kind in ("ptr",) and not isinstance(v, Ptr):
                root = self.memory.pointee(s.init, env)
                v = Ptr(root) if root else None
            if v is not None and s.name:
                env.values[s.name] = v
            return ci
        if isinstance(s, c_ast.If):
            self.conditions.add(id(s.cond))
            cc, cv = self.expr(s.cond, env)
            if isinstance(cv, int):
                tested = self.test(s.cond, bool(cv), s.iffalse is not None, env)
                return cc + tested + self.stmt(s.iftrue if cv else s.iffalse, env)
            a, b = env.copy(), env.copy()
            ct, pt = self.apart(lambda: self.stmt(s.iftrue, a))
            cf, pf = self.apart(lambda: self.stmt(s.iffalse, b))
            # the true way: the conditional branch not taken and, with an else, the branch over
            # it; the false way: the branch taken (SPRU430 B: 7 taken, 4 not)
            ct += self.op("branch_not", env)
            if s.iffalse is not None:
                ct += self.op("branch", env)
            cf += self.op("branch", env)
            self.parts += pt if cycles(ct) >= cycles(cf) else pf
            env.values = merge(a.values, b.values)
            env.forget_registers()
            # a branch that returns costs at most the dearer branch and the rest: the rest is
            # skipped only when both return
            env.done = a.done and b.done
            return cc + (ct if cycles(ct) >= cycles(cf) else cf)
        if isinstance(s, c_ast.For):
            return self._for(s, env)
        if isinstance(s, c_ast.Switch):
            return self._switch(s, env)
        if isinstance(s, c_ast.Return):
            env.done = True
            if s.expr is None:
                env.ret.append(None)
                return c
            ce, v = self.expr(s.expr, env)
            if not isinstance(v, Ptr):
                root = self.memory.pointee(s.expr, env)
                v = Ptr(root) if root else v
            env.ret.append(v)
            return ce
        if isinstance(s, (c_ast.Break, c_ast.Continue, c_ast.EmptyStatement)):
            return c
        if isinstance(s, (c_ast.While, c_ast.DoWhile)):
            raise CostError(f"{env.func.name}: a while loop has no constant trip count")
        ce, _ = self.expr(s, env)
        return ce

    def _for(self, s: c_ast.For, env: Env) -> Counter[str]:
        c = self.stmt(s.init, env) if s.init is not None else Counter()
        cond = s.cond
        if not (
            isinstance(cond, c_ast.BinaryOp)
            and cond.op in ("<", "<=")
            and isinstance(cond.left, c_ast.ID)
        ):
            raise CostError(f"{env.func.name}: loop condition {c_text(cond)} is not i < N")
        var = cond.left.name
        start = env.values.get(var)
        _, bound = self.expr(cond.right, env)
        if not isinstance(start, int) or not isinstance(bound, int):
            raise CostError(
                f"{env.func.name}: the bound of the loop over {var} ({c_text(cond)}) is not a "
                "constant of the generated C"
            )
        trips = max(0, bound - start + (1 if cond.op == "<=" else 0))
        for key in self.facts.assigned(s.stmt) | {var}:
            env.values.pop(key, None)
        # every trip starts with DP and the XARs the previous one left: not known
        env.forget_registers()
        body = self.stmt(s.stmt, env.copy())
        step = self.op("loop", env)
        for key in self.facts.assigned(s.stmt):
            env.values.pop(key, None)
        env.values[var] = bound if cond.op == "<" else bound + 1
        total = c + step
        for k, v in (body + step).items():
            total[k] += v * trips
        return total

    def _switch(self, s: c_ast.Switch, env: Env) -> Counter[str]:
        cc, cv = self.expr(s.cond, env)
        items = list(s.stmt.block_items or [])
        # a jump table, or a compare chain (per case CMPB and the branch) if dearer
        cases = sum(isinstance(x, c_ast.Case) for x in items)
        table = self.op("switch", env)
        chain = self.op("alu", env, cases) + self.op("branch", env, cases)
        cc += table if cycles(table) >= cycles(chain) else chain
        env.forget_registers()
        costs: list[Counter[str]] = []
        case_parts: list[Counter[str]] = []
        envs: list[Env] = []
        for i, case in enumerate(items):
            if isinstance(case, c_ast.Case):
                _, v = self.expr(case.expr, env)
                if isinstance(cv, int) and v != cv:
                    continue
            elif isinstance(cv, int) and any(
                isinstance(x, c_ast.Case) and self.expr(x.expr, env)[1] == cv for x in items
            ):
                continue
            e2 = env.copy()

            def case_body(i: int = i, e2: Env = e2) -> Counter[str]:
                body: Counter[str] = Counter()
                for follow in items[i:]:
                    for st in follow.stmts or []:
                        if isinstance(st, c_ast.Break):
                            return body
                        body += self.stmt(st, e2)
                return body

            body, parts = self.apart(case_body)
            costs.append(body)
            case_parts.append(parts)
            envs.append(e2)
        if not costs:
            return cc
        worst = max(range(len(costs)), key=lambda i: cycles(costs[i]))
        self.parts += case_parts[worst]
        merged = envs[0].values
        for e2 in envs[1:]:
            merged = merge(merged, e2.values)
        env.values = merged if len(envs) > 1 else envs[0].values
        return cc + costs[worst]
