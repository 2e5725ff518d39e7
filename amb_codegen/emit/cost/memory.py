"""Where the object behind an lvalue or a pointer runs: the memory whose wait states an access
pays.

:class:`Memory` follows an lvalue to its root object (a global, ``"stack"`` for a local array,
the target of a pointer the walk knows) and answers that object's memory kind by the linker
command file (:class:`~amb_codegen.emit.placement.Placement`): ``"ram"``, ``"flash"``,
``"otp"``, or ``"periph"`` for a register file of TI's headers, which the C does not define.
"""

from __future__ import annotations

from pycparser import c_ast

from amb_codegen.emit.cost.facts import Facts
from amb_codegen.emit.cost.values import Env, Ptr
from amb_codegen.emit.placement import WAIT_STATES, Placement


class Memory:
    """The memory kinds of the objects of a program (its ``facts``) placed by ``place``."""

    def __init__(self, facts: Facts, place: Placement):
        self.facts = facts
        self.prog = prog = facts.prog
        self.place = place
        #: the dearest memory of any object defined in the program: where a pointer whose
        #: target the walk does not follow may point
        self.unknown = max(
            {self.kind_of_global(n) for n, g in prog.globals.items() if g.defined} or {"ram"},
            key=lambda k: WAIT_STATES[k],
        )

    def kind_of_global(self, name: str) -> str:
        """The memory kind of the file-scope object (or function) ``name``."""
        g = self.prog.globals.get(name)
        if g is None or not g.defined:
            if name in self.prog.functions:
                return "ram"
            return "periph"
        return self.place.section_kind(self.place.data_section(name, g.const))

    def root(self, e: c_ast.Node, env: Env) -> str | None:
        """The object the lvalue ``e`` lies in, if the walk knows it."""
        if isinstance(e, c_ast.ID):
            if e.name in env.scope:
                v = env.values.get(e.name)
                if isinstance(v, Ptr):
                    return v.root
                return None if env.scope[e.name].kind == "ptr" else "stack"
            return str(e.name)
        if isinstance(e, c_ast.ArrayRef):
            t = self.facts.type_of(e.name, env.scope)
            return self.root(e.name, env) if t.kind == "array" else self.pointee(e.name, env)
        if isinstance(e, c_ast.StructRef):
            return self.root(e.name, env) if e.type == "." else self.pointee(e.name, env)
        if isinstance(e, c_ast.UnaryOp) and e.op == "*":
            return self.pointee(e.expr, env)
        if isinstance(e, c_ast.Cast):
            return self.root(e.expr, env)
        return None

    def pointee(self, e: c_ast.Node, env: Env) -> str | None:
        """The object the pointer-valued expression ``e`` points into, if the walk knows it."""
        if isinstance(e, c_ast.ID) and e.name in env.scope:
            v = env.values.get(e.name)
            if isinstance(v, Ptr):
                return v.root
            return "stack" if env.scope[e.name].kind == "array" else None
        if isinstance(e, c_ast.UnaryOp) and e.op == "&":
            return self.root(e.expr, env)
        if isinstance(e, c_ast.Cast):
            return self.pointee(e.expr, env)
        if isinstance(e, c_ast.BinaryOp) and e.op in ("+", "-"):
            return self.pointee(e.left, env)
        t = self.facts.type_of(e, env.scope)
        if t.kind == "array":
            return self.root(e, env)
        return None

    def kind(self, e: c_ast.Node, env: Env) -> str:
        """The memory kind an access of the lvalue ``e`` pays (:attr:`unknown` if the walk
        does not know its object; a local array is in RAM)."""
        root = self.root(e, env)
        if root is None:
            return self.unknown
        if root == "stack":
            return "ram"
        return self.kind_of_global(root)
