"""Rendering: banner, C28x coding rules, determinism, the manifest's schema, atomic output."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from amb_codegen import __version__, capi, pipeline, render
from amb_codegen.cli import main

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
#: Casts that make a product or shift wide enough on a 16-bit-int target.
WIDE_CASTS = ("int64_t", "int32_t", "uint32_t")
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
    return {n: b.decode() for n, b in files.items() if n.endswith((".c", ".h"))}


def test_every_file_has_the_banner(default_build: pipeline.BuildRun) -> None:
    cfg = default_build.run.cfg
    for name, text in c_files(default_build.files).items():
        head = text[:600]
        assert head.startswith(f"/*\n * {name} - "), name
        assert f"amb-codegen {__version__}" in head and cfg.digest in head, name
        assert "Generated - do not edit" in head, name
    assert set(default_build.files) == {out for _, out, _ in render.TEMPLATES} | {"manifest.json"}


def test_no_timestamps_or_paths(default_build: pipeline.BuildRun) -> None:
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


def rule_violations(text: str) -> list[str]:
    """Forbidden type tokens, and products or left shifts without a wide cast before them."""
    toks = tokens(text)
    bad = [f"token {t}" for t in toks if t in FORBIDDEN]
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


def test_c28x_rules(default_build: pipeline.BuildRun) -> None:
    shifts_right = []
    for name, text in c_files(default_build.files).items():
        assert rule_violations(text) == [], name
        toks = tokens(text)
        shifts_right += [(name, toks[k - 1]) for k, t in enumerate(toks) if t == ">>"]
    # the one arithmetic right shift of a signed value is the helper's
    assert shifts_right == [("amb_fixed.h", "x")]


def test_manifest_matches_the_contract(default_build: pipeline.BuildRun) -> None:
    m = json.loads(default_build.files["manifest.json"])
    assert m["include_dirs"] == ["."]
    assert m["sources"][0] == "amb_controller.c"
    assert set(m["sources"]) == {n for n in default_build.files if n.endswith(".c")}
    assert m["modes"] == {"NORMAL": 0, "FAULT_A": 1, "FAULT_B": 2, "OFF": 3}
    assert m["flags"]["SPEED_RANGE"] == 1
    masks = list(m["flags"].values())
    assert len(set(masks)) == len(masks) and all(v & (v - 1) == 0 for v in masks)
    assert m["api_version"] == capi.API_VERSION == 1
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


def test_two_builds_are_byte_identical(default_build: pipeline.BuildRun, tmp_path: Path) -> None:
    """A second build in a fresh process, another hash seed and another folder."""
    out = tmp_path / "again" / "amb"
    env = dict(os.environ, PYTHONHASHSEED="12345")
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(render.__file__).parents[1]), env.get("PYTHONPATH", "")]
    )
    subprocess.run(
        [sys.executable, "-m", "amb_codegen", "build", "-o", str(out)],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    again = {p.name: p.read_bytes() for p in out.iterdir()}
    assert again == default_build.files


def test_build_prints_the_summary(default_build: pipeline.BuildRun) -> None:
    text = default_build.summary
    for needle in ("NORMAL", "FAULT_A", "FAULT_B", "OFF", "Q10", "words", "cycles", "touchdown"):
        assert needle in text, needle


def test_rejected_build_leaves_the_previous_output(
    default_build: pipeline.BuildRun, tmp_path: Path
) -> None:
    out = tmp_path / "amb"
    out.mkdir()
    (out / "stale.txt").write_text("from an older build")
    # a successful build replaces the folder by exactly its files
    runner = CliRunner()
    res = runner.invoke(main, ["build", "-o", str(out)])
    assert res.exit_code == 0, res.output
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert before == default_build.files
    # a configuration whose detection is slower than the touchdown budget is refused
    slow = tmp_path / "slow.toml"
    slow.write_text(
        Path(render.__file__)
        .with_name("default.toml")
        .read_text()
        .replace("residual_periods = 20", "residual_periods = 2000")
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
