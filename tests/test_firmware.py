"""The F28335 firmware shell: carried by every build, compiled against stub register headers,
its conversions, control ISR and speed link run on the host against the Python model.

The shell needs TI's header files; ``tests/c28x/DSP2833x_Device.h`` declares the subset it uses
with TI's names (plain memory on the host), so gcc and clang compile it unchanged, and a host
library of the shell and the generated controller can be driven through ctypes.
"""

from __future__ import annotations

import ctypes
import dataclasses
import fnmatch
import json
import shutil
import struct
import subprocess
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from amb_codegen import config, pipeline, quantize
from amb_codegen.emit import render
from amb_codegen.files import write_tree
from amb_codegen.law.intmodel import IntController
from tests import cbuild, helpers
from tests.test_render import rule_violations, tokens

STUBS = Path(__file__).resolve().parent / "c28x"
ROOT = Path(__file__).resolve().parents[1]
SHELL_C = tuple(sorted(n for n in render.FIRMWARE if n.endswith(".c")))
SHELL_CH = tuple(sorted(n for n in render.FIRMWARE if n.endswith((".c", ".h"))))
#: The shell is freestanding firmware (``void main(void)``); prototypes for every function.
FLAGS = [*cbuild.STRICT, "-ffreestanding", "-Wmissing-prototypes", "-Wstrict-prototypes"]
SEED = 4
#: SCIRXBUF bits of a FIFO framing error (a corrupted byte).
RX_FRAMING_ERROR = 0x8000
#: GPADAT with every input high: no amplifier reports a fault (active low on GPIO12/13).
GPADAT_IDLE = 0xFFFFFFFF
GPIO_FAULT = (1 << 12, 1 << 13)


def compile_shell(out_dir: Path, cc: str, tmp: Path, extra: Sequence[str] = ()) -> str:
    """Compile every shell source in ``out_dir`` against the stubs; the compiler's stderr."""
    err = ""
    for src in SHELL_C:
        cmd = [cbuild.require(cc), *FLAGS, *extra, f"-isystem{STUBS}", f"-I{out_dir}", "-c"]
        res = subprocess.run(
            [*cmd, str(out_dir / src), "-o", str(tmp / f"{src}.o")],
            check=True,
            capture_output=True,
            text=True,
        )
        err += res.stderr
    return err


# ---------------------------------------------------------------------------------------------
# The output folder is a firmware source tree
# ---------------------------------------------------------------------------------------------
def test_build_carries_the_shell(default_build: pipeline.Run) -> None:
    files = default_build.files
    for name in render.FIRMWARE:
        assert files[name] == (render.firmware_dir() / name).read_bytes(), name
    m = json.loads(files["manifest.json"])
    assert not set(m["sources"]) & set(render.FIRMWARE)
    assert "amb_board.h" in files and "amb_board.h" not in m["sources"]
    assert "Makefile" in files and "cl2000" in files["Makefile"].decode()


def test_package_data_installs_every_shell_file() -> None:
    """A non-editable install carries the shell: pyproject's patterns cover every file."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = meta["tool"]["setuptools"]["package-data"]["amb_codegen.firmware"]
    for name in render.FIRMWARE:
        assert any(fnmatch.fnmatch(name, p) for p in patterns), name
    assert set(render.FIRMWARE) <= {p.name for p in render.firmware_dir().iterdir()}


def test_board_header_has_physical_comments(default_build: pipeline.Run) -> None:
    text = default_build.files["amb_board.h"].decode()
    bc = default_build.quantized.board
    assert f"#define AMB_BOARD_ADC_TBPRD {bc.adc_tbprd}u" in text and bc.adc_tbprd == 14999
    assert "2.44140625e-07 m per count" in text and "0.00390625 A per count" in text
    assert f"#define AMB_BOARD_REF_TBPRD {bc.ref_tbprd}u" in text and "50000 Hz" in text
    assert "114329 baud" in text


# ---------------------------------------------------------------------------------------------
# Compile checks and rules
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_shell_compiles_against_the_stub_headers(
    default_c: cbuild.CBuild, cc: str, tmp_path: Path
) -> None:
    assert compile_shell(default_c.out_dir, cc, tmp_path) == ""


def test_shell_with_sixteen_bit_int(default_c: cbuild.CBuild) -> None:
    """clang's MSP430 target (int 16, long 32) like the C28x; main.c needs the target's
    string.h (memcpy), which a freestanding MSP430 has not, and does no arithmetic."""
    srcs = [str(default_c.out_dir / s) for s in SHELL_C if s != "main.c"]
    cmd = [cbuild.require("clang"), "--target=msp430", "-fsyntax-only", *FLAGS]
    res = subprocess.run(
        [*cmd, f"-isystem{STUBS}", f"-I{default_c.out_dir}", *srcs],
        check=True,
        capture_output=True,
        text=True,
    )
    assert res.stderr == ""


def test_shell_keeps_the_rules_of_the_generated_code() -> None:
    shifts = []
    for name in SHELL_CH:
        text = (render.firmware_dir() / name).read_text()
        assert rule_violations(text) == [], name
        toks = tokens(text)
        shifts += [(name, toks[k - 1]) for k, t in enumerate(toks) if t == ">>"]
    # the one arithmetic right shift of a signed value is the HAL's helper
    assert shifts == [("amb_hal.c", "x")]


def test_version_guard_refuses_another_api(default_c: cbuild.CBuild, tmp_path: Path) -> None:
    out = tmp_path / "amb"
    shutil.copytree(default_c.out_dir, out)
    assert compile_shell(out, "gcc", tmp_path) == ""
    header = out / "amb_controller.h"
    text = header.read_text()
    assert "#define AMB_API_VERSION 1u" in text
    header.write_text(text.replace("#define AMB_API_VERSION 1u", "#define AMB_API_VERSION 2u"))
    cmd = [cbuild.require("gcc"), "-std=c99", f"-isystem{STUBS}", f"-I{out}", "-fsyntax-only"]
    for src in SHELL_C:
        if src == "amb_speed.c":  # the speed link does not include the controller's API
            continue
        res = subprocess.run([*cmd, str(out / src)], capture_output=True, text=True, check=False)
        assert res.returncode != 0 and "another AMB_API_VERSION" in res.stderr, src


# ---------------------------------------------------------------------------------------------
# The shell on the host: conversions, ISR, speed link
# ---------------------------------------------------------------------------------------------
U16x4 = ctypes.c_uint16 * 4
U16x8 = ctypes.c_uint16 * 8
U16x16 = ctypes.c_uint16 * 16
I32x4 = ctypes.c_int32 * 4


class Input(ctypes.Structure):
    _fields_ = [
        ("pos", ctypes.c_int32 * 4),
        ("cur", ctypes.c_int32 * 4),
        ("omega", ctypes.c_int32),
        ("amp_fault", ctypes.c_uint16),
    ]


@dataclasses.dataclass(frozen=True)
class Shell:
    """The host library of the shell (no main.c) with the stubs and the controller."""

    lib: Any
    board: quantize.board.BoardConsts
    quantized: quantize.Quantized

    def inputs(self, pos: Sequence[int], cur: Sequence[int], amp: int = 0, omega: int = 0) -> Input:
        inp = Input()
        self.lib.amb_hal_inputs(U16x4(*pos), U16x4(*cur), amp, omega, ctypes.byref(inp))
        return inp

    def refs(self, i_ref: Sequence[int]) -> tuple[int, ...]:
        out = U16x4()
        self.lib.amb_hal_refs(I32x4(*i_ref), out)
        return tuple(out)

    def var(self, name: str) -> int:
        return int(ctypes.c_int32.in_dll(self.lib, name).value)


def build_shell(files: dict[str, bytes], q: quantize.Quantized, work: Path) -> Shell:
    out = work / "amb"
    write_tree(out, files)
    manifest = json.loads(files["manifest.json"])
    srcs = [out / s for s in manifest["sources"]] + [out / s for s in SHELL_C if s != "main.c"]
    srcs += [STUBS / "c28x_stub.c", STUBS / "fw_probe.c"]
    lib_path = work / "shell.so"
    cmd = [cbuild.require("gcc"), *FLAGS, "-O1", "-fPIC", "-shared", f"-isystem{STUBS}"]
    subprocess.run(
        [*cmd, f"-I{out}", "-o", str(lib_path), *map(str, srcs)],
        check=True,
        capture_output=True,
        text=True,
    )
    lib = ctypes.CDLL(str(lib_path))
    lib.amb_hal_inputs.argtypes = [
        U16x4,
        U16x4,
        ctypes.c_uint16,
        ctypes.c_int32,
        ctypes.POINTER(Input),
    ]
    lib.amb_hal_inputs.restype = None
    lib.amb_hal_refs.argtypes = [I32x4, U16x4]
    lib.amb_hal_refs.restype = None
    lib.amb_speed_byte.argtypes = [ctypes.c_uint16]
    lib.amb_speed_byte.restype = None
    lib.amb_speed_isr.argtypes = [ctypes.POINTER(ctypes.c_uint16)]
    lib.amb_speed_isr.restype = ctypes.c_int32
    lib.probe_set_adc.argtypes = [U16x8]
    lib.probe_set_gpadat.argtypes = [ctypes.c_uint32]
    lib.probe_get_refs.argtypes = [U16x4]
    lib.probe_get_pwm.argtypes = [U16x16]
    for name in ("probe_wdkey", "probe_pieack", "probe_rst_seq1"):
        getattr(lib, name).restype = ctypes.c_uint16
    for name in (
        "amb_init",
        "amb_adc_isr",
        "amb_speed_init",
        "amb_hal_init_pwm",
        "amb_hal_init_gpio",
        "amb_hal_wd_enable",
        "amb_fw_status_reset",
        "probe_clear",
    ):
        getattr(lib, name).argtypes = []
        getattr(lib, name).restype = None
    return Shell(lib, q.board, q)


@pytest.fixture(scope="module")
def shell(default_build: pipeline.Run, tmp_path_factory: pytest.TempPathFactory) -> Shell:
    return build_shell(
        default_build.files, default_build.quantized, tmp_path_factory.mktemp("shell")
    )


#: A board whose four channels differ: sign, fractional zero, gain (catches a channel mix-up).
ODD_BOARD = """
[board]
position_gain = [2.5e-7, -3.0e-7, 1.25e-7, 4.0e-7]
position_zero = [2047.5, 2100.25, 1990.0, 2048.0]
current_gain = [0.004, 0.003, -0.005, 0.0025]
current_zero = [2050.0, 2047.0, 2000.5, 2100.0]
reference_full_scale = 4.5
reference_pwm_frequency = 75e3
"""


@pytest.fixture(scope="module")
def odd_shell(default_build: pipeline.Run, tmp_path_factory: pytest.TempPathFactory) -> Shell:
    """The default design with :data:`ODD_BOARD` ([board] does not change the design)."""
    cfg = helpers.from_text(config.default_text().split("\n[board]")[0] + ODD_BOARD)
    q = dataclasses.replace(default_build.quantized, board=quantize.board.board(cfg))
    return build_shell(render.render(cfg, q), q, tmp_path_factory.mktemp("odd"))


@pytest.mark.parametrize("which", ["default", "odd"])
def test_adc_conversion_equals_the_model(shell: Shell, odd_shell: Shell, which: str) -> None:
    s = shell if which == "default" else odd_shell
    rng = np.random.default_rng(SEED)
    codes = np.arange(quantize.board.ADC_CODES)
    for _ in range(4):  # every code on every channel, the channels with different codes
        perm = [rng.permutation(codes) for _ in range(8)]
        for n in range(codes.size):
            pos = [int(perm[k][n]) for k in range(4)]
            cur = [int(perm[4 + k][n]) for k in range(4)]
            got = s.inputs(pos, cur, amp=3, omega=-5)
            assert list(got.pos) == [s.board.pos.apply(k, pos[k]) for k in range(4)]
            assert list(got.cur) == [s.board.cur.apply(k, cur[k]) for k in range(4)]
            assert (got.omega, got.amp_fault) == (-5, 3)


def test_adc_conversion_is_the_calibration(odd_shell: Shell) -> None:
    """raw = round((code - zero) * gain) in nm / uA, to the rounding of the Q format."""
    b = helpers.from_text(config.default_text().split("\n[board]")[0] + ODD_BOARD).board
    for code in (0, 1, 2047, 2048, 4094, 4095):
        got = odd_shell.inputs([code] * 4, [code] * 4)
        for k in range(4):
            assert abs(got.pos[k] - (code - b.position_zero[k]) * b.position_gain[k] * 1e9) <= 1
            assert abs(got.cur[k] - (code - b.current_zero[k]) * b.current_gain[k] * 1e6) <= 1


@pytest.mark.parametrize("which", ["default", "odd"])
def test_reference_conversion_equals_the_model(shell: Shell, odd_shell: Shell, which: str) -> None:
    s = shell if which == "default" else odd_shell
    fs = 5_000_000 if which == "default" else 4_500_000
    lim = s.quantized.limits.iref_max
    rng = np.random.default_rng(SEED + 1)
    values = [0, 1, -1, lim, -lim, fs, -fs, fs + 1, -fs - 1, 2**31 - 1, -(2**31)]
    values += [int(v) for v in rng.integers(-lim, lim + 1, size=4000)]
    for k in range(0, len(values) - 3, 4):
        i_ref = values[k : k + 4]
        assert s.refs(i_ref) == quantize.board.board_refs(s.board, tuple(i_ref))
    tbprd = s.board.ref_tbprd
    assert s.refs([0, fs, -fs, 2**31 - 1]) == (tbprd // 2, tbprd, 0, tbprd)


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS (polynomial 0x07, initial 0), the speed frame's check (amb_speed.h)."""
    c = 0
    for b in data:
        c ^= b
        for _ in range(8):
            c = ((c << 1) ^ 0x07) & 0xFF if c & 0x80 else (c << 1) & 0xFF
    return c


def frame(w: int) -> bytes:
    payload = struct.pack("<i", w)
    return bytes([0xA5, 0x5A, *payload, crc8(payload)])


def feed(s: Shell, data: bytes, errors: Sequence[int] = ()) -> None:
    for k, b in enumerate(data):
        s.lib.amb_speed_byte(b | (RX_FRAMING_ERROR if k in errors else 0))


def speed(s: Shell) -> tuple[int, int]:
    stale = ctypes.c_uint16()
    w = s.lib.amb_speed_isr(ctypes.byref(stale))
    return int(w), stale.value


def test_crc8_check_value() -> None:
    assert crc8(b"123456789") == 0xF4  # the catalogued check value of CRC-8/SMBUS


def test_speed_frames(shell: Shell) -> None:
    s = shell
    s.lib.amb_speed_init()
    assert speed(s) == (0, 0)
    feed(s, frame(523_600))
    assert speed(s) == (523_600, 0)
    feed(s, b"\x00\xa5\x13" + frame(-42) + b"\xa5")  # garbage before, a stray sync after
    assert speed(s) == (-42, 0)
    bad = bytearray(frame(1000))
    bad[-1] ^= 0x01
    feed(s, bytes(bad))  # wrong CRC: dropped, the value is held
    assert speed(s) == (-42, 0)
    feed(s, frame(2000), errors=(3,))  # a framing error inside the frame: dropped
    assert speed(s) == (-42, 0)
    feed(s, b"\xa5" + frame(2**31 - 1))  # a repeated first sync byte resynchronises
    assert speed(s) == (2**31 - 1, 0)
    feed(s, frame(-(2**31)))
    assert speed(s) == (-(2**31), 0)
    stats = (ctypes.c_uint16 * 2).in_dll(s.lib, "amb_speed_stats")
    assert (stats[0], stats[1]) == (4, 2)
    timeout = s.board.speed_timeout
    for _ in range(timeout - 1):  # periods 1 .. timeout - 1 after the last frame
        assert speed(s) == (-(2**31), 0)
    assert speed(s) == (-(2**31), 1)  # stale: no frame for speed_timeout periods, still held
    feed(s, frame(7))
    assert speed(s) == (7, 0)


def test_init_writes_the_documented_registers(shell: Shell) -> None:
    s = shell
    s.lib.amb_hal_init_gpio()
    s.lib.amb_speed_init()
    s.lib.amb_hal_init_pwm()
    s.lib.amb_hal_wd_enable()
    pwm = U16x16()
    s.lib.probe_get_pwm(pwm)
    b = s.board
    # ePWM1: up count, sync out at zero, SOCA at CTR = 0 on every event
    assert list(pwm[:6]) == [b.adc_tbprd, 0, 1, 1, 1, 1]
    # ePWM2/3: up-down, phase-locked, CAU/CBU clear and CAD/CBD set; TBCLKSYNC on at the end
    assert list(pwm[6:]) == [b.ref_tbprd, 2, 1, 1, 2, b.ref_tbprd, 2, 1, 2, 1]
    refs = U16x4()
    s.lib.probe_get_refs(refs)
    assert list(refs) == [b.ref.apply(0, 0)] * 4  # 0 A until the controller runs
    assert s.var("c28x_eallow_count") > 0
    assert (s.var("c28x_eallow_depth"), s.var("c28x_eallow_misuse")) == (0, 0)


def test_isr_runs_the_controller_like_the_model(shell: Shell) -> None:
    """ADC codes, amplifier fault pins and speed frames in; PWM compare values out: equal to
    the board conversion, the integer model of amb_step and the reference conversion."""
    s = shell
    model = IntController(s.quantized)
    rng = np.random.default_rng(SEED + 2)
    s.lib.amb_speed_init()
    s.lib.amb_fw_status_reset()
    s.lib.amb_init()
    model.init()
    b = helpers.from_text(config.default_text()).board
    omega = 0
    i_ref = (0, 0, 0, 0)
    modes = set()
    for k in range(3000):
        if k % 10 == 0:
            omega = int(rng.integers(-1000, 1_100_000))
            feed(s, frame(omega))
        pos = [int(c) for c in rng.integers(2048 - 120, 2048 + 121, size=4)]
        # a healthy current loop: the monitors read the last references, +-2 counts of noise
        cur = [
            int(
                np.clip(
                    round(i * 1e-6 / b.current_gain[j] + b.current_zero[j])
                    + int(rng.integers(-2, 3)),
                    0,
                    quantize.board.ADC_CODES - 1,
                )
            )
            for j, i in enumerate(i_ref)
        ]
        amp = 0 if k < 2000 else (1 if k < 2500 else 3)
        gpadat = GPADAT_IDLE & ~sum(m for bit, m in enumerate(GPIO_FAULT) if amp >> bit & 1)
        s.lib.probe_set_adc(U16x8(*[v for pair in zip(pos, cur, strict=True) for v in pair]))
        s.lib.probe_set_gpadat(gpadat)
        s.lib.probe_clear()
        s.lib.amb_adc_isr()
        exp = model.step(
            [s.board.pos.apply(j, pos[j]) for j in range(4)],
            [s.board.cur.apply(j, cur[j]) for j in range(4)],
            omega,
            amp,
        )
        refs = U16x4()
        s.lib.probe_get_refs(refs)
        assert tuple(refs) == quantize.board.board_refs(s.board, exp.i_ref), f"period {k}"
        assert (s.lib.probe_wdkey(), s.lib.probe_pieack(), s.lib.probe_rst_seq1()) == (
            0xAA,
            1,
            1,
        )
        modes.add(exp.mode)
        i_ref = exp.i_ref
    assert modes == {0, 1, 3}  # normal, then amplifier A's fault pin, then both
    status = (ctypes.c_uint16 * 4).in_dll(s.lib, "amb_fw_status")
    assert status[0] == 3000  # periods (low half of the uint32)
