"""The rendered sources preprocessed for the C28x and parsed, each file once.

:func:`preprocess` runs the C preprocessor on a ``.c`` file with ``__TMS320C28XX__`` defined,
so the ``#pragma CODE_SECTION`` / ``DATA_SECTION`` lines are kept, against the tiny headers of
:data:`FAKE_HEADERS` (the integer types of the C28x: ``int`` 16 bit, ``long`` 32, ``long long``
64, SPRU514 "data types"; the register files of TI's ``DSP2833x_Device.h`` reduced to what
parsing needs). :func:`parse_units` parses every ``.c`` file into its pycparser tree.

A header is included by many files (``amb_fixed.h`` by seven, ``stdint.h`` by all nine), and
parsing a file on its own parses its headers again each time. :func:`parse_units` parses the
files in one pass instead: each file's preprocessed text is cut at its ``#include`` boundaries
(the preprocessor's line markers that enter and leave a file), and a piece that an earlier file
already had, to the byte and so at the same line of the same header, is not parsed again: its
declarations are the earlier parse's. Each file's tree has the declarations a parse of it alone
gives, in its order (the pieces are marked apart by a ``#pragma`` between them). A typedef name
one file declares is a type for the files parsed after it too; where that could change how a
piece parses (a piece names a type name declared in another file and not in its own before it,
or one its own file declares that its first parse did not know), or a piece is not at file
scope, every file is parsed on its own.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from collections import Counter
from collections.abc import Iterator, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from pycparser import c_ast, c_parser

from amb_codegen import threads
from amb_codegen.errors import ConfigError

#: The headers the preprocessor reads instead of the host's: the C28x integer types and the
#: few names of TI's device header the shell uses outside its register files.
FAKE_HEADERS: dict[str, str] = {
    "stdint.h": """
typedef signed int int16_t; typedef unsigned int uint16_t;
typedef signed long int32_t; typedef unsigned long uint32_t;
typedef signed long long int64_t; typedef unsigned long long uint64_t;
#define INT16_MAX 0x7FFF
#define UINT16_MAX 0xFFFFu
#define INT32_MAX 0x7FFFFFFF
#define INT32_MIN (-INT32_MAX - 1)
#define INT64_MAX 0x7FFFFFFFFFFFFFFF
#define INT32_C(x) ((int32_t)(x##L))
#define INT64_C(x) ((int64_t)(x##LL))
#define UINT32_C(x) ((uint32_t)(x##UL))
""",
    "stddef.h": "typedef unsigned long size_t;\n#define NULL ((void *)0)\n",
    "string.h": '#include "stddef.h"\nvoid *memcpy(void *d, const void *s, size_t n);\n',
    "limits.h": "#define CHAR_BIT 16\n",
    "DSP2833x_Device.h": """
#include <stdint.h>
#define interrupt
#define cregister
typedef int16_t int16; typedef int32_t int32; typedef int64_t int64;
typedef uint16_t Uint16; typedef uint32_t Uint32; typedef uint64_t Uint64;
extern volatile unsigned int IFR;
extern volatile unsigned int IER;
#define EALLOW __asm(" EALLOW")
#define EDIS __asm(" EDIS")
#define DINT __asm(" setc INTM")
#define EINT __asm(" clrc INTM")
#define ERTM __asm(" clrc DBGM")
#define ESTOP0 __asm(" ESTOP0")
#define M_INT1 0x0001
#define PIEACK_GROUP1 0x0001
""",
}


def preprocess(files: Mapping[str, bytes], name: str) -> str:
    """``name`` preprocessed for the C28x (``__TMS320C28XX__``) against :data:`FAKE_HEADERS`.

    Raises
    ------
    ConfigError
        No C preprocessor (``cpp``) is installed.
    """
    return preprocess_all(files, [name])[name]


def preprocess_all(files: Mapping[str, bytes], names: list[str]) -> dict[str, str]:
    """Each file of ``names`` preprocessed as :func:`preprocess` does, from one folder of
    ``files`` (the preprocessor runs on :func:`amb_codegen.threads.cores` files at a time).

    Raises
    ------
    ConfigError
        No C preprocessor (``cpp``) is installed.
    """
    if not names:
        return {}
    cpp = shutil.which("cpp")
    if cpp is None:
        raise ConfigError(names[0], "", "counting the ISR's cost needs the C preprocessor cpp")
    with tempfile.TemporaryDirectory(prefix="amb-cost-") as tmp:
        root = Path(tmp)
        (root / "fake").mkdir()
        for fname, text in FAKE_HEADERS.items():
            (root / "fake" / fname).write_text(text, encoding="utf-8")
        for fname, data in files.items():
            if fname.endswith((".c", ".h")):
                (root / fname).write_bytes(data)

        def run(name: str) -> str:
            done = subprocess.run(
                [
                    cpp,
                    "-std=c99",
                    "-undef",
                    "-nostdinc",
                    "-D__TMS320C28XX__",
                    "-I",
                    str(root / "fake"),
                    "-I",
                    str(root),
                    str(root / name),
                ],
                check=True,
                capture_output=True,
                text=True,
            )
            return done.stdout.replace(str(root / "fake") + "/", "").replace(str(root) + "/", "")

        with ThreadPoolExecutor(max_workers=min(len(names), threads.cores()) or 1) as pool:
            return dict(zip(names, pool.map(run, names), strict=True))


def parse_units(files: Mapping[str, bytes]) -> dict[str, c_ast.FileAST]:
    """Every ``.c`` file of ``files`` (by name, in sorted order) preprocessed and parsed, each
    header's piece once where that parses alike (module docstring)."""
    names = sorted(n for n in files if n.endswith(".c"))
    if not names:
        return {}
    texts = preprocess_all(files, names)
    try:
        trees = _parse_once(texts)
    except (_Apart, c_parser.ParseError):
        # parsed on its own, a file that does not parse raises here
        trees = {}
    return {
        n: trees[n] if n in trees else c_parser.CParser().parse(t, filename=n)
        for n, t in texts.items()
    }


class _Apart(Exception):
    """The files' pieces may not parse alike in one pass: parse each file on its own."""


#: A line marker of the preprocessor that enters (flag 1) or returns to (flag 2) a file.
_INCLUDE_MARK = re.compile(r'# \d+ "[^"]*"(?: \d+)*? [12](?: \d+)*$')
_MARK = re.compile(r'^# \d+ "[^"]*".*$', re.M)
_LEAD = re.compile(r'# (\d+) "([^"]*)"[ \d]*\n')
_WORD = re.compile(r"[A-Za-z_]\w*")
#: The pragma that marks the pieces apart in the one pass.
_PIECE = "amb_codegen_piece"


def _pieces(text: str) -> Iterator[str]:
    """``text`` cut before every line marker that enters or returns to a file."""
    start = 0
    lines = text.splitlines(keepends=True)
    at = 0
    for line in lines:
        if at > start and _INCLUDE_MARK.match(line.rstrip("\n")):
            yield text[start:at]
            start = at
        at += len(line)
    yield text[start:]


def _where(piece: str) -> str:
    """``piece`` from its first line of code: the file and line it starts at (by the last
    leading line marker and the blank lines after it), then the rest. Two pieces alike so
    parse to the same declarations at the same lines (a header after its includes, which an
    earlier file's include guards may have left out)."""
    body = piece
    file, line = "", 0
    while True:
        m = _LEAD.match(body)
        if m is None:
            break
        file, line = m.group(2), int(m.group(1))
        body = body[m.end() :]
    code = body.lstrip("\n")
    return f'# {line + len(body) - len(code)} "{file}"\n{code}' if file else piece


def _parse_once(texts: Mapping[str, str]) -> dict[str, c_ast.FileAST]:
    """The files of ``texts`` parsed in one pass, each piece once, but for those that may not
    parse alike so (raises :class:`_Apart` if a piece is not at file scope)."""
    pieces: list[str] = []
    known: dict[str, int] = {}
    order: dict[str, list[int]] = {}
    for name, text in texts.items():
        ks = order[name] = []
        for piece in _pieces(text):
            key = _where(piece)
            k = known.get(key)
            if k is None:
                k = known[key] = len(pieces)
                pieces.append(piece)
            ks.append(k)
    ast = c_parser.CParser().parse(
        "".join(f"#pragma {_PIECE} {k}\n{p}" for k, p in enumerate(pieces)), filename="<units>"
    )
    decls: list[list[c_ast.Node]] = []
    for ext in ast.ext:
        if isinstance(ext, c_ast.Pragma) and ext.string.startswith(_PIECE + " "):
            if ext.string != f"{_PIECE} {len(decls)}":
                raise _Apart
            decls.append([])
        elif decls:
            decls[-1].append(ext)
        else:
            raise _Apart
    if len(decls) != len(pieces):
        raise _Apart  # a piece is not at file scope (an include inside a declaration)
    apart = _typed_otherwise(pieces, decls, order)
    return {
        n: c_ast.FileAST([d for k in ks for d in decls[k]])
        for n, ks in order.items()
        if n not in apart
    }


def _typed_otherwise(
    pieces: list[str], decls: list[list[c_ast.Node]], order: Mapping[str, list[int]]
) -> set[str]:
    """The files a piece of which may parse otherwise in the file alone: it names a typedef
    name that its one-pass parse knew and the file does not (before it), or the other way
    round; but for a name the piece itself declares by a typedef and names nowhere else (a
    header without an include guard, included twice: a typedef declared again parses
    alike)."""
    types = [{d.name for d in ds if isinstance(d, c_ast.Typedef)} for ds in decls]
    parsed_with: list[set[str]] = []
    seen: set[str] = set()
    for t in types:
        parsed_with.append(set(seen))
        seen |= t
    words: dict[int, Counter[str]] = {}
    out: set[str] = set()
    for name, ks in order.items():
        own: set[str] = set()
        for k in ks:
            differ = parsed_with[k] ^ own
            if differ:
                if k not in words:
                    words[k] = Counter(_WORD.findall(_MARK.sub("", pieces[k])))
                if any(words[k][n] > (1 if n in types[k] else 0) for n in differ):
                    out.add(name)
                    break
            own |= types[k]
    return out
