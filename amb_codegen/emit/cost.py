"""The control ISR's worst-case cost on the C28x, counted from the rendered C's syntax tree.

:func:`isr_costs` parses the rendered sources (:mod:`amb_codegen.emit.csyntax`), reads the
linker command file (:mod:`amb_codegen.emit.placement`) and walks the whole control ISR (the
function main.c puts on ``PieVectTable.ADCINT``: the shell's conversions, HAL calls and
``amb_step`` with every callee) once per mode and path (:data:`PATHS`). Every operation is
priced by its C28x realisation (:data:`PRICES`, each citing SPRU430, the CPU and instruction
set, or SPRU514, the compiler and its run-time library): a 32x32->64 product is IMPYL + QMPYL,
a 64-bit add ADDUL + ADDCL, a 64-bit shift ASR64/LSL64, but a 64-bit compare, a 64x64
product, 64-bit logic or a division is a call into the run-time library. Every load and store
pays the wait states of the memory its object runs in, code running from flash pays for its
fetches, and the ISR its entry and exit.

The walk is a worst case: a condition whose value the path does not fix (:data:`PATHS` pins
the mode, the scheduler's tick, the switchover) costs its dearer branch; loops run their
constant trip counts (a loop whose bound is not a constant of the generated C is an error);
``static inline`` functions are counted inline in their caller, every other function as a
call; a ``return`` the path reaches ends the walk of its function. Local scalars are taken to
live in registers; the estimate is to be confirmed on the target (README: ``--keep_asm`` and
the CPU-timer measurement of the ISR).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TypeVar

from pycparser import c_ast, c_generator

from amb_codegen.emit import csyntax
from amb_codegen.emit.csyntax import CType, Function, Program
from amb_codegen.emit.placement import WAIT_STATES, WRITE_WAITS, Placement, placement
from amb_codegen.interface import MODE_CODES


class CostError(ValueError):
    """The C cannot be priced (a loop bound that is not a constant, an unknown construct)."""


@dataclass(frozen=True)
class Price:
    """C28x cycles of one operation class, how the C28x does it, and the manual saying so."""

    cycles: int
    how: str
    source: str


#: Cycles per operation class.
PRICES: dict[str, Price] = {
    "mul64": Price(
        4, "32x32->64 product: MOVL XT; IMPYL P,XT; QMPYL ACC,XT", "SPRU430 IMPYL, QMPYL"
    ),
    "mul32": Price(2, "32x32->32 product: MOVL XT; IMPYL ACC,XT", "SPRU430 IMPYL"),
    "mul16": Price(1, "16x16 product: MPY", "SPRU430 MPY"),
    "add64": Price(
        3,
        "64-bit add, subtract, negate: ADDUL P + ADDCL ACC (SUBUL/SUBBL, NEG64) + MOVL",
        "SPRU430 ADDUL, ADDCL, NEG64",
    ),
    "shift64": Price(2, "64-bit shift: MOV T + ASR64/LSL64/LSR64 ACC:P", "SPRU430 ASR64, LSL64"),
    "widen": Price(
        1, "int32 to int64: sign extension into ACC:P (MOVL + ASR64 #31 folded)", "SPRU430 MOVL"
    ),
    "alu": Price(
        1,
        "16/32-bit add, subtract, logic, shift, compare: ADDL, SUBL, AND, OR, LSL, ASRL, CMPL",
        "SPRU430",
    ),
    "select": Price(2, "choice after a compare: MOV/MOVL cond or MOVB", "SPRU430 MOVL, MOVB"),
    "minmax": Price(
        1,
        "the smaller or larger of two int32, compare and select in one: MINL/MAXL ACC,loc32 "
        "(the intrinsics __lmin/__lmax)",
        "SPRU430 MINL, MAXL; SPRU514 intrinsics",
    ),
    "branch": Price(7, "conditional branch, counted taken (B/SB cond: 7; 4 not)", "SPRU430 B, SB"),
    "loop": Price(
        4, "counted loop: BANZ with its auxiliary-register count (4 taken, 2 not)", "SPRU430 BANZ"
    ),
    "load": Price(1, "16/32-bit read: MOV/MOVL (64 bit: two)", "SPRU430 MOVL"),
    "store": Price(1, "16/32-bit write: MOV/MOVL (64 bit: two)", "SPRU430 MOVL"),
    "call": Price(
        12,
        "call and return: LCR 4 + LRETR 4 + argument and register set-up ~4",
        "SPRU430 LCR, LRETR; SPRU514 calling conventions",
    ),
    "asm": Price(1, "one inline instruction (EALLOW, EDIS)", "SPRU430"),
    "isr": Price(
        54,
        "interrupt entry and exit: latency 14 to the first ISR instruction with the "
        "automatic save of 14 register pairs, the compiler's save and restore of the "
        "save-on-call registers of an interrupt function that calls (~16 each), IRET 8",
        "SPRU430 interrupts, IRET; SPRU514 interrupt functions",
    ),
    "cmp64": Price(
        30,
        "64-bit compare: run-time library LL$$CMP/ULL$$CMP: 2 MOVL pushes, FFC 4, "
        "8 instructions, FFCRET 4, test of AL and the branch",
        "SPRU514 run-time-support arithmetic (64-bit compare)",
    ),
    "mul64x64": Price(
        40,
        "64x64 product: run-time library LL$$MPY",
        "SPRU514 run-time-support arithmetic (64-bit multiply)",
    ),
    "logic64": Price(
        16,
        "64-bit AND/OR/XOR: run-time library LL$$AND/OR/XOR",
        "SPRU514 run-time-support arithmetic (64-bit bitwise)",
    ),
    "div": Price(
        40,
        "division or modulo: run-time library (L$$DIV, LL$$DIV, ...)",
        "SPRU514 run-time-support arithmetic (divide, modulus)",
    ),
    "wait_flash": Price(
        5,
        "data read from flash at 150 MHz (FBANKWAIT: 5 random wait states)",
        "SPRS439 flash timing",
    ),
    "wait_periph": Price(
        2,
        "read of peripheral frames 1/2 (ePWM, GPIO, ADC, SCI); writes are 0-wait",
        "SPRS439 wait states of the peripheral frames",
    ),
    "wait_otp": Price(8, "read from OTP (FOTPWAIT 8)", "SPRS439 flash timing"),
    "fetch_flash": Price(
        1,
        "per cycle of code that runs from flash: the 64-bit prefetch (4 words) takes 6 cycles "
        "at 5 wait states and feeds about 3 one-cycle instructions",
        "SPRS439 flash pipeline",
    ),
}

#: The run-time library helper of each library-call class (for the placement check).
RTS_HELPER: dict[str, str] = {
    "cmp64": "LL$$CMP",
    "mul64x64": "LL$$MPY",
    "logic64": "LL$$AND",
    "div": "L$$DIV",
}

#: The paths of one period the cost is counted for: the scheduler's tick (0: it updates),
#: whether the mode changes in it, and ``recover``: a scheduler update during the recovery
#: (``AMB_CMD_CLEAR_FAULT``: the lift-off's ramp in NORMAL, the probe of the dead bearing in a
#: fault mode; the recovery's state left to the walk, so its dearer branches count).
PATHS: tuple[str, ...] = ("steady", "update", "switch", "recover")


def cycles(ops: Mapping[str, int]) -> int:
    """C28x cycles of an operation count."""
    return sum(PRICES[k].cycles * n for k, n in ops.items())


@dataclass(frozen=True)
class PathCost:
    """One path of one mode: the operations, their cycles, and the cycles per part of the ISR
    (each call the ISR and amb_step make, callees included; ``isr``: entry and exit)."""

    ops: Counter[str]
    cycles: int
    parts: tuple[tuple[str, int], ...]


@dataclass(frozen=True)
class ModeCost:
    """The whole control ISR's worst case in one mode, per path (:data:`PATHS`)."""

    mode: str
    paths: dict[str, PathCost]

    @property
    def worst(self) -> int:
        """The most cycles of any path."""
        return max(p.cycles for p in self.paths.values())


@dataclass(frozen=True)
class IsrCost:
    """The costs of every mode, the ISR's name, every function it reaches, the library
    helpers it calls."""

    isr: str
    modes: tuple[ModeCost, ...]
    reachable: tuple[str, ...]
    helpers: tuple[str, ...]

    @property
    def worst(self) -> int:
        """The most cycles of any mode and path."""
        return max(m.worst for m in self.modes)


@dataclass(frozen=True)
class Ptr:
    """A pointer value: the object it points into (``"stack"``: a local array) and, for the
    address of an element of a const array of structs, the element's index."""

    root: str
    index: int | None = None


@dataclass(frozen=True)
class Ones:
    """An integer the walk does not know but for bits it knows are set (``x | 1u`` with x
    unknown): enough to decide a test ``(v & m) != 0u`` whose mask m lies inside them."""

    bits: int


Value = int | Ptr | Ones | None


def _ones(v: Value) -> int:
    """The bits known to be set in v."""
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, int):
        return v
    return v.bits if isinstance(v, Ones) else 0


_T = TypeVar("_T")

_GEN = c_generator.CGenerator()


def _text(e: c_ast.Node) -> str:
    return str(_GEN.visit(e))


@dataclass
class _Env:
    """The walk's state inside one function activation."""

    func: Function
    scope: dict[str, CType]
    values: dict[str, Value]
    flash: bool
    pins: Mapping[tuple[str, str], int]
    ret: list[Value] = field(default_factory=list)
    #: every way through the statements walked so far has returned: the rest is not reached
    done: bool = False

    def copy(self) -> _Env:
        return _Env(
            self.func, self.scope, dict(self.values), self.flash, self.pins, self.ret, self.done
        )


def _merge(a: dict[str, Value], b: dict[str, Value]) -> dict[str, Value]:
    return {k: v for k, v in a.items() if k in b and b[k] == v}


def _assigned(node: c_ast.Node) -> set[str]:
    out = set()
    for n in csyntax.walk(node):
        if isinstance(n, c_ast.Assignment):
            out.add(_text(n.lvalue))
        elif isinstance(n, c_ast.UnaryOp) and n.op in ("++", "--", "p++", "p--"):
            out.add(_text(n.expr))
    return out


def _mask(v: int, t: CType) -> int:
    if t.kind != "int":
        return v
    v &= (1 << t.bits) - 1
    return v - (1 << t.bits) if t.signed and v >> (t.bits - 1) else v


_FOLD: dict[str, Callable[[int, int], int]] = {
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


class Walker:
    """Prices functions of a :class:`Program` with a :class:`Placement` under ``pins``."""

    def __init__(self, prog: Program, place: Placement, pins: Mapping[tuple[str, str], int]):
        self.prog = prog
        self.place = place
        self.pins = pins
        self.parts: Counter[str] = Counter()
        self.helpers: set[str] = set()
        #: the functions whose calls :attr:`parts` records (the ISR and amb_step)
        self.part_owners: tuple[str, ...] = ()
        self.unknown_wait = self._unknown_wait()
        #: ids of the operands of every product met (their casts to int64 cost nothing)
        self._product_operands: set[int] = set()

    # -- memory -------------------------------------------------------------------------
    def _kind_of_global(self, name: str) -> str:
        g = self.prog.globals.get(name)
        if g is None or not g.defined:
            if name in self.prog.functions:
                return "ram"
            return "periph"
        return self.place.section_kind(self.place.data_section(name, g.const))

    def _unknown_wait(self) -> str:
        """The dearest memory of any object defined in the program: where a pointer whose
        target the walk does not follow may point."""
        kinds = {self._kind_of_global(n) for n, g in self.prog.globals.items() if g.defined}
        return max(kinds or {"ram"}, key=lambda k: WAIT_STATES[k])

    def _access(self, kind: str, words: int, cls: str, env: _Env) -> Counter[str]:
        n = max(1, (words + 1) // 2)
        c = self._op(cls, env, n)
        waits = WRITE_WAITS.get(kind, WAIT_STATES[kind]) if cls == "store" else WAIT_STATES[kind]
        if waits:
            c[f"wait_{kind}"] += n
        return c

    def _root(self, e: c_ast.Node, env: _Env) -> str | None:
        if isinstance(e, c_ast.ID):
            if e.name in env.scope:
                v = env.values.get(e.name)
                if isinstance(v, Ptr):
                    return v.root
                return None if env.scope[e.name].kind == "ptr" else "stack"
            return str(e.name)
        if isinstance(e, c_ast.ArrayRef):
            t = self.prog.type_of(e.name, env.scope)
            return self._root(e.name, env) if t.kind == "array" else self._ptr(e.name, env)
        if isinstance(e, c_ast.StructRef):
            return self._root(e.name, env) if e.type == "." else self._ptr(e.name, env)
        if isinstance(e, c_ast.UnaryOp) and e.op == "*":
            return self._ptr(e.expr, env)
        if isinstance(e, c_ast.Cast):
            return self._root(e.expr, env)
        return None

    def _ptr(self, e: c_ast.Node, env: _Env) -> str | None:
        """The object the pointer-valued expression ``e`` points into, if the walk knows it."""
        if isinstance(e, c_ast.ID) and e.name in env.scope:
            v = env.values.get(e.name)
            if isinstance(v, Ptr):
                return v.root
            return "stack" if env.scope[e.name].kind == "array" else None
        if isinstance(e, c_ast.UnaryOp) and e.op == "&":
            return self._root(e.expr, env)
        if isinstance(e, c_ast.Cast):
            return self._ptr(e.expr, env)
        if isinstance(e, c_ast.BinaryOp) and e.op in ("+", "-"):
            return self._ptr(e.left, env)
        t = self.prog.type_of(e, env.scope)
        if t.kind == "array":
            return self._root(e, env)
        return None

    def _mem(self, e: c_ast.Node, env: _Env) -> str:
        root = self._root(e, env)
        if root is None:
            return self.unknown_wait
        if root == "stack":
            return "ram"
        return self._kind_of_global(root)

    # -- pricing helpers ----------------------------------------------------------------
    def _apart(self, walk: Callable[[], _T]) -> tuple[_T, Counter[str]]:
        """``walk()`` with the parts it records kept apart: a branch's parts count only if the
        worst case takes that branch."""
        saved = self.parts
        self.parts = Counter()
        try:
            return walk(), self.parts
        finally:
            self.parts = saved

    def _op(self, cls: str, env: _Env, n: int = 1) -> Counter[str]:
        c: Counter[str] = Counter({cls: n})
        if env.flash and not cls.startswith("wait_"):
            c["fetch_flash"] += PRICES[cls].cycles * n
        if cls in RTS_HELPER:
            self.helpers.add(RTS_HELPER[cls])
        return c

    def _pin(self, key: str, env: _Env) -> Value:
        v = env.values.get(key)
        if isinstance(v, (int, Ptr)):
            return v
        # the path's value where the walk knows at most some set bits
        pin = env.pins.get((env.func.name, key))
        return v if pin is None else pin

    # -- expressions --------------------------------------------------------------------
    def expr(self, e: c_ast.Node, env: _Env) -> tuple[Counter[str], Value]:
        """Cost and (if the walk knows it) value of expression ``e`` as an rvalue."""
        c: Counter[str] = Counter()
        if isinstance(e, c_ast.Constant):
            return c, csyntax.literal_value(e)
        if isinstance(e, c_ast.ID):
            if e.name in env.scope:
                t = env.scope[e.name]
                if t.kind == "array":
                    return c, Ptr("stack")
                return c, self._pin(e.name, env)
            g = self.prog.globals.get(e.name)
            if g is not None and g.type.kind == "array":
                return c, Ptr(e.name)
            if e.name in self.prog.functions:
                return c, None
            t = self.prog.type_of(e, env.scope)
            return self._access(self._kind_of_global(e.name), t.words, "load", env), self._pin(
                e.name, env
            )
        if isinstance(e, (c_ast.ArrayRef, c_ast.StructRef)) or (
            isinstance(e, c_ast.UnaryOp) and e.op == "*"
        ):
            t = self.prog.type_of(e, env.scope)
            c += self._address(e, env)
            if t.kind in ("array", "struct"):
                root = self._root(e, env)
                return c, Ptr(root) if root else None
            c += self._access(self._mem(e, env), t.words, "load", env)
            known = self._pin(_text(e), env)
            if known is None and isinstance(e, c_ast.StructRef) and e.type == "->":
                known = self._const_field(e, env)
            return c, known
        if isinstance(e, c_ast.Cast):
            ci, v = self.expr(e.expr, env)
            to = self.prog.type_of(e, env.scope)
            frm = self.prog.type_of(e.expr, env.scope)
            if isinstance(v, int):
                return ci, _mask(v, to)
            if to.wide and frm.kind == "int" and not frm.wide and not self._in_product(e, env):
                ci += self._op("widen", env)
            if isinstance(v, (Ptr, Ones)):
                return ci, v
            return ci, None
        if isinstance(e, c_ast.UnaryOp):
            return self._unary(e, env)
        if isinstance(e, c_ast.BinaryOp):
            return self._binary(e, env)
        if isinstance(e, c_ast.TernaryOp):
            cc, cv = self.expr(e.cond, env)
            if isinstance(cv, int):
                ct, tv = self.expr(e.iftrue if cv else e.iffalse, env)
                return cc + ct, tv
            (ct, tv), pt = self._apart(lambda: self.expr(e.iftrue, env.copy()))
            (cf, fv), pf = self._apart(lambda: self.expr(e.iffalse, env.copy()))
            worst, parts = (ct, pt) if cycles(ct) >= cycles(cf) else (cf, pf)
            self.parts += parts
            return cc + worst + self._op("select", env), tv if tv == fv else None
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
                c += cx + self._op("store", env)
            return c, None
        raise CostError(f"{env.func.name}: cannot price {type(e).__name__}")

    def _address(self, e: c_ast.Node, env: _Env) -> Counter[str]:
        """Cost of forming the address of lvalue ``e`` (index arithmetic, pointer loads)."""
        c: Counter[str] = Counter()
        if isinstance(e, c_ast.ArrayRef):
            base_t = self.prog.type_of(e.name, env.scope)
            if base_t.kind == "array":
                c += self._address(e.name, env)
            else:
                cb, _ = self.expr(e.name, env)
                c += cb
            ci, iv = self.expr(e.subscript, env)
            c += ci
            if not isinstance(iv, int):
                c += self._op("alu", env)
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

    def _unary(self, e: c_ast.UnaryOp, env: _Env) -> tuple[Counter[str], Value]:
        if e.op == "&":
            root = self._root(e.expr, env)
            index = None
            if isinstance(e.expr, c_ast.ArrayRef) and isinstance(e.expr.name, c_ast.ID):
                _, iv = self.expr(e.expr.subscript, env)
                index = iv if isinstance(iv, int) else None
            return self._address(e.expr, env), Ptr(root, index) if root else None
        if e.op == "sizeof":
            return Counter(), None
        if e.op in ("++", "--", "p++", "p--"):
            c, v = self._lvalue_update(e.expr, env)
            t = self.prog.type_of(e.expr, env.scope)
            c += self._op("add64" if t.wide else "alu", env)
            key = _text(e.expr)
            if isinstance(v, int):
                env.values[key] = v + (1 if "+" in e.op else -1)
            else:
                env.values.pop(key, None)
            return c, None
        c, v = self.expr(e.expr, env)
        t = self.prog.type_of(e, env.scope)
        if isinstance(v, int):
            folded = {"-": -v, "+": v, "~": ~v, "!": int(not v)}[e.op]
            return c, _mask(folded, t) if e.op != "!" else folded
        c += self._op(
            "add64"
            if (t.wide and e.op == "-")
            else ("logic64" if t.wide and e.op == "~" else "alu"),
            env,
        )
        return c, None

    def _binary(self, e: c_ast.BinaryOp, env: _Env) -> tuple[Counter[str], Value]:
        if e.op in ("&&", "||"):
            ca, av = self.expr(e.left, env)
            if isinstance(av, int) and (bool(av) == (e.op == "||")):
                return ca, int(bool(av))
            cb, bv = self.expr(e.right, env)
            c = ca + cb
            if isinstance(av, int) and isinstance(bv, int):
                return c, _FOLD[e.op](av, bv)
            if isinstance(bv, int) and (bool(bv) == (e.op == "||")):
                # the right operand decides alone (x && 0, x || 1): its value, the left's cost
                return c + self._op("branch", env), int(bool(bv))
            return c + self._op("branch", env), None
        if e.op == "*":
            self._product_operands |= {id(e.left), id(e.right)}
        ca, av = self.expr(e.left, env)
        cb, bv = self.expr(e.right, env)
        c = ca + cb
        ta = self.prog.type_of(e.left, env.scope)
        tb = self.prog.type_of(e.right, env.scope)
        t = self.prog.type_of(e, env.scope)
        if isinstance(av, int) and isinstance(bv, int) and e.op in _FOLD:
            return c, _mask(_FOLD[e.op](av, bv), t)
        if isinstance(av, int) and isinstance(bv, int) and e.op in ("/", "%") and bv:
            return c, _mask(int(av / bv) if e.op == "/" else av % bv, t)
        operand = csyntax.usual(ta, tb)
        wide = operand.wide
        if e.op in ("<", ">", "<=", ">=", "==", "!="):
            return c + self._op("cmp64" if wide else "alu", env), None
        if e.op == "*":
            if not t.wide:
                return c + self._op("mul32" if t.bits == 32 else "mul16", env), None
            if _pow2(av) or _pow2(bv):
                return c + self._op("shift64", env), None
            narrow = all(self._narrow(x, v, env) for x, v in ((e.left, av), (e.right, bv)))
            return c + self._op("mul64" if narrow else "mul64x64", env), None
        if e.op in ("/", "%"):
            if _pow2(bv):
                return c + self._op("shift64" if wide else "alu", env), None
            return c + self._op("div", env), None
        if e.op in ("+", "-"):
            return c + self._op("add64" if t.wide else "alu", env), (
                av if isinstance(av, Ptr) else None
            )
        if e.op in ("<<", ">>"):
            return c + self._op("shift64" if t.wide else "alu", env), None
        if e.op in ("&", "|", "^"):
            known: Value = None
            if e.op == "|" and not wide and (_ones(av) | _ones(bv)) != 0:
                known = Ones(_ones(av) | _ones(bv))
            if e.op == "&" and not wide:
                # a constant mask whose bits the other operand is known to have set
                for m, o in ((av, bv), (bv, av)):
                    if isinstance(m, int) and m > 0 and (_ones(o) & m) == m:
                        known = m
            return c + self._op("logic64" if wide else "alu", env), known
        raise CostError(f"{env.func.name}: cannot price operator {e.op}")

    def _const_field(self, e: c_ast.StructRef, env: _Env) -> Value:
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

    def _in_product(self, e: c_ast.Node, env: _Env) -> bool:
        """``e`` (a cast to int64) is an operand of a widening product: IMPYL/QMPYL take the
        32-bit operand as it is, the cast costs nothing."""
        return id(e) in self._product_operands

    def _narrow(self, e: c_ast.Node, v: Value, env: _Env) -> bool:
        """``e`` is a 32-bit value widened for a product (a cast of one, or a constant that
        fits): its product with another is IMPYL/QMPYL, not the library's 64x64 multiply."""
        if isinstance(v, int):
            return -(2**31) <= v < 2**31
        while isinstance(e, c_ast.Cast):
            inner = self.prog.type_of(e.expr, env.scope)
            if inner.kind == "int" and inner.bits <= 32:
                return True
            e = e.expr
        t = self.prog.type_of(e, env.scope)
        return t.kind == "int" and t.bits <= 32

    def _lvalue_update(self, lv: c_ast.Node, env: _Env) -> tuple[Counter[str], Value]:
        """Read-modify-write of ``lv``: its load and store (nothing for a local scalar)."""
        if isinstance(lv, c_ast.ID) and lv.name in env.scope:
            return Counter(), self._pin(lv.name, env)
        c, v = self.expr(lv, env)
        t = self.prog.type_of(lv, env.scope)
        return c + self._access(self._mem(lv, env), t.words, "store", env), v

    def _assign(self, e: c_ast.Assignment, env: _Env) -> tuple[Counter[str], Value]:
        cr, rv = self.expr(e.rvalue, env)
        lv = e.lvalue
        t = self.prog.type_of(lv, env.scope)
        key = _text(lv)
        c = cr
        if e.op != "=":
            cu, old = self._lvalue_update(lv, env)
            c += cu
            op = e.op[:-1]
            wide = t.wide
            cls = {"+": "add64", "-": "add64", "<<": "shift64", ">>": "shift64"}.get(op, "alu")
            c += self._op(cls if wide else ("mul32" if op == "*" else "alu"), env)
            rv = (
                _mask(_FOLD[op](old, rv), t)
                if isinstance(old, int) and isinstance(rv, int)
                else None
            )
        elif not (isinstance(lv, c_ast.ID) and lv.name in env.scope):
            c += self._address(lv, env)
            kind = self._mem(lv, env)
            c += self._access(kind, t.words, "store", env)
            if kind == "periph" and ".bit." in f".{key}.":
                c += self._access(kind, 1, "load", env) + self._op("alu", env)
        if isinstance(rv, int):
            rv = _mask(rv, t)
        if rv is None:
            env.values.pop(key, None)
        else:
            env.values[key] = rv
        return c, rv

    # -- calls --------------------------------------------------------------------------
    def call(self, e: c_ast.FuncCall, env: _Env) -> tuple[Counter[str], Value]:
        """A call: the arguments, then the callee inline or as a call (with its placement)."""
        name = e.name.name if isinstance(e.name, c_ast.ID) else ""
        args = list(e.args.exprs) if e.args is not None else []
        c: Counter[str] = Counter()
        if name == "__asm":
            return self._op("asm", env), None
        if name in csyntax.INTRINSICS:
            for a in args:
                ca, _ = self.expr(a, env)
                c += ca
            return c + self._op(csyntax.INTRINSICS[name][1], env), None
        f = self.prog.functions.get(name)
        if f is None:
            raise CostError(f"{env.func.name}: calls {name or _text(e.name)}, which is not defined")
        values: dict[str, Value] = {}
        for (pname, ptype), a in zip(f.params, args, strict=True):
            ca, av = self.expr(a, env)
            c += ca
            if ptype.kind in ("ptr", "array") and not isinstance(av, Ptr):
                root = self._ptr(a, env)
                av = Ptr(root) if root else None
            if av is not None:
                values[pname] = av
        if f.inline:
            cc, rv = self.function(f, values, env.flash)
            return c + cc, rv
        flash = self.place.section_kind(self.place.code_section(f.name)) != "ram"
        cc, rv = self.function(f, values, flash)
        # a path may fix what a function returns (its verdict), pinned as "return"
        rv = self.pins.get((f.name, "return"), rv)
        total = c + self._op("call", env) + cc
        if env.func.name in self.part_owners:
            self.parts[f.name] += cycles(total)
        return total, rv

    def function(
        self, f: Function, values: dict[str, Value], flash: bool
    ) -> tuple[Counter[str], Value]:
        """Cost of one activation of ``f`` with the known argument ``values``."""
        env = _Env(f, self.prog.locals_of(f), dict(values), flash, self.pins)
        c = self.stmt(f.node.body, env)
        rets = set(env.ret)
        return c, next(iter(rets)) if len(rets) == 1 else None

    # -- statements ---------------------------------------------------------------------
    def stmt(self, s: c_ast.Node | None, env: _Env) -> Counter[str]:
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
            if t.kind in ("ptr",) and not isinstance(v, Ptr):
                root = self._ptr(s.init, env)
                v = Ptr(root) if root else None
            if v is not None and s.name:
                env.values[s.name] = v
            return ci
        if isinstance(s, c_ast.If):
            cc, cv = self.expr(s.cond, env)
            if isinstance(cv, int):
                return cc + self.stmt(s.iftrue if cv else s.iffalse, env)
            a, b = env.copy(), env.copy()
            ct, pt = self._apart(lambda: self.stmt(s.iftrue, a))
            cf, pf = self._apart(lambda: self.stmt(s.iffalse, b))
            self.parts += pt if cycles(ct) >= cycles(cf) else pf
            env.values = _merge(a.values, b.values)
            # a branch that returns costs at most the dearer branch and the rest: the rest is
            # skipped only when both return
            env.done = a.done and b.done
            return cc + self._op("branch", env) + (ct if cycles(ct) >= cycles(cf) else cf)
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
                root = self._ptr(s.expr, env)
                v = Ptr(root) if root else v
            env.ret.append(v)
            return ce
        if isinstance(s, (c_ast.Break, c_ast.Continue, c_ast.EmptyStatement)):
            return c
        if isinstance(s, (c_ast.While, c_ast.DoWhile)):
            raise CostError(f"{env.func.name}: a while loop has no constant trip count")
        ce, _ = self.expr(s, env)
        return ce

    def _for(self, s: c_ast.For, env: _Env) -> Counter[str]:
        c = self.stmt(s.init, env) if s.init is not None else Counter()
        cond = s.cond
        if not (
            isinstance(cond, c_ast.BinaryOp)
            and cond.op in ("<", "<=")
            and isinstance(cond.left, c_ast.ID)
        ):
            raise CostError(f"{env.func.name}: loop condition {_text(cond)} is not i < N")
        var = cond.left.name
        start = env.values.get(var)
        _, bound = self.expr(cond.right, env)
        if not isinstance(start, int) or not isinstance(bound, int):
            raise CostError(
                f"{env.func.name}: the bound of the loop over {var} ({_text(cond)}) is not a "
                "constant of the generated C"
            )
        trips = max(0, bound - start + (1 if cond.op == "<=" else 0))
        for key in _assigned(s.stmt) | {var}:
            env.values.pop(key, None)
        body = self.stmt(s.stmt, env.copy())
        step = self._op("loop", env)
        for key in _assigned(s.stmt):
            env.values.pop(key, None)
        env.values[var] = bound if cond.op == "<" else bound + 1
        total = c + step
        for k, v in (body + step).items():
            total[k] += v * trips
        return total

    def _switch(self, s: c_ast.Switch, env: _Env) -> Counter[str]:
        cc, cv = self.expr(s.cond, env)
        cc += self._op("alu", env) + self._op("branch", env)
        items = list(s.stmt.block_items or [])
        costs: list[Counter[str]] = []
        case_parts: list[Counter[str]] = []
        envs: list[_Env] = []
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

            def case_body(i: int = i, e2: _Env = e2) -> Counter[str]:
                body: Counter[str] = Counter()
                for follow in items[i:]:
                    for st in follow.stmts or []:
                        if isinstance(st, c_ast.Break):
                            return body
                        body += self.stmt(st, e2)
                return body

            body, parts = self._apart(case_body)
            costs.append(body)
            case_parts.append(parts)
            envs.append(e2)
        if not costs:
            return cc
        worst = max(range(len(costs)), key=lambda i: cycles(costs[i]))
        self.parts += case_parts[worst]
        merged = envs[0].values
        for e2 in envs[1:]:
            merged = _merge(merged, e2.values)
        env.values = merged if len(envs) > 1 else envs[0].values
        return cc + costs[worst]


def _pow2(v: Value) -> bool:
    return isinstance(v, int) and v > 0 and (v & (v - 1)) == 0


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


#: ``AMB_STATE_MARK`` of the generated controller: the mark ``amb_init`` leaves in its state.
STATE_MARK = 0x5AA5C33C


def _pins(mode: str, path: str) -> dict[tuple[str, str], int]:
    """What a path fixes: the detector's verdict ``dead`` (the mode), the mode before (the
    same, or for a switch NORMAL, or FAULT_A for a switch into NORMAL), the scheduler's tick
    (0 for an update, which a switch or a recovery period may coincide with), a primed
    detector whose latched declarations are the mode before, no first period, a valid speed
    (the fallback's gain set is refreshed only in the period it comes or goes, like a mode
    switch), and but for ``recover`` and a switch into NORMAL (a recovery's end) no
    recovery."""
    code = MODE_CODES[mode]
    before = code
    if path == "switch":
        before = MODE_CODES["NORMAL"] if code != MODE_CODES["NORMAL"] else MODE_CODES["FAULT_A"]
    tick = 1 if path == "steady" else 0
    pins = {
        ("amb_step", "dead"): code,
        ("amb_step", "amb_st.mode"): before,
        ("amb_step", "amb_st.first"): 0,
        # no bearing's detector starts afresh (the period after amb_init or a recovery, whose
        # priming of a bearing is cheaper than that bearing's CUSUM and models it replaces)
        ("amb_fault_update", "f->fresh"): 0,
        # the declarations latched before the period: the mode before (amb_recover clears
        # both together)
        ("amb_fault_update", "f->dead"): before,
        ("amb_sched_update", "s->tick"): tick,
        ("amb_sched_update", "first"): 0,
        ("amb_sched_update", "leave"): 1,
        # a valid speed, as in the period before: no fallback coming or going, no resync
        ("amb_sched_update", "speed_ok"): 1,
        ("amb_sched_update", "resync"): 0,
        ("amb_sched_update", "was_fallback"): 0,
        # no period without a valid speed, before this one or in it (the fallback not in force)
        ("amb_sched_validity", "s->stale"): 0,
        ("amb_sched_update", "s->stale"): 0,
        # a state amb_init has written
        ("amb_step", "amb_st.mark"): STATE_MARK,
    }
    if path != "recover":
        # no recovery: no probe in progress and none asked, no lift-off running
        pins |= {
            ("amb_recover", "rc->probe"): 0,
            ("amb_recover", "ask"): 0,
            ("amb_probe_refs", "rc->probe"): 0,
            ("amb_lift_error", "rc->lift"): 0,
        }
    if path == "switch" and code == MODE_CODES["NORMAL"]:
        # a switch into NORMAL ends a recovery: the detector still has the fault mode before,
        # amb_recover's probe completes in it (its state left to the walk) and returns NORMAL
        del pins[("amb_step", "dead")]
        del pins[("amb_recover", "rc->probe")]
        del pins[("amb_recover", "ask")]
        pins[("amb_recover", "dead")] = before
        pins[("amb_recover", "return")] = code
    return pins


def program(files: Mapping[str, bytes]) -> tuple[Program, Placement]:
    """The parsed rendered sources and their placement by ``F28335_amb.cmd``."""
    prog = csyntax.parse(files)
    return prog, placement(files["F28335_amb.cmd"].decode("utf-8"), prog)


def isr_costs(files: Mapping[str, bytes]) -> IsrCost:
    """The whole control ISR's worst case per mode and path, from the rendered ``files``."""
    prog, place = program(files)
    isr = isr_name(prog)
    helpers: set[str] = set()
    modes = []
    for mode in MODE_CODES:
        paths = {}
        for path in PATHS:
            w = Walker(prog, place, _pins(mode, path))
            w.part_owners = (isr, "amb_step")
            f = prog.functions[isr]
            flash = place.section_kind(place.code_section(isr)) != "ram"
            ops, _ = w.function(f, {}, flash)
            ops += Counter({"isr": 1})
            helpers |= w.helpers
            parts = sorted(
                [("isr entry/exit", PRICES["isr"].cycles), *w.parts.items()], key=lambda kv: -kv[1]
            )
            paths[path] = PathCost(ops, cycles(ops), tuple(parts))
        modes.append(ModeCost(mode, paths))
    return IsrCost(isr, tuple(modes), call_graph(prog, isr), tuple(sorted(helpers)))
