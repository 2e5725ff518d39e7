"""Parameter tolerances: the corner verification, the robust weight search, the [tolerance]
section and the weights in the design JSON."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from amb_codegen import admit, cli, config, design, pipeline, remedies
from amb_codegen.law.scheduler import Scheduler
from amb_codegen.search import robust
from amb_codegen.verify import corners, tolerance
from tests import helpers, reference

#: Two solutions of one discrete Riccati equation (ours and control.dlqr's) agree to about its
#: condition times the machine epsilon *of the gain matrix's norm*, not entry by entry: an entry
#: four decades below the largest carries the same absolute error (2e-12 of the norm seen with
#: numpy 2.4 / scipy 1.17, 1e-8 of that small entry). 1e-9 of the norm is 500 times that.
LQR_NORM_RTOL = 1e-9


def assert_same_lqr(K: np.ndarray, ref: np.ndarray) -> None:
    """``K`` equals the reference LQR gain ``ref`` within :data:`LQR_NORM_RTOL` of its norm."""
    err = float(np.linalg.norm(K - ref))
    assert err <= LQR_NORM_RTOL * float(np.linalg.norm(ref)), (err, float(np.linalg.norm(ref)))


#: The fault mode of the default that the tolerances break (bearing A dead, B alone).
MODE = "fault_A"
#: Its working bearing and integrator sensors (x_seB, y_seB), for the hand-written loop.
WORKING, SENSORS = "B", (1, 3)


def _only(cfg: config.Config, **tol: object) -> config.Config:
    """``cfg`` with every tolerance 0 except ``tol``."""
    zero = config.ToleranceConfig(0.0, 0.0, 0.0, (0.0, 0.0), (0.0, 0.0), 0.0)
    return replace(cfg, tolerance=replace(zero, **tol))


def _hand_loop(
    cfg: config.Config, omega: float, P: np.ndarray, D: np.ndarray, I: np.ndarray, delay: int
) -> np.ndarray:
    """The firmware's law closed with the hand-typed plant of ``tests.reference``, state
    ``[z, y_prev, s, u_prev]``: ``u = -(P y + D (y - y_prev) / Ts + s)``, ``s+ = s - I y_int``."""
    A, B, C = reference.plant(cfg, omega, WORKING)
    Phi, Gam = reference.zoh(A, B, cfg.Ts)
    Ts, nu, ni = cfg.Ts, 2, len(SENSORS)
    Ci = C[list(SENSORS)]
    # u = Uz z + Up y_prev + Us s
    Uz = -(P + D / Ts) @ C
    Up = D / Ts
    Us = -np.eye(nu)
    n = 8 + 4 + ni + (nu if delay else 0)
    M = np.zeros((n, n))
    z, yp, s, up = slice(0, 8), slice(8, 12), slice(12, 12 + ni), slice(12 + ni, n)
    if delay == 0:
        M[z, z] = Phi + Gam @ Uz
        M[z, yp] = Gam @ Up
        M[z, s] = Gam @ Us
    else:
        M[z, z] = Phi
        M[z, up] = Gam
        M[up, z], M[up, yp], M[up, s] = Uz, Up, Us
    M[yp, z] = C
    M[s, z] = -I @ Ci
    M[s, s] = np.eye(ni)
    return M


def _decay_damping(M: np.ndarray, Ts: float) -> tuple[float, float]:
    """Slowest decay rate [1/s] and least damping of the oscillatory poles of ``M``."""
    z = np.linalg.eigvals(M)
    z = z[np.abs(z) > 1e-9]
    s = np.log(z) / Ts
    osc = np.abs(s.imag) > 1.0  # every rotor mode here is far above 1 rad/s
    damping = -s.real[osc] / np.abs(s[osc])
    return float(-s.real.max()), float(damping.min()) if osc.any() else 1.0


def test_corner_verification_refuses_a_rotor_that_fails_only_at_one_corner() -> None:
    """I_e +-10 % alone: the eq. 47 design passes nominally and at I_e +10 %, and fails at
    I_e -10 % near the weakly reachable whirl (the hand-written loop agrees). The law is the
    raw difference on an ideal amplifier, the loop the hand-written one types."""
    base = admit.load(None)
    cfg = replace(
        _only(base, Ie=0.1),
        law=replace(base.law, derivative_cutoff_hz=0.5 / base.Ts),
        amplifier=replace(base.amplifier, bandwidth_hz=0.0),
    )
    des = design.design(cfg)
    ms = des.modes[MODE]
    assert pipeline.verify.verify_mode(cfg, ms).passed
    m = tolerance.verify_mode_corners(cfg, ms)
    assert not m.passed and m.n_corners == 3
    assert m.worst is not None and m.worst_corner is not None
    assert m.worst_corner.label == "Ie -10 %"
    assert 560.0 < m.worst.speed_rad_s < 720.0
    # independently: the gain sets the scheduler can hold at that speed, on the hand plant
    sch = Scheduler(ms.speeds, cfg.schedule.method, cfg.schedule.hysteresis)
    w = m.worst.speed_rad_s
    v = cfg.verify
    low = corners.perturb(cfg, {"Ie": -0.1})
    high = corners.perturb(cfg, {"Ie": 0.1})
    worst_low = min(
        _decay_damping(_hand_loop(low, w, ms.P[j], ms.D[j], ms.I[j], d), cfg.Ts)[0]
        for j in sch.candidates(w)
        for d in (0, 1)
    )
    assert worst_low < v.decay_rate_min
    for c in (cfg, high):
        for j in sch.candidates(w):
            for d in (0, 1):
                decay, damping = _decay_damping(
                    _hand_loop(c, w, ms.P[j], ms.D[j], ms.I[j], d), cfg.Ts
                )
                assert decay >= v.decay_rate_min and damping >= v.damping_min


def test_corner_count_and_the_dead_actuators_ki_not_varied() -> None:
    cfg = admit.load(None)
    t = cfg.tolerance
    # fault A: bearing A is dead, its k_i does not enter the plant; every other nonzero one does
    nonzero = [t.mass, t.Ie, t.Ip, t.ki[1], t.kx[0], t.kx[1]]
    k = sum(x > 0.0 for x in nonzero)
    box = corners.corners(cfg, MODE)
    assert len(box) == 2**k + 1
    assert "ki_A" not in dict(box[1].errors)
    assert len(corners.corners(cfg, "normal")) == 2 ** (k + 1) + 1
    # a corner's rotor: the configured values times 1 +- the tolerance, anisotropy kept
    c = corners.perturb(cfg, {"kx_A": 0.2, "mass": -0.1})
    assert c.bearing_a.kx == pytest.approx((36600.0 * 1.2, 30500.0 * 1.2))
    assert c.rotor.mass == pytest.approx(4.5 * 0.9)


@pytest.fixture(scope="module")
def hardened() -> tuple[design.Design, design.Design, dict[str, robust.ModeSearch]]:
    """The default's eq. 47 design, the hardened one and the search."""
    cfg = helpers.default()
    crit = pipeline.critical_speeds(pipeline.analysis.analyze(cfg))
    des = design.design(cfg)
    return (des, *robust.harden(cfg, des, crit))


def test_search_keeps_eq47_gains_exactly_where_they_hold(
    hardened: tuple[design.Design, design.Design, dict[str, robust.ModeSearch]],
) -> None:
    cfg = helpers.default()
    crit = pipeline.critical_speeds(pipeline.analysis.analyze(cfg))
    des, hard, searches = hardened
    searched = {p.index for p in searches[MODE].points}
    assert searched  # the default needs the search in fault A
    for name, ms in hard.modes.items():
        ref = des.modes[name]
        keep = [j for j in range(ms.speeds.size) if j not in (searched if name == MODE else ())]
        for block in ("K", "P", "D", "I"):
            assert np.array_equal(getattr(ms, block)[keep], getattr(ref, block)[keep]), name
    # and the kept gains are eq. 47's LQR (control.dlqr point by point)
    ms = hard.modes[MODE]
    j = min(set(range(ms.speeds.size)) - searched)
    K, _, _ = reference.fault_lqr(cfg, float(ms.speeds[j]), MODE)
    assert_same_lqr(ms.K[j], K)
    # no tolerance: nothing is searched, the design is eq. 47's everywhere
    none = _only(cfg)
    hard0, s0 = robust.harden(none, design.design(none), crit)
    assert all(not s.points for s in s0.values())
    assert np.array_equal(hard0.modes[MODE].K, des.modes[MODE].K, equal_nan=True)


def test_searched_weights_are_the_rate_weights_scaled_and_hold_the_corners(
    hardened: tuple[design.Design, design.Design, dict[str, robust.ModeSearch]],
) -> None:
    cfg = helpers.default()
    _, hard, searches = hardened
    q = np.array(cfg.fault_design.q)
    for p in searches[MODE].points:
        assert p.holds and p.before < 1.0
        w = np.array(p.weights.q)
        scale = w[4] / q[4]
        assert scale in robust.RATE_SCALES
        assert np.array_equal(w[:4], q[:4]) and np.array_equal(w[8:], q[8:])
        assert np.allclose(w[4:8], scale * q[4:8])
        # the gain at that point is the LQR of those weights (control.dlqr)
        c = replace(cfg, fault_design=replace(cfg.fault_design, q=tuple(w)))
        K, _, _ = reference.fault_lqr(c, p.speed_rad_s, MODE)
        assert_same_lqr(hard.modes[MODE].K[p.index], K)


def test_default_passes_at_every_corner(default_build: pipeline.Run) -> None:
    run = default_build
    assert run.rejection is None
    assert run.corners is not None
    for name, m in run.corners.items():
        assert m.passed, name
        assert m.slowest is not None and m.slowest.decay_rate >= 1.0


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("mass = 0.5", "tolerance.mass"),
        ("Ie = -0.1", "tolerance.Ie"),
        ("ki = [0.1]", "tolerance.ki"),
        ('kx = [0.2, "a"]', "tolerance.kx"),
        ("Ip = true", "tolerance.Ip"),
    ],
)
def test_bad_tolerance_is_one_error_line(tmp_path: Path, line: str, key: str) -> None:
    text = config.default_text()
    name = line.split(" = ")[0]
    head, tail = text.split("[tolerance]")
    lines = tail.split("\n")
    lines = [line if x.startswith(f"{name} = ") else x for x in lines]
    path = tmp_path / "bad.toml"
    path.write_text(head + "[tolerance]" + "\n".join(lines))
    res = CliRunner().invoke(cli.main, ["design", str(path)])
    assert res.exit_code == 2
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}: {key}: ")


def test_design_json_records_weights_per_point(shared_runs: None) -> None:
    res = CliRunner().invoke(cli.main, ["design", "--json", "-"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    cfg = admit.load(None)
    fd = cfg.fault_design
    for name in ("fault_A", "fault_B"):
        weights = doc["modes"][name]["weights"]
        assert len(weights) == cfg.schedule.points
        for w in weights:
            assert w["r"] == list(fd.r)
            # the fallback set's weights may set their own radius (search.fallback.LADDER)
            assert w["radius"] == fd.radius or w["source"] == "fallback"
            assert (w["q"] == list(fd.q)) == (w["source"] == "configured")
    sources = [w["source"] for w in doc["modes"][MODE]["weights"]]
    assert "tolerance" in sources
    assert "weights" not in doc["modes"]["normal"]
    tol = doc["verification"]["tolerance"]
    assert all(tol[n]["passed"] for n in tol)
    assert doc["verification"]["passed"]


@pytest.mark.slow
def test_no_weights_hold_refuses_naming_band_and_corner() -> None:
    """I_p +-10 % on top of the defaults: fault A cannot be held (README); the refusal is the
    tolerance stage's, names a band and a corner with I_p in it, and eq. 47 stays there."""
    cfg = admit.load(None)
    cfg = replace(cfg, tolerance=replace(cfg.tolerance, Ip=0.1))
    run = helpers.run(cfg, until="verification")
    rej = run.rejection
    assert rej is not None and rej.stage == "tolerance"
    assert rej.summary.startswith("fault_A: ") and "rad/s" in rej.summary
    assert "Ip " in rej.summary and "with mass " in rej.summary
    assert run.search is not None
    kept = [p for p in run.search[MODE].points if not p.holds]
    assert kept and all(p.weights.source == "configured" for p in kept)


def test_tolerance_remedies_are_the_dead_bearing_more_anisotropic() -> None:
    cfg = admit.load(None)
    cands = remedies.tolerance_candidates(cfg, [MODE])
    assert [c.group for c in cands] == ["anisotropy_A"] * len(remedies.ANISOTROPY_STEPS)
    kx = [c.cfg.bearing_a.kx for c in cands]
    assert all(k[1] == 30500.0 for k in kx)  # the softer direction is kept
    assert all(a[0] < b[0] for a, b in itertools.pairwise(kx))  # least first
    assert kx[0][0] == pytest.approx(36600.0 * 1.05)


def test_reused_loops_equal_a_fresh_corner_screen(
    hardened: tuple[design.Design, design.Design, dict[str, robust.ModeSearch]],
) -> None:
    """The verification reuses the search's loops: the figures equal closing all of them anew."""
    cfg = helpers.default()
    crit = pipeline.critical_speeds(pipeline.analysis.analyze(cfg))
    _, hard, searches = hardened
    fresh = corners.screen(cfg, hard.modes[MODE], [c.speed_rad_s for c in crit[MODE]])
    reused = searches[MODE].screen.judged
    for a, b in zip(
        reused.score + reused.decay, fresh.judged.score + fresh.judged.decay, strict=True
    ):
        assert np.array_equal(a, b)


@pytest.mark.slow
def test_analyze_recommends_the_checked_least_anisotropy(tmp_path: Path) -> None:
    """The isotropic Table I rotor at the default tolerances: ``analyze --tolerances`` names an
    anisotropy of the dead bearing A as checked, the steps below it as refused, and the
    recommended rotor passes nominally and at every corner when designed again here."""
    iso = config.default_text().replace("kx = [36600.0, 30500.0]", "kx = 30500.0")
    path = tmp_path / "iso_tol.toml"
    path.write_text(iso)
    res = CliRunner().invoke(cli.main, ["analyze", str(path), "--tolerances", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)["tolerance"]
    assert not doc["holds"]
    checked = [x for x in doc["lines"] if x.startswith("remedy (checked")]
    assert len(checked) == 1 and "[bearing.A] kx = [" in checked[0]
    assert any(x.startswith("tried and refused (anisotropy_A)") for x in doc["lines"])
    kx = checked[0].split("kx = ")[1].split("]")[0] + "]"
    fixed = admit.parse(iso.replace("kx = 30500.0", f"kx = {kx}", 1), "fixed.toml")
    assert fixed.bearing_a.kx[1] == 30500.0 and fixed.bearing_a.kx[0] > 30500.0
    run = helpers.run(fixed, until="verification")
    assert run.rejection is None and run.corners is not None
    assert all(m.passed for m in run.corners.values())
