"""The generated C under the target's integer widths, without running it.

- clang ``--target=msp430`` and ``--target=avr`` (int 16, long 32, long long 64, as on C28x) with
  the strict warning set and ``-Werror``, C99 and C11; in C11 the header's ``_Static_assert``s
  and ``tests/c/target_widths.c`` check the widths the code relies on.
- cppcheck (warning, portability) with a C28x platform file (char_bit 16; sizeof int 1, long 2,
  long long 4) and the C28x's ``stdint.h`` on every generated file and the firmware shell.

The running proof on a 16-bit-int machine is ``test_c_avr.py``.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from amb_codegen.emit import render
from tests import cbuild, tools

HERE = Path(__file__).resolve().parent
WIDTHS = HERE / "c" / "target_widths.c"
PLATFORM = HERE / "c28x" / "c28x_platform.xml"
C28X_LIBC = HERE / "c28x" / "cppcheck"
STUBS = HERE / "c28x"
TARGETS = {"msp430": ["--target=msp430"], "avr": ["--target=avr", "-mmcu=atmega1284p"]}


def clang_target(
    b: cbuild.CBuild, target: str, std: str, extra: list[str]
) -> subprocess.CompletedProcess[str]:
    flags = [a if a != "-std=c99" else f"-std={std}" for a in cbuild.STRICT]
    incs = [f"-I{b.out_dir / d}" for d in b.manifest["include_dirs"]]
    srcs = [str(b.out_dir / s) for s in b.manifest["sources"]]
    cmd = [tools.tool("clang"), *TARGETS[target], "-ffreestanding", "-fsyntax-only", *flags]
    return subprocess.run([*cmd, *incs, *srcs, *extra], capture_output=True, text=True, check=False)


@pytest.fixture(params=["default", "interpolating", "notch"])
def variant(request: pytest.FixtureRequest) -> cbuild.CBuild:
    """The default, the other scheduler, and the default with unbalance rejection (the
    notch's C: ``tests/conftest.py::notch_c``)."""
    name = {"default": "default_c", "interpolating": "interpolating", "notch": "notch_c"}
    c: cbuild.CBuild = request.getfixturevalue(name[request.param])
    return c


@pytest.mark.parametrize("target", sorted(TARGETS))
@pytest.mark.parametrize("std", ["c99", "c11"])
def test_sixteen_bit_int_targets(variant: cbuild.CBuild, target: str, std: str) -> None:
    extra = [str(WIDTHS)] if std == "c11" else []
    res = clang_target(variant, target, std, extra)
    assert (res.returncode, res.stderr) == (0, "")


def test_width_asserts_are_live(default_c: cbuild.CBuild) -> None:
    """The same asserts fail where int is 32 bit (the host), so they do check something."""
    incs = [f"-I{default_c.out_dir}"]
    res = subprocess.run(
        [cbuild.require("clang"), "-std=c11", "-fsyntax-only", *incs, str(WIDTHS)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode != 0 and "int is 16 bit" in res.stderr


def cppcheck(
    files: list[Path], includes: list[Path], platform: str
) -> subprocess.CompletedProcess[str]:
    cmd = [tools.tool("cppcheck"), f"--platform={platform}", "--enable=warning,portability"]
    cmd += ["--std=c99", "--error-exitcode=1", "--quiet", f"-I{C28X_LIBC}"]
    cmd += [f"-I{p}" for p in includes]
    return subprocess.run([*cmd, *map(str, files)], capture_output=True, text=True, check=False)


def test_cppcheck_clean_on_every_generated_file(variant: cbuild.CBuild) -> None:
    out = variant.out_dir
    generated = sorted(
        out / n
        for n in variant.manifest["sources"] + [p.name for p in out.glob("amb_*.h")]
        if n not in render.FIRMWARE
    )
    assert {p.name for p in generated} >= {"amb_controller.c", "amb_controller.h", "amb_board.h"}
    res = cppcheck(generated, [out], str(PLATFORM))
    assert (res.returncode, res.stderr) == (0, "")


def test_cppcheck_clean_on_the_shell(default_c: cbuild.CBuild) -> None:
    out = default_c.out_dir
    shell = [out / n for n in sorted(render.FIRMWARE) if n.endswith(".c")]
    res = cppcheck(shell, [STUBS, out], str(PLATFORM))
    assert (res.returncode, res.stderr) == (0, "")


def test_cppcheck_platform_catches_sixteen_bit_overflow(tmp_path: Path) -> None:
    """What the platform file is for: 1 << 20 and 300 * 300 overflow a 16-bit int."""
    bad = tmp_path / "bad.c"
    bad.write_text(
        "#include <stdint.h>\nint32_t f(void);\n"
        "int32_t f(void)\n{\n    int32_t x = 1 << 20;\n    int32_t y = 300 * 300;\n"
        "    return x + y;\n}\n"
    )
    res = cppcheck([bad], [], str(PLATFORM))
    assert res.returncode == 1
    assert "shiftTooManyBits" in res.stderr or "integerOverflow" in res.stderr
    assert "300*300" in res.stderr.replace(" ", "")
    assert cppcheck([bad], [], "unix64").returncode == 0


#: The MISRA C:2012 rules the README says the generated C and the shell keep, as far as
#: cppcheck's MISRA addon checks them: essential types (10.1-10.8) and shift counts (12.2).
MISRA_KEPT = re.compile(r"^(?:10\.[1-8]|12\.2)$")
MISRA_LINE = re.compile(r"^(?P<file>[^:\s]+):(?P<line>\d+):\d+: .*\[misra-c2012-(?P<rule>[\d.]+)\]")


def misra(files: list[Path], includes: list[Path]) -> set[tuple[str, str, str]]:
    """(file, rule, source line) of every kept-rule finding of cppcheck's MISRA addon."""
    cmd = [tools.tool("cppcheck"), "--addon=misra", f"--platform={PLATFORM}", "--std=c99"]
    cmd += ["--quiet", f"-I{C28X_LIBC}", *[f"-I{p}" for p in includes], *map(str, files)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert "Failed to execute addon" not in res.stderr, res.stderr
    found = set()
    lines = res.stderr.splitlines()
    for k, line in enumerate(lines):
        m = MISRA_LINE.match(line)
        if m and MISRA_KEPT.match(m.group("rule")) and C28X_LIBC.name not in m.group("file"):
            found.add((Path(m.group("file")).name, m.group("rule"), lines[k + 1].strip()))
    return found


@pytest.mark.slow
def test_misra_essential_types_and_shifts(variant: cbuild.CBuild) -> None:
    """Only the documented deviation: the one arithmetic right shift of a signed value (10.1)."""
    out = variant.out_dir
    srcs = [out / s for s in variant.manifest["sources"]]
    assert misra(srcs, [out]) == {("amb_fixed.h", "10.1", "return x >> n;")}


@pytest.mark.slow
def test_misra_essential_types_and_shifts_in_the_shell(default_c: cbuild.CBuild) -> None:
    out = default_c.out_dir
    shell = [out / n for n in sorted(render.FIRMWARE) if n.endswith(".c")]
    # the same deviation, in the shell's shifts and in amb_fixed.h (its min/max, which the
    # shell's reference conversion uses, share the header with the controller's shifts)
    assert misra(shell, [STUBS, out]) == {
        ("amb_hal.h", "10.1", "return x >> n;"),
        ("amb_fixed.h", "10.1", "return x >> n;"),
    }


def test_misra_check_finds_a_violation(tmp_path: Path) -> None:
    bad = tmp_path / "bad.c"
    bad.write_text(
        "#include <stdint.h>\nuint16_t f(int32_t a, int32_t b);\n"
        "uint16_t f(int32_t a, int32_t b)\n{\n    return (uint16_t)(a < b);\n}\n"
    )
    assert misra([bad], []) == {("bad.c", "10.5", "return (uint16_t)(a < b);")}
