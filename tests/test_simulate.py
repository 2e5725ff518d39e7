"""The simulation library: plant, host timing, events, and the ctypes harness's conversions."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from amb_codegen import admit, config
from amb_codegen.fixed import round_half_up
from amb_codegen.host import simulate
from amb_codegen.host.harness import FieldSpec
from tests import reference
from tests.cbuild import require

#: A simulated trajectory against a closed form, relative to the largest entry compared (the
#: states and readings span decades and cross zero, so entry by entry is no measure): the
#: closed form A^-1 (e^{At} - I) B u loses digits to the cancellation in e^{At} - I one period
#: in (7e-13 of the largest reading seen) and the simulation accumulates the round-off of up
#: to 200 products; 1e-9 leaves a factor 1000 over that.
TRAJ_RTOL = 1e-9
#: The simulation's ZOH against scipy's expm and scipy.signal's ZOH, relative to the matrix's
#: largest entry: Pade approximants of the same matrix, a few machine epsilons of the largest
#: entry apart (2e-16 seen). Entry by entry is no measure: at speed Phi holds gyroscopic
#: couplings of 1e-16 next to entries of 20 (the tilt stiffness times Ts), and those carry
#: the same absolute error. 1e-12 is 5000 times that.
ZOH_RTOL = 1e-12
#: Sensors -> state -> sensors through the 4x4 sensor geometry (a solve, then the product),
#: relative to the largest reading: round-off times the geometry's condition (17), 8e-17
#: of it seen; 1e-12.
ROUND_TRIP_RTOL = 1e-12


def assert_close_to_scale(got: np.ndarray, ref: np.ndarray, rtol: float) -> None:
    """``got`` equals ``ref`` within ``rtol`` of the largest entry of ``ref``."""
    np.testing.assert_allclose(got, ref, rtol=0, atol=rtol * float(np.max(np.abs(ref))))


class Recorder:
    """A controller returning fixed references and recording what it is given."""

    def __init__(self, ref: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        self.ref = tuple(ref)
        self.inits = 0
        self.seen: list[tuple[tuple[float, ...], tuple[float, ...], float, int]] = []

    def init(self) -> None:
        self.inits += 1

    def step(
        self, pos: Sequence[float], cur: Sequence[float], omega: float, amp_fault: int
    ) -> simulate.StepOutput:
        self.seen.append((tuple(pos), tuple(cur), omega, amp_fault))
        r = self.ref
        return simulate.StepOutput((r[0], r[1], r[2], r[3]), 0, 0)


@pytest.fixture(scope="module")
def cfg() -> config.Config:
    """The default with ideal amplifiers: these tests check the rotor against the paper's
    equations and the host timing; the amplifiers' lag is tests/test_amplifier.py's."""
    return admit.parse(
        config.default_text().replace("bandwidth_hz = 1500.0", "bandwidth_hz = 0.0"), "ideal.toml"
    )


@pytest.fixture(scope="module")
def plant(cfg: config.Config) -> simulate.Plant:
    return simulate.Plant.from_config(cfg)


def test_open_loop_growth_equals_eigenvalue(cfg: config.Config, plant: simulate.Plant) -> None:
    """Released along its fastest unstable mode, the uncontrolled rotor grows as exp(lambda t)."""
    A, _, Cs = reference.plant(cfg, 0.0, "AB")
    w, V = np.linalg.eig(A)
    j = int(np.argmax(w.real))
    lam, v = float(w[j].real), np.real(V[:, j])
    y0 = Cs @ v
    y0 *= 1e-6 / np.max(np.abs(y0))
    # the harness starts at rest; start the mode through the state directly
    z0 = v * (1e-6 / np.max(np.abs(Cs @ v)))
    n = 200
    Phi, _ = plant.discrete(0.0)
    z = z0
    for _ in range(n):
        z = Phi @ z
    expected = z0 * np.exp(lam * n * cfg.Ts)
    assert_close_to_scale(z, expected, TRAJ_RTOL)
    # and run() reproduces the same propagation from rest: y grows at most as fast as exp(lambda t)
    res = simulate.run(plant, Recorder(), simulate.Scenario(duration=n * cfg.Ts, y0=tuple(y0)))
    growth = np.max(np.abs(res.y[-1])) / np.max(np.abs(res.y[0]))
    assert growth <= np.exp(lam * (n - 1) * cfg.Ts) * (1 + TRAJ_RTOL)
    assert growth >= np.cosh(lam * (n - 1) * cfg.Ts) * (1 - TRAJ_RTOL)


def test_zoh_current_step_matches_analytic(cfg: config.Config, plant: simulate.Plant) -> None:
    """Constant currents from rest: z(t) = A^-1 (e^{At} - I) B u at every sample."""
    u = np.array([0.3, -0.2, 0.1, 0.05])
    n = 150
    res = simulate.run(plant, Recorder(u.tolist()), simulate.Scenario(duration=n * cfg.Ts))
    A, B, Cs = reference.plant(cfg, 0.0, "AB")
    for k in (1, 10, 75, n - 1):
        z = np.linalg.solve(A, (scipy.linalg.expm(A * k * cfg.Ts) - np.eye(8)) @ B @ u)
        assert_close_to_scale(res.y[k], Cs @ z, TRAJ_RTOL)
    np.testing.assert_array_equal(res.current, np.broadcast_to(u, (n, 4)))


def test_force_step_matches_analytic(cfg: config.Config, plant: simulate.Plant) -> None:
    """A COG load step at t1 acts like M^-1 f held from the first period at or after t1."""
    f = np.array([0.01, 2.0, -0.02, -1.0])
    n, k1 = 100, 20
    scen = simulate.Scenario(
        duration=n * cfg.Ts, disturbances=(simulate.Disturbance(k1 * cfg.Ts, tuple(f)),)
    )
    res = simulate.run(plant, Recorder(), scen)
    A, _, Cs = reference.plant(cfg, 0.0, "AB")
    m, Ie = cfg.rotor.mass, cfg.rotor.Ie
    Bf = np.vstack([np.zeros((4, 4)), np.diag([1 / Ie, 1 / m, 1 / Ie, 1 / m])])
    np.testing.assert_array_equal(res.y[: k1 + 1], 0.0)
    for k in (k1 + 1, k1 + 30, n - 1):
        dt = (k - k1) * cfg.Ts
        z = np.linalg.solve(A, (scipy.linalg.expm(A * dt) - np.eye(8)) @ Bf @ f)
        assert_close_to_scale(res.y[k], Cs @ z, TRAJ_RTOL)


def test_gyroscopic_plant_at_speed(cfg: config.Config, plant: simulate.Plant) -> None:
    """At speed the ZOH equals expm of the independent A(Omega), Omega on the speed grid."""
    for w in (0.0, 523.6, cfg.speed_max):
        w_grid = round(w / simulate.SPEED_RESOLUTION) * simulate.SPEED_RESOLUTION
        assert abs(w_grid - w) <= simulate.SPEED_RESOLUTION / 2
        A, B, _ = reference.plant(cfg, w_grid, "AB")
        Phi, Gamma = plant.discrete(w)
        assert_close_to_scale(Phi, scipy.linalg.expm(A * cfg.Ts), ZOH_RTOL)
        assert_close_to_scale(Gamma[:, :4], reference.zoh(A, B, cfg.Ts)[1], ZOH_RTOL)


def test_host_timing_dead_coil_and_delay(cfg: config.Config, plant: simulate.Plant) -> None:
    """cur at period k is the coil current of period k-1; a dead bearing's coils carry 0."""
    u = (0.5, 0.6, 0.7, 0.8)
    rec = Recorder(u)
    Ts = cfg.Ts
    scen = simulate.Scenario(
        duration=10 * Ts, faults=(simulate.Fault("A", 4 * Ts, dead=True, flag=True),)
    )
    res = simulate.run(plant, rec, scen)
    assert rec.seen[0][1] == (0.0, 0.0, 0.0, 0.0)
    for k in range(1, 5):
        assert rec.seen[k][1] == u
    assert rec.seen[5][1] == (0.0, 0.6, 0.0, 0.8)
    assert [s[3] for s in rec.seen] == [0] * 4 + [1] * 6
    np.testing.assert_array_equal(res.current[4:], np.broadcast_to((0.0, 0.6, 0.0, 0.8), (6, 4)))
    np.testing.assert_array_equal(res.i_ref, np.broadcast_to(u, (10, 4)))
    # one period of actuation delay: the coil follows the reference a period later
    rec = Recorder(u)
    res = simulate.run(plant, rec, simulate.Scenario(duration=5 * Ts, delay=1))
    np.testing.assert_array_equal(res.current[0], 0.0)
    assert rec.seen[1][1] == (0.0, 0.0, 0.0, 0.0)
    assert rec.seen[2][1] == u


def test_off_window_and_speed_profile(cfg: config.Config, plant: simulate.Plant) -> None:
    Ts = cfg.Ts
    rec = Recorder((1.0, 1.0, 1.0, 1.0))
    scen = simulate.Scenario(
        duration=20 * Ts, speed=((0.0, 100.0), (20 * Ts, 300.0)), off=(5 * Ts, 10 * Ts)
    )
    res = simulate.run(plant, rec, scen)
    assert rec.inits == 2
    assert len(rec.seen) == 15
    assert np.all(res.mode[5:10] == simulate.NOT_RUNNING)
    np.testing.assert_array_equal(res.current[5:10], 0.0)
    assert rec.seen[5][1] == (0.0, 0.0, 0.0, 0.0)  # first period after the window
    np.testing.assert_allclose([s[2] for s in rec.seen[:5]], 100.0 + 10.0 * np.arange(5))


def test_radial_displacement(plant: simulate.Plant) -> None:
    """Pure translation and pure tilt about the COG."""
    z = np.zeros(8)
    z[1], z[3] = 3e-6, 4e-6
    np.testing.assert_allclose(plant.radial(z), 5e-6, rtol=1e-12)
    z = np.zeros(8)
    z[0] = 1e-3  # beta: x displacement p * beta
    np.testing.assert_allclose(plant.radial(z), 1e-3 * np.abs(plant.axial), rtol=1e-12)
    y = (1e-5, -2e-5, 3e-6, 4e-6)
    assert_close_to_scale(plant.sensors(plant.state_at_rest(y)), np.array(y), ROUND_TRIP_RTOL)


def test_field_conversions() -> None:
    pos = FieldSpec("pos", "int32_t", 4, 1e-9, 0.0)
    assert pos.to_raw(1.23456e-6) == 1235
    assert pos.to_raw(-3.0) == -(2**31)
    assert pos.to_raw(3.0) == 2**31 - 1
    assert pos.to_phys(1235) == pytest.approx(1.235e-6)
    biased = FieldSpec("adc", "uint16_t", 1, 0.5, 32768.0)
    assert biased.to_raw(0.0) == 32768
    assert biased.to_raw(-1.0) == 32766
    assert biased.to_phys(0) == -16384.0
    assert biased.to_raw(1e9) == 65535
    flags = FieldSpec("mode", "uint16_t", 1, None, 0.0)
    assert flags.to_raw(3) == 3
    assert flags.to_phys(3) == 3.0
    # halves round up, as every conversion of the quantizer does (not to even)
    raw = FieldSpec("cur", "int32_t", 4, None, 0.0)
    assert [raw.to_raw(v) for v in (0.5, 1.5, 2.5, -0.5, -2.5)] == [1, 2, 3, 0, -2]


def test_round_half_up_is_exact_for_floats() -> None:
    rng = np.random.default_rng(11)
    xs = np.concatenate(
        [rng.uniform(-1e6, 1e6, 2000), np.arange(-20, 20) + 0.5, [0.49999999999999994, -0.5]]
    )
    for x in xs:
        assert round_half_up(float(x)) == round_half_up(Fraction(float(x)))
    with pytest.raises(ValueError, match="ctype"):
        FieldSpec.from_json({"name": "x", "ctype": "int8_t"})


ECHO_H = """#include <stdint.h>
typedef struct { int16_t pos[4]; uint32_t cur[4]; int32_t omega; uint16_t amp_fault; } amb_input_t;
typedef struct { int32_t i_ref[4]; uint16_t mode; uint16_t flags; } amb_output_t;
void amb_init(void);
void amb_step(const amb_input_t *in, amb_output_t *out);
"""
ECHO_C = """#include "echo.h"
static int32_t n;
void amb_init(void) { n = 0; }
void amb_step(const amb_input_t *in, amb_output_t *out) {
    int j;
    for (j = 0; j < 4; ++j) out->i_ref[j] = (int32_t)in->pos[j] * 1000 + (int32_t)in->cur[j];
    out->mode = in->amp_fault;
    out->flags = (uint16_t)(in->omega + n++);
}
"""
ECHO_MANIFEST = {
    "structs": {
        "amb_input_t": [
            {"name": "pos", "ctype": "int16_t", "count": 4, "scale": 1e-8, "offset": 0},
            {"name": "cur", "ctype": "uint32_t", "count": 4, "scale": 1e-3, "offset": 10000},
            {"name": "omega", "ctype": "int32_t", "count": 1, "scale": 0.5, "offset": 0},
            {"name": "amp_fault", "ctype": "uint16_t", "count": 1},
        ],
        "amb_output_t": [
            {"name": "i_ref", "ctype": "int32_t", "count": 4, "scale": 1e-3, "offset": 0},
            {"name": "mode", "ctype": "uint16_t", "count": 1},
            {"name": "flags", "ctype": "uint16_t", "count": 1},
        ],
    },
    "modes": {"NORMAL": 0, "FAULT_A": 1, "FAULT_B": 2, "OFF": 3},
    "flags": {"SPEED_RANGE": 1},
}


def test_harness_builds_structures_from_manifest(tmp_path: Path) -> None:
    """A synthetic library with mixed C types and an offset: layout and conversions."""
    (tmp_path / "echo.h").write_text(ECHO_H)
    (tmp_path / "echo.c").write_text(ECHO_C)
    (tmp_path / "manifest.json").write_text(json.dumps(ECHO_MANIFEST))
    lib = tmp_path / "libecho.so"
    subprocess.run(
        [require("gcc"), "-shared", "-fPIC", "-O1", "-o", str(lib), str(tmp_path / "echo.c")],
        check=True,
    )
    ctl = simulate.CController.load(lib, tmp_path / "manifest.json")
    ctl.init()
    out = ctl.step_raw({"pos": [1, -2, 3, -4], "cur": [5, 6, 7, 8], "omega": 100, "amp_fault": 3})
    assert out == {"i_ref": (1005, -1994, 3007, -3992), "mode": (3,), "flags": (100,)}
    # physical: pos 1e-8 m/LSB, cur (raw - 10000) * 1e-3 A, i_ref 1e-3 A/LSB
    s = ctl.step((1e-8, 2e-8, 0.0, -1e-8), (0.0, 0.001, -0.002, 1.0), 10.0, 2)
    assert s.i_ref == pytest.approx((11.0, 12.001, 9.998, 10.0))
    assert (s.mode, s.flags) == (2, 21)
    ctl.init()
    assert ctl.step_raw({})["flags"] == (0,)
    assert ctl.spec("cur").offset == 10000.0
    assert ctl.modes["OFF"] == 3
