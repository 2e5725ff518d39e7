"""The configuration schema: section -> key -> (required, default, check).

The single source of every key, its default and its validation; the TOML sections are the
dotted names (``bearing.A``, ``design.fault``, ...).
"""

from __future__ import annotations

from typing import Any

from amb_codegen.config.checks import Check, choice, four, integer, kx, number, vector

_POS = number(lambda x: x > 0.0, "> 0")
_ANY = number()

#: section -> key -> (required, default, check). ``required`` keys have no default.
SCHEMA: dict[str, dict[str, tuple[bool, Any, Check]]] = {
    "rotor": {"mass": (True, None, _POS), "Ip": (True, None, _POS), "Ie": (True, None, _POS)},
    "bearing.A": {
        "position": (True, None, _ANY),
        "ki": (True, None, _POS),
        "kx": (True, None, kx),
    },
    "bearing.B": {
        "position": (True, None, _ANY),
        "ki": (True, None, _POS),
        "kx": (True, None, kx),
    },
    "sensor.A": {"position": (True, None, _ANY)},
    "sensor.B": {"position": (True, None, _ANY)},
    "speed": {"max": (True, None, _POS)},
    "sampling": {"Ts": (True, None, _POS)},
    "schedule": {
        "points": (False, 32, integer(2, 4096)),
        "method": (False, "nearest", choice("nearest", "interpolate")),
        "hysteresis": (False, 0.25, number(lambda x: 0.0 <= x < 0.5, "in [0, 0.5)")),
        "update_divider": (False, 10, integer(1, 1000)),
    },
    "design.fault": {
        "q": (
            False,
            [1000.0] * 4 + [1.0] * 4 + [0.001] * 2,
            vector(10, lambda x: x >= 0.0, ">= 0"),
        ),
        "r": (False, [0.1, 0.1], vector(2, lambda x: x > 0.0, "> 0")),
        "radius": (False, 0.9998, number(lambda x: 0.0 < x <= 1.0, "in (0, 1]")),
    },
    "design.normal": {
        "natural_frequency_hz": (False, 100.0, _POS),
        "integral_frequency_hz": (False, 2.0, number(lambda x: x >= 0.0, ">= 0")),
        "c_att": (False, 0.9, number(lambda x: 0.0 <= x <= 1.0, "in [0, 1]")),
    },
    "verify": {
        "grid_factor": (False, 10, integer(10, 1000)),
        "decay_rate_min": (False, 1.0, number(lambda x: x >= 0.0, ">= 0")),
        "damping_min": (False, 0.02, number(lambda x: 0.0 <= x < 1.0, "in [0, 1)")),
        "delay_periods": (False, 1, integer(0, 1)),
    },
    "limits": {
        "current_max": (False, 4.0, _POS),
        "sensor_range": (False, 500e-6, _POS),
        "current_sensor_range": (False, 8.0, _POS),
        "integrator_max": (False, 2.0, _POS),
    },
    "fault": {
        "residual_threshold": (False, 1.0, _POS),
        "residual_periods": (False, 20, integer(1, 10000)),
        "touchdown_clearance": (False, 250e-6, _POS),
        "initial_offset": (False, 10e-6, _POS),
        "transfer_time": (False, 1e-3, number(lambda x: 0.0 <= x <= 1.0, "in [0, 1] s")),
    },
    "board": {
        # +-500 um over the 0..3 V input: 1 mm / 4096 counts, 0 m at mid-scale
        "position_gain": (
            False,
            [1e-3 / 4096] * 4,
            four(lambda x: x != 0.0 and abs(x) <= 1e-4, "non-zero, |gain| <= 1e-4 m per count"),
        ),
        "position_zero": (False, [2048.0] * 4, four(lambda x: 0.0 <= x <= 4095.0, "in [0, 4095]")),
        # +-8 A over the 0..3 V input: 16 A / 4096 counts
        "current_gain": (
            False,
            [16.0 / 4096] * 4,
            four(lambda x: x != 0.0 and abs(x) <= 0.1, "non-zero, |gain| <= 0.1 A per count"),
        ),
        "current_zero": (False, [2048.0] * 4, four(lambda x: 0.0 <= x <= 4095.0, "in [0, 4095]")),
        "reference_full_scale": (False, 5.0, _POS),
        "reference_pwm_frequency": (
            False,
            50e3,
            number(lambda x: 10e3 <= x <= 1e6, "in [10e3, 1e6] Hz"),
        ),
        "speed_baud": (False, 115200, integer(1200, 2_000_000)),
        "speed_timeout": (False, 0.1, number(lambda x: 0.0 < x <= 5.0, "in (0, 5] s")),
    },
}
