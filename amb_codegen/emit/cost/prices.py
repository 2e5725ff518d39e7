"""The C28x price of every operation class the cost model counts, each with its manual.

Each :class:`Price` says how the C28x does the operation and cites SPRU430 (the CPU and
instruction set), SPRU514 (the compiler and its run-time library) or SPRS439 (the F28335's
memories and wait states). :data:`RTS_HELPER` names the run-time library helper behind each
class the C28x has no instruction for; :func:`cycles` prices an operation count.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass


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


def cycles(ops: Mapping[str, int]) -> int:
    """C28x cycles of an operation count."""
    return sum(PRICES[k].cycles * n for k, n in ops.items())
