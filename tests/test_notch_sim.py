"""Unbalance rejection in the loop: the default's generated C with the notch's integer model in
front (:class:`amb_codegen.host.intnotch.NotchedController`), on the host plant with the
default's 2 um static + 20 urad couple unbalance, at firmware timing (delay 1).

Figures come from demodulating the coil references at the rotor's angle over whole windows of
periods (the plant's unbalance turns with that angle): a synchronous amplitude per coil.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from amb_codegen import config, design
from amb_codegen.config import UnbalanceRejectionConfig
from amb_codegen.host import simulate
from amb_codegen.host.intnotch import IntNotchTable, NotchedController
from amb_codegen.interface import MODE_CODES
from amb_codegen.quantize import notch as qn
from amb_codegen.verify import notch as vn
from amb_codegen.verify import unbalance as vu
from amb_codegen.verify.loops import mode_loops
from amb_codegen.verify.points import axial_positions
from tests.sim_fixtures import c_controller, default_cfg, default_design, plant

__all__ = ["c_controller", "default_cfg", "default_design", "plant"]

#: Periods of one demodulation window (0.02 s: 1.9 revolutions at 600 rad/s, enough to
#: separate the synchronous part from the loop's transients of >= 60 rad/s).
WINDOW = 200
#: ``Result.radial`` columns (bearing A, bearing B, sensor A, sensor B) in POINTS order.
SIM_COLUMNS = [2, 3, 0, 1]


@pytest.fixture(scope="module")
def notch_cfg(default_cfg: config.Config) -> config.Config:
    r = UnbalanceRejectionConfig(True, "force", (300.0, 1047.2), 50.0, 20.0)
    return replace(default_cfg, unbalance_rejection=r)


@pytest.fixture(scope="module")
def notch_model(
    notch_cfg: config.Config, default_design: design.Design
) -> tuple[qn.NotchFormat, dict[int, IntNotchTable]]:
    """The notch's constants and every mode's gains T, quantized in one Q format."""
    tabs = {n: vn.table(notch_cfg, ms) for n, ms in default_design.modes.items()}
    q_t = qn.table_q([t.T for t in tabs.values()])
    out = {}
    for n, t in tabs.items():
        re, im = qn.quantize_gain(t.T, q_t)
        out[MODE_CODES[n.upper()]] = IntNotchTable(t.speeds, re, im, t.channels)
    return qn.notch_format(notch_cfg, q_t), out


def _run(
    model: tuple[qn.NotchFormat, dict[int, IntNotchTable]],
    c: simulate.CController,
    plant: simulate.Plant,
    scen: simulate.Scenario,
    start: int = 0,
) -> tuple[simulate.Result, NotchedController]:
    ctl = NotchedController(c, model[0], model[1], start)
    return simulate.run(plant, ctl, scen), ctl


def _sync(
    res: simulate.Result, scen: simulate.Scenario, w: float, Ts: float = 100e-6
) -> tuple[np.ndarray, int]:
    """Synchronous amplitude [A] of each coil reference per window (rows) of whole
    revolutions at the constant speed ``w`` (about :data:`WINDOW` periods: a window of whole
    revolutions leaves no leak of the negative frequency), and the window's periods."""
    rev = 2.0 * np.pi / (w * Ts)
    win = round(max(1, round(WINDOW / rev)) * rev)
    phi = scen.angle_at(res.t)
    n = res.t.size // win * win
    z = (res.i_ref[:n] * np.exp(-1j * phi[:n, None])).reshape(-1, win, 4)
    return np.asarray(2.0 * np.abs(z.mean(axis=1)), dtype=float), win


def _prediction(cfg: config.Config, ms: design.ModeSchedule, w: float) -> tuple[float, float]:
    """The fine-grid speed nearest ``w`` (whose plants the build's verification discretized
    already) and the linear loop's synchronous current amplitude there without the notch
    (largest coil), static and couple in phase (as the plant's :class:`~simulate.Unbalance`)."""
    loops = mode_loops(cfg, ms)
    row = int(np.argmin(np.abs(loops.speeds - w)))
    static, couple = vu.forcing(cfg, loops.speeds)
    _, _, U = vu.phasors(
        cfg, loops.take(np.array([row])), cfg.verify.delay_periods, (static + couple)[[row]]
    )
    return float(loops.speeds[row]), float(np.abs(U[0]).max())


def _scenario(cfg: config.Config, w: float, duration: float, **kw: object) -> simulate.Scenario:
    return simulate.Scenario(
        duration,
        speed=kw.pop("speed", ((0.0, w),)),  # type: ignore[arg-type]
        unbalance=simulate.Unbalance(cfg.unbalance.eccentricity, cfg.unbalance.couple),
        delay=cfg.verify.delay_periods,
        **kw,  # type: ignore[arg-type]
    )


#: The enabling's period: the loop has settled from rest (normal mode's slowest pole >= 12.6
#: 1/s: 0.4 s, e^-5) without the notch.
START = 4000


@pytest.fixture(scope="module")
def steady(
    notch_cfg: config.Config,
    default_design: design.Design,
    notch_model: tuple[qn.NotchFormat, dict[int, IntNotchTable]],
    c_controller: simulate.CController,
    plant: simulate.Plant,
) -> dict[float, tuple[simulate.Result, simulate.Scenario, NotchedController]]:
    """Normal mode at two speeds of the band (the fine grid's nearest 350 and 1000 rad/s):
    0.4 s without the notch, then enabled (fade-in over qn.FADE_TIME) for 0.6 s."""
    out = {}
    for target in (350.0, 1000.0):
        w, _ = _prediction(notch_cfg, default_design.modes["normal"], target)
        scen = _scenario(notch_cfg, w, 1.0)
        res, ctl = _run(notch_model, c_controller, plant, scen, START)
        out[w] = (res, scen, ctl)
    return out


def test_force_rejection_in_the_loop(
    notch_cfg: config.Config,
    default_design: design.Design,
    steady: dict[float, tuple[simulate.Result, simulate.Scenario, NotchedController]],
) -> None:
    """Before the enabling the C's synchronous current is the linear loop's (2 %: the start
    transient's remainder and the fixed point, as tests/test_load_sim.py); 0.3 s after it
    (fade-in included) within 10 % of that (the issue's convergence), at the end >= 20 dB
    below it; the orbit at every point within the rotor's own e + chi |p| plus 10 %; no store
    of the notch saturates and the mode stays NORMAL."""
    cfg = notch_cfg
    own = cfg.unbalance.eccentricity + cfg.unbalance.couple * np.abs(axial_positions(cfg))
    for w, (res, scen, ctl) in steady.items():
        sync, win = _sync(res, scen, w)
        amp = sync.max(axis=1)
        before = amp[START // win - 1]
        _, pred = _prediction(cfg, default_design.modes["normal"], w)
        assert before == pytest.approx(pred, rel=0.02), w
        k03 = -(-(START + round(0.3 / cfg.Ts)) // win)  # the first window after 0.3 s
        assert amp[k03:].max() <= 0.1 * before, (w, amp[k03:].max() / before)
        assert amp[-1] <= 0.1 * before, w
        orbit = res.radial[-2 * win :, SIM_COLUMNS].max(axis=0)
        assert np.all(orbit <= 1.1 * own), (w, orbit, own)
        assert ctl.saturated == 0
        assert (res.mode == MODE_CODES["NORMAL"]).all()


def test_speed_invalid_fades_the_notch_out(
    notch_cfg: config.Config,
    notch_model: tuple[qn.NotchFormat, dict[int, IntNotchTable]],
    c_controller: simulate.CController,
    plant: simulate.Plant,
) -> None:
    """At 600 rad/s with the notch converged, speed_ok = 0 for 0.25 s: the weight falls to 0
    within qn.FADE_TIME and the synchronous current returns to the level without the notch
    (the C's fallback gains in force then, within 30 %); no reference step larger than the
    unbalance's own change in a period plus 10 mA (bumpless)."""
    cfg = notch_cfg
    scen = _scenario(cfg, 600.0, 0.95, speed_invalid=(simulate.SpeedInvalid(0.6, 0.85),))
    res, ctl = _run(notch_model, c_controller, plant, scen)
    w = np.array(ctl.weights) / qn.ONE
    k = round(0.6 / cfg.Ts)
    fade = round(qn.FADE_TIME / cfg.Ts)
    assert w[k - 1] == 1.0 and w[k + fade] == 0.0
    sync, win = _sync(res, scen, 600.0)
    amp = sync.max(axis=1)
    on, off = amp[k // win - 1], amp[(k + round(0.25 / cfg.Ts)) // win]
    assert on <= 0.1 * off
    steps = np.abs(np.diff(res.i_ref[k - 10 : k + fade + 10], axis=0)).max()
    sync_step = off * 600.0 * cfg.Ts  # the unbalance current's own change in a period
    assert steps <= sync_step + 0.01


def test_fault_while_the_notch_runs(
    notch_cfg: config.Config,
    default_design: design.Design,
    notch_model: tuple[qn.NotchFormat, dict[int, IntNotchTable]],
    c_controller: simulate.CController,
    plant: simulate.Plant,
) -> None:
    """At 600 rad/s with the notch converged (0.5 s), amplifier B fails: the C switches to
    FAULT_B with the notch running (its state kept, fault_B's output gain from the switch),
    the rotor stays far from the retainer, and 0.6 s later the synchronous current is >= 20 dB
    below fault_B's without the notch (the linear loop's, which the C's matches to 2 %)."""
    cfg = notch_cfg
    t_f = 0.5
    w, pred = _prediction(cfg, default_design.modes["fault_B"], 600.0)
    scen = _scenario(cfg, w, t_f + 0.6, faults=(simulate.Fault("B", t_f, flag=True),))
    res, ctl = _run(notch_model, c_controller, plant, scen)
    k = round(t_f / cfg.Ts)
    assert (res.mode[k + cfg.fault.amp_fault_periods :] == MODE_CODES["FAULT_B"]).all()
    assert not res.touched_down
    # the switch's transient: within a tenth of the clearance (the trips sit at 2/3)
    assert res.radial[k:].max() < 0.1 * cfg.fault.touchdown_clearance
    sync, _ = _sync(res, scen, w)
    assert sync[-1].max() <= 0.1 * pred
    assert ctl.saturated == 0


def test_run_up_through_the_fade_in(
    notch_cfg: config.Config,
    default_design: design.Design,
    notch_model: tuple[qn.NotchFormat, dict[int, IntNotchTable]],
    c_controller: simulate.CController,
    plant: simulate.Plant,
) -> None:
    """A run-up at 100 rad/s^2 (speed.validity.rate_max) from 230 rad/s through the fade
    (250-300 rad/s) and three table points' changes, then 0.3 s at the speed reached (~400):
    the weight follows the speed's fade, no store saturates, no trip, and at the end the
    synchronous current is >= 20 dB below the linear loop's without the notch. Not bumpless
    yet: where the scheduler's nearest table point changes, T steps by 12-21 % (the table's
    neighbours) and so does the notch's output: a reference kick of 0.06-0.12 A (measured;
    without the notch the largest step is 4 mA), bounded here at 0.15 A so that a change
    that makes it worse fails."""
    cfg = notch_cfg
    w, pred = _prediction(cfg, default_design.modes["normal"], 400.0)
    t_up = (w - 230.0) / 100.0
    scen = _scenario(cfg, w, t_up + 0.3, speed=((0.0, 230.0), (t_up, w)))
    res, ctl = _run(notch_model, c_controller, plant, scen)
    weight = np.array(ctl.weights) / qn.ONE
    speed = scen.speed_at(res.t)
    # the fade's weight, at most FADE_TIME's step behind it (the ramp moves it 0.2 a period)
    assert np.all(np.abs(weight - np.clip((speed - 250.0) / 50.0, 0.0, 1.0)) < 1e-3)
    steps = np.abs(np.diff(res.i_ref, axis=0))[round(0.3 / cfg.Ts) :].max()
    assert steps <= 0.15
    assert ctl.saturated == 0 and (res.mode == MODE_CODES["NORMAL"]).all()
    sync, _ = _sync(res, scen, w)
    assert sync[-1].max() <= 0.1 * pred
