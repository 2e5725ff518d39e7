"""The rendered C as the C28x compiler sees it: preprocessed, parsed, typed with C28x widths.

:func:`parse` takes the rendered files (the generated controller and the firmware shell) as
:mod:`amb_codegen.emit.cparse` preprocesses and parses them for the C28x (``__TMS320C28XX__``
defined, so the ``#pragma CODE_SECTION`` / ``DATA_SECTION`` lines are in the tree; the C28x
integer types: ``int`` 16 bit, ``long`` 32, ``long long`` 64, SPRU514 "data types") into a
:class:`Program`: every function, global object, struct and ``#pragma`` with the file it comes
from. :meth:`Program.type_of` gives an expression's type
(:class:`CType`) by the C rules with the C28x widths; the cost model
(:mod:`amb_codegen.emit.cost`) prices every operation by it.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

from pycparser import c_ast

from amb_codegen.emit import cparse
from amb_codegen.emit.cparse import FAKE_HEADERS, preprocess

__all__ = [
    "FAKE_HEADERS",
    "INT16",
    "INT32",
    "INT64",
    "INTRINSICS",
    "REG",
    "UINT16",
    "VOID",
    "CType",
    "Function",
    "Global",
    "Program",
    "int_type",
    "literal_value",
    "parse",
    "preprocess",
    "promote",
    "usual",
    "walk",
]

#: Bits of the C28x's integer types (SPRU514, "data types": char, short and int are 16 bit).
_BITS = {"char": 16, "short": 16, "int": 16, "long": 32, "long long": 64, "_Bool": 16}


@dataclass(frozen=True)
class CType:
    """A C type reduced to what the cost model needs.

    ``kind``: ``"int"`` (``bits``, ``signed``), ``"ptr"`` / ``"array"`` (``inner``),
    ``"struct"`` (``name``: its tag or typedef), ``"void"``, or ``"reg"`` (a member of TI's
    register files, whose structs are not declared here: a 16-bit peripheral word).
    """

    kind: str
    bits: int = 0
    signed: bool = True
    inner: CType | None = None
    name: str = ""
    volatile: bool = False

    @property
    def wide(self) -> bool:
        """A 64-bit integer (the C28x's ``long long``)."""
        return self.kind == "int" and self.bits == 64

    @property
    def words(self) -> int:
        """16-bit words of one load or store of the value (pointers are 32 bit, -ml)."""
        if self.kind == "int":
            return max(1, self.bits // 16)
        return 2 if self.kind in ("ptr", "array") else 1


INT16 = CType("int", 16, True)
UINT16 = CType("int", 16, False)
INT32 = CType("int", 32, True)
INT64 = CType("int", 64, True)
VOID = CType("void")
REG = CType("reg", 16, False, volatile=True)

#: The cl2000 intrinsics the generated C may call on the target (SPRU514, "Using Intrinsics to
#: Access Assembly Language Statements"): each one's result type. They are built into the
#: compiler, so they have no prototype. Each one's result type and its price class in
#: :data:`amb_codegen.emit.cost.PRICES`.
INTRINSICS: dict[str, tuple[CType, str]] = {
    "__lmin": (INT32, "minmax"),
    "__lmax": (INT32, "minmax"),
}


def int_type(bits: int, signed: bool) -> CType:
    """The integer type of ``bits`` bits."""
    return CType("int", bits, signed)


@dataclass
class Function:
    """One function definition: its tree, the file it is in, ``static inline`` or not."""

    name: str
    node: c_ast.FuncDef
    file: str
    inline: bool
    params: list[tuple[str, CType]]
    ret: CType


@dataclass
class Global:
    """One object at file scope: its type, ``const``, its initializer, its file."""

    name: str
    type: CType
    const: bool
    init: c_ast.Node | None
    file: str
    defined: bool


@dataclass
class Program:
    """The parsed translation units of one build (every ``.c`` file, one tree each)."""

    functions: dict[str, Function] = field(default_factory=dict)
    globals: dict[str, Global] = field(default_factory=dict)
    structs: dict[str, list[tuple[str, CType]]] = field(default_factory=dict)
    typedefs: dict[str, CType] = field(default_factory=dict)
    #: (pragma name, symbol, argument) of every ``#pragma NAME(symbol, "argument")``
    pragmas: list[tuple[str, str, str]] = field(default_factory=list)
    #: the rendered ``.c`` files' trees by file name
    units: dict[str, c_ast.FileAST] = field(default_factory=dict)

    # -- types ----------------------------------------------------------------------------
    def decl_type(self, node: c_ast.Node) -> CType:
        """The :class:`CType` of a declaration's type node."""
        if isinstance(node, c_ast.TypeDecl):
            t = self.decl_type(node.type)
            if "volatile" in (node.quals or []):
                t = CType(t.kind, t.bits, t.signed, t.inner, t.name, True)
            return t
        if isinstance(node, c_ast.PtrDecl):
            return CType("ptr", inner=self.decl_type(node.type))
        if isinstance(node, c_ast.ArrayDecl):
            return CType("array", inner=self.decl_type(node.type))
        if isinstance(node, c_ast.FuncDecl):
            return self.decl_type(node.type)
        if isinstance(node, c_ast.Struct):
            if node.decls is not None and node.name:
                self._struct(node.name, node)
            return CType("struct", name=node.name or "")
        if isinstance(node, c_ast.IdentifierType):
            return self._named(node.names)
        raise ValueError(f"unsupported type node {type(node).__name__}")

    def _named(self, names: list[str]) -> CType:
        if len(names) == 1 and names[0] in self.typedefs:
            return self.typedefs[names[0]]
        if names == ["void"]:
            return VOID
        signed = "unsigned" not in names
        base = [n for n in names if n not in ("signed", "unsigned")]
        key = "long long" if base.count("long") == 2 else (base[0] if base else "int")
        if key == "long" or "long" in base:
            key = "long long" if base.count("long") == 2 else "long"
        return int_type(_BITS.get(key, 16), signed)

    def _struct(self, name: str, node: c_ast.Struct) -> None:
        self.structs[name] = [(d.name, self.decl_type(d.type)) for d in node.decls or []]

    def field_type(self, struct: CType, member: str) -> CType:
        """The type of ``member`` of ``struct`` (a register-file member if undeclared)."""
        for name, t in self.structs.get(struct.name, []):
            if name == member:
                return t
        return REG

    def type_of(self, e: c_ast.Node, scope: Mapping[str, CType]) -> CType:
        """The type of expression ``e`` with the local names ``scope`` (C28x widths)."""
        if isinstance(e, c_ast.Constant):
            return _literal_type(e)
        if isinstance(e, c_ast.ID):
            if e.name in scope:
                return scope[e.name]
            if e.name in self.globals:
                return self.globals[e.name].type
            if e.name in self.functions:
                return self.functions[e.name].ret
            return REG  # a register file (TI's header: extern volatile struct ...)
        if isinstance(e, c_ast.Cast):
            return self.decl_type(e.to_type.type)
        if isinstance(e, c_ast.ArrayRef):
            base = self.type_of(e.name, scope)
            return base.inner if base.inner is not None else REG
        if isinstance(e, c_ast.StructRef):
            base = self.type_of(e.name, scope)
            if e.type == "->":
                base = base.inner if base.inner is not None else REG
            if base.kind != "struct":
                return REG
            return self.field_type(base, e.field.name)
        if isinstance(e, c_ast.UnaryOp):
            return self._unary(e, scope)
        if isinstance(e, c_ast.BinaryOp):
            return self._binary(e, scope)
        if isinstance(e, c_ast.TernaryOp):
            return usual(self.type_of(e.iftrue, scope), self.type_of(e.iffalse, scope))
        if isinstance(e, c_ast.Assignment):
            return self.type_of(e.lvalue, scope)
        if isinstance(e, c_ast.FuncCall):
            name = e.name.name if isinstance(e.name, c_ast.ID) else ""
            if name in INTRINSICS:
                return INTRINSICS[name][0]
            return self.functions[name].ret if name in self.functions else INT16
        if isinstance(e, c_ast.ExprList):
            return self.type_of(e.exprs[-1], scope)
        return INT16

    def _unary(self, e: c_ast.UnaryOp, scope: Mapping[str, CType]) -> CType:
        t = self.type_of(e.expr, scope)
        if e.op == "&":
            return CType("ptr", inner=t)
        if e.op == "*":
            return t.inner if t.inner is not None else REG
        if e.op == "!":
            return INT16
        if e.op == "sizeof":
            return UINT16
        return promote(t) if e.op in ("-", "+", "~") else t

    def _binary(self, e: c_ast.BinaryOp, scope: Mapping[str, CType]) -> CType:
        a, b = self.type_of(e.left, scope), self.type_of(e.right, scope)
        if e.op in ("<", ">", "<=", ">=", "==", "!=", "&&", "||"):
            return INT16
        if e.op in ("<<", ">>"):
            return promote(a)
        if a.kind in ("ptr", "array") and e.op in ("+", "-"):
            return INT32 if b.kind in ("ptr", "array") else CType("ptr", inner=a.inner)
        if b.kind in ("ptr", "array") and e.op == "+":
            return CType("ptr", inner=b.inner)
        return usual(a, b)

    # -- walking --------------------------------------------------------------------------
    def locals_of(self, f: Function) -> dict[str, CType]:
        """Parameters and every local declared in ``f`` (names are unique per function in
        the generated C and the shell)."""
        scope = dict(f.params)
        for d in walk(f.node.body):
            if isinstance(d, c_ast.Decl) and d.name and not isinstance(d.type, c_ast.FuncDecl):
                scope[d.name] = self.decl_type(d.type)
        return scope


def walk(node: c_ast.Node | None) -> Iterator[c_ast.Node]:
    """Every node under ``node`` (pre-order), ``node`` included."""
    todo = [] if node is None else [node]
    while todo:
        n = todo.pop()
        yield n
        todo.extend(child for _, child in reversed(n.children()))


def promote(t: CType) -> CType:
    """Integer promotion: below ``int`` (16 bit) nothing changes on the C28x."""
    return t if t.kind == "int" else INT16


def usual(a: CType, b: CType) -> CType:
    """The usual arithmetic conversions of two integer operands (C99 6.3.1.8)."""
    a, b = promote(a), promote(b)
    if a.kind != "int" or b.kind != "int":
        return a if a.kind != "int" else b
    if a.bits != b.bits:
        # the wider type holds every value of the narrower one (16/32/64 bit)
        return a if a.bits > b.bits else b
    return int_type(a.bits, a.signed and b.signed)


_SUFFIX = re.compile(r"([uUlL]*)$")


def _literal_type(c: c_ast.Constant) -> CType:
    """The type of an integer literal on the C28x (C99 6.4.4.1 with 16-bit ``int``)."""
    if c.type not in ("int", "unsigned int", "long int", "unsigned long int") and not (
        c.type.endswith("int")
    ):
        return INT16
    m = _SUFFIX.search(c.value)
    suffix = (m.group(1) if m else "").lower()
    digits = c.value[: len(c.value) - len(suffix)]
    value = literal_value(c)
    if value is None:
        return INT16
    unsigned = "u" in suffix
    longs = suffix.count("l")
    hexa = digits.lower().startswith("0x") or (digits.startswith("0") and len(digits) > 1)
    for bits in (16, 32, 64):
        if bits < (16, 32, 64)[longs]:
            continue
        if not unsigned and value < 2 ** (bits - 1):
            return int_type(bits, True)
        if (unsigned or hexa) and value < 2**bits:
            return int_type(bits, False)
    return int_type(64, not unsigned)


def literal_value(c: c_ast.Constant) -> int | None:
    """The value of an integer literal, or None for other constants."""
    m = _SUFFIX.search(c.value)
    digits = c.value[: len(c.value) - len(m.group(1) if m else "")]
    try:
        if digits.lower().startswith("0x"):
            return int(digits, 16)
        if digits.startswith("0") and len(digits) > 1:
            return int(digits, 8)
        return int(digits)
    except ValueError:
        return None


_PRAGMA = re.compile(r'^\s*(\w+)\s*\(\s*(\w+)\s*,\s*"([^"]*)"\s*\)\s*$')


def parse(files: Mapping[str, bytes]) -> Program:
    """Every ``.c`` file of ``files`` parsed into one :class:`Program`."""
    prog = Program()
    for name, ast in cparse.parse_units(files).items():
        prog.units[name] = ast
        _collect(prog, ast, name)
    return prog


def _collect(prog: Program, ast: c_ast.FileAST, unit: str) -> None:
    for ext in ast.ext:
        if isinstance(ext, c_ast.Typedef):
            inner = ext.type.type if isinstance(ext.type, c_ast.TypeDecl) else None
            if isinstance(inner, c_ast.Struct) and inner.decls is not None and not inner.name:
                prog._struct(ext.name, inner)
                prog.typedefs[ext.name] = CType("struct", name=ext.name)
            else:
                prog.typedefs[ext.name] = prog.decl_type(ext.type)
        elif isinstance(ext, c_ast.Pragma):
            m = _PRAGMA.match(ext.string)
            if m:
                prog.pragmas.append((m.group(1), m.group(2), m.group(3)))
        elif isinstance(ext, c_ast.FuncDef):
            d = ext.decl
            fdecl = d.type
            params: list[tuple[str, CType]] = []
            for p in (fdecl.args.params if fdecl.args else []) or []:
                if isinstance(p, c_ast.Decl) and p.name:
                    params.append((p.name, prog.decl_type(p.type)))
            prog.functions[d.name] = Function(
                d.name,
                ext,
                unit,
                "inline" in (d.funcspec or []),
                params,
                prog.decl_type(fdecl.type),
            )
        elif isinstance(ext, c_ast.Decl):
            if isinstance(ext.type, c_ast.Struct):
                prog.decl_type(ext.type)
                continue
            if isinstance(ext.type, c_ast.FuncDecl) or not ext.name:
                continue
            t = prog.decl_type(ext.type)
            const = "const" in _quals(ext.type)
            defined = "extern" not in (ext.storage or [])
            old = prog.globals.get(ext.name)
            if old is None or (defined and not old.defined):
                prog.globals[ext.name] = Global(ext.name, t, const, ext.init, unit, defined)


def _quals(t: c_ast.Node) -> list[str]:
    """The qualifiers of the object itself (an array's element, not a pointer's target)."""
    while isinstance(t, c_ast.ArrayDecl):
        t = t.type
    return list(getattr(t, "quals", []) or [])
