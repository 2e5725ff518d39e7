"""Design stage: gains against an independent computation, and the paper's Figs. 6-8."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
import scipy.linalg

from amb_codegen import admit, config, design, model
from amb_codegen.design import riccati
from tests import reference
from tests.helpers import table_i

#: Gains from the warm-started sequence vs control.dlqr (or scipy's DARE) point by point (the
#: bench's promise), relative to the gain matrix's largest entry (:func:`_rel`): two Riccati
#: solutions differ by about the condition times eps *of the matrix's norm*; the gains span
#: 4-5 decades, and a small entry carries the same absolute error (4e-12 of the largest seen,
#: 3e-9 of a small entry itself). 1e-9 is 250 times what is seen. Also the bound of the gains'
#: structural zeros: a Riccati solution's zero carries the same error as any entry.
GAIN_RTOL = 1e-9
#: The normal mode's per-axis gains vs control.dlqr on the 3-state axis, relative to the
#: largest gain: a Riccati equation with no velocity weight whose gains span three decades
#: (1.7e6 A/m down to 2e3), 2e-11 of the largest seen; 1e-8 is 500 times that.
NORMAL_GAIN_RTOL = 1e-8
#: The sensor-space gains (P, D: K's blocks through the inverse sensor geometry) against the
#: state feedback, on random states: relative to the size of the terms summed (|K_x| |x| +
#: |K_v| |v|), which the round-off of both routes follows, not the sum, which may cancel
#: (4e-16 of the terms seen); 1e-9.
SENSOR_RTOL = 1e-9
#: The normal law's decoupled stiffness and damping matrices vs the axis gains, relative to
#: the largest entry: products of 4x4 matrices with entries up to 2e6 (1e-17 of it seen); the
#: damping's gyroscopic entries are 1e-4 of its largest, so entry by entry is no measure.
DECOUPLE_RTOL = 1e-9
#: Normal-mode per-axis loop: natural frequency and damping within 10 % of the LQR target
#: (the integrator and the 100 us discretization move the PD pair slightly).
TARGET_RTOL = 0.10
#: The paper's printed Omega_uc (611.4 rad/s) and eq. 34's frequency (163.62 rad/s) to one unit
#: of their last digit [rad/s] (611.440 and 163.622 here).
PAPER_SPEED_TOL, PAPER_FREQ_TOL = 0.1, 0.01
#: Fig. 6's pole pair against eq. 34's frequency, a physical bound: the pair tends to it as the
#: speed tends to Omega_uc, 0.6 % below it 5 rad/s away (0.06 % at 0.5 rad/s); 1 %.
WHIRL_FREQ_RTOL = 0.01
#: Closed-loop eigenvalues (numpy, 10 x 10) against the designed radius: eig's round-off, a
#: few eps of |Phi_e - Gamma_e K| (entries up to ~20); the radius is met by 2e-4 here, so
#: 1e-9 only absorbs round-off.
RADIUS_SLACK = 1e-9


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("mode", ["fault_A", "fault_B"])
def test_fault_gains_equal_control_dlqr(mode: str) -> None:
    cfg = admit.load(None)
    d = design.design(cfg)
    ms = d.modes[mode]
    for k in (0, 7, 18, ms.speeds.size - 1):
        K, _, _ = reference.fault_lqr(cfg, float(ms.speeds[k]), mode)
        assert _rel(ms.K[k], K) < GAIN_RTOL


def test_eq47_layout_and_signs() -> None:
    """Eq. 44: K = [P (4) | D (4) | I (2)]; at standstill x and y decouple (zeros)."""
    ms = design.design(admit.load(None)).modes["fault_A"]
    K0 = ms.K[0]
    assert K0.shape == (2, 10)
    # at rest the x row does not see the y plane (alpha, y_s and their rates, z_I2)
    assert np.allclose(K0[0, [2, 3, 6, 7, 9]], 0.0, atol=GAIN_RTOL * np.abs(K0).max())
    assert np.allclose(K0[1, [0, 1, 4, 5, 8]], 0.0, atol=GAIN_RTOL * np.abs(K0).max())
    # rotation couples the planes
    assert np.abs(ms.K[-1][0, [2, 3]]).max() > 1e-3 * np.abs(ms.K[-1]).max()


@pytest.mark.parametrize("mode", model.MODE_NAMES)
def test_sensor_gains_reproduce_the_state_feedback(mode: str) -> None:
    """-(P y + D y') equals -(K_x x + K_v x') for y = C x, any x (seeded)."""
    cfg = admit.load(None)
    ms = design.design(cfg).modes[mode]
    C = model.rotor_matrices(cfg).C
    rng = np.random.default_rng(1)
    for k in (0, ms.speeds.size // 2, ms.speeds.size - 1):
        x, v = rng.normal(size=4) * 1e-5, rng.normal(size=4) * 1e-3
        lhs = ms.P[k] @ (C @ x) + ms.D[k] @ (C @ v)
        rhs = ms.K[k][:, :4] @ x + ms.K[k][:, 4:8] @ v
        terms = np.abs(ms.K[k][:, :4]) @ np.abs(x) + np.abs(ms.K[k][:, 4:8]) @ np.abs(v)
        assert np.allclose(lhs, rhs, rtol=0, atol=SENSOR_RTOL * terms.max())
        assert np.array_equal(ms.I[k], ms.K[k][:, 8:])


def test_normal_axis_gains_equal_control_dlqr() -> None:
    cfg = admit.load(None)
    w = 2 * np.pi * cfg.normal_design.natural_frequency_hz
    wi = 2 * np.pi * cfg.normal_design.integral_frequency_hz
    Ts = cfg.Ts
    got = design.normal_axis_gains(cfg)
    for k, J in enumerate([cfg.rotor.Ie, cfg.rotor.mass, cfg.rotor.Ie, cfg.rotor.mass]):
        Phi, Gam = reference.zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1 / J]]), Ts)
        Pe = np.block([[Phi, np.zeros((2, 1))], [np.array([[-1.0, 0.0, 1.0]])]])
        Ge = np.vstack([Gam, [[0.0]]])
        Q = J**2 * np.diag([w**4, 0.0, (wi * Ts) ** 2 * w**4])
        K, _, _ = control.dlqr(Pe, Ge, Q, np.eye(1))
        assert _rel(got[k], np.asarray(K)[0]) < NORMAL_GAIN_RTOL


def test_normal_axis_loop_meets_its_physical_target() -> None:
    """Per axis, the PD pair sits at the configured frequency with damping 1/sqrt(2)."""
    cfg = admit.load(None)
    w = 2 * np.pi * cfg.normal_design.natural_frequency_hz
    g = design.normal_axis_gains(cfg)
    for k, J in enumerate([cfg.rotor.Ie, cfg.rotor.mass, cfg.rotor.Ie, cfg.rotor.mass]):
        Phi, Gam = reference.zoh(
            np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1 / J]]), cfg.Ts
        )
        Pe = np.block([[Phi, np.zeros((2, 1))], [np.array([[-1.0, 0.0, 1.0]])]])
        Ge = np.vstack([Gam, [[0.0]]])
        s = np.log(np.linalg.eigvals(Pe - Ge @ g[k][None, :]).astype(complex)) / cfg.Ts
        pair = s[np.argmax(np.abs(s.imag))]
        assert abs(abs(pair) / w - 1) < TARGET_RTOL
        assert abs(-pair.real / abs(pair) - 1 / np.sqrt(2)) < TARGET_RTOL


@pytest.mark.parametrize("omega", [0.0, 500.0, 1047.2])
def test_normal_law_decouples_the_rotor(omega: float) -> None:
    """Normal gains give M x'' = -K_p x - K_d x' - (1 - C_att) G x' (eqs. 12-15; 2014 eq. 6)."""
    cfg = admit.load(None)
    ms = design.design_normal_mode(cfg)
    rm = model.rotor_matrices(cfg)
    k = int(np.argmin(np.abs(ms.speeds - omega)))
    w = float(ms.speeds[k])
    g = design.normal_axis_gains(cfg)
    stiff = rm.B @ rm.Kx @ rm.B.T - rm.B @ rm.Ki @ ms.K[k][:, :4]
    damp = -rm.G(w) - rm.B @ rm.Ki @ ms.K[k][:, 4:8]
    scale = np.abs(np.diag(g[:, 0])).max()
    assert np.allclose(stiff, -np.diag(g[:, 0]), rtol=0, atol=DECOUPLE_RTOL * scale)
    expected = -np.diag(g[:, 1]) - (1 - cfg.normal_design.c_att) * rm.G(w)
    assert np.allclose(damp, expected, rtol=0, atol=DECOUPLE_RTOL * np.abs(expected).max())


def _ideal_poles(cfg: config.Config, speeds: np.ndarray) -> np.ndarray:
    """Eigenvalues of Phi_e - Gamma_e K of the fault-A design (state feedback, eq. 46)."""
    ms, _, _ = design.design_fault_mode(cfg, "fault_A", speeds)
    out = []
    for k, w in enumerate(speeds):
        _, Pe, Ge = reference.fault_lqr(cfg, float(w), "fault_A")
        out.append(np.linalg.eigvals(Pe - Ge @ ms.K[k]))
    return np.asarray(out)


def _pair_near(z: np.ndarray, freq: float, Ts: float) -> complex:
    """The closed-loop pole whose frequency |angle z|/Ts is closest to ``freq``."""
    f = np.abs(np.angle(z)) / Ts
    return complex(z[int(np.argmin(np.abs(f - freq)))])


def test_fig6_isotropic_pole_pair_reaches_unit_circle_at_omega_uc() -> None:
    """Fig. 6 (r = 1 as in eq. 45): the pole pair of eq. 34's frequency drifts to |z| = 1 as
    the speed approaches eq. 29's Omega_uc: its distance to the circle shrinks linearly."""
    cfg = table_i(r="radius = 0.9998=>radius = 1.0")
    w_uc, lam = reference.eq29(cfg), reference.eq34(cfg)
    assert abs(w_uc - 611.4) < PAPER_SPEED_TOL and abs(lam - 163.62) < PAPER_FREQ_TOL
    gaps = []
    for delta in (5.0, 0.5, 0.05):
        p = _pair_near(_ideal_poles(cfg, np.array([w_uc - delta]))[0], lam, cfg.Ts)
        gaps.append(1.0 - abs(p))
        assert abs(abs(np.angle(p)) / cfg.Ts - lam) < WHIRL_FREQ_RTOL * lam
    # within 0.05 rad/s of Omega_uc the pair is within 2e-6 of the unit circle
    assert gaps[0] > 5 * gaps[1] > 25 * gaps[2] > 0.0
    assert gaps[2] < 2e-6


def test_fig7_anisotropic_every_pole_inside() -> None:
    """Fig. 7: 20 % anisotropy keeps every pole inside, also the 163 rad/s pair at Omega_uc."""
    text = config.default_text().replace("radius = 0.9998", "radius = 1.0")
    aniso = admit.parse(text, "aniso.toml")
    w_uc = reference.eq29(table_i())
    speeds = np.sort(np.concatenate([np.linspace(0.0, aniso.speed_max, 41), [w_uc]]))
    z = _ideal_poles(aniso, speeds)
    assert np.abs(z).max() < 1.0
    iso = table_i(r="radius = 0.9998=>radius = 1.0")
    near = _pair_near(_ideal_poles(aniso, np.array([w_uc - 0.05]))[0], 163.6, aniso.Ts)
    near_iso = _pair_near(_ideal_poles(iso, np.array([w_uc - 0.05]))[0], 163.6, iso.Ts)
    # the anisotropic pair stays two orders of magnitude further from the circle
    assert 1 - abs(near) > 100 * (1 - abs(near_iso))


def test_fig8_cog_between_bearings_every_pole_inside() -> None:
    cfg = table_i(b="position = -0.02=>position = 0.02")
    speeds = np.linspace(0.0, cfg.speed_max, 61)
    ms, _, _ = design.design_fault_mode(cfg, "fault_A", speeds)
    assert ms.ok.all()
    z = _ideal_poles(cfg, speeds)
    assert np.abs(z).max() <= cfg.fault_design.radius + RADIUS_SLACK


def test_warm_started_sequence_equals_direct_solver() -> None:
    cfg = admit.load(None)
    speeds = np.linspace(0.0, cfg.speed_max, 64)
    p = model.discretize(model.continuous_plant(cfg, "fault_B"), speeds, cfg.Ts)
    Pe, Ge = design.extend_with_integrators(p.Phi, p.Gamma, p.C, (0, 2))
    Q, R = design.fault_weights(cfg, "fault_B")
    res = riccati.dlqr_sequence(Pe, Ge, Q, R)
    assert res.ok.all() and res.fallbacks == 0
    for k in range(0, 64, 9):
        X = scipy.linalg.solve_discrete_are(Pe[k], Ge[k], Q, R)
        K = np.linalg.solve(R + Ge[k].T @ X @ Ge[k], Ge[k].T @ X @ Pe[k])
        assert _rel(res.K[k], K) < GAIN_RTOL


def test_unstabilizable_point_is_flagged_not_raised() -> None:
    """Exactly at eq. 29's Omega_uc of the isotropic rotor (r < 1) the 163 rad/s whirl is
    unreachable and marginal, so no LQR places it inside |z| < r: the point is flagged and
    its gains are NaN; next to it the gains explode as reachability fades."""
    cfg = table_i()
    w = reference.eq29(cfg)
    ms, _, _ = design.design_fault_mode(cfg, "fault_A", np.array([0.0, w, w - 0.04, w - 4.0]))
    assert ms.ok.tolist() == [True, False, True, True]
    assert np.isnan(ms.K[1]).all()
    assert np.abs(ms.K[2]).max() > 20 * np.abs(ms.K[3]).max()


def test_design_json_layout() -> None:
    doc = design.to_json(design.design(admit.load(None)))
    text = json.dumps(doc, allow_nan=False)
    back = json.loads(text)
    assert back["Ts"] == 1e-4
    fa = back["modes"]["fault_A"]
    assert len(fa["speeds_rad_s"]) == 32 and fa["speeds_rad_s"][0] == 0.0
    assert np.array(fa["K"]).shape == (32, 2, 10)
    assert fa["rows"] == ["i_xB", "i_yB"]
    assert fa["columns"][-2:] == ["z_I(x_seB)", "z_I(y_seB)"]
    assert np.array(back["modes"]["normal"]["K"]).shape == (32, 4, 12)
    assert back["modes"]["fault_B"]["working_bearing"] == "A"
