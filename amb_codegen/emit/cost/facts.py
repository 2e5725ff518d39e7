"""What the parsed sources say before any walk: the control ISR, the call graph, and the facts
every walk of the program asks for again and again, computed once.

:class:`Facts` keeps, per program, each function's scope and the functions it reaches, the
type and C text of each node and the lvalues each loop body assigns: a walk asks for them at
every visit, and the 16 walks of :func:`~amb_codegen.emit.cost.paths.isr_costs` visit the same
nodes many times.
"""

from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

from pycparser import c_ast

from amb_codegen.emit import csyntax
from amb_codegen.emit.cost.results import CostError
from amb_codegen.emit.cost.values import c_text
from amb_codegen.emit.csyntax import CType, Function, Program


def isr_name(prog: Program) -> str:
    """The control ISR: the function main.c puts on ``PieVectTable.ADCINT``."""
    for f in prog.functions.values():
        for n in csyntax.walk(f.node):
            if (
                isinstance(n, c_ast.Assignment)
                and isinstance(n.lvalue, c_ast.StructRef)
                and n.lvalue.field.name == "ADCINT"
                and isinstance(n.rvalue, c_ast.UnaryOp)
                and isinstance(n.rvalue.expr, c_ast.ID)
            ):
                return str(n.rvalue.expr.name)
    raise CostError("no function is put on PieVectTable.ADCINT")


def call_graph(prog: Program, root: str) -> tuple[str, ...]:
    """Every function reachable from ``root`` by calls (``root`` first), in call order."""
    return Facts(prog).call_graph(root)


_V = TypeVar("_V")


class _ByNode(Generic[_V]):
    """Values keyed by the identity of objects (syntax-tree nodes, scopes), each kept alive
    with its value so that its id is not reused."""

    def __init__(self) -> None:
        self._items: dict[tuple[int, ...], tuple[tuple[object, ...], _V]] = {}

    def get(self, *objs: object) -> _V | None:
        """The value kept for ``objs``, if any."""
        hit = self._items.get(tuple(map(id, objs)))
        return hit[1] if hit is not None else None

    def put(self, value: _V, *objs: object) -> _V:
        """Keep ``value`` for ``objs``; returns it."""
        self._items[tuple(map(id, objs))] = (objs, value)
        return value


class Facts:
    """The static facts of ``prog`` the walks consult, each computed on first use."""

    def __init__(self, prog: Program):
        self.prog = prog
        self._scopes: dict[str, dict[str, CType]] = {}
        self._graphs: dict[str, tuple[str, ...]] = {}
        self._reach: dict[str, frozenset[str]] = {}
        self._calls: dict[str, tuple[str, ...]] = {}
        self._types: _ByNode[CType] = _ByNode()
        self._texts: _ByNode[str] = _ByNode()
        self._assigned: _ByNode[frozenset[str]] = _ByNode()

    def scope(self, f: Function) -> dict[str, CType]:
        """The parameters and locals of ``f`` (:meth:`Program.locals_of`), one dict per
        function."""
        scope = self._scopes.get(f.name)
        if scope is None:
            scope = self._scopes[f.name] = self.prog.locals_of(f)
        return scope

    def call_graph(self, root: str) -> tuple[str, ...]:
        """Every function reachable from ``root`` by calls (``root`` first), breadth first in
        call order."""
        out = self._graphs.get(root)
        if out is None:
            seen: dict[str, None] = {}
            todo = deque([root])
            while todo:
                name = todo.popleft()
                if name in seen or name not in self.prog.functions:
                    continue
                seen[name] = None
                todo.extend(self._callees(name))
            out = self._graphs[root] = tuple(seen)
        return out

    def reach(self, name: str) -> frozenset[str]:
        """``name`` and every function its walk may enter (:meth:`call_graph`)."""
        out = self._reach.get(name)
        if out is None:
            out = self._reach[name] = frozenset(self.call_graph(name))
        return out

    def _callees(self, name: str) -> tuple[str, ...]:
        """The names ``name`` calls (intrinsics and undefined names included), in call
        order."""
        out = self._calls.get(name)
        if out is None:
            out = self._calls[name] = tuple(
                n.name.name
                for n in csyntax.walk(self.prog.functions[name].node.body)
                if isinstance(n, c_ast.FuncCall) and isinstance(n.name, c_ast.ID)
            )
        return out

    def type_of(self, e: c_ast.Node, scope: dict[str, CType]) -> CType:
        """:meth:`Program.type_of` of ``e`` in ``scope``."""
        t = self._types.get(e, scope)
        return t if t is not None else self._types.put(self.prog.type_of(e, scope), e, scope)

    def text(self, e: c_ast.Node) -> str:
        """:func:`~amb_codegen.emit.cost.values.c_text` of ``e``."""
        t = self._texts.get(e)
        return t if t is not None else self._texts.put(c_text(e), e)

    def assigned(self, node: c_ast.Node) -> frozenset[str]:
        """The C text of every lvalue the statement ``node`` assigns or increments."""
        out = self._assigned.get(node)
        if out is None:
            found = set()
            for n in csyntax.walk(node):
                if isinstance(n, c_ast.Assignment):
                    found.add(self.text(n.lvalue))
                elif isinstance(n, c_ast.UnaryOp) and n.op in ("++", "--", "p++", "p--"):
                    found.add(self.text(n.expr))
            out = self._assigned.put(frozenset(found), node)
        return out
