"""The call graph of the parsed sources: the control ISR and every function reachable from it."""

from __future__ import annotations

from pycparser import c_ast

from amb_codegen.emit import csyntax
from amb_codegen.emit.cost.results import CostError
from amb_codegen.emit.csyntax import Program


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
    seen: list[str] = []
    todo = [root]
    while todo:
        name = todo.pop(0)
        if name in seen or name not in prog.functions:
            continue
        seen.append(name)
        for n in csyntax.walk(prog.functions[name].node.body):
            if isinstance(n, c_ast.FuncCall) and isinstance(n.name, c_ast.ID):
                todo.append(n.name.name)
    return tuple(seen)
