"""Rendering: banner, C28x coding rules, determinism, the manifest's schema, atomic output."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import jinja2
import pytest
from click.testing import CliRunner

from amb_codegen import __version__, config, interface, pipeline, quantize
from amb_codegen.cli import main
from amb_codegen.emit import render
from amb_codegen.files import STAMP, write_output
from amb_codegen.summary import build_summary

#: Tokens the generated C must not contain (C28x rules: fixed-width types only, no 8-bit types,
#: no floating point).
FORBIDDEN = (
    "int",
    "long",
    "short",
    "char",
    "signed",
    "unsigned",
    "float",
    "double",
    "int8_t",
    "uint8_t",
)
#: Casts that make a product or shift wide enough on a 16-bit-int target, and their widths.
WIDE_CASTS = ("int64_t", "uint64_t", "int32_t", "uint32_t")
WIDTH = {"int64_t": 64, "uint64_t": 64, "int32_t": 32, "uint32_t": 32}
#: Tokens that make a shift count depend on the width of int or of a byte.
WIDTH_DEPENDENT = frozenset(
    "sizeof CHAR_BIT INT_MAX INT_MIN UINT_MAX LONG_MAX LONG_MIN ULONG_MAX SHRT_MAX".split()
)
#: A floating-point literal (1.5, .5, 1e3, 2.0f), not part of an identifier or hex number.
FLOAT_LITERAL = re.compile(
    r"(?<![\w.])(?:\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)[fFlL]?"
)
CTYPES = ("int16_t", "uint16_t", "int32_t", "uint32_t")
DATE_OR_TIME = re.compile(r"\b\d{4}-\d{2}-\d{2}\b|\b\d{1,2}:\d{2}:\d{2}\b")


def code_only(text: str) -> str:
    """C text without comments and string literals."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.sub(r'"(?:\\.|[^"\\])*"', '""', text)


def tokens(text: str) -> list[str]:
    return re.findall(r"[A-Za-z_]\w*|\d\w*|->|<<|>>|[^\s\w]", code_only(text))


def c_files(files: dict[str, bytes]) -> dict[str, str]:
    """The generated C sources and headers (not the copied firmware shell)."""
    return {
        n: b.decode()
        for n, b in files.items()
        if n.endswith((".c", ".h")) and n not in render.FIRMWARE
    }


def test_every_file_has_the_banner(default_build: pipeline.Run) -> None:
    cfg = default_build.cfg
    for name, text in c_files(default_build.files).items():
        head = text[:600]
        assert head.startswith(f"/*\n * {name} - "), name
        assert f"amb-codegen {__version__}" in head and cfg.digest in head, name
        assert "Generated - do not edit" in head, name
    generated = {out for _, out, _ in render.TEMPLATES} | {"manifest.json"}
    assert set(default_build.files) == generated | set(render.FIRMWARE)


def test_no_timestamps_or_paths(default_build: pipeline.Run) -> None:
    here = [str(Path.cwd()), str(Path.home()), str(Path(render.__file__).parent), "/tmp"]
    for name, data in default_build.files.items():
        text = data.decode()
        assert not DATE_OR_TIME.search(text), name
        for p in here:
            assert p not in text, (name, p)


def _operand_start(toks: list[str], k: int) -> int:
    """Index of the first token of the primary expression that ends at ``toks[k]``."""
    closing = {")": "(", "]": "["}
    j = k
    while True:
        if toks[j] in closing:
            depth, open_ = 0, closing[toks[j]]
            while True:
                if toks[j] in closing:
                    depth += 1
                elif toks[j] in ("(", "["):
                    depth -= 1
                    if depth == 0 and toks[j] == open_:
                        break
                j -= 1
            if j > 0 and re.fullmatch(r"\w+", toks[j - 1]):  # a call, sizeof or subscript
                j -= 1
        if j >= 2 and toks[j - 1] in (".", "->"):  # member access
            j -= 2
            continue
        return j


def _shift_count(toks: list[str], k: int) -> list[str]:
    """The tokens of the right operand of the shift at ``toks[k]``."""
    depth, j = 0, k + 1
    while j < len(toks):
        t = toks[j]
        if t in ("(", "["):
            depth += 1
        elif t in (")", "]"):
            if depth == 0:
                break
            depth -= 1
        elif depth == 0 and t in (";", ",", "?", ":", "&", "|", "^", "+", "-", "<", ">", "="):
            break
        j += 1
    return toks[k + 1 : j]


def shift_violations(toks: list[str]) -> list[str]:
    """Shifts whose count depends on the width of int (sizeof, CHAR_BIT, INT_MAX, ...) or
    reaches the width of the cast type of the shifted operand."""
    bad = []
    for k, t in enumerate(toks):
        if t not in ("<<", ">>"):
            continue
        count = _shift_count(toks, k)
        if WIDTH_DEPENDENT.intersection(count):
            bad.append("width-dependent shift count: " + " ".join(toks[k : k + 1 + len(count)]))
            continue
        j = _operand_start(toks, k - 1)
        cast = toks[j - 2] if j >= 3 and toks[j - 3] == "(" and toks[j - 1] == ")" else ""
        lit = count[0].rstrip("uUlL") if len(count) == 1 else ""
        if cast in WIDTH and lit.isdigit() and int(lit) >= WIDTH[cast]:
            bad.append(f"shift by {lit} of a {cast}")
    return bad


def rule_violations(text: str) -> list[str]:
    """Forbidden type tokens, floating-point literals, width-dependent shifts, and products
    or left shifts without a wide cast before them."""
    toks = tokens(text)
    bad = [f"token {t}" for t in toks if t in FORBIDDEN]
    bad += [f"floating-point literal {m.group(0)}" for m in FLOAT_LITERAL.finditer(code_only(text))]
    bad += shift_violations(toks)
    for k, t in enumerate(toks):
        if t not in ("<<", "*") or (t == "*" and not _is_product(toks, k)):
            continue
        j = _operand_start(toks, k - 1)
        cast = toks[j - 3 : j] in [["(", c, ")"] for c in WIDE_CASTS]
        # the right operand of a product may carry the cast; sizeof(...) * CHAR_BIT is size_t
        other = t == "*" and (toks[k + 1 : k + 3] == ["(", "int64_t"] or toks[j] == "sizeof")
        if not (cast or other):
            bad.append(f"{t} without a cast: " + " ".join(toks[max(0, j - 3) : k + 3]))
    return bad


def _is_product(toks: list[str], k: int) -> bool:
    """``*`` at ``toks[k]`` is a multiplication (not a pointer declaration or dereference)."""
    prev = toks[k - 1]
    if prev in CTYPES or prev.endswith("_t") or prev in ("const", "(", ",", "=", "return"):
        return False
    if k >= 2 and toks[k - 2] in ("struct", "union", "enum"):  # struct TAG *p
        return False
    if prev == ")" and toks[k - 3] == "(" and toks[k - 2].endswith("_t"):  # (int64_t)*p
        return False
    return prev in (")", "]") or re.fullmatch(r"\w+", prev) is not None


def test_rule_check_finds_violations() -> None:
    assert rule_violations("int16_t f(int16_t a, int16_t b) { return (int32_t)a + a * b; }")
    assert rule_violations("long x; x = y;") == ["token long"]
    assert rule_violations("x = (int16_t)1 << 20;")
    assert rule_violations("x = (int64_t)a[0] + g[1] * v[1];")
    assert rule_violations("x = (a + b) * c;")
    good = (
        "x = (int64_t)g[0] * v[0] + (int64_t)s->t * k; y = (int64_t)1 << n; const int32_t *p;"
        " z = ((int64_t)a - b) * (int64_t)c; n = sizeof(int16_t) * CHAR_BIT; w = (int64_t)*q;"
    )
    assert rule_violations(good) == []
    assert rule_violations("x = y * 0.5f;") and rule_violations("x = 1e3;")
    assert rule_violations("x = (int32_t)1 << (sizeof(int16_t) * CHAR_BIT);")
    assert rule_violations("x = (uint32_t)c << 32;") == ["shift by 32 of a uint32_t"]
    assert rule_violations("x = (int64_t)a >> (INT_MAX - 1);")
    assert rule_violations("volatile struct EPWM_REGS *p; x = 0x1E5u; y = (int64_t)1 << 62;") == []


@pytest.mark.parametrize("which", ["default", "interpolating", "notch"])
def test_c28x_rules(
    default_build: pipeline.Run,
    interpolating_build: tuple[config.Config, dict[str, bytes], quantize.Quantized],
    which: str,
    request: pytest.FixtureRequest,
) -> None:
    """Every generated file (both scheduler templates, and with the notch: the default with
    unbalance rejection, ``tests/conftest.py::notch_build``) keeps the mechanical rules."""
    files = default_build.files if which == "default" else interpolating_build[1]
    if which == "notch":
        files = request.getfixturevalue("notch_build").files
    shifts_right = []
    for name, text in c_files(files).items():
        assert rule_violations(text) == [], name
        toks = tokens(text)
        shifts_right += [(name, toks[k - 1]) for k, t in enumerate(toks) if t == ">>"]
    # the arithmetic right shifts of a signed value are the helpers' (amb_asr32, amb_asr64)
    assert shifts_right == [("amb_fixed.h", "x")] * 2


def test_manifest_matches_the_contract(default_build: pipeline.Run) -> None:
    m = json.loads(default_build.files["manifest.json"])
    assert m["include_dirs"] == ["."]
    assert m["sources"][0] == "amb_controller.c"
    # only the portable controller: not the firmware shell copied beside it
    assert set(m["sources"]) == set(c_files(default_build.files)) - {
        n for n in default_build.files if n.endswith(".h")
    }
    assert not set(m["sources"]) & set(render.FIRMWARE)
    assert m["firmware"]["files"] == sorted(render.FIRMWARE)
    assert m["modes"] == {"NORMAL": 0, "FAULT_A": 1, "FAULT_B": 2, "OFF": 3}
    assert m["flags"]["SPEED_RANGE"] == 1
    masks = list(m["flags"].values())
    assert len(set(masks)) == len(masks) and all(v & (v - 1) == 0 for v in masks)
    assert m["api_version"] == interface.API_VERSION == 1
    header = default_build.files["amb_controller.h"].decode()
    for struct, fields in m["structs"].items():
        body = re.search(r"typedef struct \{([^{}]*)\} " + struct + ";", header)
        assert body is not None, struct
        declared = re.findall(r"(\w+) (\w+)(?:\[(\d+)\])?;", code_only(body.group(1)))
        listed = [(f["ctype"], f["name"], f["count"]) for f in fields]
        assert listed == [(t, n, int(c or 1)) for t, n, c in declared], struct
        for f in fields:
            assert f["ctype"] in CTYPES
            if "scale" in f:
                assert f["offset"] == 0 and f["scale"] > 0 and f["unit"]
    by_name = {f["name"]: f for f in m["structs"]["amb_input_t"]}
    assert by_name["pos"]["scale"] == 1e-9 and by_name["pos"]["unit"] == "m"
    assert by_name["omega"]["scale"] == 1e-3 and by_name["cur"]["scale"] == 1e-6
    assert "#define AMB_API_VERSION 1u" in header


def test_two_builds_are_byte_identical(default_build: pipeline.Run, tmp_path: Path) -> None:
    """A second build in a fresh process, another hash seed and another folder."""
    out = tmp_path / "again" / "amb"
    env = dict(os.environ, PYTHONHASHSEED="12345")
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(__file__).resolve().parents[1]), env.get("PYTHONPATH", "")]
    )
    subprocess.run(
        [sys.executable, "-m", "amb_codegen", "build", "-o", str(out)],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    again = {p.name: p.read_bytes() for p in out.iterdir() if p.name != STAMP}
    assert again == default_build.files


def test_build_prints_the_summary(default_build: pipeline.Run) -> None:
    text = build_summary(default_build)
    for needle in ("NORMAL", "FAULT_A", "FAULT_B", "OFF", "Q10", "words", "cycles", "touchdown"):
        assert needle in text, needle


@pytest.mark.slow
def test_rejected_build_leaves_the_previous_output(
    default_build: pipeline.Run, tmp_path: Path, shared_runs: None
) -> None:
    out = tmp_path / "amb"
    write_output(out, {"stale.txt": b"from an older build"}, "build")
    # a successful build replaces the earlier build's files by exactly its own
    runner = CliRunner()
    res = runner.invoke(main, ["build", "-o", str(out)])
    assert res.exit_code == 0, res.output
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {k: v for k, v in before.items() if k != STAMP} == default_build.files
    # a configuration whose detection is slower than the touchdown budget is refused
    slow = tmp_path / "slow.toml"
    slow.write_text(
        config.default_text().replace("residual_min_periods = 3", "residual_min_periods = 300")
    )
    res = runner.invoke(main, ["build", str(slow), "-o", str(out)])
    assert res.exit_code == 1
    assert res.stderr.startswith(f"error: {slow}: design rejected: ")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["amb", "slow.toml"]


@pytest.mark.parametrize("name", ["fault_A", "x-y", "int", "2nd"])
def test_naming_filters(name: str) -> None:
    ident = render.c_ident(name)
    assert re.fullmatch(r"[a-z_][a-z0-9_]*", ident) and ident not in ("int",)
    assert render.c_macro(name, "AMB_") == "AMB_" + re.sub(r"[^0-9A-Z_]", "_", name.upper())


#: A Jinja tag's code: ``{{ ... }}`` or ``{% ... %}``.
JINJA_TAG = re.compile(r"{{(.*?)}}|{%(.*?)%}", re.S)
#: A string literal inside a tag (its text is layout).
JINJA_STRING = re.compile(r'"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])*\'')
#: What computes inside a tag: arithmetic, comparison, indexing, counting, string surgery.
JINJA_COMPUTES = re.compile(
    r"[-+*/%<>\[]|==|!=|\brange\b|\bloop\.(?:index|revindex|length)"
    r"|\|\s*(?:length|count|sum|selectattr|rejectattr|select|reject|map|first|last|max|min)\b"
    r"|\.(?:rstrip|lstrip|split|count|index)\("
)
#: The most lines of one template (a longer one is split by job into included parts).
TEMPLATE_LINES_MAX = 300


def test_templates_lay_out_only() -> None:
    """Every index, count and arithmetic is computed in Python: no template tag computes, and
    no template is longer than TEMPLATE_LINES_MAX lines."""
    loader = render.environment().loader
    assert isinstance(loader, jinja2.FileSystemLoader)
    folder = Path(loader.searchpath[0])
    templates = sorted(folder.glob("*.j2"))
    assert {t for t, _, _ in render.TEMPLATES} <= {p.name for p in templates}
    computing = []
    for p in templates:
        text = p.read_text(encoding="utf-8")
        assert text.count("\n") <= TEMPLATE_LINES_MAX, p.name
        for m in JINJA_TAG.finditer(text):
            code = JINJA_STRING.sub('""', (m.group(1) or m.group(2)).strip("-+ \n"))
            if JINJA_COMPUTES.search(code):
                computing.append(f"{p.name}: {code}")
    assert computing == []
