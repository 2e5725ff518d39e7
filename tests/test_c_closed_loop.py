"""Issue item 4: the generated C in closed loop with the rotor plant at Ts.

The C library is stepped once per period by :func:`amb_codegen.host.simulate.run` with the host
timing of the C interface (README, C API); the plant is the ZOH rotor (all four currents, a
dead actuator's coils carry no current). Every run starts from rest at
``fault.initial_offset`` on each sensor (the deviation the touchdown budget assumes). Runs
last :data:`RUN` seconds.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from amb_codegen import config, design
from amb_codegen.host import simulate
from amb_codegen.verify import touchdown
from amb_codegen.verify.load import CLEARANCE_SHARE
from tests.sim_fixtures import c_controller, default_cfg, default_design, plant

__all__ = ["c_controller", "default_cfg", "default_design", "plant"]

#: Simulated time per run [s]. The fast modes (>= 100 1/s) decay within 50 ms; the fault modes'
#: slowest pole (fault_A's integrators, about 4 1/s per the verification) keeps e^-4 = 2 % of its
#: excitation at the end, so "settled" is judged on the fast modes: see FAST_RIPPLE. 1 s, not
#: 0.3 s: at the table points where the tolerance search raised the rate weights (507-811
#: rad/s in fault mode A of the default) the rotor recovers more slowly after a fault (at
#: 5000 r/min its displacement peaks again near 0.3 s, 4.8 um, and is below 1 um at 1 s).
RUN = 1.0
#: Final window in which settling is judged [s]: at least 0.5 cycle of the slowest oscillatory
#: rigid-body mode at the test speeds (27 Hz), 2 % of the slow time constant (0.25 s).
WINDOW = 0.02
#: Normal mode: its slowest pole (the 2 Hz integral corner, 12.6 1/s) leaves e^-3.8 = 2.3 % of
#: its excitation after 0.3 s (less after RUN); 5 % of the initial offset allows twice that.
NORMAL_FINAL = 0.05
#: Fault modes, fast modes settled: peak-to-peak of every sensor over WINDOW after removing a
#: straight line [m]. A line follows the slow integrator tail to (W / tau)^2 / 8 = 0.08 % of its
#: level (0.2 um at 250 um); an oscillatory mode above 1 um, a tenth of the initial offset,
#: has not decayed.
FAST_RIPPLE = 1e-6
#: Run-down: after the initial transient (RUNDOWN_SKIP) the displacement's maximum over each
#: 50 ms window may not grow by more than 5 % over the previous one: the sweep (a gain switch
#: every table point, 32 ms apart at 1047 rad/s^2) must not excite the rotor. A switch between a
#: table point with eq. 47's weights and one with the tolerance search's (larger rate weights,
#: a larger step of P and D) kicks the lightly damped whirl by a fraction of a micrometre
#: (window peaks up to 1.1 um); growth is allowed while the peak stays below RUNDOWN_KICK,
#: 15 % of the initial offset.
RUNDOWN_SKIP, RUNDOWN_GROWTH, RUNDOWN_KICK = 0.1, 1.05, 0.15

SPEEDS = {"standstill": 0.0, "mid": 0.5, "top": 1.0}  # fractions of speed.max


def y0(cfg: config.Config) -> tuple[float, float, float, float]:
    """Initial sensor positions: the initial offset on every sensor, x and y."""
    o = cfg.fault.initial_offset
    return (o, o, o, -o)


def ripple(res: simulate.Result, window: float) -> float:
    """Largest peak-to-peak of a sensor position about its straight-line fit, final ``window``."""
    m = res.t >= res.t[-1] - window
    t = res.t[m] - res.t[m][0]
    basis = np.vstack([np.ones_like(t), t]).T
    coef = np.linalg.lstsq(basis, res.y[m], rcond=None)[0]
    dev = res.y[m] - basis @ coef
    return float(np.max(dev.max(axis=0) - dev.min(axis=0)))


#: A displacement at this level has settled: ten LSBs of the C's position input (1 nm), where
#: its rounding, not a decaying tail, sets the last digits (fault_B's integrators, 22.6 1/s,
#: leave less than that after RUN).
SETTLED_FLOOR = 10e-9


def settled(res: simulate.Result) -> None:
    """Fast modes decayed (FAST_RIPPLE) and the remaining slow tail shrinking (or gone)."""
    m = res.t >= res.t[-1] - WINDOW
    assert ripple(res, WINDOW) <= FAST_RIPPLE
    r = res.radial[m].max(axis=1)
    assert r[-1] <= max(r[0], SETTLED_FLOOR)


def final_level(res: simulate.Result, window: float) -> float:
    """Largest radial displacement over the final ``window``."""
    return float(res.radial[res.t >= res.t[-1] - window].max())


def report(name: str, res: simulate.Result) -> None:
    print(
        f"{name}: peak {res.peak_radial * 1e6:.1f} um (clearance {res.clearance * 1e6:g}), "
        f"final {final_level(res, WINDOW) * 1e6:.2f} um, ripple {ripple(res, WINDOW) * 1e6:.2f} um"
    )


@pytest.mark.parametrize("speed", list(SPEEDS))
def test_normal_mode_settles(
    speed: str, plant: simulate.Plant, c_controller: simulate.CController
) -> None:
    cfg = plant.cfg
    w = SPEEDS[speed] * cfg.speed_max
    res = simulate.run(plant, c_controller, simulate.Scenario(RUN, ((0.0, w),), y0(cfg)))
    report(f"normal {speed}", res)
    assert np.all(res.mode == simulate.MODE_CODES["NORMAL"])
    assert not res.touched_down
    assert final_level(res, WINDOW) <= NORMAL_FINAL * cfg.fault.initial_offset


@pytest.fixture(scope="module")
def timing(default_cfg: config.Config, default_design: design.Design) -> touchdown.Timing:
    """The touchdown budget of the default."""
    return touchdown.timing(default_cfg, default_design)


def check_fault_run(
    res: simulate.Result,
    cfg: config.Config,
    bearing: str,
    t_fault: float,
    by_flag: bool,
    timing: touchdown.Timing,
) -> None:
    """Switched in time, inside the clearance throughout, settled."""
    mode = simulate.MODE_CODES["FAULT_A" if bearing == "A" else "FAULT_B"]
    ks = res.first_period(mode)
    where = ("bearing A", "bearing B", "sensor A", "sensor B")
    peaks = ", ".join(
        f"{w} {p * 1e6:.0f}" for w, p in zip(where, res.radial.max(axis=0), strict=True)
    )
    switched = "never" if ks is None else f"at {res.t[ks] * 1e3:.1f} ms"
    touched = res.touched_down
    assert not touched, (
        f"touchdown: peaks {peaks} um (clearance {res.clearance * 1e6:g}); switched {switched}"
    )
    if by_flag:
        assert ks is not None
        assert res.t[ks] - t_fault <= timing.flag_detection_time_s + 1e-12
    else:
        # declared by the residual before the rotor leaves half the clearance
        assert ks is not None
        limit = CLEARANCE_SHARE * cfg.fault.touchdown_clearance
        assert res.radial[:ks].max() < limit
    assert np.all(res.mode[ks:] == mode)
    dead = list(simulate.COILS[bearing])
    assert np.all(res.i_ref[ks:, dead] == 0.0)
    settled(res)


@pytest.mark.parametrize("by_flag", [True, False], ids=["flag", "residual"])
@pytest.mark.parametrize("bearing", ["A", "B"])
@pytest.mark.parametrize("speed", list(SPEEDS))
def test_actuator_fault(
    speed: str,
    bearing: str,
    by_flag: bool,
    plant: simulate.Plant,
    c_controller: simulate.CController,
    timing: touchdown.Timing,
) -> None:
    """The actuator dies (coils 0) at the start, with the rotor at the initial offset."""
    cfg = plant.cfg
    w = SPEEDS[speed] * cfg.speed_max
    fault = simulate.Fault(bearing, 0.0, dead=True, flag=by_flag)
    res = simulate.run(plant, c_controller, simulate.Scenario(RUN, ((0.0, w),), y0(cfg), (fault,)))
    report(f"fault {bearing} {'flag' if by_flag else 'residual'} {speed}", res)
    check_fault_run(res, cfg, bearing, 0.0, by_flag, timing)


@pytest.mark.parametrize("bearing", ["A", "B"])
def test_fault_of_a_centred_rotor(
    bearing: str,
    plant: simulate.Plant,
    c_controller: simulate.CController,
    timing: touchdown.Timing,
) -> None:
    """Normal operation first (rotor centred), then the actuator dies, at standstill."""
    cfg = plant.cfg
    t_fault = 0.1
    fault = simulate.Fault(bearing, t_fault)
    scen = simulate.Scenario(RUN + t_fault, ((0.0, 0.0),), y0(cfg), (fault,))
    res = simulate.run(plant, c_controller, scen)
    report(f"centred fault {bearing}", res)
    check_fault_run(res, cfg, bearing, t_fault, False, timing)


def test_fault_mode_run_down(plant: simulate.Plant, c_controller: simulate.CController) -> None:
    """FAULT_A from top speed down to 0 in 1 s (anisotropic k_xA: reachable everywhere)."""
    cfg = plant.cfg
    ramp = 1.0
    scen = simulate.Scenario(
        ramp + 0.1,
        ((0.0, cfg.speed_max), (ramp, 0.0)),
        y0(cfg),
        (simulate.Fault("A", 0.0, flag=True),),
    )
    res = simulate.run(plant, c_controller, scen)
    report("run-down fault_A", res)
    # the flag counts after fault.amp_fault_periods periods; FAULT_A from then on
    q = cfg.fault.amp_fault_periods - 1
    assert np.all(res.mode[:q] == simulate.MODE_CODES["NORMAL"])
    assert np.all(res.mode[q:] == simulate.MODE_CODES["FAULT_A"])
    assert not res.touched_down
    assert np.all(res.i_ref[q:, [0, 2]] == 0.0)
    n = round(0.05 / cfg.Ts)
    k0 = round(RUNDOWN_SKIP / cfg.Ts)
    peaks = [res.radial[k : k + n].max() for k in range(k0, res.t.size - n + 1, n)]
    growth = max(b / a for a, b in itertools.pairwise(peaks))
    print(f"run-down: largest window-to-window growth {growth:.3f}")
    kick = RUNDOWN_KICK * cfg.fault.initial_offset
    for a, b in itertools.pairwise(peaks):
        assert b <= max(RUNDOWN_GROWTH * a, kick), (a, b)
    settled(res)


def test_fig13_off_then_fault_mode(
    plant: simulate.Plant, c_controller: simulate.CController
) -> None:
    """Paper Fig. 13: everything off for 10 ms, then the fault mode (A declared) recovers."""
    cfg = plant.cfg
    w = 523.6  # 5000 r/min
    off = (0.0, 0.010)
    fault = simulate.Fault("A", off[1], dead=True, flag=True)
    scen = simulate.Scenario(RUN, ((0.0, w),), y0(cfg), (fault,), off=off)
    res = simulate.run(plant, c_controller, scen)
    report("fig13", res)
    on = res.t >= off[1] - 1e-12
    assert np.all(res.mode[~on] == simulate.NOT_RUNNING)
    k_on = int(np.flatnonzero(on)[0]) + cfg.fault.amp_fault_periods - 1  # the flag qualified
    assert np.all(
        res.mode[on][: k_on - int(np.flatnonzero(on)[0])] == simulate.MODE_CODES["NORMAL"]
    )
    assert np.all(res.mode[k_on:] == simulate.MODE_CODES["FAULT_A"])
    assert not res.touched_down
    settled(res)


@pytest.mark.parametrize("second_by_flag", [True, False], ids=["flags", "flag+residual"])
def test_double_fault_is_off(
    second_by_flag: bool,
    plant: simulate.Plant,
    c_controller: simulate.CController,
    timing: touchdown.Timing,
) -> None:
    """A fails (flag), then B: mode OFF, every reference 0 from the switch on."""
    cfg = plant.cfg
    faults = (
        simulate.Fault("A", 0.0, flag=True),
        simulate.Fault("B", 0.05, flag=second_by_flag),
    )
    res = simulate.run(plant, c_controller, simulate.Scenario(0.1, ((0.0, 0.0),), y0(cfg), faults))
    k_off = res.first_period(simulate.MODE_CODES["OFF"])
    assert k_off is not None
    assert np.all(res.mode[k_off:] == simulate.MODE_CODES["OFF"])
    assert np.all(res.i_ref[k_off:] == 0.0)
    q = cfg.fault.amp_fault_periods - 1  # the flag counts from then on
    assert np.all(res.mode[q : round(0.05 / cfg.Ts)] == simulate.MODE_CODES["FAULT_A"])
    if second_by_flag:
        assert res.t[k_off] - 0.05 <= timing.flag_detection_time_s + 1e-12


@pytest.mark.parametrize("delay", [0, 1], ids=["host-timing", "firmware-timing"])
def test_no_false_fault_detection(
    delay: int, plant: simulate.Plant, c_controller: simulate.CController
) -> None:
    """Both admissible current-loop timings and a hard load step are not mistaken for a fault.

    The load step (30 N on x and y at the COG, 1.5 N m about each axis) drives references of
    more than the residual threshold within a few periods, the fastest ordinary transient.
    """
    cfg = plant.cfg
    load = simulate.Disturbance(0.05, (1.5, 30.0, -1.5, 30.0))
    scen = simulate.Scenario(
        0.15, ((0.0, 0.5 * cfg.speed_max),), y0(cfg), disturbances=(load,), delay=delay
    )
    res = simulate.run(plant, c_controller, scen)
    report(f"load step, delay {delay}", res)
    residual = c_controller.flags["RESIDUAL_A"] | c_controller.flags["RESIDUAL_B"]
    assert np.all(res.mode == simulate.MODE_CODES["NORMAL"])
    assert not np.any(res.flags & residual)
    assert np.abs(res.i_ref).max() > 10 * cfg.fault.residual_allowance
    assert not res.touched_down
