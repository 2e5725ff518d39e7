"""Configuration stage: defaults, the contract's keys, and every error path."""

from __future__ import annotations

import math
import re

import pytest

from amb_codegen import admit, config
from amb_codegen.errors import ConfigError
from tests.helpers import TABLE_I

MINIMAL = """
[rotor]
mass = 4.5
Ip = 0.00878
Ie = 0.0239
[bearing.A]
position = -0.099
ki = 26.0
kx = 30500.0
[bearing.B]
position = -0.02
ki = 50.0
kx = 67000.0
[sensor.A]
position = -0.119
[sensor.B]
position = 0.0024
[speed]
max = 1047.2
[sampling]
Ts = 100e-6
"""


def test_default_is_table_i_with_anisotropic_bearing_a() -> None:
    cfg = admit.load(None)
    assert cfg.source == "<default>"
    assert cfg.rotor.mass == 4.5 and cfg.rotor.Ip == 0.00878 and cfg.rotor.Ie == 0.0239
    assert cfg.bearing_a.kx == (36600.0, 30500.0)
    # 20 % higher in x than in y
    assert math.isclose(cfg.bearing_a.kx[0] / cfg.bearing_a.kx[1], 1.2, rel_tol=1e-3)
    assert cfg.bearing_b.kx == (67000.0, 67000.0)
    assert (cfg.bearing_a.position, cfg.bearing_b.position) == (-0.099, -0.02)
    assert (cfg.sensor_a, cfg.sensor_b) == (-0.119, 0.0024)
    # 10 000 r/min
    assert math.isclose(cfg.speed_max, 10000 * 2 * math.pi / 60, rel_tol=1e-4)
    assert cfg.Ts == 100e-6


def test_minimal_file_takes_documented_defaults() -> None:
    cfg = admit.parse(MINIMAL, "m.toml")
    default = admit.load(None)
    assert cfg.schedule == default.schedule
    assert cfg.fault_design == default.fault_design
    assert cfg.verify == default.verify
    assert cfg.fault_design.q == (1000.0,) * 4 + (1.0,) * 4 + (0.001,) * 2  # eq. 47
    assert cfg.fault_design.r == (0.1, 0.1)
    assert cfg.fault_design.radius == 0.9998
    assert cfg.bearing_a.kx == (30500.0, 30500.0)


def test_every_default_key_is_written_by_the_default_file() -> None:
    """The commented default documents every key of the schema."""
    text = config.default_text()
    for section, sec in config.SCHEMA.items():
        assert f"[{section}]" in text, section
        for key in sec.keys:
            assert re.search(rf"^{re.escape(key)} = ", text, re.M), f"{section}.{key}"


def test_digest_ignores_comments_and_changes_with_values() -> None:
    a = admit.parse(MINIMAL, "a.toml")
    b = admit.parse("# comment\n" + MINIMAL, "b.toml")
    c = admit.parse(MINIMAL.replace("mass = 4.5", "mass = 4.6"), "c.toml")
    assert a.digest == b.digest
    assert a.digest != c.digest


def test_load_reads_file(tmp_path: pytest.TempPathFactory) -> None:
    p = tmp_path / "x.toml"  # type: ignore[operator]
    p.write_text(TABLE_I)
    cfg = admit.load(p)
    assert cfg.source == str(p)
    assert cfg.bearing_a.kx == (30500.0, 30500.0)


def _err(text: str) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        admit.parse(text, "bad.toml")
    return info.value


@pytest.mark.parametrize(
    ("old", "new", "key", "why"),
    [
        ("mass = 4.5", "mass = 0.0", "rotor.mass", "in (0, 10000]"),
        ("mass = 4.5", "mass = -1.0", "rotor.mass", "in (0, 10000]"),
        ("mass = 4.5", "mass = 1e300", "rotor.mass", "in (0, 10000]"),
        ("Ip = 0.00878", "Ip = 1e12", "rotor.Ip", "in (0, 10000]"),
        ("position = -0.119", "position = 1e9", "sensor.A.position", "in [-10, 10]"),
        ("ki = 26.0", "ki = 1e30", "bearing.A.ki", "in (0, 100000]"),
        ("mass = 4.5", 'mass = "heavy"', "rotor.mass", "number"),
        ("mass = 4.5", "mass = true", "rotor.mass", "number"),
        ("mass = 4.5", "mass = nan", "rotor.mass", "finite"),
        ("mass = 4.5", "mass = inf", "rotor.mass", "finite"),
        ("Ip = 0.00878", "Ip = 0", "rotor.Ip", "in (0, 10000]"),
        ("Ie = 0.0239", "Ie = -0.1", "rotor.Ie", "in (0, 10000]"),
        ("ki = 26.0", "ki = 0.0", "bearing.A.ki", "in (0, 100000]"),
        ("kx = 30500.0", "kx = -1.0", "bearing.A.kx", ">= 0"),
        ("kx = 30500.0", "kx = [1.0, 2.0, 3.0]", "bearing.A.kx", "pair"),
        ("kx = 30500.0", "kx = [1.0, -2.0]", "bearing.A.kx", ">= 0"),
        ("kx = 30500.0", 'kx = "x"', "bearing.A.kx", "number"),
        ("Ts = 100e-6", "Ts = 0.0", "sampling.Ts", "> 0"),
        ("max = 1047.2", "max = 0", "speed.max", "> 0"),
        ("position = -0.02", "position = -0.099", "bearing.B.position", "a = b"),
        ("position = 0.0024", "position = -0.119", "sensor.B.position", "singular"),
        ("[sampling]\nTs = 100e-6", "", "sampling.Ts", "missing"),
    ],
)
def test_value_errors_name_file_and_key(old: str, new: str, key: str, why: str) -> None:
    assert old in MINIMAL
    err = _err(MINIMAL.replace(old, new, 1))
    assert err.file == "bad.toml"
    assert err.key == key
    assert why in err.why
    assert str(err).startswith(f"bad.toml: {key}: ")
    assert "\n" not in str(err)


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ("[rotor.extra]\nx = 1\n", "rotor.extra"),
        ("[bearing.C]\nposition = 0.1\n", "bearing.C"),
        ("[schedule]\npointz = 3\n", "schedule.pointz"),
        ("[whatever]\nx = 1\n", "whatever"),
        ("[design.fault]\nQ = 1\n", "design.fault.Q"),
        ("[design]\nweights = 1\n", "design.weights"),
    ],
)
def test_unknown_keys_are_rejected_by_name(extra: str, key: str) -> None:
    err = _err(MINIMAL + extra)
    assert err.key == key
    assert "unknown key" in err.why


def test_unknown_section_names_the_nearest() -> None:
    err = _err(MINIMAL + "[faults]\nresidual_allowance = 0.1\n")
    assert err.key == "faults" and "no section [faults]; did you mean [fault]?" in err.why


def test_a_section_in_the_wrong_case_names_the_right_one() -> None:
    """[bearing.a] is bearing.A; difflib's nearest was bearing.B (it used to suggest it)."""
    err = _err(MINIMAL + "[bearing.a]\nki = 26.0\n")
    assert err.key == "bearing.a" and "did you mean [bearing.A]?" in err.why
    err = _err(MINIMAL.replace("mass = 4.5", "Mass = 4.5"))
    assert err.key == "rotor.Mass" and "did you mean rotor.mass?" in err.why


def test_a_speed_timeout_beyond_the_count_names_the_sample_time() -> None:
    err = _err(MINIMAL.replace("Ts = 100e-6", "Ts = 1.0e-7"))
    assert err.key == "board.speed_timeout" and "sampling.Ts = 1e-07 s" in err.why


def test_unknown_key_inside_known_section() -> None:
    err = _err(MINIMAL.replace("mass = 4.5", "mass = 4.5\ncolour = 1"))
    assert (err.key, err.why) == ("rotor.colour", "unknown key")


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ("[schedule]\npoints = 1\n", "schedule.points"),
        ("[schedule]\npoints = 2.5\n", "schedule.points"),
        ('[schedule]\nmethod = "cubic"\n', "schedule.method"),
        ("[schedule]\nhysteresis = 0.5\n", "schedule.hysteresis"),
        ("[design.fault]\nq = [1.0, 2.0]\n", "design.fault.q"),
        ("[design.fault]\nr = [0.1, 0.0]\n", "design.fault.r"),
        ("[design.fault]\nradius = 1.5\n", "design.fault.radius"),
        ("[design.normal]\nc_att = 2.0\n", "design.normal.c_att"),
        ("[verify]\ngrid_factor = 5\n", "verify.grid_factor"),
        ("[verify]\ngrid_factor = 1000\n", "verify.grid_factor"),  # out of memory
        ("[verify]\ndelay_periods = 2\n", "verify.delay_periods"),
        ("[limits]\ncurrent_max = 0\n", "limits.current_max"),
        ("[fault]\nresidual_min_periods = 0\n", "fault.residual_min_periods"),
        ("[fault]\namp_fault_periods = 0\n", "fault.amp_fault_periods"),
        ("[fault]\nfalse_alarm_probability = 1.0\n", "fault.false_alarm_probability"),
    ],
)
def test_project_keys_are_validated(extra: str, key: str) -> None:
    assert _err(MINIMAL + extra).key == key


def test_syntax_error_names_the_file() -> None:
    err = _err(MINIMAL + "[rotor\n")
    assert err.file == "bad.toml" and "TOML syntax" in err.why


def test_section_that_is_not_a_table() -> None:
    err = _err("rotor = 3\n" + MINIMAL.split("[bearing.A]", 1)[1])
    assert err.key == "rotor"


def test_missing_file() -> None:
    with pytest.raises(ConfigError) as info:
        admit.load("/nonexistent/amb.toml")
    assert info.value.file == "/nonexistent/amb.toml"
    assert "cannot read" in info.value.why


def test_board_defaults_and_shorthand() -> None:
    b = admit.parse(MINIMAL, "m.toml").board
    assert b == admit.load(None).board
    assert b.position_gain == (1e-3 / 4096,) * 4 and b.position_zero == (2048.0,) * 4
    assert b.current_gain == (16.0 / 4096,) * 4 and b.current_zero == (2048.0,) * 4
    assert (b.reference_full_scale, b.reference_pwm_frequency) == (5.0, 50e3)
    assert (b.speed_baud, b.speed_timeout) == (115200, 0.1)
    one = admit.parse(MINIMAL + "[board]\nposition_gain = -3e-7\ncurrent_zero = 2000.5\n")
    assert one.board.position_gain == (-3e-7,) * 4 and one.board.current_zero == (2000.5,) * 4
    # [board] is part of the configuration's hash: the generated amb_board.h depends on it
    assert one.digest != admit.parse(MINIMAL).digest


@pytest.mark.parametrize(
    ("extra", "key", "why"),
    [
        ("position_gain = 0.0", "board.position_gain", "non-zero"),
        ("position_gain = [1e-7, 1e-7, 1e-7]", "board.position_gain", "list of 4"),
        ("position_gain = 1e-3", "board.position_gain", "1e-4"),
        ("current_gain = [0.004, 0.004, 0.004, nan]", "board.current_gain", "finite"),
        ("position_zero = 4096.0", "board.position_zero", "[0, 4095]"),
        ("current_zero = -1.0", "board.current_zero", "[0, 4095]"),
        ("reference_full_scale = 3.0", "board.reference_full_scale", "limits.current_max"),
        ("reference_pwm_frequency = 5e3", "board.reference_pwm_frequency", "10e3"),
        ("speed_baud = 115200.5", "board.speed_baud", "integer"),
        ("speed_timeout = 0.0", "board.speed_timeout", "(0, 5]"),
        ("adc_bits = 12", "board.adc_bits", "unknown key"),
    ],
)
def test_board_keys_are_validated(extra: str, key: str, why: str) -> None:
    err = _err(MINIMAL + "[board]\n" + extra + "\n")
    assert (err.key, why in err.why) == (key, True), err.why


def test_speed_validity_is_a_section_inside_speed() -> None:
    """``[speed.validity]`` is read beside ``speed.max``; its keys are checked by name."""
    cfg = admit.parse(
        MINIMAL + "\n[speed.validity]\nhold_time = 0.25\nrate_max = 50.0\n", "ok.toml"
    )
    assert (cfg.speed_validity.hold_time, cfg.speed_validity.rate_max) == (0.25, 50.0)
    assert cfg.speed_max == admit.parse(MINIMAL, "ok.toml").speed_max
    err = _err(MINIMAL + "\n[speed.validity]\nhold = 1\n")
    assert (err.key, err.why) == (
        "speed.validity.hold",
        "unknown key; did you mean speed.validity.hold_time?",
    )
    err = _err(MINIMAL + "\n[speed.validity]\nhold_time = -1.0\n")
    assert err.key == "speed.validity.hold_time"
    err = _err(MINIMAL + "\n[speed.validity]\nrate_max = 0.0\n")
    assert err.key == "speed.validity.rate_max"
