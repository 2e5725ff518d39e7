"""The touchdown budget: a dead coil under the normal law until the detector declares it.

Checked against hand computations (the CUSUM on simple reference sequences) and against an
independent closed-loop simulation of the same scenario (:mod:`amb_codegen.host.simulate`'s
plant with the floating-point reference law of ``tests/floatref.py``, not the verification's
closed-loop matrices).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from amb_codegen import config, design
from amb_codegen.host import simulate
from amb_codegen.quantize.detector import ALPHA_BITS, Detector, detector
from amb_codegen.verify import touchdown
from amb_codegen.verify.load import CLEARANCE_SHARE
from tests.floatref import ReferenceController
from tests.sim_fixtures import default_cfg, default_design

__all__ = ["default_cfg", "default_design"]

#: Periods by which the independent simulation may differ from the budget's: both cross the
#: same threshold on the same sampled trajectory up to round-off (1e-12 relative), so only a
#: sample within round-off of the threshold could move; one period covers that.
PERIOD_SLACK = 1


def _det(alpha_q: int, slew: int, allowance: int, limit: int, clip: int) -> Detector:
    return Detector(
        alpha=alpha_q / (1 << ALPHA_BITS),
        alpha_q=alpha_q,
        slew=slew,
        allowance=allowance,
        limit=limit,
        clip=clip,
        amp_periods=3,
        sigma=0.02,
        theta=1.0,
        false_alarm_bound=0.0,
    )


def test_cusum_ideal_amplifier_by_hand() -> None:
    """alpha = 1: the models equal the last reference; a constant reference R from period 0 on
    gives residual 0 at period 1 (the band still holds the 0 before) and min(R, clip) from 2 on:
    declared at 1 + ceil(h / (min(R, clip) - kappa))."""
    kappa, h, clip = 100_000, 250_000, 180_000
    det = _det(1 << ALPHA_BITS, 10**9, kappa, h, clip)
    R = np.array([150_000.0, 170_000.0, 2_000_000.0, 90_000.0])
    ref = np.repeat(R[:, None], 40, axis=1)
    # 150 mA: 50 mA a period, 5 periods; 170 mA: 70, ceil(250/70) = 4; 2 A clipped at
    # 180 mA: 80, ceil(250/80) = 4; 90 mA is below the allowance: never
    assert touchdown.declared(ref, det).tolist() == [6, 5, 5, -1]


def test_cusum_with_lag_and_slew_by_hand() -> None:
    """alpha = 1/2, R = 0.4 A: lin = 0.2, 0.3, 0.35 after 1, 2, 3 periods; the band's lower edge
    at period k is the model one period older, less the integer models' error bound (1 uA at
    alpha = 1/2: a step's floor drops at most 1/2 uA, the lag halves an error). Without slew
    limit: r = 0, 0.2, 0.3 A (less 1 uA each) at k = 1, 2, 3, the CUSUM (kappa 0.1 A) 0, 0.1,
    0.3 A less 1, 2 uA: declared at 3 with h = 0.3 A less 3 uA. A slew limit of 0.05 A per
    period holds the slow model at 0.05 k, which is then the lower edge: r = 0, 0.05, 0.1,
    0.15, 0.2, 0.25 ... A (less 1 uA from 0.05 on): CUSUM 0, 0, 0, 0.05, 0.15, 0.3 A less 1, 2,
    3 uA: declared at 6."""
    ref = np.full((1, 20), 400_000.0)
    fast = _det(1 << (ALPHA_BITS - 1), 10**9, 100_000, 300_000 - 3, 10**9)
    slow = dataclasses.replace(fast, slew=50_000)
    assert touchdown.declared(ref, fast).tolist() == [3]
    assert touchdown.declared(ref, slow).tolist() == [6]


def test_cusum_takes_the_models_error_bound() -> None:
    """The case above with h = 0.3 A exactly: the real-arithmetic models would reach it at 3,
    but the C's integer models may stay up to 1 uA lower each period (its residual 2 uA less by
    then), so the budget declares only at 4 (r = 0.35 A less 1 uA then)."""
    ref = np.full((1, 20), 400_000.0)
    det = _det(1 << (ALPHA_BITS - 1), 10**9, 100_000, 300_000, 10**9)
    assert det.model_error == 1.0
    assert touchdown.declared(ref, det).tolist() == [4]


@pytest.fixture(scope="module")
def budget(default_cfg: config.Config, default_design: design.Design) -> touchdown.Timing:
    return touchdown.timing(default_cfg, default_design)


def test_default_budget(default_cfg: config.Config, budget: touchdown.Timing) -> None:
    cfg = default_cfg
    Ts = cfg.Ts
    assert budget.ok
    assert budget.margin == min(c.margin for c in budget.cases)
    w = budget.worst
    assert budget.margin == pytest.approx(w.touchdown_s / (w.detection_s + budget.switch_time_s))
    assert budget.switch_time_s == pytest.approx(cfg.verify.delay_periods * Ts)
    # the amplifier flag: qualified over amp_fault_periods, then the switch; within 0.5 ms
    flag = (cfg.fault.amp_fault_periods + touchdown.DECLARE_PERIODS) * Ts
    assert budget.flag_detection_time_s == pytest.approx(flag)
    assert budget.flag_detection_time_s + budget.switch_time_s <= 0.5e-3 + 1e-12
    # every coil and every speed of the fine grid
    assert {c.coil for c in budget.cases} == {"i_xA", "i_xB", "i_yA", "i_yB"}
    assert f"margin {budget.margin:.2f}" in budget.text
    assert f"{w.touchdown_s * 1e3:.2f} ms" in budget.text


@pytest.mark.parametrize("coil", [0, 3], ids=["i_xA", "i_yB"])
def test_budget_matches_an_independent_simulation(
    default_cfg: config.Config, default_design: design.Design, coil: int
) -> None:
    """Standstill, one envelope corner: declaration and touchdown period of the budget equal
    those of a closed-loop simulation with the floating-point law (which never declares in
    the touchdown run: its allowance is 100 A)."""
    cfg = default_cfg
    det = detector(cfg)
    loops = touchdown.mode_loops(cfg, default_design.modes["normal"])
    assert loops.speeds[0] == 0.0
    plant = simulate.Plant.from_config(cfg)
    ph = touchdown.detection_phase(cfg, loops, coil, plant, det)
    corner = 5
    y0 = tuple(touchdown.envelope(cfg.fault.initial_offset)[corner].tolist())
    bearing = "A" if coil in simulate.COILS["A"] else "B"
    which = simulate.DIRECTIONS[simulate.COILS[bearing].index(coil)]
    scen = simulate.Scenario(
        0.2,
        ((0.0, 0.0),),
        y0,
        (simulate.Fault(bearing, 0.0, coil=which),),
        delay=cfg.verify.delay_periods,
    )
    blind = dataclasses.replace(cfg, fault=dataclasses.replace(cfg.fault, residual_allowance=100.0))
    # the budget's rotor is at rest under the law: no start-up lift-off (its reference is the
    # rest position, so a dying coil would carry less)
    res = simulate.run(plant, ReferenceController(blind, default_design, lift_off=False), scen)
    limit = CLEARANCE_SHARE * cfg.fault.touchdown_clearance
    over = np.flatnonzero(res.radial.max(axis=1) >= limit)
    assert over.size
    assert ph.exact[corner] or ph.touchdown[corner] < 0
    if ph.exact[corner]:
        assert abs(int(over[0]) - int(ph.touchdown[corner])) <= PERIOD_SLACK
    res = simulate.run(plant, ReferenceController(cfg, default_design, lift_off=False), scen)
    k = res.first_period(simulate.MODE_CODES[f"FAULT_{bearing}"])
    assert k is not None
    assert abs(k - int(ph.declared[corner])) <= PERIOD_SLACK


def _advised_periods_pass(cfg: config.Config, line: str, des: design.Design) -> int:
    """The fault.residual_min_periods a refusal advises, checked to pass the budget."""
    value = int(line.split("set fault.residual_min_periods = ")[1].split()[0])
    fixed = dataclasses.replace(
        cfg, fault=dataclasses.replace(cfg.fault, residual_min_periods=value)
    )
    assert touchdown.timing(fixed, des).ok
    return value


@pytest.mark.slow
def test_too_slow_detection_is_refused(
    default_cfg: config.Config, default_design: design.Design
) -> None:
    """300 periods before the CUSUM may declare: far beyond the time to touchdown."""
    cfg = default_cfg
    slow = dataclasses.replace(cfg, fault=dataclasses.replace(cfg.fault, residual_min_periods=300))
    t = touchdown.timing(slow, default_design)
    assert not t.ok
    assert t.margin < touchdown.TOUCHDOWN_MARGIN
    assert math.isfinite(t.worst.touchdown_s)
    assert "too late" in t.text
    line = t.refusal
    assert "\n" not in line and line.startswith("fault timing too late: mode NORMAL, dead coil ")
    assert f"coil {t.worst.coil} at {t.worst.speed_rad_s:.1f} rad/s" in line
    assert f"margin {t.margin:.2f} < 2" in line
    assert "set fault.residual_min_periods = " in line and "checked" in line
    # the remedy it names passes
    _advised_periods_pass(cfg, line, default_design)


@pytest.mark.slow
def test_the_remedy_search_goes_on_until_a_value_passes(
    default_cfg: config.Config, default_design: design.Design
) -> None:
    """60 periods before the CUSUM may declare: the first rescaled value (32) still misses the
    margin; the search rescales again by that trial's margin instead of giving up (it used to
    say "no checked remedy among fault.residual_min_periods = 32" although 16 passes)."""
    cfg = default_cfg
    slow = dataclasses.replace(cfg, fault=dataclasses.replace(cfg.fault, residual_min_periods=60))
    t = touchdown.timing(slow, default_design)
    assert not t.ok
    line = t.refusal
    assert "set fault.residual_min_periods = " in line and "no checked remedy" not in line, line
    assert 1 <= _advised_periods_pass(cfg, line, default_design) < 32


def test_the_flag_path_does_not_depend_on_the_residual_detector(
    default_cfg: config.Config, default_design: design.Design
) -> None:
    """35 periods of amplifier flag miss the budget whatever the residual detector does: the
    flag path's time to touchdown is the first touchdown of any case (a later-declaring
    residual detector used to stop the worst row early and lengthen it, 7.0 -> 10.3 ms,
    and pass the flag path)."""
    f = default_cfg.fault
    flag = dataclasses.replace(default_cfg, fault=dataclasses.replace(f, amp_fault_periods=35))
    both = dataclasses.replace(
        default_cfg, fault=dataclasses.replace(f, amp_fault_periods=35, residual_min_periods=21)
    )
    t1 = touchdown.timing(flag, default_design)
    t2 = touchdown.timing(both, default_design)
    assert t1.shortest_touchdown_s == t2.shortest_touchdown_s
    assert t1.flag_margin == t2.flag_margin < touchdown.TOUCHDOWN_MARGIN
    assert not t1.ok and not t2.ok
