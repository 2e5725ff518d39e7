"""Unbalance rejection in the loop: the C of the default with force
rejection enabled (``tests/conftest.py::notch_build``: band [300, 1047.2] rad/s, fades of
50 rad/s, epsilon 20 1/s) alone on the host plant with the default's 2 um static + 20 urad
couple unbalance, at firmware timing (delay 1); its integer model in lockstep
(:class:`tests.lockstep.Lockstep`: every period bit for bit, and its fade weight to read).

Figures come from demodulating the coil references at the rotor's angle over whole windows of
periods (the plant's unbalance turns with that angle): a synchronous amplitude per coil. The
level without the notch is the linear loop's (:func:`tests.lockstep.linear_sync_current`),
which the C without the notch matches to 2 % (``tests/test_load_sim.py``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from amb_codegen import config, design, pipeline
from amb_codegen.emit import render
from amb_codegen.host import simulate
from amb_codegen.host.intmodel import IntController
from amb_codegen.interface import MODE_CODES
from amb_codegen.quantize import notch as qn
from amb_codegen.quantize import notch_term
from amb_codegen.verify import notch as vn
from amb_codegen.verify import notch_ramp
from amb_codegen.verify.points import axial_positions, point_map
from tests import cbuild
from tests.lockstep import (
    WINDOW,
    Lockstep,
    linear_sync_current,
    linear_sync_sensors,
    sync_amplitude,
)
from tests.sim_fixtures import default_cfg, plant

__all__ = ["default_cfg", "plant"]


@pytest.fixture(scope="module")
def cfg(notch_build: pipeline.Run) -> config.Config:
    assert notch_build.pinned is not None
    return notch_build.pinned


@pytest.fixture(scope="module")
def des(notch_build: pipeline.Run) -> design.Design:
    assert notch_build.design is not None
    return notch_build.design


@pytest.fixture(scope="module")
def ctl(notch_c: cbuild.CBuild) -> Lockstep:
    return Lockstep(
        simulate.CController.load(notch_c.lib, notch_c.manifest), IntController(notch_c.quantized)
    )


def _orbit(
    cfg: config.Config, res: simulate.Result, scen: simulate.Scenario, w: float, windows: int
) -> np.ndarray:
    """The synchronous orbit's radius [m] (its ellipse's semi-major axis) at each of
    :data:`~amb_codegen.verify.points.POINTS` over the last ``windows`` windows: the sensors'
    phasors (x and y at A and B), carried to the bearing planes along the rigid axis
    (:func:`~amb_codegen.verify.points.point_map`); the radius is the forward circle's plus the
    backward circle's, ``|X - jY| / 2 + |X + jY| / 2``. The window's mean rejects the loop's
    own transients (non-synchronous), which the largest radial displacement would include."""
    rev = 2.0 * np.pi / (w * cfg.Ts)
    win = round(max(1, round(WINDOW / rev)) * rev) * windows
    phi = scen.angle_at(res.t[-win:])
    z = 2.0 * (res.y[-win:] * np.exp(-1j * phi[:, None])).mean(axis=0)  # xA, xB, yA, yB
    X, Y = point_map(cfg) @ z[:2], point_map(cfg) @ z[2:]
    return np.asarray(np.abs(X - 1j * Y) / 2.0 + np.abs(X + 1j * Y) / 2.0, dtype=float)


def _scenario(
    cfg: config.Config, w: float, duration: float, start: float = 0.0, **kw: object
) -> simulate.Scenario:
    return simulate.Scenario(
        duration,
        speed=kw.pop("speed", ((0.0, w),)),  # type: ignore[arg-type]
        unbalance=simulate.Unbalance(cfg.unbalance.eccentricity, cfg.unbalance.couple, start=start),
        delay=cfg.verify.delay_periods,
        **kw,  # type: ignore[arg-type]
    )


def _range_flags(ctl: Lockstep, res: simulate.Result) -> int:
    """Periods with AMB_FLAG_SENSOR_RANGE (the notch's saturation raises it)."""
    return int(np.count_nonzero(res.flags & ctl.flags["SENSOR_RANGE"]))


#: The unbalance's step [s]: the loop has settled from rest (normal mode's slowest pole
#: >= 12.6 1/s: 0.4 s, e^-5) and the notch has faded in (qn.FADE_TIME) on a rotor without it.
STEP = 0.4


#: The steady cases: the mode (its other actuator flagged dead from the start) and the
#: target speed [rad/s] (the fine grid's nearest is run): both ends of the band in the normal
#: mode, each fault mode inside it.
CASES = (("normal", 350.0), ("normal", 1000.0), ("fault_A", 600.0), ("fault_B", 800.0))


@pytest.fixture(scope="module")
def steady(
    cfg: config.Config, des: design.Design, ctl: Lockstep, plant: simulate.Plant
) -> dict[tuple[str, float], tuple[simulate.Result, simulate.Scenario, float]]:
    """Each of :data:`CASES`: the unbalance steps on at :data:`STEP` and acts for 0.6 s; the
    linear loop's synchronous current without the notch."""
    out = {}
    for mode, target in CASES:
        w, pred = linear_sync_current(cfg, des.modes[mode], target)
        dead = () if mode == "normal" else (simulate.Fault(mode[-1], 0.0, flag=True),)
        scen = _scenario(cfg, w, STEP + 0.6, start=STEP, faults=dead)
        out[mode, w] = (simulate.run(plant, ctl, scen), scen, pred)
        assert ctl.weights[round(STEP / cfg.Ts)] == qn.ONE  # faded in before the step
    return out


def test_force_rejection_in_the_loop(
    cfg: config.Config,
    ctl: Lockstep,
    steady: dict[tuple[str, float], tuple[simulate.Result, simulate.Scenario, float]],
) -> None:
    """In the first window after the step the synchronous current is at least half the level
    without the notch (the notch converges at ~eps/2 = 10 1/s: it has not yet); from 0.3 s
    after the step on within 10 % of it (the issue's convergence), at the end >= 20 dB below;
    the synchronous orbit at every point (:func:`_orbit`) within the rotor's own e + chi |p|
    plus 10 %; no saturation
    (SENSOR_RANGE) and the mode held."""
    own = cfg.unbalance.eccentricity + cfg.unbalance.couple * np.abs(axial_positions(cfg))
    for (mode, w), (res, scen, pred) in steady.items():
        sync, win = sync_amplitude(res, scen, w)
        amp = sync.max(axis=1)
        k0 = -(-round(STEP / cfg.Ts) // win)  # the first whole window after the step
        assert amp[k0] >= 0.5 * pred, (mode, w, amp[k0] / pred)
        k03 = -(-(round((STEP + 0.3) / cfg.Ts)) // win)  # the first window after 0.3 s
        assert amp[k03:].max() <= 0.1 * pred, (mode, w, amp[k03:].max() / pred)
        assert amp[-1] <= 0.1 * pred, (mode, w)
        orbit = _orbit(cfg, res, scen, w, 4)
        print(
            f"{mode} {w:.1f} rad/s: {pred * 1e3:.1f} mA without the notch, "
            f"{20 * np.log10(amp[-1] / pred):.1f} dB with it; orbit / own {orbit / own}"
        )
        assert np.all(orbit <= 1.1 * own), (mode, w, orbit, own)
        assert _range_flags(ctl, res) == 0
        held = res.mode[round(STEP / cfg.Ts) :]
        assert (held == MODE_CODES[mode.upper()]).all(), mode


def test_speed_invalid_fades_the_notch_out(
    cfg: config.Config, ctl: Lockstep, plant: simulate.Plant
) -> None:
    """At 600 rad/s with the notch converged, speed_ok = 0 for 0.25 s: the weight falls to 0
    within qn.FADE_TIME and the synchronous current returns to the level without the notch
    (the C's fallback gains in force then: >= 10 x the converged level); no reference step
    larger than the unbalance's own change in a period plus 10 mA (bumpless)."""
    scen = _scenario(cfg, 600.0, 0.95, speed_invalid=(simulate.SpeedInvalid(0.6, 0.85),))
    res = simulate.run(plant, ctl, scen)
    w = np.array(ctl.weights) / qn.ONE
    k = round(0.6 / cfg.Ts)
    fade = round(qn.FADE_TIME / cfg.Ts)
    assert w[k - 1] == 1.0 and w[k + fade] == 0.0
    sync, win = sync_amplitude(res, scen, 600.0)
    amp = sync.max(axis=1)
    on, off = amp[k // win - 1], amp[(k + round(0.25 / cfg.Ts)) // win]
    assert on <= 0.1 * off
    steps = np.abs(np.diff(res.i_ref[k - 10 : k + fade + 10], axis=0)).max()
    sync_step = off * 600.0 * cfg.Ts  # the unbalance current's own change in a period
    assert steps <= sync_step + 0.01
    assert _range_flags(ctl, res) == 0


def test_fault_while_the_notch_runs(
    cfg: config.Config, des: design.Design, ctl: Lockstep, plant: simulate.Plant
) -> None:
    """At 600 rad/s with the notch converged (0.5 s), amplifier B fails: the C switches to
    FAULT_B with the notch running (its state and output kept, fault_B's gain from the
    switch on), bumpless: no reference step above 20 mA (the output needs no change: with no
    synchronous force the rotor's orbit is the same whatever holds it; measured 2 mA, against
    0.33 A with T behind the integration and 0.16 A without the notch), the rotor within a
    tenth of the clearance, and 0.6 s later the synchronous current is >= 20 dB below
    fault_B's without the notch."""
    t_f = 0.5
    w, pred = linear_sync_current(cfg, des.modes["fault_B"], 600.0)
    scen = _scenario(cfg, w, t_f + 0.6, faults=(simulate.Fault("B", t_f, flag=True),))
    res = simulate.run(plant, ctl, scen)
    k = round(t_f / cfg.Ts)
    step = np.abs(np.diff(res.i_ref[k - 1 :], axis=0)).max()
    print(f"fault B: largest reference step {step:.4f} A, radial {res.radial[k:].max():.3g} m")
    assert step <= 0.02
    assert (res.mode[k + cfg.fault.amp_fault_periods :] == MODE_CODES["FAULT_B"]).all()
    assert not res.touched_down
    # the switch's transient: within a tenth of the clearance (the trips sit at 2/3)
    assert res.radial[k:].max() < 0.1 * cfg.fault.touchdown_clearance
    sync, _ = sync_amplitude(res, scen, w)
    assert sync[-1].max() <= 0.1 * pred
    assert _range_flags(ctl, res) == 0


@pytest.fixture(scope="module")
def notch_tab(notch_build: pipeline.Run) -> vn.NotchTable:
    assert notch_build.notch is not None
    return notch_build.notch.modes["normal"].table


def test_run_up_through_the_fade_in(
    cfg: config.Config,
    des: design.Design,
    ctl: Lockstep,
    plant: simulate.Plant,
    notch_tab: vn.NotchTable,
) -> None:
    """A run-up at 100 rad/s^2 (speed.validity.rate_max) from 230 rad/s through the fade
    (250-300 rad/s) and three table points' changes, then 0.3 s at the speed reached (~400):
    the weight follows the speed's fade, no store saturates, no trip, and at the end the
    synchronous current is >= 20 dB below the linear loop's without the notch. Bumpless:
    where the scheduler's table point changes, T steps by 12-21 %, but it acts before the
    notch's integration, so its output does not jump: no reference step above 10 mA (the
    loop without the notch steps by up to 4 mA on this run-up; T behind the integration, as
    Herzog writes it, kicked by 60-120 mA)."""
    w, pred = linear_sync_current(cfg, des.modes["normal"], 400.0)
    t_up = (w - 230.0) / 100.0
    scen = _scenario(cfg, w, t_up + 0.3, speed=((0.0, 230.0), (t_up, w)))
    res = simulate.run(plant, ctl, scen)
    weight = np.array(ctl.weights) / qn.ONE
    speed = scen.speed_at(res.t)
    # the fade's weight, at most FADE_TIME's step behind it (the ramp moves it 0.2 a period)
    assert np.all(np.abs(weight - np.clip((speed - 250.0) / 50.0, 0.0, 1.0)) < 1e-3)
    steps = np.abs(np.diff(res.i_ref, axis=0))[round(0.3 / cfg.Ts) :].max()
    print(f"run-up: largest reference step {steps * 1e3:.2f} mA")
    assert steps <= 0.01
    assert _range_flags(ctl, res) == 0 and (res.mode == MODE_CODES["NORMAL"]).all()
    sync, win = sync_amplitude(res, scen, w)
    assert sync[-1].max() <= 0.1 * pred
    # the build's ramp verification (verify/notch_ramp.py: the linear loop on a staircase of
    # 0.25 rad/s steps) against this run on the stretch it judges (330 rad/s on) while the
    # speed still rises: the same largest synchronous reference within 25 % (the C's 0.02 s
    # demodulation windows of a changing speed; measured 0.49 against 0.49 mA)
    up, _ = notch_ramp.ramps(cfg, des.modes["normal"], notch_tab, 100.0)
    mid = (np.arange(sync.shape[0]) + 0.5) * win * cfg.Ts
    rising = (scen.speed_at(mid) >= 330.0) & (mid < t_up)
    on_c = float(sync[rising].max())
    on_linear = float(up.with_notch[up.judged & (up.speeds <= w)].max())
    print(f"run-up 330-{w:.0f} rad/s: C {on_c * 1e3:.3f} mA, ramp check {on_linear * 1e3:.3f} mA")
    assert on_c == pytest.approx(on_linear, rel=0.25)


def test_the_ramp_check_refuses_a_ramp_too_fast_for_the_notch(
    cfg: config.Config, des: design.Design, notch_tab: vn.NotchTable
) -> None:
    """At 1000 rad/s^2 the run-up is judged from 600 rad/s (0.3 s after full weight) and
    passes, leaving 4.5 % (the notch converges at ~eps/2 = 10 1/s and lags its target by about
    (2/eps) |dX/dOmega| rate); at 5000 rad/s^2 it leaves the band before the notch has had
    0.3 s at full weight: refused."""
    fast, _ = notch_ramp.ramps(cfg, des.modes["normal"], notch_tab, 1000.0)
    assert fast.passed and 0.01 < fast.ratio < 0.1
    too_fast, _ = notch_ramp.ramps(cfg, des.modes["normal"], notch_tab, 5000.0)
    assert not too_fast.passed and not too_fast.judged.any()
    rc = notch_ramp.RampCheck(5000.0, {"normal": (too_fast, too_fast)})
    assert "speed.validity.rate_max" in rc.refusals()[0]


@pytest.fixture(scope="module")
def displacement(
    cfg: config.Config,
    des: design.Design,
    notch_build: pipeline.Run,
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[config.Config, Lockstep]:
    """Displacement rejection on band [300, 1000] (its normal mode fails a corner above
    1020 rad/s, README): the build's integer tables with their notch replaced by this one's,
    as ``build`` attaches it (:func:`~amb_codegen.quantize.notch_term.attach`), rendered and
    compiled; its integer model in lockstep."""
    r = replace(cfg.unbalance_rejection, objective="displacement", band=(300.0, 1000.0))
    dcfg = replace(cfg, unbalance_rejection=r)
    assert notch_build.quantized is not None
    qz = notch_build.quantized
    bare = {
        n: replace(t, law=type(t.law)(t.law.mode, t.law.terms[1:])) for n, t in qz.modes.items()
    }
    tabs = {n: vn.table(dcfg, ms) for n, ms in des.modes.items()}
    qz = notch_term.attach(
        dcfg, replace(qz, modes=bare), {n: (t.speeds, t.T, t.reads_y) for n, t in tabs.items()}
    )
    b = cbuild.from_files(render.render(dcfg, qz), tmp_path_factory.mktemp("disp") / "amb", qz)
    return dcfg, Lockstep(simulate.CController.load(b.lib, b.manifest), IntController(qz))


@pytest.mark.parametrize(("mode", "target"), [("normal", 600.0), ("fault_A", 600.0)])
def test_displacement_rejection_in_the_loop(
    mode: str,
    target: float,
    des: design.Design,
    displacement: tuple[config.Config, Lockstep],
    plant: simulate.Plant,
) -> None:
    """The unbalance steps on at :data:`STEP`: 0.3 s later the synchronous orbit at the
    sensors the notch reads (all four; fault_A: bearing B's, x_B and y_B) is within 10 % of
    the linear loop's without the notch and at the end >= 20 dB below it, with every coil's
    synchronous current within ``limits.current_max`` (the notch buys the orbit with
    current); no saturation, the mode held."""
    dcfg, ctl = displacement
    w, _ = linear_sync_current(dcfg, des.modes[mode], target)
    without = linear_sync_sensors(dcfg, des.modes[mode], target)
    dead = () if mode == "normal" else (simulate.Fault(mode[-1], 0.0, flag=True),)
    scen = _scenario(dcfg, w, STEP + 0.6, start=STEP, faults=dead)
    res = simulate.run(plant, ctl, scen)
    read = [1, 3] if mode == "fault_A" else [0, 1, 2, 3]
    orbit, win = sync_amplitude(res, scen, w, signal=res.y[:, read])
    ratio = orbit / without[read]
    k03 = -(-(round((STEP + 0.3) / dcfg.Ts)) // win)
    print(f"displacement {mode} {w:.1f} rad/s: orbit ratio at the end {ratio[-1]}")
    assert ratio[k03:].max() <= 0.1, (mode, ratio[k03:].max(axis=0))
    assert ratio[-1].max() <= 0.1, mode
    cur, _ = sync_amplitude(res, scen, w)
    print(f"  synchronous current {cur[-1]} A")
    assert cur[-1].max() <= dcfg.limits.current_max
    assert _range_flags(ctl, res) == 0
    held = res.mode[round(STEP / dcfg.Ts) :]
    assert (held == MODE_CODES[mode.upper()]).all(), mode


def test_displacement_rejection_through_a_run_up(
    des: design.Design, displacement: tuple[config.Config, Lockstep], plant: simulate.Plant
) -> None:
    """The run-up of :func:`test_run_up_through_the_fade_in` (100 rad/s^2 from 230 rad/s,
    then 0.3 s at ~400) with displacement rejection: no trip, no saturation, no reference step
    above 10 mA (bumpless across the fade and the table changes, as force rejection), and at
    the end the synchronous orbit at every sensor >= 20 dB below the linear loop's."""
    dcfg, ctl = displacement
    w, _ = linear_sync_current(dcfg, des.modes["normal"], 400.0)
    without = linear_sync_sensors(dcfg, des.modes["normal"], 400.0)
    t_up = (w - 230.0) / 100.0
    scen = _scenario(dcfg, w, t_up + 0.3, speed=((0.0, 230.0), (t_up, w)))
    res = simulate.run(plant, ctl, scen)
    steps = np.abs(np.diff(res.i_ref, axis=0))[round(0.3 / dcfg.Ts) :].max()
    print(f"displacement run-up: largest reference step {steps * 1e3:.2f} mA")
    assert steps <= 0.01
    assert _range_flags(ctl, res) == 0 and (res.mode == MODE_CODES["NORMAL"]).all()
    orbit, _ = sync_amplitude(res, scen, w, signal=res.y)
    assert (orbit[-1] / without).max() <= 0.1, orbit[-1] / without
