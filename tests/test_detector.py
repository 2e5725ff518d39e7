"""The fault detector with the generated C in the loop, on the machine as it is.

Every closed-loop run has 1 um rms sensor noise, 20 mA rms current noise, the 1.5 kHz
amplifier with a 5 kA/s slew limit, the default unbalance, the firmware's computation delay
and the plant at the tolerance corner of fastest drift (:data:`CORNER`); the controller is the
default build. A single coil dies (its current 0 whatever its reference, the bearing's other
coil healthy) in each mode that has it, at standstill, about 600 rad/s and top speed, from a
centred rotor. A healthy machine runs 10^6 periods without a declaration, and a glitch of the
amplifier flag shorter than ``fault.amp_fault_periods`` does not latch. The detector's C equals
its integer model bit for bit on sequences that hit its boundaries.
"""

from __future__ import annotations

import numpy as np
import pytest

from amb_codegen import config
from amb_codegen.host import simulate
from amb_codegen.host.harness import CController
from amb_codegen.host.intmodel import IntController
from amb_codegen.verify.corners import perturb
from amb_codegen.verify.load import CLEARANCE_SHARE
from tests import cbuild
from tests.lockstep import linear_sync_current
from tests.sequences import SEED, Story, compare, random_blocks, story_blocks
from tests.sim_fixtures import c_controller, default_cfg

__all__ = ["c_controller", "default_cfg"]

#: The tolerance corner of fastest drift: lighter rotor, weaker coils, stronger negative
#: stiffness (the default tolerance box's bounds).
CORNER = {"mass": -0.1, "Ie": -0.1, "ki_A": -0.1, "ki_B": -0.1, "kx_A": 0.2, "kx_B": 0.2}
#: Slew limit of the simulated amplifiers [A/s] (the default amplifier.slew_rate).
SLEW = 5000.0
#: Speeds of the single-coil runs [rad/s] (the top speed is speed.max).
SPEEDS = {"standstill": 0.0, "600": 600.0, "top": None}
#: Time the machine runs healthy before the coil dies [s]: the start-up transient of the
#: centred rotor (and, in a fault mode, of the switch) has decayed below the noise level.
SETTLE = 0.15
#: Time simulated after the failure [s]: ten times the longest detection measured.
AFTER = 0.15
#: Healthy periods of the false-alarm run (the 100 s of fault.false_alarm_periods), in chunks.
HEALTHY_PERIODS = 1_000_000
CHUNKS = 10
#: Largest share of healthy periods with evidence: the allowance is 5 sigma of the current
#: noise, which a Gaussian sample exceeds with probability 5.7e-7, so four coils give 2.3e-6
#: per period; 1e-5 allows four times that (the fixed 1 A threshold flagged 2e-3 of them).
EVIDENCE_RATE_MAX = 1e-5


def _speed(cfg: config.Config, name: str) -> float:
    w = SPEEDS[name]
    return cfg.speed_max if w is None else w


@pytest.fixture(scope="module")
def corner_plant(default_cfg: config.Config) -> simulate.Plant:
    return simulate.Plant.from_config(perturb(default_cfg, CORNER))


def machine(cfg: config.Config, **kw: object) -> dict[str, object]:
    """The conditions every run shares (module docstring)."""
    u = cfg.unbalance
    return {
        "sensor_noise": 1e-6,
        "current_noise": 0.02,
        "slew_rate": SLEW,
        "unbalance": simulate.Unbalance(u.eccentricity, u.couple),
        "delay": cfg.verify.delay_periods,
        **kw,
    }


SINGLE_COILS = [
    (mode, bearing, coil, speed)
    for mode, bearings in (("NORMAL", "AB"), ("FAULT_A", "B"), ("FAULT_B", "A"))
    for bearing in bearings
    for coil in simulate.DIRECTIONS
    for speed in SPEEDS
]


@pytest.mark.parametrize(("mode", "bearing", "coil", "speed"), SINGLE_COILS)
def test_single_dead_coil_is_declared_inside_half_the_clearance(
    mode: str,
    bearing: str,
    coil: str,
    speed: str,
    corner_plant: simulate.Plant,
    c_controller: simulate.CController,
) -> None:
    cfg = corner_plant.cfg
    w = _speed(cfg, speed)
    before: tuple[simulate.Fault, ...] = ()
    if mode != "NORMAL":  # the other actuator flagged dead at the start
        before = (simulate.Fault(mode[-1], 0.0, flag=True),)
    faults = (*before, simulate.Fault(bearing, SETTLE, coil=coil))
    scen = simulate.Scenario(SETTLE + AFTER, ((0.0, w),), faults=faults, **machine(cfg, seed=11))
    res = simulate.run(corner_plant, c_controller, scen)
    k0 = round(SETTLE / cfg.Ts)
    assert np.all(res.mode[k0 - 1] == simulate.MODE_CODES[mode])
    target = "OFF" if mode != "NORMAL" else f"FAULT_{bearing}"
    kd = res.first_period(simulate.MODE_CODES[target], SETTLE)
    limit = CLEARANCE_SHARE * cfg.fault.touchdown_clearance
    at_switch = res.radial[k0 : (kd or res.t.size) + 1].max()
    print(
        f"{mode} coil {coil}{bearing} {w:.0f} rad/s: declared "
        f"{'never' if kd is None else f'{(kd - k0) * cfg.Ts * 1e3:.1f} ms'} after the failure, "
        f"{at_switch * 1e6:.1f} um at the switch, peak "
        f"{(res.radial[k0:].max() if target != 'OFF' else at_switch) * 1e6:.1f} um"
    )
    assert kd is not None, "never declared"
    assert np.all(res.mode[kd:] == simulate.MODE_CODES[target])
    assert at_switch < limit
    if target != "OFF":  # the fault mode holds the rotor; OFF leaves it to the touchdown bearings
        assert res.radial[k0:].max() < limit


#: The false-alarm runs' controllers and speeds: the default build over the three speeds, and
#: the build with unbalance rejection (``tests/conftest.py::notch_build``) at the two speeds
#: inside its band, where the notch runs.
FALSE_ALARM_RUNS = {"default": ("standstill", "600", "top"), "notch": ("600", "top")}


@pytest.mark.slow
@pytest.mark.parametrize("build", list(FALSE_ALARM_RUNS))
def test_no_false_alarm_in_a_million_healthy_periods(
    build: str,
    corner_plant: simulate.Plant,
    c_controller: CController,
    request: pytest.FixtureRequest,
) -> None:
    """10 runs of 10^5 periods over the build's speeds, both firmware timings; no declaration,
    no saturation (SENSOR_RANGE), and evidence (a CUSUM above 0) only as rarely as the
    Gaussian noise explains. With the notch it runs in every period (the top speed is its
    band's end) and rejects: the synchronous current of each run's second half is >= 20 dB
    below the linear loop's without it at the corner (over 5 * 10^4 periods the noise leaves
    ~2 x 0.3 A rms / sqrt(5e4) = 3 mA in the phasor, against >= 16 mA allowed)."""
    cfg = corner_plant.cfg
    ctl = c_controller
    if build == "notch":
        b: cbuild.CBuild = request.getfixturevalue("notch_c")
        ctl = CController.load(b.lib, b.manifest)
        normal = request.getfixturevalue("notch_build").design.modes["normal"]
    without: dict[float, float] = {}
    per = HEALTHY_PERIODS // CHUNKS
    residual = ctl.flags["RESIDUAL_A"] | ctl.flags["RESIDUAL_B"]
    names = FALSE_ALARM_RUNS[build]
    periods = evidence = 0
    for j in range(CHUNKS):
        w = _speed(cfg, names[j % len(names)])
        scen = simulate.Scenario(
            per * cfg.Ts, ((0.0, w),), **machine(cfg, seed=1000 + j, delay=j % 2)
        )
        res = simulate.run(corner_plant, ctl, scen)
        assert np.all(res.mode == simulate.MODE_CODES["NORMAL"]), (j, w)
        assert not np.any(res.flags & ctl.flags["SENSOR_RANGE"]), (j, w)
        if build == "notch":
            half = res.t.size // 2
            phasor = (res.i_ref[half:] * np.exp(-1j * scen.angle_at(res.t[half:]))[:, None]).mean(0)
            if w not in without:
                without[w] = linear_sync_current(cfg, normal, w)[1]
            assert 2.0 * np.abs(phasor).max() <= 0.1 * without[w], (j, w)
        periods += res.t.size
        evidence += int(np.count_nonzero(res.flags & residual))
    print(f"false alarms: 0 in {periods} healthy periods; periods with evidence: {evidence}")
    assert periods == HEALTHY_PERIODS
    assert evidence <= EVIDENCE_RATE_MAX * periods


@pytest.mark.parametrize("bits", ["A", "B", "AB"])
def test_amp_fault_glitch_does_not_latch(
    bits: str, corner_plant: simulate.Plant, c_controller: simulate.CController
) -> None:
    """One period of the flag, and amp_fault_periods - 1: NORMAL throughout; then the flag for
    amp_fault_periods: declared (the qualification does not swallow a real fault)."""
    cfg = corner_plant.cfg
    n = cfg.fault.amp_fault_periods
    glitches = tuple(
        simulate.Fault(b, t, dead=False, flag=True, flag_periods=p)
        for b in bits
        for t, p in ((0.05, 1), (0.08, n - 1))
    )
    scen = simulate.Scenario(0.12, ((0.0, 600.0),), faults=glitches, **machine(cfg, seed=5))
    res = simulate.run(corner_plant, c_controller, scen)
    assert np.all(res.mode == simulate.MODE_CODES["NORMAL"])
    real = tuple(simulate.Fault(b, 0.05, dead=False, flag=True, flag_periods=n) for b in bits)
    scen = simulate.Scenario(0.06, ((0.0, 600.0),), faults=real, **machine(cfg, seed=5))
    res = simulate.run(corner_plant, c_controller, scen)
    code = simulate.MODE_CODES["OFF" if bits == "AB" else f"FAULT_{bits}"]
    k = res.first_period(code)
    assert k is not None and k == round(0.05 / cfg.Ts) + n - 1


#: The detector's own structured sequences: single coils dying in each mode, flag glitches of
#: one and amp_fault_periods - 1 periods, a restart while currents flow, both timings.
DETECTOR_STORIES = (
    Story(3_000, dead=((400, (1,)),)),  # i_xB alone -> FAULT_B
    Story(3_000, delay=1, dead=((500, (2,)),)),  # i_yA alone, one more period of delay
    Story(3_000, amp=((200, 1), (201, 0), (600, 2), (602, 0), (900, 3), (901, 0))),
    Story(3_000, amp=((100, 1),), dead=((1_200, (3,)),)),  # FAULT_A, then i_yB -> OFF
    Story(3_000, amp=((100, 2),), dead=((1_200, (0,)),)),  # FAULT_B, then i_xA -> OFF
    Story(3_000, inits=(1_500,), amplitude=0.6),  # amb_init with the currents flowing
)


@pytest.fixture(scope="module")
def pair(default_c: cbuild.CBuild) -> tuple[CController, IntController]:
    return CController.load(default_c.lib, default_c.manifest), IntController(default_c.quantized)


def test_detector_bit_exact_on_its_stories(pair: tuple[CController, IntController]) -> None:
    c, model = pair
    per_mode = compare(c, model, story_blocks(model.q, DETECTOR_STORIES))
    assert all(n > 0 for n in per_mode), per_mode


def test_detector_bit_exact_on_random_boundaries(pair: tuple[CController, IntController]) -> None:
    """Random blocks, 3 % of healthy periods with a CUSUM placed exactly at 0 or at the
    threshold (or 1 uA off), extreme currents, every mode."""
    c, model = pair
    per_mode = compare(c, model, random_blocks(model.q, SEED + 31, 1_000))
    assert min(per_mode) > 0, per_mode
