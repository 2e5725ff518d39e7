"""Every check runs when the configuration is loaded: exit 2 naming the file and the key.

Before these checks moved to the loader, each input below was accepted by ``analyze`` and
``design`` and refused only by ``build``, after the design (exit 1 "design rejected" for most,
without the key), or not at all.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from amb_codegen import admit, config
from amb_codegen.cli import main
from amb_codegen.errors import ConfigError

#: (old text of the default file, new text, the key the error must name).
REFUSED = [
    ("points = 32", "points = 64", "schedule.points"),
    ("points = 32", "points = 4096", "schedule.points"),
    ("sensor_range = 500e-6", "sensor_range = 10.0", "limits.sensor_range"),
    ("sensor_range = 500e-6", "sensor_range = 501e-6", "limits.sensor_range"),
    ("current_sensor_range = 8.0", "current_sensor_range = 9.0", "limits.current_sensor_range"),
    ("integrator_max = 2.0", "integrator_max = 1e12", "limits.integrator_max"),
    ("integrator_max = 2.0", "integrator_max = 1e-7", "limits.integrator_max"),
    ("initial_offset = 10e-6", "initial_offset = 1e-3", "fault.initial_offset"),
    # on x and y at once: sqrt(2) x 89 um = 125.9 um radially, past half the 250 um clearance
    ("initial_offset = 10e-6", "initial_offset = 89e-6", "fault.initial_offset"),
    ("Ts = 100e-6", "Ts = 1.0", "sampling.Ts"),
    ("Ts = 100e-6", "Ts = 1e-9", "sampling.Ts"),
    ("Ts = 100e-6", "Ts = 100.003e-6", "sampling.Ts"),
    ("speed_baud = 115200", "speed_baud = 2000000", "board.speed_baud"),
    ("max = 1047.2", "max = 3e6", "speed.max"),
    # beyond int32 in mrad/s: named before the rate test, which that range breaks too
    ("max = 1047.2", "max = 1e9", "speed.max"),
    # the firmware's rate test would need more than 2^31 periods to cover the speed range
    ("rate_max = 100.0", "rate_max = 1e-3", "speed.validity.rate_max"),
    ("rate_max = 100.0", "rate_max = 0.0", "speed.validity.rate_max"),
    ("ready_timeout = 2.0", "ready_timeout = 0.0", "board.ready_timeout"),
    # the rotor would fall into its bearings at 3.2e8 rad/s: 3.2e4 per period
    ("mass = 4.5", "mass = 1e-12", "rotor.mass"),
    # the tilt: 1e-9 kg m^2 between the bearings' negative stiffnesses
    ("Ie = 0.0239", "Ie = 1e-9", "rotor.Ie"),
    # 1 uA would move bearing A's equilibrium by 3e19 m
    ("ki = 26.0", "ki = 1e30", "bearing.A.ki"),
]


def _text(old: str, new: str) -> str:
    text = config.default_text()
    assert old in text, old
    return text.replace(old, new)


@pytest.mark.parametrize(("old", "new", "key"), REFUSED)
def test_refused_at_load_naming_the_key(old: str, new: str, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        admit.parse(_text(old, new), "bad.toml")
    assert (info.value.file, info.value.key) == ("bad.toml", key), str(info.value)
    assert "\n" not in str(info.value)


def test_a_sample_period_must_hold_whole_carrier_periods() -> None:
    """ePWM1's sync restarts the 50 kHz reference carrier (20 us) every sample period: 50 us
    would cut it at 2.5 periods, 12 us before its first; 40 kHz (25 us) fits 50 us."""
    for ts in ("Ts = 50e-6", "Ts = 12e-6"):
        with pytest.raises(ConfigError) as info:
            admit.parse(_text("Ts = 100e-6", ts), "bad.toml")
        assert info.value.key == "board.reference_pwm_frequency", str(info.value)
        assert "must divide the sample period" in info.value.why
    text = _text("Ts = 100e-6", "Ts = 50e-6").replace(
        "reference_pwm_frequency = 50000.0", "reference_pwm_frequency = 40000.0"
    )
    admit.parse(text, "ok.toml")


def test_speed_timeout_beyond_the_period_counter() -> None:
    # 5 s at 50 us is 100 000 periods, more than the uint16 counter holds
    text = _text("speed_timeout = 0.1", "speed_timeout = 5.0").replace("Ts = 100e-6", "Ts = 50e-6")
    with pytest.raises(ConfigError) as info:
        admit.parse(text, "bad.toml")
    assert info.value.key == "board.speed_timeout"


def test_current_max_beyond_int32_microamperes() -> None:
    text = _text("current_max = 4.0 ", "current_max = 1e4 ").replace(
        "reference_full_scale = 5.0", "reference_full_scale = 1e4"
    )
    with pytest.raises(ConfigError) as info:
        admit.parse(text, "bad.toml")
    assert info.value.key == "limits.current_max"


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("points = 32", "points = 45"),  # 45 x 182 = 8190 words
        ("Ts = 100e-6", "Ts = 60e-6"),  # 3 periods of the 50 kHz reference carrier
        # sqrt(2) x 88 um = 124.5 um radially: below half the 250 um clearance
        ("initial_offset = 10e-6", "initial_offset = 88e-6"),
        ("integrator_max = 2.0", "integrator_max = 2000.0"),
        # sqrt(103 600 N/m / 0.01 kg) = 3219 rad/s: 0.32 per period
        ("mass = 4.5", "mass = 0.01"),
        # 1 uA moves bearing A's equilibrium by 0.82 um
        ("ki = 26.0", "ki = 25000.0"),
    ],
)
def test_edges_that_still_load(old: str, new: str) -> None:
    admit.parse(_text(old, new), "ok.toml")


def test_interpolate_has_no_threshold_tables() -> None:
    # 46 x 176 = 8096 words: allowed for interpolate, 46 x 182 = 8372 refused for nearest
    text = _text("points = 32", "points = 46")
    with pytest.raises(ConfigError):
        admit.parse(text)
    admit.parse(text.replace('method = "nearest"', 'method = "interpolate"'))


@pytest.mark.parametrize("cmd", ["analyze", "design", "build", "report"])
@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("points = 32", "points = 64", "schedule.points"),
        ("sensor_range = 500e-6", "sensor_range = 10.0", "limits.sensor_range"),
        ("Ts = 100e-6", "Ts = 1.0", "sampling.Ts"),
    ],
)
def test_every_command_exits_2_before_designing(
    tmp_path: Path, cmd: str, old: str, new: str, key: str
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(_text(old, new))
    out = tmp_path / "out"
    args = [cmd, str(bad)] + (["-o", str(out)] if cmd in ("build", "report") else [])
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, res.output
    (line,) = res.stderr.splitlines()
    assert line.startswith(f"error: {bad}: {key}: "), line
    assert not out.exists()


def test_a_non_integer_is_named_with_its_value() -> None:
    for text, shown in (
        ("points = 32.0", "got a number 32.0"),
        ('points = "many"', "got a string 'many'"),
    ):
        with pytest.raises(config.ConfigError) as exc:
            admit.parse(config.default_text().replace("points = 32", text), "x.toml")
        assert str(exc.value) == f"x.toml: schedule.points: expected an integer, {shown}"


def test_a_non_boolean_is_named_in_words() -> None:
    """The type a boolean key got is named in words whatever it is (a trial found "got int"
    beside "got a string")."""
    for text, shown in (("enabled = 1", "an integer"), ('enabled = "yes"', "a string")):
        on = re.sub(r"(?m)^enabled = false .*# run the notch.*$", text, config.default_text())
        with pytest.raises(config.ConfigError) as exc:
            admit.parse(on, "x.toml")
        assert str(exc.value) == (
            f"x.toml: unbalance_rejection.enabled: expected true or false, got {shown}"
        )


def test_an_int32_range_refusal_names_the_keys_largest_value() -> None:
    """The speed input is an int32 in mrad/s: speed.max at most (2^31 - 1) / 1000 rad/s, which
    the refusal names in the key's unit; that value itself loads, one mrad/s more does not."""
    most = (2**31 - 1) / 1000.0  # 2147483.647 rad/s
    with pytest.raises(ConfigError) as info:
        admit.parse(_text("max = 1047.2", "max = 1e9"), "bad.toml")
    assert info.value.key == "speed.max"
    assert f"(speed.max at most {most:.10g} rad/s)" in str(info.value), str(info.value)
    admit.parse(_text("max = 1047.2", f"max = {most:.10g}"), "ok.toml")
    with pytest.raises(ConfigError):
        admit.parse(_text("max = 1047.2", f"max = {most + 1e-3:.10g}"), "bad.toml")
