"""Noise through the implemented loop (:mod:`amb_codegen.verify.noise`) and the derivative's
chosen cutoff (:mod:`amb_codegen.search.cutoff`), against scipy and the C in the loop."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from amb_codegen import admit, config, design, interface
from amb_codegen.cli import main
from amb_codegen.host import simulate
from amb_codegen.quantize.recovery import LIFT_RAMP_TIME
from amb_codegen.search import cutoff
from amb_codegen.verify import noise
from amb_codegen.verify.loops import loop_io, mode_loops
from tests import helpers
from tests.sim_fixtures import c_controller, default_cfg, default_design, plant

__all__ = ["c_controller", "default_cfg", "default_design", "plant"]

#: The doubling iteration against the plain sum of the series: both exact up to round-off.
#: (scipy's default bilinear solver is off by 3e-6 relative on these loops, whose slowest
#: poles lie within 1e-3 of |z| = 1; its direct Kronecker solve agrees to 1e-12.)
LYAP_RTOL = 1e-9
#: Periods of the plain sum: 60 time constants of the slowest pole checked (|z| = 0.99959,
#: fault_A's integrators), so the tail left out is below e^-100 of the sum.
SERIES_PERIODS = 150_000
#: Simulated time per mode [s] and the initial part left out: the start-up lift-off (its
#: ramp from the first period's noisy reading, ~1 um, to 0 over LIFT_RAMP_TIME, 0.25 s, moves
#: the rotor by as much as its noise rms) and 50 ms after it (5 time constants of the normal
#: mode's slowest fast pole).
RUN, SKIP = 2.0, LIFT_RAMP_TIME + 0.05
#: The simulated rms against the Lyapunov rms: the reference noise is nearly white (the
#: derivative of white noise), so 2 s hold ~2e4 independent samples and an rms estimate
#: within 1 % (1 / sqrt(2 N)); 5 % leaves room for the C's rounding to 1 uA and 1 nm.
RMS_TOL = 0.05
#: The fault modes' positions carry a lightly damped mode (damping 0.03 at 27 Hz, a 0.2 s
#: correlation time): 2 s hold only ~10 independent samples of it, so their position rms is
#: compared in the normal mode only, whose position noise decorrelates within ~10 ms.
POS_MODES = ("normal",)
#: Mode -> the dead bearing of the run (flagged by its amplifier from t = 0).
RUNS = {"normal": None, "fault_A": "A", "fault_B": "B"}


def test_doubling_lyapunov_is_the_sum_of_the_series() -> None:
    cfg = helpers.default()
    des = design.design(cfg)
    for name in ("normal", "fault_A"):
        lo = mode_loops(cfg, des.modes[name])
        cl = loop_io(lo, cfg.Ts, 1)
        pick = [0, int(np.argmax(np.abs(np.linalg.eigvals(cl.A)).max(axis=1)))]
        Q = (
            np.einsum("lij,lkj->lik", cl.Bv[pick], cl.Bv[pick]) * 1e-12
            + np.einsum("lij,lkj->lik", cl.Bi[pick], cl.Bi[pick]) * 4e-4
        )
        S = noise.lyapunov(cl.A[pick], Q)
        for k, j in enumerate(pick):
            A, total, term = cl.A[j], Q[k].copy(), Q[k].copy()
            for _ in range(SERIES_PERIODS):
                term = A @ term @ A.T
                total += term
            np.testing.assert_allclose(
                S[k], total, rtol=LYAP_RTOL, atol=LYAP_RTOL * np.abs(total).max()
            )


def test_unstable_loop_has_no_noise_figure() -> None:
    with pytest.raises(ValueError, match="unstable"):
        noise.lyapunov(np.array([[[1.01]]]), np.eye(1)[None])


@pytest.fixture(scope="module")
def noisy_runs(
    plant: simulate.Plant, c_controller: simulate.CController, default_cfg: config.Config
) -> dict[str, simulate.Result]:
    """The C in the loop at standstill with the configured noise, one run per mode."""
    out = {}
    for k, (name, dead) in enumerate(RUNS.items()):
        faults = () if dead is None else (simulate.Fault(dead, 0.0, dead=True, flag=True),)
        sc = simulate.Scenario(
            duration=RUN,
            delay=default_cfg.verify.delay_periods,
            faults=faults,
            sensor_noise=default_cfg.noise.sensor_rms,
            current_noise=default_cfg.noise.current_rms,
            seed=11 + k,
        )
        out[name] = simulate.run(plant, c_controller, sc)
    return out


@pytest.mark.slow
def test_lyapunov_rms_is_the_c_in_the_loop(
    noisy_runs: dict[str, simulate.Result],
    default_cfg: config.Config,
    default_design: design.Design,
) -> None:
    for name, res in noisy_runs.items():
        ms = default_design.modes[name]
        # the mode from the period a flag is qualified in (fault.amp_fault_periods)
        q = default_cfg.fault.amp_fault_periods - 1
        assert set(res.mode[q:].tolist()) == {interface.MODE_CODES[ms.mode.macro]}
        n = noise.mode_noise(default_cfg, ms)
        assert n.speeds[0] == 0.0  # the runs are at standstill
        keep = res.t >= SKIP
        sim_ref = res.i_ref[keep][:, list(ms.mode.actuators)].std(axis=0)
        np.testing.assert_allclose(sim_ref, n.ref[0], rtol=RMS_TOL, err_msg=name)
        if name in POS_MODES:
            np.testing.assert_allclose(res.y[keep].std(axis=0), n.pos[0], rtol=RMS_TOL)


@pytest.mark.slow
def test_no_saturated_period_at_the_target_noise(noisy_runs: dict[str, simulate.Result]) -> None:
    sat = interface.FLAG_MASK["OUTPUT_SAT"]
    for name, res in noisy_runs.items():
        assert int(np.count_nonzero(res.flags & sat)) == 0, name


def test_chosen_cutoff_is_the_highest_that_meets_the_target() -> None:
    cfg = admit.load(None)
    des = design.design(cfg)
    choice = cutoff.resolve(cfg)
    target = cfg.noise.reference_rms_max
    assert choice.chosen and not choice.problem
    assert 1.0 < choice.cutoff_hz < 0.5 / cfg.Ts

    def worst(f: float) -> float:
        c = cutoff.with_cutoff(cfg, f)
        return max(noise.mode_noise(c, ms).worst_ref for ms in des.modes.values())

    assert worst(choice.cutoff_hz) <= target
    assert worst(choice.cutoff_hz * (1.0 + 2.0 * cutoff.REL_RESOLUTION)) > target
    # the raw difference misses the target by far: the filter is what meets it
    assert worst(0.5 / cfg.Ts) > 2.0 * target
    assert all(choice.zones[n] <= choice.raw_zones[n] for n in choice.zones)


#: The noise between table speeds is within a few % of theirs (cutoff.FINE_STEPS' premise).
BETWEEN_TABLE_SPEEDS = 1.1


def test_an_unreachable_noise_target_names_the_least_any_cutoff_reaches() -> None:
    """A 1 mA target: the refusal gives the least worst-mode noise of its scan and where (it
    used to quote the figures at the last cutoff tried, where the normal loop is unstable:
    "normal inf A")."""
    cfg = admit.load(None)
    quiet = dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, reference_rms_max=1e-3))
    problem = cutoff.choose(quiet, design.design(quiet)).problem
    m = re.search(r"the least any cutoff reaches is ([\d.e+-]+) A, at ([\d.e+-]+) Hz", problem)
    assert m, problem
    least, f = float(m.group(1)), float(m.group(2))
    assert "inf" not in problem and least > 1e-3
    des = design.design(cfg)
    c = cutoff.with_cutoff(cfg, f)
    fine = max(noise.mode_noise(c, ms).worst_ref for ms in des.modes.values())
    # the fine grid holds the table speeds: at least their figure (3 digits), a little more
    assert least * (1.0 - 5e-3) <= fine <= BETWEEN_TABLE_SPEEDS * least


def test_adc_step_noise_is_that_of_uniform_steps() -> None:
    cfg = admit.load(None)
    lsb = 1e-3 / 4096  # the default position ADC: 1 mm over 4096 counts
    assert noise.adc_step_rms(cfg) == pytest.approx(lsb / np.sqrt(3.0), rel=1e-12)


def test_design_json_names_the_derivative_filter_in_force(shared_runs: None) -> None:
    """``design --json``'s ``law``: the cutoff is the one the quantized coefficient implements,
    a = coef / 2^coef_bits = 1 - exp(-2 pi f_c Ts)."""
    res = CliRunner().invoke(main, ["design", "--json", "-"])
    assert res.exit_code == 0, res.stderr
    d = json.loads(res.stdout)["law"]["derivative"]
    cfg = admit.load(None)
    a = d["coef"] / 2.0 ** d["coef_bits"]
    assert a == pytest.approx(1.0 - np.exp(-2.0 * np.pi * d["cutoff_hz"] * cfg.Ts), rel=1e-12)
    assert d["cutoff_chosen_by_tool"] is True


def test_saturating_reference_noise_is_refused(tmp_path: Path) -> None:
    """The raw difference (cutoff beyond Nyquist): fault_A's rate-weighted points carry far
    more than half of current_max in rms at 1 um + 20 mA (each reference about 2.2 A rms per
    um through D/Ts alone), so build refuses, naming the mode; no output is written."""
    text = config.default_text()
    assert text.count("\nderivative_cutoff_hz = 0.0 ") == 1
    f = tmp_path / "raw.toml"
    f.write_text(text.replace("\nderivative_cutoff_hz = 0.0 ", "\nderivative_cutoff_hz = 1e6 ", 1))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["build", str(f), "-o", str(out)])
    assert res.exit_code == 1
    first = res.stderr.splitlines()[0]
    assert "reference noise" in first and "half of limits.current_max" in first
    assert not out.exists()
    cfg = helpers.pinned(admit.load(str(f)))
    sat = noise.saturation_refusals(
        cfg, {"x": noise.mode_noise(cfg, design.design(cfg).modes["normal"])}
    )
    assert sat and sat[0].startswith("x: ")  # the normal mode's 2.2 A rms alone is over 2 A
