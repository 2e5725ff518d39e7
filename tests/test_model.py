"""Model stage against the paper's equations typed in independently (tests/reference.py)."""

from __future__ import annotations

import numpy as np
import pytest

from amb_codegen import admit, model
from tests import reference
from tests.helpers import table_i

#: Matrices built two ways from the same numbers (M^-1 B K_x B^T and M^-1 G, multiplied in
#: another order) agree to round-off of their largest entry: A(Omega) holds 1 next to 2e5
#: 1/s^2, so an entry's error is a few machine epsilons of the largest, not of itself (0 seen
#: here); 1e-12 of it.
EXACT = 1e-12
#: Batched expm vs scipy.signal's ZOH, relative to the matrix's largest entry: both Pade-based,
#: 2e-17 of it seen; entry by entry is no measure (Phi at speed holds 1e-16 next to 20).
ZOH_TOL = 1e-10
#: Eigenvalues of the 8x8 A(0) (numpy) against the closed form through the 2x2 plane
#: stiffness, relative to the largest: eig's backward error is eps |A| (|A| ~ 2e5 1/s^2, the
#: eigenvalues 61 and 178 1/s, each pair semisimple: the planes are uncoupled), 2e-15 seen.
EIG_RTOL = 1e-9


def assert_close_to_scale(got: np.ndarray, ref: np.ndarray, rtol: float) -> None:
    """``got`` equals ``ref`` within ``rtol`` of the largest entry of ``ref``."""
    assert np.allclose(got, ref, rtol=0, atol=rtol * float(np.max(np.abs(ref)))), (
        float(np.max(np.abs(got - ref))),
        float(np.max(np.abs(ref))),
    )


@pytest.mark.parametrize("mode, working", [("normal", "AB"), ("fault_A", "B"), ("fault_B", "A")])
@pytest.mark.parametrize("omega", [0.0, 333.3, 1047.2])
def test_continuous_plant_matches_eq_9(mode: str, working: str, omega: float) -> None:
    cfg = admit.load(None)
    p = model.continuous_plant(cfg, mode)
    A, B, C = reference.plant(cfg, omega, working)
    assert_close_to_scale(p.A(omega), A, EXACT)
    assert_close_to_scale(p.B, B, EXACT)
    assert_close_to_scale(p.C, C, EXACT)


def test_dead_bearing_keeps_its_negative_stiffness() -> None:
    """Fault mode A: A's currents are gone from B_u, A's k_x is still in A(Omega)."""
    cfg = admit.load(None)
    full = model.continuous_plant(cfg, "normal")
    fa = model.continuous_plant(cfg, "fault_A")
    assert np.array_equal(full.A0, fa.A0)
    assert fa.B.shape == (8, 2)
    assert np.array_equal(fa.B, full.B[:, [1, 3]])


def test_standstill_eigenvalues_from_the_stiffness_per_plane() -> None:
    """At rest each plane is M q'' = B K_x B^T q: eigenvalues +-sqrt(eig(M^-1 B K B^T))."""
    cfg = table_i()
    m, Ie = cfg.rotor.mass, cfg.rotor.Ie
    a, b = cfg.bearing_a.position, cfg.bearing_b.position
    kA, kB = cfg.bearing_a.kx[0], cfg.bearing_b.kx[0]
    # 2x2 plane stiffness in (beta, x_s), written out by hand
    K2 = np.array([[a * a * kA + b * b * kB, a * kA + b * kB], [a * kA + b * kB, kA + kB]])
    lam2 = np.linalg.eigvals(np.diag([1 / Ie, 1 / m]) @ K2)
    expected = np.sort(np.concatenate([np.sqrt(lam2), -np.sqrt(lam2)] * 2).real)
    got = np.sort(np.linalg.eigvals(model.continuous_plant(cfg, "normal").A(0.0)).real)
    assert_close_to_scale(got, expected, EIG_RTOL)


def test_gyroscopic_coupling_is_skew_and_linear_in_speed() -> None:
    rm = model.rotor_matrices(admit.load(None))
    assert np.array_equal(rm.G1, -rm.G1.T)
    assert np.array_equal(rm.G(2.0), 2.0 * rm.G1)


@pytest.mark.parametrize("mode", model.MODE_NAMES)
def test_batched_zoh_matches_scipy_signal(mode: str) -> None:
    cfg = admit.load(None)
    speeds = np.array([0.0, 200.0, 611.4, 1047.2])
    d = model.discretize(model.continuous_plant(cfg, mode), speeds, cfg.Ts)
    working = model.MODES[mode].working
    for k, w in enumerate(speeds):
        A, B, _ = reference.plant(cfg, float(w), working)
        Phi, Gam = reference.zoh(A, B, cfg.Ts)
        assert_close_to_scale(d.Phi[k], Phi, ZOH_TOL)
        assert_close_to_scale(d.Gamma[k], Gam, ZOH_TOL)
