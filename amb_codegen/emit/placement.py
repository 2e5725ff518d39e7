"""Where the firmware's code and data run on the F28335: the linker command file, read.

:func:`placement` reads ``F28335_amb.cmd`` (its ``MEMORY`` and ``SECTIONS``) and the
``#pragma CODE_SECTION`` / ``DATA_SECTION`` of the parsed sources, and answers, for a
function, an object or a run-time library object, the memory it *runs* in and that memory's
wait states at 150 MHz (:data:`WAIT_STATES`). The cost model
(:mod:`amb_codegen.emit.cost`) prices every access with them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from amb_codegen.emit.csyntax import Program

#: Address ranges of the F28335's memories (SPRS439, memory map; 16-bit words): kind, first,
#: last. SARAM M0/M1 and L0..L7 are zero-wait; the flash needs FBANKWAIT's 5 random/paged
#: wait states at 150 MHz (SPRS439, flash timing; main.c sets them), the OTP 8.
MEMORY_KINDS: tuple[tuple[str, int, int], ...] = (
    ("ram", 0x000000, 0x0007FF),
    ("ram", 0x008000, 0x00FFFF),
    ("flash", 0x300000, 0x33FFFF),
    ("otp", 0x380000, 0x3807FF),
)
#: Wait states of one read per memory kind at 150 MHz. "periph": the peripheral frames
#: (ePWM, GPIO, ADC, SCI, PIE registers), charged two wait states each, the most SPRS439 gives
#: for a CPU read of peripheral frames 1 and 2; its writes there are 0-wait (:data:`WRITE_WAITS`).
WAIT_STATES: dict[str, int] = {"ram": 0, "flash": 5, "otp": 8, "periph": 2}
#: Wait states of one CPU write, where they differ from a read's (SPRS439's wait-state table:
#: peripheral frames 0-2 take writes with 0 wait states).
WRITE_WAITS: dict[str, int] = {"periph": 0}

#: The run-time library objects (rts2800_fpu32.lib) that hold each helper cl2000 calls for an
#: operation the C28x has no instruction for (SPRU514, "run-time-support arithmetic").
RTS_OBJECTS: dict[str, str] = {
    "LL$$CMP": "ll_cmp28",
    "ULL$$CMP": "ll_cmp28",
    "LL$$MPY": "ll_mpy28",
    "LL$$AND": "ll_aox28",
    "LL$$OR": "ll_aox28",
    "LL$$XOR": "ll_aox28",
    "LL$$DIV": "ll_div28",
    "LL$$MOD": "ll_div28",
    "ULL$$DIV": "ll_div28",
    "L$$DIV": "l_div",
    "UL$$DIV": "l_div",
}

_MEMORY = re.compile(r"^\s*(\w+)\s*:\s*origin\s*=\s*(0x[0-9A-Fa-f]+)", re.M)
_SECTION = re.compile(r"^\s*([.\w]+)\s*:\s*(.*?)(?=^\s*[.\w]+\s*:|\Z)", re.M | re.S)
_RUN = re.compile(r"(?:RUN\s*=|>)\s*(\w+)")
_LIB = re.compile(r"\.lib<([^>]*)>\s*\(\s*\.text\s*\)")


def _strip_comments(text: str) -> str:
    return re.sub(r"/\*.*?\*/", "", text, flags=re.S)


@dataclass(frozen=True)
class Placement:
    """The run memory of every section, function and object of one build."""

    #: memory name -> kind ("ram", "flash", "otp")
    memories: dict[str, str]
    #: output section -> the memory it runs in
    sections: dict[str, str]
    #: run-time library object (member name prefix) -> the output section it is placed in
    rts: dict[str, str]
    #: symbol -> section of its CODE_SECTION / DATA_SECTION pragma
    pragmas: dict[str, str]

    def section_kind(self, section: str) -> str:
        """Kind of the memory ``section`` runs in ("flash" when the file does not place it)."""
        mem = self.sections.get(section)
        return self.memories.get(mem, "flash") if mem is not None else "flash"

    def code_section(self, func: str) -> str:
        """The section a function's code is in (``.text`` without a CODE_SECTION)."""
        return self.pragmas.get(func, ".text")

    def data_section(self, obj: str, const: bool) -> str:
        """The section of a file-scope object: its DATA_SECTION, else ``.econst`` for a const
        and ``.ebss`` otherwise (SPRU514, sections of the large memory model)."""
        return self.pragmas.get(obj, ".econst" if const else ".ebss")

    def rts_kind(self, helper: str) -> str:
        """Kind of the memory the run-time library helper ``helper`` runs in."""
        obj = RTS_OBJECTS.get(helper, "")
        return self.section_kind(self.rts.get(obj, ".text"))


def placement(cmd: str, prog: Program) -> Placement:
    """The placement of ``prog`` by the linker command file text ``cmd``."""
    text = _strip_comments(cmd)
    mem_block = text[text.index("MEMORY") : text.index("SECTIONS")]
    memories: dict[str, str] = {}
    for name, origin in _MEMORY.findall(mem_block):
        addr = int(origin, 16)
        kind = next((k for k, lo, hi in MEMORY_KINDS if lo <= addr <= hi), "flash")
        memories[name] = kind
    sec_block = text[text.index("SECTIONS") :]
    sec_block = sec_block[sec_block.index("{") + 1 : sec_block.rindex("}")]
    sections: dict[str, str] = {}
    rts: dict[str, str] = {}
    for name, body in _SECTION.findall(sec_block):
        run = _RUN.findall(body)
        if run:
            sections[name] = run[-1]
        for members in _LIB.findall(body):
            for m in members.split(","):
                rts[m.strip().rstrip("*").split(".")[0]] = name
    pragmas = {sym: sec for kind, sym, sec in prog.pragmas if kind.endswith("_SECTION")}
    return Placement(memories, sections, rts, pragmas)
