"""Verification stage: the implemented loop, its verdicts and its messages."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from amb_codegen import admit, config, design, model, pipeline, remedies, verify
from amb_codegen.law import statespace
from amb_codegen.law.description import describe
from amb_codegen.law.scheduler import Scheduler, fine_grid
from amb_codegen.verify import text as verify_text
from tests import helpers, reference
from tests.helpers import SUMMARY_CHARS_MAX, table_i

#: Step-by-step simulation vs powers of the closed-loop matrix: same arithmetic, other order.
#: Relative to the size of the terms each state is summed from, over the run (|A| |x|): a
#: state's round-off is that of its terms, not of its own size, and angles, positions and
#: rates differ by decades and cross zero (normal mode's tilt falls to 1e-3 of the other
#: states in one period). 3e-13 of the terms seen (the round-off carried over 50 periods),
#: 5e-10 of an entry near a zero crossing.
SIM_RTOL = 1e-9
#: The worst pole of the refused band against eq. 34's whirl [rad/s]: a physical bound, not
#: round-off. The worst pole may lie anywhere in the band (here at its top, 20 rad/s above
#: eq. 29's speed), where the closed loop has moved the whirl by a few rad/s (168.1 against
#: 163.6 seen); 10 rad/s is about twice that.
WHIRL_TOL = 10.0


def _simulate(
    Phi: np.ndarray,
    Gam: np.ndarray,
    C: np.ndarray,
    P: np.ndarray,
    D: np.ndarray,
    I: np.ndarray,
    sensors: tuple[int, ...],
    Ts: float,
    delay: int,
    z0: np.ndarray,
    n: int,
) -> np.ndarray:
    """The firmware's law written as a loop (no matrices): returns the plant states."""
    z = z0.copy()
    y_prev = C @ z
    s = np.zeros(P.shape[0])
    u_prev = np.zeros(P.shape[0])
    out = [z.copy()]
    for _ in range(n):
        y = C @ z
        u = -(P @ y + D @ (y - y_prev) / Ts + s)
        s = s + I @ (-y[list(sensors)])
        applied = u if delay == 0 else u_prev
        z = Phi @ z + Gam @ applied
        y_prev, u_prev = y, u
        out.append(z.copy())
    return np.asarray(out)


@pytest.mark.parametrize("mode", model.MODE_NAMES)
@pytest.mark.parametrize("delay", [0, 1])
def test_closed_loop_matrix_is_the_firmware_law(mode: str, delay: int) -> None:
    cfg = admit.load(None)
    ms = design.design(cfg).modes[mode]
    k = 11
    p = model.discretize(model.continuous_plant(cfg, mode), ms.speeds[k : k + 1], cfg.Ts)
    gains = {"P": ms.P[k : k + 1], "D": ms.D[k : k + 1], "I": ms.I[k : k + 1]}
    ctl = statespace.controller(describe(ms.mode), gains, cfg.Ts)
    A = statespace.closed_loop(p.Phi, p.Gamma, p.C, ctl, delay)[0]
    rng = np.random.default_rng(7)
    z0 = np.concatenate([rng.normal(size=4) * 1e-5, np.zeros(4)])
    traj = _simulate(
        p.Phi[0],
        p.Gamma[0],
        p.C,
        ms.P[k],
        ms.D[k],
        ms.I[k],
        ms.mode.integrator_sensors,
        cfg.Ts,
        delay,
        z0,
        50,
    )
    x = np.concatenate([z0, p.C @ z0, np.zeros(A.shape[0] - 12)])
    powers, terms = [], []
    for _ in range(50):
        terms.append((np.abs(A) @ np.abs(x))[:8])  # the size of what each state is summed from
        x = A @ x
        powers.append(x[:8])
    err = np.abs(np.asarray(powers) - traj[1:]).max(axis=0)
    scale = np.asarray(terms).max(axis=0)
    assert np.all(err <= SIM_RTOL * scale), (err / scale).max()


def test_default_design_passes_with_eq47_integrator_slowest(default_build: pipeline.Run) -> None:
    cfg = admit.load(None)
    run = default_build
    ver = run.verification
    assert ver.passed, verify_text.to_text(ver)
    assert ver.delays == (0, 1)
    for name in ("fault_A", "fault_B"):
        m = ver.modes[name]
        assert m.n_speeds >= cfg.verify.grid_factor * (cfg.schedule.points - 1) + 1
    # eq. 47: the slowest pole is real (the integrator), decaying at a few 1/s
    for name in ("fault_A", "fault_B"):
        m = ver.modes[name]
        assert m.worst.freq_rad_s < 1.0
        assert cfg.verify.decay_rate_min <= m.worst.decay_rate < 10.0


def test_isotropic_table_i_is_refused_in_fault_a_near_611() -> None:
    cfg = table_i()
    run = helpers.run(cfg, until="verification")
    fa = run.verification.modes["fault_A"]
    assert not fa.passed
    assert run.verification.modes["normal"].passed
    assert run.verification.modes["fault_B"].passed
    w_uc = reference.eq29(cfg)
    assert any(lo - 1.0 <= w_uc <= hi + 1.0 for lo, hi in fa.bands), fa.bands
    assert "fault_A" in fa.message and "worst pole" in fa.message
    assert "611" in fa.message and "remedy" in fa.message
    # the worst mode is the 163 rad/s whirl the analysis names
    assert abs(fa.worst.freq_rad_s - reference.eq34(cfg)) < WHIRL_TOL


def test_unreachable_speed_is_on_the_grid_even_off_the_fine_grid() -> None:
    speeds = np.linspace(0.0, 100.0, 5)
    g = fine_grid(speeds, 10, (33.333, 150.0))
    assert g[0] == 0.0 and g[-1] == 100.0
    assert 33.333 in g and 150.0 not in g
    assert g.size == 41 + 1


def test_scheduler_candidates_follow_hysteresis() -> None:
    s = Scheduler(np.linspace(0.0, 100.0, 11), "nearest", 0.25)
    assert s.candidates(0.0) == [0]
    # hold band of each index: +-(0.5 + 0.25) * 10 = 7.5 rad/s
    assert s.candidates(12.0) == [1]
    assert s.candidates(13.0) == [1, 2]
    assert s.candidates(15.0) == [1, 2]  # midpoint: both neighbours can hold
    assert s.candidates(17.0) == [1, 2]
    assert s.candidates(18.0) == [2]
    assert s.hold(1, 17.4) == 1 and s.hold(1, 17.6) == 2
    assert s.hold(2, 12.6) == 2 and s.hold(2, 12.4) == 1
    assert s.candidates(-5.0) == [0] and s.candidates(500.0) == [10]


def test_scheduler_interpolation_is_linear() -> None:
    s = Scheduler(np.linspace(0.0, 100.0, 11), "interpolate", 0.0)
    table = np.arange(11.0)[:, None] * np.array([[1.0, -2.0]])
    (g,) = s.gains_at(table, 23.0)
    assert np.allclose(g, [2.3, -4.6])
    (g,) = s.gains_at(table, 100.0)
    assert np.allclose(g, [10.0, -20.0])


#: Seed of the random speeds the vectorized scheduler is checked on.
SCHED_SEED = 11
#: The largest admissible hysteresis (h < 1/2): the hold band rounds to a whole spacing.
H_TOP = float(np.nextafter(0.5, 0.0))


def _brute_candidates(s: Scheduler, omegas: np.ndarray) -> list[tuple[int, int]]:
    """The ``nearest`` rule read literally: (speed, index) for every index of the table whose
    hold band contains the speed, tested against all of them."""
    w = np.minimum(np.maximum(omegas, float(s.speeds[0])), float(s.speeds[-1]))
    band = (0.5 + s.hysteresis) * s.spacing
    rows, index = np.nonzero(np.abs(w[:, None] - s.speeds[None, :]) <= band)
    return list(zip(rows.tolist(), index.tolist(), strict=True))


def _probe_speeds(speeds: np.ndarray, hysteresis: float, rng: np.random.Generator) -> np.ndarray:
    """Random speeds over and beyond the range plus every table speed, midpoint and band edge."""
    d = float(speeds[1] - speeds[0])
    band = (0.5 + hysteresis) * d
    edges = np.concatenate([speeds - band, speeds + band])
    mids = 0.5 * (speeds[1:] + speeds[:-1])
    near_edges = np.concatenate([np.nextafter(edges, np.inf), np.nextafter(edges, -np.inf)])
    span = float(speeds[-1] - speeds[0])
    rand = rng.uniform(float(speeds[0]) - 0.1 * span, float(speeds[-1]) + 0.1 * span, 2000)
    return np.concatenate([rand, speeds, mids, edges, near_edges])


@pytest.mark.parametrize("points", [2, 3, 11, 32, 1024])
@pytest.mark.parametrize("hysteresis", [0.0, 0.25, 0.45, 0.4999, H_TOP])
@pytest.mark.parametrize("start", [0.0, 7.3])
def test_candidate_sets_equal_the_rule_read_literally(
    points: int, hysteresis: float, start: float
) -> None:
    rng = np.random.default_rng(SCHED_SEED)
    s = Scheduler(np.linspace(start, start + 1047.2, points), "nearest", hysteresis)
    omegas = _probe_speeds(s.speeds, hysteresis, rng)
    rows, index = s.candidate_sets(omegas)
    expected = _brute_candidates(s, omegas)
    assert list(zip(rows.tolist(), index.tolist(), strict=True)) == expected
    for k, w in enumerate(omegas[:50]):
        assert s.candidates(float(w)) == [j for r, j in expected if r == k]


@pytest.mark.parametrize("method", ["nearest", "interpolate"])
def test_gain_sets_equal_the_per_speed_rule(method: str) -> None:
    rng = np.random.default_rng(SCHED_SEED)
    s = Scheduler(np.linspace(0.0, 1047.2, 32), method, 0.25)
    table = rng.standard_normal((32, 3, 5))
    omegas = _probe_speeds(s.speeds, 0.25, rng)
    rows, sets = s.gain_sets(table, omegas)
    pairs = _brute_candidates(s, omegas)
    expected_rows: list[int] = []
    expected: list[np.ndarray] = []
    for k, w in enumerate(omegas):
        if method == "interpolate":
            x = (min(max(float(w), 0.0), 1047.2) - 0.0) / s.spacing
            j = min(int(np.floor(x)), 30)
            t = x - j
            got = [(1.0 - t) * table[j] + t * table[j + 1]]
        else:
            got = [table[j] for r, j in pairs if r == k]
        expected_rows += [k] * len(got)
        expected += got
    assert rows.tolist() == expected_rows
    # same arithmetic on the same operands: equal to the bit
    assert np.array_equal(sets, np.asarray(expected))
    singles = [g for w in omegas[:50] for g in s.gains_at(table, float(w))]
    assert np.array_equal(np.asarray(singles), np.asarray(expected[: len(singles)]))


def test_mode_loops_close_every_candidate_in_order() -> None:
    cfg = helpers.default()
    sched = design.design(cfg).modes["fault_A"]
    loops = verify.mode_loops(cfg, sched, (333.3,))
    s = Scheduler(sched.speeds, cfg.schedule.method, cfg.schedule.hysteresis)
    pairs = _brute_candidates(s, loops.grid)
    assert loops.rows.tolist() == [k for k, _ in pairs]
    assert np.array_equal(loops.gains["P"], sched.P[[j for _, j in pairs]])
    assert np.array_equal(loops.gains["I"], sched.I[[j for _, j in pairs]])
    plants = model.discretize(model.loop_plant(cfg, "fault_A"), loops.grid, cfg.Ts)
    assert np.array_equal(loops.Phi, plants.Phi[loops.rows])


def test_interpolating_scheduler_verifies_the_interpolated_gains() -> None:
    text = config.default_text().replace('method = "nearest"', 'method = "interpolate"')
    cfg = admit.parse(text, "interp.toml")
    ver = helpers.run(cfg, until="verification").verification
    assert ver.passed
    assert ver.modes["fault_A"].n_loops == 2 * ver.modes["fault_A"].n_speeds


def test_too_coarse_table_is_refused_with_a_remedy() -> None:
    """Two table points for the whole range cannot hold the rotor in the fault modes."""
    text = config.default_text().replace("points = 32", "points = 2")
    cfg = admit.parse(text, "coarse.toml")
    ver = helpers.run(cfg, until="verification").verification
    failed = [m for m in ver.modes.values() if not m.passed]
    assert failed
    assert all("schedule.points" in m.message for m in failed)


def test_margins_are_configurable() -> None:
    strict = config.default_text().replace("decay_rate_min = 1.0", "decay_rate_min = 50.0")
    ver = helpers.run(admit.parse(strict, "strict.toml"), until="verification").verification
    assert not ver.modes["fault_A"].passed
    assert "decay" in ver.modes["fault_A"].message


def test_pole_on_the_negative_real_axis_is_not_oscillatory() -> None:
    """z < 0 maps to Im s = pi/Ts: an alternating pole, not a Nyquist-frequency oscillation."""
    Ts = 1e-4
    theta = np.pi - 0.1  # 0.1 rad from the negative real axis
    z = np.array(
        [-0.5 + 0j, -0.5 + 1e-6j, 0.5 * np.exp(1j * theta), 0.99 * np.exp(1j * theta)],
        dtype=np.complex128,
    )
    decay, damping, freq = verify.pole_metrics(z, Ts)
    # the envelope of 0.5 e^{i theta} turns by 0.1 rad per period and decays by ln 2 = 0.69:
    # alternating; that of 0.99 e^{i theta} decays by 0.01 only: an oscillation
    assert list(verify.alternating(z, Ts)) == [True, True, True, False]
    assert (freq[:3] == 0.0).all() and (damping[:3] == 1.0).all()
    assert decay[0] == pytest.approx(np.log(2.0) / Ts)
    sigma = np.log(0.99) / Ts
    assert freq[3] == pytest.approx(theta / Ts)
    assert damping[3] == pytest.approx(-sigma / np.hypot(sigma, theta / Ts))


def test_default_least_damped_pole_is_not_an_alternating_one(
    default_build: pipeline.Run,
) -> None:
    cfg = default_build.cfg
    ver = default_build.verification
    assert ver is not None
    for m in ver.modes.values():
        p = m.least_damped
        assert p is not None
        assert not verify.alternating(np.array([p.z], dtype=np.complex128), cfg.Ts)[0], m.mode


def test_refusal_is_a_short_line_then_details_and_a_checked_remedy() -> None:
    """The isotropic rotor: the printed configuration change passes design and verification."""
    run = remedies.run(table_i(), until="verification")
    rej = run.rejection
    assert rej is not None and rej.stage == "verification"
    first, *rest = rej.text.split("\n")
    assert len(first) < SUMMARY_CHARS_MAX and "fault_A" in first and "611.4" in first
    assert all(line.startswith("  ") for line in rest)
    assert any(d.startswith("cause:") for d in rej.details)
    (fix,) = [d for d in rej.details if d.startswith("remedy (checked")]
    toml = fix.split("pass): ", 1)[1].split(" (")[0]  # "[bearing.A] kx = [..., ...]"
    assert toml.startswith("[bearing.A] kx = [")
    kx = toml.split("= ", 1)[1]
    # applied by hand to the configuration text, the change passes
    fixed = table_i(kx="kx = 30500.0 => kx = " + kx)
    ver = helpers.run(fixed, until="verification").verification
    assert ver is not None and ver.passed
    # the analysis's 5 % restores reachability only: eq. 47 alone is still refused there; the
    # rate weights of the tolerance search (the nominal point is in the box) hold it, so it is
    # the remedy printed
    five = table_i(kx="kx = 30500.0 => kx = [32025.0, 30500.0]")
    crit = pipeline.critical_speeds(pipeline.analysis.analyze(five))["fault_A"]
    eq47 = design.design(five).modes["fault_A"]
    assert not verify.verify_mode(helpers.pinned(five), eq47, crit).passed
    assert kx == "[32025.0, 30500.0]" and "(5 %)" in fix
    assert "restore reachability only" in rej.text


def test_no_lqr_is_said_and_no_inapplicable_remedy() -> None:
    """kx_A = 0: no LQR in fault_A anywhere; no |z| of zeroed loops, no anisotropy of [0, 0]."""
    run = remedies.run(table_i(kx="kx = 30500.0 => kx = 0.0"), until="verification")
    assert run.verification is not None and run.rejection is not None
    fa = run.verification.modes["fault_A"]
    assert fa.worst is None and fa.no_lqr
    text = run.rejection.text + verify_text.to_text(run.verification)
    assert "no stabilizing LQR at 0.0-1047.2 rad/s" in text.split("\n")[0]
    assert "0.0000000" not in text and "inf" not in text
    assert "does not help: with kx_A" not in text
    assert "bias flux" in text


@pytest.mark.slow
def test_a_remedy_the_loader_would_refuse_is_not_offered() -> None:
    """Twice the table points of the default (64) exceeds the tables' memory budget."""
    from amb_codegen import remedies

    cfg = admit.load(None)
    strict = replace(cfg, verify=replace(cfg.verify, decay_rate_min=500.0))
    run = helpers.run(strict, until="verification")
    assert run.verification is not None and run.analysis is not None
    assert not run.verification.passed
    offered = remedies.candidates(strict, run.verification, run.analysis)
    assert offered, "interpolation is still a candidate"
    assert all(c.cfg.schedule.points <= 45 for c in offered)
    assert not any("points = 64" in c.toml for c in offered)


@pytest.mark.slow
def test_a_remedy_refused_before_its_verification_is_reported() -> None:
    """A candidate whose design is refused (no derivative cutoff meets the noise target) is
    listed as tried and refused with that reason; it used to stop the remedies with an
    AssertionError traceback."""
    from amb_codegen import remedies

    cfg = admit.load(None)
    strict = replace(cfg, verify=replace(cfg.verify, decay_rate_min=500.0))
    run = helpers.run(strict, until="verification")
    assert run.verification is not None and run.analysis is not None
    quiet = replace(strict, noise=replace(strict.noise, reference_rms_max=1e-3))
    assert helpers.run(quiet, until="verification").verification is None
    cand = remedies.Candidate("noise", "noise.reference_rms_max = 0.001", "1 mA", quiet)
    lines = remedies.checked_remedies(strict, run.verification, run.analysis, [cand])
    assert any(
        line.startswith("tried and refused (noise): 1 mA: ") and "reference noise" in line
        for line in lines
    ), lines


def test_gains_without_a_finite_loop_are_said() -> None:
    """A mode whose designed gains give no finite loop anywhere (no worst pole) but that has an
    LQR at every table speed says so; it used to end in "no stabilizing LQR at " and nothing."""
    m = verify.ModeVerification("normal", False, 10, 20, None, None, ((0.0, 1047.2),), ())
    assert verify.worst_text(m) == (
        "the gains give no finite closed loop at 0.0-1047.2 rad/s (they overflow)"
    )
    lqr = replace(m, no_lqr=((0.0, 100.0),))
    assert verify.worst_text(lqr) == "no stabilizing LQR at 0.0-100.0 rad/s"


def _failed(mode: str, abs_z: float) -> verify.ModeVerification:
    p = verify.Pole(500.0, 1, complex(abs_z, 0.0), -np.log(abs_z) / 1e-4, 0.01, 100.0)
    return verify.ModeVerification(mode, False, 10, 10, p, p, ((0.0, 1047.2),))


def test_the_generic_remedy_relaxes_margins_only_for_a_stable_loop() -> None:
    """An unstable loop (|z| >= 1) is not cured by relaxing decay or damping minima: the
    direction names the design's speed and the amplifier instead (it used to advise relaxed
    margins for |z| = 1.0064 with a 100 Hz amplifier)."""
    cfg = admit.load(None)
    unstable = verify.generic_remedy(cfg, _failed("normal", 1.0064))
    assert "relaxed" not in unstable and unstable.startswith("the loop is unstable there")
    assert "design.normal.natural_frequency_hz" in unstable
    assert "amplifier.bandwidth_hz = 1500" in unstable
    slow = verify.generic_remedy(cfg, _failed("fault_A", 0.9999))
    assert "relaxed verify.decay_rate_min" in slow and "design.fault" in slow
    ideal = replace(cfg, amplifier=replace(cfg.amplifier, bandwidth_hz=0.0))
    assert "amplifier" not in verify.generic_remedy(ideal, _failed("normal", 1.01))


def test_a_failing_normal_mode_is_offered_a_slower_design_and_faster_amplifiers() -> None:
    from amb_codegen import remedies

    cfg = admit.load(None)
    strict = replace(cfg, verify=replace(cfg.verify, decay_rate_min=500.0))
    run = helpers.run(strict, until="verification")
    assert run.verification is not None and run.analysis is not None
    assert not run.verification.modes["normal"].passed
    offered = [c.toml for c in remedies.candidates(strict, run.verification, run.analysis)]
    assert "[design.normal] natural_frequency_hz = 50" in offered
    assert "[design.normal] natural_frequency_hz = 25" in offered
    assert "[amplifier] bandwidth_hz = 3000" in offered
    assert "[amplifier] bandwidth_hz = 6000" in offered


def test_a_refused_remedy_names_the_damping_it_misses() -> None:
    """A trial that fails by its damping alone says so (it used to show only |z| and a decay
    above the minimum, so the reason could not be read)."""
    from amb_codegen import remedies

    cfg = admit.load(None)
    strict = replace(cfg, verify=replace(cfg.verify, decay_rate_min=500.0))
    run = helpers.run(strict, until="verification")
    assert run.verification is not None and run.analysis is not None
    damped = replace(cfg, verify=replace(cfg.verify, damping_min=0.95))
    cand = remedies.Candidate("damping", "verify.damping_min = 0.95", "0.95", damped)
    lines = remedies.checked_remedies(strict, run.verification, run.analysis, [cand])
    refused = [line for line in lines if line.startswith("tried and refused (damping)")]
    assert refused and "(min 0.95)" in refused[0] and ", damping 0." in refused[0], lines
