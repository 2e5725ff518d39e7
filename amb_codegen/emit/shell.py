"""The firmware shell as the render stage sees it: its files and the ``amb_board.h`` context.

The shell (``firmware/``, installed as the data package ``amb_codegen.firmware``) is
hand-written and the same for every design; :func:`amb_codegen.emit.render.render` copies
:data:`FIRMWARE` beside the generated sources. The only design-dependent part is the board
calibration, rendered into ``amb_board.h`` from :class:`amb_codegen.quantize.BoardConsts`
(the numbers) and ``[board]`` (their physical values, for the comments).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from amb_codegen import interface
from amb_codegen.config import Config
from amb_codegen.quantize.board import Affine, BoardConsts

#: The hand-written F28335 firmware shell (``firmware/``), copied beside the generated files
#: so that the output folder is a complete firmware source tree (not in ``sources``: it needs
#: TI's header files).
FIRMWARE: tuple[str, ...] = (
    "F28335_amb.cmd",
    "Makefile",
    "amb_codestart.asm",
    "amb_hal.c",
    "amb_hal.h",
    "amb_isr.c",
    "amb_speed.c",
    "amb_speed.h",
    "main.c",
)


def firmware_dir() -> Path:
    """``firmware/`` of a source checkout (or editable install), else the installed package."""
    repo = Path(__file__).resolve().parents[2] / "firmware"
    if (repo / FIRMWARE[0]).is_file():
        return repo
    # installed: amb_codegen.firmware is a namespace package; locate it through one file
    return Path(str(resources.files("amb_codegen.firmware").joinpath(FIRMWARE[0]))).parent


def _affine(a: Affine, names: tuple[str, ...], per: int, unit: str, zeros: Any) -> dict[str, Any]:
    """One ADC conversion: gains and offsets with the physical calibration in the comments."""
    scale = 2.0**a.shift * per
    return {
        "shift": a.shift,
        "gain": [
            _entry_c(f"INT32_C({g})", f"{n}: {g / scale:.9g} {unit} per count")
            for n, g in zip(names, a.gain, strict=True)
        ],
        "offset": [
            _entry_c(f"INT64_C({o})", f"{n}: 0 {unit} at code {z:.6g}, plus 1/2 for rounding")
            for n, o, z in zip(names, a.offset, zeros, strict=True)
        ],
    }


def _entry_c(literal: str, comment: str) -> dict[str, str]:
    return {"literal": literal, "comment": comment}


def _speed_and_ready(cfg: Config, bc: BoardConsts) -> list[tuple[str, str, str]]:
    """The speed link's plausibility and rate test, the start-up wait (amb_speed.c, amb_isr.c)."""
    sc = bc.speed_check
    per_period = cfg.speed_validity.rate_max * cfg.Ts * interface.OMEGA_PER_RAD_S
    return [
        (
            "AMB_BOARD_SPEED_MAX",
            f"INT32_C({sc.omega_max})",
            f"plausible speeds: 0 ... this [mrad/s] (speed.max = {cfg.speed_max:g} rad/s)",
        ),
        (
            "AMB_BOARD_SPEED_RATE_Q16",
            f"UINT32_C({sc.rate_q16})",
            f"speed.validity.rate_max {cfg.speed_validity.rate_max:g} rad/s^2 = "
            f"{per_period:.6g} mrad/s per period, Q16",
        ),
        (
            "AMB_BOARD_SPEED_RATE_FULL",
            f"UINT32_C({sc.rate_full})",
            "periods after the last accepted frame from which any plausible speed is accepted",
        ),
        (
            "AMB_BOARD_READY_TIMEOUT",
            f"UINT32_C({bc.ready_timeout})",
            f"periods the shell waits for both amplifiers to report ready: "
            f"{cfg.board.ready_timeout:g} s",
        ),
    ]


def board_context(cfg: Config, bc: BoardConsts) -> dict[str, Any]:
    """What ``amb_board.h.j2`` prints: the ADC conversions and the shell's constants."""
    b = cfg.board
    adc_a = tuple(f"{n} (ADCINA{k})" for k, n in enumerate(interface.SENSORS))
    adc_b = tuple(f"{n} (ADCINB{k})" for k, n in enumerate(interface.CURRENTS))
    ref = bc.ref
    err = (bc.speed_baud / b.speed_baud - 1.0) * 100.0
    consts = [
        ("AMB_BOARD_REF_SHIFT", f"{ref.shift}u", "fraction bits of the gain"),
        (
            "AMB_BOARD_REF_GAIN",
            f"INT32_C({ref.gain[0]})",
            f"{ref.gain[0] / 2.0**ref.shift:.9g} counts per uA: +-{b.reference_full_scale:g} A "
            "at 100 % / 0 % duty",
        ),
        (
            "AMB_BOARD_REF_OFFSET",
            f"INT64_C({ref.offset[0]})",
            f"{bc.ref_tbprd / 2:g} counts (50 % duty) = 0 A, plus 1/2 for rounding",
        ),
        (
            "AMB_BOARD_REF_ZERO",
            f"{ref.apply(0, 0)}u",
            "compare count of 0 A (the references before the controller runs)",
        ),
        (
            "AMB_BOARD_REF_TBPRD",
            f"{bc.ref_tbprd}u",
            f"ePWM2/3 period, up-down count: {bc.ref_frequency:.6g} Hz carrier, "
            f"{bc.ref_amps_per_count * 1e3:.6g} mA per count",
        ),
        (
            "AMB_BOARD_ADC_TBPRD",
            f"{bc.adc_tbprd}u",
            f"ePWM1 period, up count: {bc.adc_tbprd + 1} clocks of 150 MHz = Ts "
            f"{cfg.Ts * 1e6:g} us (SOCA at CTR = 0)",
        ),
        (
            "AMB_BOARD_SPEED_BRR_HI",
            f"{bc.speed_brr >> 8}u",
            f"SCI-B baud register, high byte (BRR = {bc.speed_brr})",
        ),
        (
            "AMB_BOARD_SPEED_BRR_LO",
            f"{bc.speed_brr & 0xFF}u",
            f"low byte: LSPCLK 37.5 MHz / (8 (BRR + 1)) = {bc.speed_baud:.0f} baud "
            f"({b.speed_baud} requested, {err:+.2f} %)",
        ),
        (
            "AMB_BOARD_SPEED_TIMEOUT",
            f"{bc.speed_timeout}u",
            f"periods without a speed frame before it is stale: {b.speed_timeout:g} s",
        ),
        *_speed_and_ready(cfg, bc),
    ]
    return {
        "pos": _affine(bc.pos, adc_a, interface.POS_PER_M, "m", b.position_zero),
        "cur": _affine(bc.cur, adc_b, interface.CUR_PER_A, "A", b.current_zero),
        "constants": [{"name": n, "literal": lit, "doc": doc} for n, lit, doc in consts],
    }
