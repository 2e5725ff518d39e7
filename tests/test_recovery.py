"""Recovery (``AMB_CMD_CLEAR_FAULT``) with the generated C in closed loop, and its verification.

From FAULT_A / FAULT_B the repaired bearing's coils are probed, then the normal law takes over
without a kick; the probe refuses while the amplifier flags or while a coil does not carry
the probe. From OFF the rotor, resting against the retainer (the touchdown contact of
:class:`amb_codegen.host.simulate.Contact`), is lifted to the centre. The lift-off's linear
verification (:mod:`amb_codegen.verify.liftoff`) is checked against the C in the loop.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from amb_codegen import config, pipeline
from amb_codegen.host import simulate as sim
from amb_codegen.interface import FLAG_MASK, MODE_CODES
from amb_codegen.quantize.recovery import LIFT_TIME_MAX, Recovery, recovery
from amb_codegen.summary import build_summary
from amb_codegen.verify import liftoff
from tests.sim_fixtures import c_controller, default_cfg, plant

__all__ = ["c_controller", "default_cfg", "plant"]

CLEAR = 1  # AMB_CMD_CLEAR_FAULT
NORMAL, OFF = MODE_CODES["NORMAL"], MODE_CODES["OFF"]
#: Fault at FAULT_T (by the amplifier's flag), repaired at REPAIR_T, command at COMMAND_T [s]:
#: the fault mode has held the rotor for 140 ms when it is asked to recover.
FAULT_T, REPAIR_T, COMMAND_T = 0.01, 0.1, 0.15
SPEEDS = {"standstill": 0.0, "top": 1.0}  # fractions of speed.max
#: The reference step at the switch to NORMAL, noise-free [A]: the transfer makes the first
#: reference equal the last one (to the 1 uA of the reference's rounding); a kick from the
#: normal law's different output would be tenths of an ampere.
SWITCH_STEP_MAX = 1e-3
#: Rotor near the centre through the recovery, noise-free [m]: at the command the fault mode
#: still holds the rotor up to fault.initial_offset off centre (its slow integrators); the
#: probe and the switch may add as much again.
NEAR_FACTOR = 2.0
#: Centred at the end of a recovery run [m]: the normal law has pulled the rotor back.
END_CENTRED = 1e-6
#: Noise of the machine the default is designed for (noise.sensor_rms, noise.current_rms).
SENSOR_NOISE, CURRENT_NOISE = 1e-6, 0.02
#: Under that noise the rotor stays within this share of the clearance through a recovery
#: (fault_A's noise alone is 2.6 um rms at a sensor).
NOISY_SHARE = 0.2
#: Lift-off: the rotor's rest positions (direction at bearing A, tilt of bearing B's).
RESTS = {
    "x": (0.0, 0.0),
    "y": (np.pi / 2, 0.0),
    "225deg": (5 * np.pi / 4, 0.0),
    "crossed": (2.0, np.pi),
}
#: Lift-off: both amplifiers fail at 0, are repaired at LIFT_REPAIR_T, command at LIFT_T [s].
LIFT_REPAIR_T, LIFT_T = 0.02, 0.05
#: The C in the loop against the linear verification's prediction (from the worst rest
#: position for one coil): relative agreement of the peak current. The C starts
#: fault.amp_fault_periods (3) periods later: OFF is declared once both flags are qualified, and
#: in those periods the free rotor drifts outwards from rest, which the linear loop (starting at
#: rest) leaves out; with the quantized gains and the ramp's integer rounding: 4.9 % on the
#: default (one period of drift gave 3 %).
AGREE = 0.06
#: ... and of the whole reference, relative to the peak: the speed that drift gives the rotor
#: drives the derivative in the first milliseconds (0.10 A of 0.66 A on the default; 0.034 A
#: with one period of drift).
SERIES_AGREE = 0.2


@pytest.fixture(scope="module")
def rc(default_build: pipeline.Run) -> Recovery:
    """The recovery's constants of the compiled default."""
    q = default_build.quantized
    assert q is not None
    return recovery(q.limits, q.Ts)


def _run(plant: sim.Plant, ctl: sim.CController, sc: sim.Scenario) -> tuple[sim.Result, int]:
    res = sim.run(plant, ctl, sc)
    return res, int(np.searchsorted(res.t, COMMAND_T - 1e-9))


def _recovery_scenario(
    cfg: config.Config, bearing: str, speed: float, **kw: object
) -> sim.Scenario:
    o = cfg.fault.initial_offset
    base = dict(
        duration=0.35,
        speed=((0.0, speed * cfg.speed_max),),
        y0=(o, o, o, -o),
        faults=(sim.Fault(bearing, FAULT_T, flag=True),),
        repairs=(sim.Repair(bearing, REPAIR_T),),
        commands=(sim.Command(COMMAND_T, CLEAR),),
        delay=cfg.verify.delay_periods,
    )
    base.update(kw)
    return sim.Scenario(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize("speed", SPEEDS.values(), ids=SPEEDS.keys())
@pytest.mark.parametrize("bearing", ["A", "B"])
def test_return_to_normal_without_kick(
    plant: sim.Plant,
    c_controller: sim.CController,
    default_cfg: config.Config,
    rc: Recovery,
    bearing: str,
    speed: float,
) -> None:
    cfg = default_cfg
    res, k0 = _run(plant, c_controller, _recovery_scenario(cfg, bearing, speed))
    fault_mode = MODE_CODES[f"FAULT_{bearing}"]
    flag = FLAG_MASK[f"FAULT_{bearing}_DETECTED"]
    assert res.mode[k0 - 1] == fault_mode and res.flags[k0 - 1] & flag
    k = res.first_period(NORMAL, after=COMMAND_T)
    assert k is not None, "no return to NORMAL"
    # the probe, its release and the switch: NORMAL right after them, for good
    assert k - k0 == rc.probe_total, (k, k0)
    assert (res.mode[k:] == NORMAL).all() and not (res.flags[k:] & flag).any()
    coils = sim.COILS[bearing]
    assert np.all(res.current[k0 + rc.probe_on // 2 : k0 + rc.probe_on, list(coils)] > 0.0)
    step = float(np.abs(res.i_ref[k] - res.i_ref[k - 1]).max())
    assert step <= SWITCH_STEP_MAX, step
    near = NEAR_FACTOR * cfg.fault.initial_offset
    assert res.radial[k0:].max() <= near, res.radial[k0:].max()
    assert res.radial[-1].max() <= END_CENTRED


def test_return_to_normal_under_noise(
    plant: sim.Plant, c_controller: sim.CController, default_cfg: config.Config
) -> None:
    """The probe passes under the machine's noise (a 1.5 kHz amplifier, 20 mA rms on the
    current) and the rotor stays near the centre."""
    cfg = default_cfg
    sc = _recovery_scenario(
        cfg, "A", 1.0, sensor_noise=SENSOR_NOISE, current_noise=CURRENT_NOISE, seed=11
    )
    res, k0 = _run(plant, c_controller, sc)
    k = res.first_period(NORMAL, after=COMMAND_T)
    assert k is not None and (res.mode[k:] == NORMAL).all()
    assert res.radial[k0:].max() <= NOISY_SHARE * cfg.fault.touchdown_clearance


def test_no_recovery_while_the_amplifier_flags(
    plant: sim.Plant, c_controller: sim.CController, default_cfg: config.Config
) -> None:
    sc = _recovery_scenario(
        default_cfg, "B", 0.0, repairs=(), commands=(sim.Command(COMMAND_T, CLEAR, 500),)
    )
    res, k0 = _run(plant, c_controller, sc)
    assert (res.mode[k0:] == MODE_CODES["FAULT_B"]).all()
    assert (res.flags[k0:] & FLAG_MASK["FAULT_B_DETECTED"]).all()
    assert not res.i_ref[k0:, list(sim.COILS["B"])].any()  # not even probed


def test_no_recovery_while_a_coil_does_not_follow(
    plant: sim.Plant, c_controller: sim.CController, default_cfg: config.Config, rc: Recovery
) -> None:
    """The flag clears but the coils stay dead: the probe is tried and refused; once the coils
    are repaired the same command returns to NORMAL."""
    cfg = default_cfg
    sc = _recovery_scenario(
        cfg,
        "A",
        0.0,
        repairs=(sim.Repair("A", REPAIR_T, coils=False), sim.Repair("A", 0.25)),
        commands=(sim.Command(COMMAND_T, CLEAR), sim.Command(0.3, CLEAR)),
        duration=0.45,
    )
    res, k0 = _run(plant, c_controller, sc)
    a = list(sim.COILS["A"])
    k1 = int(np.searchsorted(res.t, 0.3 - 1e-9))
    assert np.allclose(res.i_ref[k0, a], rc.probe / 1e6)  # probed...
    assert (res.mode[k0:k1] == MODE_CODES["FAULT_A"]).all()  # ... and refused
    assert not res.i_ref[k0 + rc.probe_on : k1, a].any()
    k = res.first_period(NORMAL, after=0.3)
    assert k == k1 + rc.probe_total


def _lift_scenario(
    cfg: config.Config, rest: tuple[float, float], speed: float, noise: bool = False
) -> sim.Scenario:
    return sim.Scenario(
        duration=LIFT_T + 0.65,
        speed=((0.0, speed * cfg.speed_max),),
        y0=sim.resting(cfg, *rest),
        faults=(sim.Fault("A", 0.0, flag=True), sim.Fault("B", 0.0, flag=True)),
        repairs=(sim.Repair("A", LIFT_REPAIR_T), sim.Repair("B", LIFT_REPAIR_T)),
        commands=(sim.Command(LIFT_T, CLEAR),),
        delay=cfg.verify.delay_periods,
        sensor_noise=SENSOR_NOISE if noise else 0.0,
        current_noise=CURRENT_NOISE if noise else 0.0,
        seed=5,
        contact=sim.Contact(),
    )


def centred_after(res: sim.Result, cfg: config.Config, t0: float) -> float:
    """Time from ``t0`` after which the rotor stays within fault.initial_offset at both bearing
    planes (inf: not by the end)."""
    out = np.flatnonzero(res.radial[:, :2].max(axis=1) > cfg.fault.initial_offset)
    if out.size and out[-1] == res.t.size - 1:
        return float("inf")
    return float(res.t[out[-1] + 1] - t0) if out.size else 0.0


def _qualified(cfg: config.Config) -> int:
    """The first period in which flags raised from the start count (fault.amp_fault_periods
    consecutive periods, the first being period 0)."""
    return cfg.fault.amp_fault_periods - 1


def _lift(
    plant: sim.Plant, ctl: sim.CController, cfg: config.Config, sc: sim.Scenario
) -> tuple[float, float]:
    """Run a lift-off; check the phases; its peak reference [A] and time to centred [s]."""
    res = sim.run(plant, ctl, sc)
    k0 = int(np.searchsorted(res.t, LIFT_T - 1e-9))
    c = cfg.fault.touchdown_clearance
    # resting against the retainer in OFF (held by the contact; OFF once both flags have been
    # qualified), then lifted in NORMAL
    q = _qualified(cfg)
    assert (res.mode[q:k0] == OFF).all()
    assert res.radial[k0 - 1, :2].min() >= c and res.radial[:k0, :2].max() <= 1.01 * c
    assert (res.mode[k0:] == NORMAL).all()
    return float(np.abs(res.i_ref[k0:]).max()), centred_after(res, cfg, LIFT_T)


@pytest.mark.parametrize("speed", SPEEDS.values(), ids=SPEEDS.keys())
@pytest.mark.parametrize("rest", RESTS.values(), ids=RESTS.keys())
def test_lift_off_from_the_retainer(
    plant: sim.Plant,
    c_controller: sim.CController,
    default_build: pipeline.Run,
    rest: tuple[float, float],
    speed: float,
) -> None:
    """Noise-free: within the current limit, centred in time, and within the verification's
    margin over the linear loop's verified peak."""
    cfg, lc = default_build.cfg, default_build.liftoff
    assert lc is not None
    peak, t = _lift(plant, c_controller, cfg, _lift_scenario(cfg, rest, speed))
    assert peak <= cfg.limits.current_max
    assert peak <= liftoff.CURRENT_MARGIN * lc.worst_current.peak_current
    assert t <= LIFT_TIME_MAX, t
    print(f"lift-off {rest} at {speed * cfg.speed_max:.0f} rad/s: {peak:.3f} A, {t:.4f} s")


def test_lift_off_under_noise(
    plant: sim.Plant, c_controller: sim.CController, default_cfg: config.Config
) -> None:
    cfg = default_cfg
    peak, t = _lift(plant, c_controller, cfg, _lift_scenario(cfg, RESTS["crossed"], 1.0, True))
    assert peak <= cfg.limits.current_max
    assert t <= LIFT_TIME_MAX, t


def test_no_lift_off_while_an_amplifier_flags(
    plant: sim.Plant, c_controller: sim.CController, default_cfg: config.Config
) -> None:
    sc = replace(
        _lift_scenario(default_cfg, RESTS["x"], 0.0),
        repairs=(sim.Repair("B", LIFT_REPAIR_T),),
        duration=LIFT_T + 0.05,
    )
    res = sim.run(plant, c_controller, sc)
    q = _qualified(default_cfg)
    assert (res.mode[q:] == OFF).all() and not res.i_ref[q:].any()


# ---------------------------------------------------------------------------------------------
# the verification
# ---------------------------------------------------------------------------------------------
def test_verification_agrees_with_the_c_in_the_loop(
    plant: sim.Plant, c_controller: sim.CController, default_build: pipeline.Run
) -> None:
    """The linear lift-off's worst current (0 rad/s, the firmware's delay) is what the C draws
    from the rest position the verification finds worst, on a free rotor (no contact, as the
    linear loop), and the C's rotor is centred no later than the verified bound."""
    cfg, des = default_build.pinned, default_build.design
    assert des is not None
    delay = cfg.verify.delay_periods
    speeds, u, q = liftoff.responses(cfg, des.modes["normal"], delay)
    loop = int(np.flatnonzero(speeds == 0.0)[0])
    c = cfg.fault.touchdown_clearance
    h = u[loop]  # (period, coil, column of p)
    score = np.linalg.norm(h[..., [0, 2]], axis=-1) + np.linalg.norm(h[..., [1, 3]], axis=-1)
    k, coil = np.unravel_index(int(np.argmax(score)), score.shape)
    p = np.zeros(4)
    for cols in ([0, 2], [1, 3]):
        p[cols] = c * h[k, coil, cols] / np.linalg.norm(h[k, coil, cols])
    predicted = float(c * score[k, coil])
    y0 = liftoff.plane_to_sensors(cfg) @ p
    n0 = cfg.fault.amp_fault_periods
    sc = sim.Scenario(
        duration=0.7,
        y0=(float(y0[0]), float(y0[1]), float(y0[2]), float(y0[3])),
        faults=(sim.Fault("A", 0.0, flag=True), sim.Fault("B", 0.0, flag=True)),
        # OFF is declared in the period the flags are qualified (period n0 - 1), the lift-off
        # starts in the next
        repairs=(sim.Repair("A", n0 * cfg.Ts), sim.Repair("B", n0 * cfg.Ts)),
        commands=(sim.Command(n0 * cfg.Ts, CLEAR),),
        delay=delay,
    )
    res = sim.run(plant, c_controller, sc)
    drawn = float(np.abs(res.i_ref[n0:, coil]).max())
    assert abs(drawn - predicted) <= AGREE * predicted, (drawn, predicted)
    # the whole reference of that coil follows the linear prediction, n0 periods later
    lin = h[: res.t.size - n0, coil] @ p
    assert np.abs(res.i_ref[n0:, coil] - lin).max() <= SERIES_AGREE * predicted
    peak, t = liftoff.worst(cfg, u, q)
    assert np.isclose(peak[loop], predicted)
    assert centred_after(res, cfg, n0 * cfg.Ts) <= t[loop] + cfg.Ts


def test_verification_in_the_build(default_build: pipeline.Run) -> None:
    lc = default_build.liftoff
    assert lc is not None and lc.ok
    cfg = default_build.cfg
    speeds = {p.speed_rad_s for p in lc.points}
    assert len(speeds) == cfg.schedule.points
    assert {p.delay for p in lc.points} == {0, cfg.verify.delay_periods}
    assert liftoff.text(lc) in build_summary(default_build)


def test_refuses_a_lift_off_beyond_the_current_limit(default_build: pipeline.Run) -> None:
    """A current limit below the lift-off's peak is refused, naming the key; the advised limit
    passes when checked again."""
    cfg, des = default_build.pinned, default_build.design
    assert des is not None and default_build.liftoff is not None
    low = default_build.liftoff.worst_current.peak_current
    bad = replace(cfg, limits=replace(cfg.limits, current_max=low))
    lc = liftoff.check(bad, des)
    assert not lc.ok
    lines = lc.refusals()
    assert lines[0].startswith("lift-off: peak current") and "limits.current_max" in lines[0]
    assert "retainer" in lines[0]
    advice = next(x for x in lines if x.startswith("remedy (checked"))
    value = float(advice.rsplit("=", 1)[1])
    fixed = replace(cfg, limits=replace(cfg.limits, current_max=value))
    assert liftoff.check(fixed, des, advise=False).ok


def test_lift_off_remedy_is_a_configuration_the_loader_takes(
    default_build: pipeline.Run,
) -> None:
    """A board whose PWM full scale is the current limit: the advised larger limit comes with
    the full scale it needs (the loader refuses a limit beyond it), and both applied pass."""
    from amb_codegen.admit import rules

    cfg, des = default_build.pinned, default_build.design
    assert des is not None and default_build.liftoff is not None
    low = default_build.liftoff.worst_current.peak_current
    bad = replace(
        cfg,
        limits=replace(cfg.limits, current_max=low),
        board=replace(cfg.board, reference_full_scale=low),
    )
    rules.check(bad)
    advice = next(x for x in liftoff.check(bad, des).refusals() if x.startswith("remedy (chec"))
    assert "limits.current_max = " in advice and "board.reference_full_scale = " in advice
    value = float(advice.split("limits.current_max = ", 1)[1].split(",", 1)[0])
    full = float(advice.rsplit("board.reference_full_scale = ", 1)[1])
    fixed = replace(
        bad,
        limits=replace(bad.limits, current_max=value),
        board=replace(bad.board, reference_full_scale=full),
    )
    rules.check(fixed)
    assert liftoff.check(fixed, des, advise=False).ok


def test_refuses_a_lift_off_that_is_not_centred_in_time(default_build: pipeline.Run) -> None:
    """Centred within a tenth of a micrometre takes the normal loop's slow integral corner:
    longer than 0.5 s, refused with the time."""
    cfg, des = default_build.pinned, default_build.design
    assert des is not None
    tight = replace(cfg, fault=replace(cfg.fault, initial_offset=1e-7))
    lc = liftoff.check(tight, des, advise=False)
    assert not lc.ok
    assert any("centred (within 0.1 um)" in x and "> 0.5 s" in x for x in lc.refusals())


#: The integer ramp's reference against the ideal y0 n / N [nm]: the reference's rounding (1/2)
#: plus half a count of the step's rounding per period, N / 2^(f + 1) nm (0.3 nm by default).
RAMP_TOL_NM = 1.0


@pytest.mark.parametrize("y0", [500_000, -500_000, 123_457, -1, 0])
def test_lift_off_ramp_follows_the_ideal_ramp(default_cfg: config.Config, y0: int) -> None:
    """The firmware's incremental ramp (start y0 2^f, a fixed step a period) gives, in every
    period of the lift-off, the reference y0 n / N to within a nanometre, and stays in int32."""
    from amb_codegen.quantize.limits import declared_limits

    lim = declared_limits(default_cfg)
    rc = recovery(lim, default_cfg.Ts)
    ramp, step = rc.lift_start(y0)
    n_periods = rc.lift_periods
    assert rc.ramp_max(lim.pos_max) <= 2**31 - 1
    for left in range(n_periods, 0, -1):
        ideal = y0 * left / n_periods
        assert abs(rc.lift_reference(ramp) - ideal) <= RAMP_TOL_NM, left
        assert abs(ramp) + (1 << rc.lift_frac) // 2 <= rc.ramp_max(lim.pos_max)
        ramp -= step
    # after the last period the ramp is at 0 within the tolerance
    assert abs(rc.lift_reference(ramp)) <= RAMP_TOL_NM
