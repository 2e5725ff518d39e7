"""Configuration stage: TOML text -> validated, frozen :class:`Config`.

Every key, its type, its default and its check live in :data:`SCHEMA`; nothing is computed
before the whole file has been validated. Errors are :class:`~amb_codegen.errors.ConfigError`
naming the file and the dotted key.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import ConfigError

DEFAULT_NAME = "<default>"

Check = Callable[[Any], str | None]


# ---------------------------------------------------------------------------------------------
# Frozen configuration dataclasses
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Rotor:
    """Rigid-rotor inertia data: mass [kg], polar and equatorial moments [kg m^2]."""

    mass: float
    Ip: float
    Ie: float


@dataclass(frozen=True)
class Bearing:
    """One radial actuator: axial position [m], k_i [N/A], k_x per direction (x, y) [N/m]."""

    position: float
    ki: float
    kx: tuple[float, float]


@dataclass(frozen=True)
class ScheduleConfig:
    """Gain-table grid and the scheduler's semantics."""

    points: int
    method: str
    hysteresis: float
    update_divider: int


@dataclass(frozen=True)
class FaultDesign:
    """LQR weights of the fault modes (paper eq. 47): Q, R diagonals and the radius r."""

    q: tuple[float, ...]
    r: tuple[float, float]
    radius: float


@dataclass(frozen=True)
class NormalDesign:
    """Per-axis LQR of the decoupled normal mode and the gyroscopic factor C_att."""

    natural_frequency_hz: float
    integral_frequency_hz: float
    c_att: float


@dataclass(frozen=True)
class VerifyConfig:
    """Margins the implemented closed loop must meet on the fine speed grid."""

    grid_factor: int
    decay_rate_min: float
    damping_min: float
    delay_periods: int


@dataclass(frozen=True)
class LimitsConfig:
    """Declared signal ranges: inputs are clamped to them, outputs saturated at them."""

    current_max: float
    sensor_range: float
    current_sensor_range: float
    integrator_max: float


@dataclass(frozen=True)
class FaultConfig:
    """Fault detection by amplifier flag and current residual, and the touchdown geometry."""

    residual_threshold: float
    residual_periods: int
    touchdown_clearance: float
    initial_offset: float
    transfer_time: float


@dataclass(frozen=True)
class BoardConfig:
    """The F28335 board around the controller, for the firmware shell (``amb_board.h``).

    ADC channel ``k`` of positions (ADCINA0..3) and currents (ADCINB0..3) reads
    ``value = (code - zero[k]) * gain[k]`` for a 12-bit code; the order is the contract's
    (``x_seA, x_seB, y_seA, y_seB`` and ``i_xA, i_xB, i_yA, i_yB``). The current references go
    out as PWM duty: 50 % is 0 A, 0 % and 100 % are -/+ ``reference_full_scale``.
    """

    position_gain: tuple[float, float, float, float]
    position_zero: tuple[float, float, float, float]
    current_gain: tuple[float, float, float, float]
    current_zero: tuple[float, float, float, float]
    reference_full_scale: float
    reference_pwm_frequency: float
    speed_baud: int
    speed_timeout: float


@dataclass(frozen=True)
class Config:
    """The whole validated configuration.

    ``source`` is the file name used in messages; ``digest`` is the SHA-256 of the canonical
    values (not of the text), so comments and key order do not change generated output.
    """

    rotor: Rotor
    bearing_a: Bearing
    bearing_b: Bearing
    sensor_a: float
    sensor_b: float
    speed_max: float
    Ts: float
    schedule: ScheduleConfig
    fault_design: FaultDesign
    normal_design: NormalDesign
    verify: VerifyConfig
    limits: LimitsConfig
    fault: FaultConfig
    board: BoardConfig
    source: str = DEFAULT_NAME

    @property
    def digest(self) -> str:
        """SHA-256 (hex) of the canonical JSON of every value except ``source``."""
        values = asdict(self)
        values.pop("source")
        canon = json.dumps(values, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()


# ---------------------------------------------------------------------------------------------
# Checks
# ---------------------------------------------------------------------------------------------
def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _number(cond: Callable[[float], bool] | None = None, what: str = "") -> Check:
    def check(v: Any) -> str | None:
        if not _is_number(v):
            return f"expected a number, got {_typename(v)}"
        if not math.isfinite(v):
            return "must be finite"
        if cond is not None and not cond(float(v)):
            return f"must be {what}, got {v}"
        return None

    return check


def _integer(lo: int, hi: int) -> Check:
    def check(v: Any) -> str | None:
        if not isinstance(v, int) or isinstance(v, bool):
            return f"expected an integer, got {_typename(v)}"
        if not lo <= v <= hi:
            return f"must be between {lo} and {hi}, got {v}"
        return None

    return check


def _kx(v: Any) -> str | None:
    items = v if isinstance(v, list) else [v]
    if isinstance(v, list) and len(v) != 2:
        return f"expected a number or a pair [x, y], got a list of {len(v)}"
    for item in items:
        msg = _number(lambda x: x >= 0.0, ">= 0")(item)
        if msg:
            return msg
    return None


def _vector(n: int, cond: Callable[[float], bool], what: str) -> Check:
    def check(v: Any) -> str | None:
        if not isinstance(v, list) or len(v) != n:
            return f"expected a list of {n} numbers"
        for item in v:
            msg = _number(cond, what)(item)
            if msg:
                return msg
        return None

    return check


def _four(cond: Callable[[float], bool], what: str) -> Check:
    """A number (the same for the four channels) or a list of four numbers."""

    def check(v: Any) -> str | None:
        if isinstance(v, list) and len(v) != 4:
            return f"expected a number or a list of 4 numbers, got a list of {len(v)}"
        for item in v if isinstance(v, list) else [v]:
            msg = _number(cond, what)(item)
            if msg:
                return msg
        return None

    return check


def _choice(*options: str) -> Check:
    def check(v: Any) -> str | None:
        if v not in options:
            return "must be one of " + ", ".join(f'"{o}"' for o in options) + f", got {v!r}"
        return None

    return check


def _typename(v: Any) -> str:
    return {str: "a string", bool: "a boolean", list: "a list", dict: "a table"}.get(
        type(v), type(v).__name__
    )


_POS = _number(lambda x: x > 0.0, "> 0")
_ANY = _number()

#: section -> key -> (required, default, check). ``required`` keys have no default.
SCHEMA: dict[str, dict[str, tuple[bool, Any, Check]]] = {
    "rotor": {"mass": (True, None, _POS), "Ip": (True, None, _POS), "Ie": (True, None, _POS)},
    "bearing.A": {
        "position": (True, None, _ANY),
        "ki": (True, None, _POS),
        "kx": (True, None, _kx),
    },
    "bearing.B": {
        "position": (True, None, _ANY),
        "ki": (True, None, _POS),
        "kx": (True, None, _kx),
    },
    "sensor.A": {"position": (True, None, _ANY)},
    "sensor.B": {"position": (True, None, _ANY)},
    "speed": {"max": (True, None, _POS)},
    "sampling": {"Ts": (True, None, _POS)},
    "schedule": {
        "points": (False, 32, _integer(2, 4096)),
        "method": (False, "nearest", _choice("nearest", "interpolate")),
        "hysteresis": (False, 0.25, _number(lambda x: 0.0 <= x < 0.5, "in [0, 0.5)")),
        "update_divider": (False, 10, _integer(1, 1000)),
    },
    "design.fault": {
        "q": (
            False,
            [1000.0] * 4 + [1.0] * 4 + [0.001] * 2,
            _vector(10, lambda x: x >= 0.0, ">= 0"),
        ),
        "r": (False, [0.1, 0.1], _vector(2, lambda x: x > 0.0, "> 0")),
        "radius": (False, 0.9998, _number(lambda x: 0.0 < x <= 1.0, "in (0, 1]")),
    },
    "design.normal": {
        "natural_frequency_hz": (False, 100.0, _POS),
        "integral_frequency_hz": (False, 2.0, _number(lambda x: x >= 0.0, ">= 0")),
        "c_att": (False, 0.9, _number(lambda x: 0.0 <= x <= 1.0, "in [0, 1]")),
    },
    "verify": {
        "grid_factor": (False, 10, _integer(10, 1000)),
        "decay_rate_min": (False, 1.0, _number(lambda x: x >= 0.0, ">= 0")),
        "damping_min": (False, 0.02, _number(lambda x: 0.0 <= x < 1.0, "in [0, 1)")),
        "delay_periods": (False, 1, _integer(0, 1)),
    },
    "limits": {
        "current_max": (False, 4.0, _POS),
        "sensor_range": (False, 500e-6, _POS),
        "current_sensor_range": (False, 8.0, _POS),
        "integrator_max": (False, 2.0, _POS),
    },
    "fault": {
        "residual_threshold": (False, 1.0, _POS),
        "residual_periods": (False, 20, _integer(1, 10000)),
        "touchdown_clearance": (False, 250e-6, _POS),
        "initial_offset": (False, 10e-6, _POS),
        "transfer_time": (False, 1e-3, _number(lambda x: 0.0 <= x <= 1.0, "in [0, 1] s")),
    },
    "board": {
        # +-500 um over the 0..3 V input: 1 mm / 4096 counts, 0 m at mid-scale
        "position_gain": (
            False,
            [1e-3 / 4096] * 4,
            _four(lambda x: x != 0.0 and abs(x) <= 1e-4, "non-zero, |gain| <= 1e-4 m per count"),
        ),
        "position_zero": (False, [2048.0] * 4, _four(lambda x: 0.0 <= x <= 4095.0, "in [0, 4095]")),
        # +-8 A over the 0..3 V input: 16 A / 4096 counts
        "current_gain": (
            False,
            [16.0 / 4096] * 4,
            _four(lambda x: x != 0.0 and abs(x) <= 0.1, "non-zero, |gain| <= 0.1 A per count"),
        ),
        "current_zero": (False, [2048.0] * 4, _four(lambda x: 0.0 <= x <= 4095.0, "in [0, 4095]")),
        "reference_full_scale": (False, 5.0, _POS),
        "reference_pwm_frequency": (
            False,
            50e3,
            _number(lambda x: 10e3 <= x <= 1e6, "in [10e3, 1e6] Hz"),
        ),
        "speed_baud": (False, 115200, _integer(1200, 2_000_000)),
        "speed_timeout": (False, 0.1, _number(lambda x: 0.0 < x <= 5.0, "in (0, 5] s")),
    },
}


# ---------------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------------
def default_text() -> str:
    """Return the embedded default configuration (commented TOML)."""
    return resources.files("amb_codegen").joinpath("default.toml").read_text(encoding="utf-8")


def load(path: str | Path | None) -> Config:
    """Read and validate a configuration file; ``None`` means the embedded default.

    Raises
    ------
    ConfigError
        Unreadable file, TOML syntax error, unknown key, wrong type or value out of range.
    """
    if path is None:
        return parse(default_text(), DEFAULT_NAME)
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(name, "", f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(name, "", "not UTF-8 text") from None
    return parse(text, name)


def parse(text: str, name: str = DEFAULT_NAME) -> Config:
    """Validate TOML ``text`` (reported as file ``name``) and build the :class:`Config`."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(name, "", f"TOML syntax: {exc}") from None
    flat = _flatten(raw, name)
    values = _validate(flat, name)
    return _build(values, name)


def _flatten(raw: Mapping[str, Any], name: str) -> dict[str, dict[str, Any]]:
    """Map the nested TOML tables onto SCHEMA's dotted section names; reject unknown keys."""
    out: dict[str, dict[str, Any]] = {}

    def walk(table: Mapping[str, Any], prefix: str) -> None:
        for key, value in table.items():
            dotted = f"{prefix}.{key}" if prefix else key
            if dotted in SCHEMA:
                if not isinstance(value, dict):
                    raise ConfigError(name, dotted, "expected a table")
                for sub, subval in value.items():
                    if sub not in SCHEMA[dotted]:
                        raise ConfigError(name, f"{dotted}.{sub}", "unknown key")
                    out.setdefault(dotted, {})[sub] = subval
            elif isinstance(value, dict) and any(s.startswith(dotted + ".") for s in SCHEMA):
                walk(value, dotted)
            else:
                raise ConfigError(name, dotted, "unknown key")

    walk(raw, "")
    return out


def _validate(flat: dict[str, dict[str, Any]], name: str) -> dict[str, dict[str, Any]]:
    values: dict[str, dict[str, Any]] = {}
    for section, keys in SCHEMA.items():
        given = flat.get(section, {})
        values[section] = {}
        for key, (required, default, check) in keys.items():
            dotted = f"{section}.{key}"
            if key not in given:
                if required:
                    raise ConfigError(name, dotted, "missing (required)")
                values[section][key] = default
                continue
            msg = check(given[key])
            if msg:
                raise ConfigError(name, dotted, msg)
            values[section][key] = given[key]
    _cross_checks(values, name)
    return values


def _cross_checks(v: dict[str, dict[str, Any]], name: str) -> None:
    a = float(v["bearing.A"]["position"])
    b = float(v["bearing.B"]["position"])
    c = float(v["sensor.A"]["position"])
    d = float(v["sensor.B"]["position"])
    if a == b:
        raise ConfigError(name, "bearing.B.position", "must differ from bearing.A.position (a = b)")
    if c == d:
        raise ConfigError(
            name, "sensor.B.position", "must differ from sensor.A.position (c = d: C is singular)"
        )
    full_scale = float(v["board"]["reference_full_scale"])
    current_max = float(v["limits"]["current_max"])
    if full_scale < current_max:
        raise ConfigError(
            name,
            "board.reference_full_scale",
            f"must be >= limits.current_max ({current_max:g} A), got {full_scale:g}: the PWM "
            "could not express a saturated reference",
        )


def _quad(v: Any) -> tuple[float, float, float, float]:
    items = [float(x) for x in v] if isinstance(v, list) else [float(v)] * 4
    return (items[0], items[1], items[2], items[3])


def _pair(v: Any) -> tuple[float, float]:
    if isinstance(v, list):
        return (float(v[0]), float(v[1]))
    return (float(v), float(v))


def _build(v: dict[str, dict[str, Any]], name: str) -> Config:
    def bearing(section: str) -> Bearing:
        s = v[section]
        return Bearing(position=float(s["position"]), ki=float(s["ki"]), kx=_pair(s["kx"]))

    sch = v["schedule"]
    fd = v["design.fault"]
    nd = v["design.normal"]
    ver = v["verify"]
    lim = v["limits"]
    flt = v["fault"]
    brd = v["board"]
    return Config(
        rotor=Rotor(
            mass=float(v["rotor"]["mass"]), Ip=float(v["rotor"]["Ip"]), Ie=float(v["rotor"]["Ie"])
        ),
        bearing_a=bearing("bearing.A"),
        bearing_b=bearing("bearing.B"),
        sensor_a=float(v["sensor.A"]["position"]),
        sensor_b=float(v["sensor.B"]["position"]),
        speed_max=float(v["speed"]["max"]),
        Ts=float(v["sampling"]["Ts"]),
        schedule=ScheduleConfig(
            points=int(sch["points"]),
            method=str(sch["method"]),
            hysteresis=float(sch["hysteresis"]),
            update_divider=int(sch["update_divider"]),
        ),
        fault_design=FaultDesign(
            q=tuple(float(x) for x in fd["q"]),
            r=_pair(fd["r"]),
            radius=float(fd["radius"]),
        ),
        normal_design=NormalDesign(
            natural_frequency_hz=float(nd["natural_frequency_hz"]),
            integral_frequency_hz=float(nd["integral_frequency_hz"]),
            c_att=float(nd["c_att"]),
        ),
        verify=VerifyConfig(
            grid_factor=int(ver["grid_factor"]),
            decay_rate_min=float(ver["decay_rate_min"]),
            damping_min=float(ver["damping_min"]),
            delay_periods=int(ver["delay_periods"]),
        ),
        limits=LimitsConfig(**{k: float(x) for k, x in lim.items()}),
        fault=FaultConfig(
            residual_threshold=float(flt["residual_threshold"]),
            residual_periods=int(flt["residual_periods"]),
            touchdown_clearance=float(flt["touchdown_clearance"]),
            initial_offset=float(flt["initial_offset"]),
            transfer_time=float(flt["transfer_time"]),
        ),
        board=BoardConfig(
            position_gain=_quad(brd["position_gain"]),
            position_zero=_quad(brd["position_zero"]),
            current_gain=_quad(brd["current_gain"]),
            current_zero=_quad(brd["current_zero"]),
            reference_full_scale=float(brd["reference_full_scale"]),
            reference_pwm_frequency=float(brd["reference_pwm_frequency"]),
            speed_baud=int(brd["speed_baud"]),
            speed_timeout=float(brd["speed_timeout"]),
        ),
        source=name,
    )
