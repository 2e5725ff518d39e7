"""Model stage against the paper's equations typed in independently (tests/reference.py)."""

from __future__ import annotations

import numpy as np
import pytest

from amb_codegen import admit, model
from tests import reference
from tests.helpers import table_i

#: Matrices built two ways from the same numbers agree to round-off.
EXACT = 1e-12
#: Batched expm vs scipy.signal's ZOH: both Pade-based, agree to ~1e-13 relative.
ZOH_TOL = 1e-10


@pytest.mark.parametrize("mode, working", [("normal", "AB"), ("fault_A", "B"), ("fault_B", "A")])
@pytest.mark.parametrize("omega", [0.0, 333.3, 1047.2])
def test_continuous_plant_matches_eq_9(mode: str, working: str, omega: float) -> None:
    cfg = admit.load(None)
    p = model.continuous_plant(cfg, mode)
    A, B, C = reference.plant(cfg, omega, working)
    assert np.allclose(p.A(omega), A, rtol=EXACT, atol=0)
    assert np.allclose(p.B, B, rtol=EXACT, atol=0)
    assert np.allclose(p.C, C, rtol=EXACT, atol=0)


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
    assert np.allclose(got, expected, rtol=1e-9)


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
        assert np.allclose(d.Phi[k], Phi, rtol=ZOH_TOL, atol=ZOH_TOL)
        assert np.allclose(d.Gamma[k], Gam, rtol=ZOH_TOL, atol=ZOH_TOL * np.abs(Gam).max())
