"""The schema is the single source: dataclasses, default file and README derive from it."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import random
import re
import tomllib
import typing
from pathlib import Path

import pytest

from amb_codegen import admit, config
from amb_codegen.admit import reference
from amb_codegen.config import text
from amb_codegen.config.sections import Config

README = Path(__file__).resolve().parents[1] / "README.md"

#: Digest of the embedded default configuration as the hand-kept ``default.toml`` gave it
#: (commit 79bf107): the generated default must load the very same values.
HAND_KEPT_DEFAULT_DIGEST = "a2c7d67be8280b1d4f5777e7c46ab69d942ba70c67db14d2deb22e4247c59d83"
#: The physical keys the file format fixes as required (no default).
REQUIRED = {
    "rotor.mass",
    "rotor.Ip",
    "rotor.Ie",
    "bearing.A.position",
    "bearing.A.ki",
    "bearing.A.kx",
    "bearing.B.position",
    "bearing.B.ki",
    "bearing.B.kx",
    "sensor.A.position",
    "sensor.B.position",
    "speed.max",
    "sampling.Ts",
}

SEED = 20260101


def test_dataclass_fields_correspond_to_schema_keys() -> None:
    """One field per key, same names, same order, same types; one Config field per section."""
    hints = typing.get_type_hints(Config)
    # ``bending`` is the [[bending]] array of tables (amb_codegen.config.schema_bending)
    fields = [f.name for f in dataclasses.fields(Config) if f.name not in ("source", "bending")]
    assert fields == [f for sec in config.SCHEMA.values() for f in sec.fields]
    for section, sec in config.SCHEMA.items():
        if sec.cls is None:
            assert len(sec.fields) == len(sec.keys), section
            for field, key in zip(sec.fields, sec.keys.values(), strict=True):
                assert hints[field] == key.check.annotation, f"{section}: {field}"
            continue
        assert hints[sec.field] is sec.cls, section
        assert isinstance(sec.cls, type) and dataclasses.is_dataclass(sec.cls)
        cls_hints = typing.get_type_hints(sec.cls)
        assert [f.name for f in dataclasses.fields(sec.cls)] == list(sec.keys), section
        for name, key in sec.keys.items():
            assert cls_hints[name] == key.check.annotation, f"{section}.{name}"


def test_required_keys_are_the_physical_data() -> None:
    required = {
        f"{s}.{k}"
        for s, sec in config.SCHEMA.items()
        for k, key in sec.keys.items()
        if key.required
    }
    assert required == REQUIRED
    for sec in config.SCHEMA.values():
        for key in sec.keys.values():
            assert (key.example is not None) == key.required
            assert key.help and "\n" not in key.help


#: Keys added since the hand-kept file, with their defaults: the static load and unbalance the
#: build checks, the fault modes' integral-weight factor, the tolerance box, the derivative's
#: filter, the amplifier, the noise, the fault detector's CUSUM and flag qualification, the
#: speed validity and the amplifiers' ready wait, the trips and the landing, the bending modes.
ADDED_SINCE_HAND_KEPT = {
    "fault.residual_allowance": 0.1,
    "fault.residual_min_periods": 3,
    "fault.false_alarm_periods": 1_000_000,
    "fault.false_alarm_probability": 1e-3,
    "fault.amp_fault_periods": 3,
    "load": {"force": 0.0, "direction_deg": 0.0},
    "unbalance": {"eccentricity": 2e-6, "couple": 20e-6, "grade": 0.0},
    "fault_design.integral_weight_factor": (1.0, 1.0),
    "tolerance": {
        "mass": 0.1,
        "Ie": 0.1,
        "Ip": 0.0,
        "ki": (0.1, 0.1),
        "kx": (0.2, 0.2),
        "bending_frequency": 0.1,
    },
    # the bending modes (issue 21): the array and the keys only they read
    "bending": (),
    "verify.bending_damping_min": 0.005,
    "law": {"derivative_cutoff_hz": 0.0},
    "amplifier": {"bandwidth_hz": 1500.0, "slew_rate": 5000.0},
    "noise": {"sensor_rms": 1e-6, "current_rms": 0.02, "reference_rms_max": 0.5},
    "speed_validity": {"hold_time": 0.03, "rate_max": 100.0},
    "board.ready_timeout": 2.0,
    "board.overrun_limit": 3,
    # the 2014 paper's bending filter (eq. 23), per mode: normal, fault_A, fault_B
    "bending_filter": {
        "enabled": False,
        "lowpass_hz": (600.0, 0.0, 0.0),
        "lowpass_damping": (0.1, 0.5, 0.5),
        "numerator_hz": (1000.0, 1000.0, 1000.0),
        "numerator_damping": (1.0, 1.0, 1.0),
        "denominator_hz": (1000.0, 1000.0, 1000.0),
        "denominator_damping": (1.0, 1.0, 1.0),
        "prewarp_hz": 840.0,
    },
    # unbalance rejection (issue 22), off by default
    "unbalance_rejection": {
        "enabled": False,
        "objective": "force",
        "band": (300.0, 1047.2),
        "fade": 50.0,
        "epsilon": 20.0,
    },
    # the trips and the landing (AMB_CMD_LAND)
    "fault.trip_fraction": 2.0 / 3.0,
    "fault.trip_periods": 5,
    "fault.vibration_level": 0.5,
    "fault.vibration_time": 0.05,
    "fault.landing_time": 0.25,
}
#: Hand-kept keys removed since, with their hand-kept values (put back for the digest): the
#: fixed-threshold residual detector the CUSUM replaced.
REMOVED_SINCE_HAND_KEPT = {"fault.residual_threshold": 1.0, "fault.residual_periods": 20}


def _hand_kept_digest(cfg: Config) -> str:
    """SHA-256 of ``cfg``'s canonical values without :data:`ADDED_SINCE_HAND_KEPT`."""
    values = dataclasses.asdict(cfg)
    values.pop("source")
    for dotted, default in ADDED_SINCE_HAND_KEPT.items():
        *path, last = dotted.split(".")
        parent = values
        for p in path:
            parent = parent[p]
        assert parent.pop(last) == default, dotted
    for dotted, value in REMOVED_SINCE_HAND_KEPT.items():
        section, key = dotted.split(".")
        values[section][key] = value
    canon = json.dumps(values, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()


def test_default_file_loads_the_hand_kept_values() -> None:
    """The hand-kept values are unchanged; the keys added since have the defaults named above."""
    assert _hand_kept_digest(admit.load(None)) == HAND_KEPT_DEFAULT_DIGEST
    parsed = admit.parse(admit.default_text(), "init.toml")
    assert _hand_kept_digest(parsed) == HAND_KEPT_DEFAULT_DIGEST


def test_the_loaders_default_is_inits_file_but_for_the_rules_comments() -> None:
    """The embedded default the loader parses is ``init``'s file with the same values; only
    the range comments of the keys that rules report (one floor up) are shorter."""
    mine, init = config.default_text(), admit.default_text()
    assert tomllib.loads(mine) == tomllib.loads(init)
    assert len(mine.splitlines()) == len(init.splitlines())
    assert mine != init  # the rules' conditions are in init's comments only
    for a, b in zip(mine.splitlines(), init.splitlines(), strict=True):
        assert a.split("#")[0] == b.split("#")[0]


def test_default_file_writes_every_key_once_with_its_value() -> None:
    raw = tomllib.loads(admit.default_text())
    for section, sec in config.SCHEMA.items():
        table = raw
        for part in section.split("."):
            table = table[part]
        # a section inside this one ([speed.validity] in [speed]) is its own section
        own = [k for k in table if f"{section}.{k}" not in config.SCHEMA]
        assert own == list(sec.keys), section
        for name, key in sec.keys.items():
            assert table[name] == key.value, f"{section}.{name}"
    for line in admit.default_text().splitlines():
        if "=" in line.split("#")[0]:
            assert "#" in line, line  # every key has its comment


def test_literals_read_back_exactly() -> None:
    rng = random.Random(SEED)
    values = [0.0, 1e-3, 100e-6, 2.44140625e-7, 50e3, 1e12, -0.099, 1e-300, 6.02e23]
    values += [rng.uniform(-1, 1) * 10.0 ** rng.randint(-12, 12) for _ in range(2000)]
    for v in values:
        assert tomllib.loads(f"x = {text.literal(v)}")["x"] == v, v
    assert text.literal(100e-6) == "100e-6" and text.literal(2.44140625e-7) == "2.44140625e-7"


def test_readme_reference_is_the_generated_table() -> None:
    readme = README.read_text(encoding="utf-8")
    match = re.search(
        re.escape(reference.BEGIN) + r"\n(.*?)" + re.escape(reference.END), readme, re.S
    )
    assert match, "README lacks the generated configuration reference"
    assert match.group(1) == reference.markdown_table()


def test_reference_has_every_key_with_unit_default_and_range() -> None:
    table = reference.markdown_table()
    for section, sec in config.SCHEMA.items():
        for name in sec.keys:
            assert f"| `{section}.{name}` |" in table
    for key in ("schedule.update_divider", "verify.grid_factor", "board.speed_baud"):
        row = next(r for r in table.splitlines() if f"`{key}`" in r)
        assert "..." in row, row  # the range
    row = next(r for r in table.splitlines() if "`fault.residual_min_periods`" in r)
    assert "1 ... 1000" in row


@pytest.mark.parametrize("section", ["rotor", "bearing.A", "design.fault", "board"])
def test_unknown_key_is_still_named(section: str) -> None:
    with pytest.raises(config.ConfigError) as info:
        admit.parse(config.default_text().replace(f"\n[{section}]", f"\n[{section}]\nbogus = 1"))
    assert info.value.key == f"{section}.bogus"
