"""Configuration stage: TOML text -> validated, frozen :class:`Config`.

Every key, its type, its default and its check live in :data:`SCHEMA`; nothing is computed
before the whole file has been validated. Errors are :class:`~amb_codegen.errors.ConfigError`
naming the file and the dotted key.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from amb_codegen.config.schema import SCHEMA
from amb_codegen.config.sections import (
    DEFAULT_NAME,
    Bearing,
    BoardConfig,
    Config,
    FaultConfig,
    FaultDesign,
    LimitsConfig,
    NormalDesign,
    Rotor,
    ScheduleConfig,
    VerifyConfig,
)
from amb_codegen.errors import ConfigError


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
