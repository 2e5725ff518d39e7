"""Reachability / observability analysis against the 2020 paper's physics (eqs. 20, 29, 34, 35).

Every expected value is computed here from first principles (the closed forms, or matrices
built in the test from the equation of motion), never copied from the implementation's output.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pytest
import scipy.linalg

from amb_codegen import admit, analysis, config

#: The contract fixes the unreachable speed to within 0.1 rad/s.
SPEED_TOL = 0.1
#: Mode frequency vs eq. 34: the refined speed is within ~1e-6 rad/s of eq. 29 and the mode
#: frequency moves by ~0.5 rad/s per rad/s of speed there, so 0.01 rad/s is generous.
FREQ_TOL = 0.01
#: Node position vs the working bearing (eq. 35): the refined eigenvector gives it to ~1e-9 m;
#: 0.1 mm is a thousandth of the rotor length.
NODE_TOL = 1e-4
#: |w^H B| / (|w| |B|) of the unreachable left eigenvector at the closed-form speed is round-off
#: (~1e-18 here); one rad/s away it is ~5e-6, elsewhere ~1e-3.
LEFT_EIG_ZERO = 1e-10
LEFT_EIG_NONZERO = 1e-7
#: The node shape's image under the plane stiffness is parallel to the shape: their cross
#: product relative to the image's norm is round-off (~1e-16; not parallel would be O(1)).
PARALLEL_RTOL = 1e-9
#: ``to_json`` rounds the figures to 2 decimals: half a unit of the last one [rad/s].
JSON_ROUNDING = 0.005


# ---------------------------------------------------------------------------------------------
# Rotors
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Rotor:
    """Physical data of one rotor-bearing system (SI), positions from the COG."""

    m: float = 4.5
    Ip: float = 0.008780
    Ie: float = 0.023900
    a: float = -0.099
    kiA: float = 26.0
    kxA: float | tuple[float, float] = 30500.0
    b: float = -0.02
    kiB: float = 50.0
    kxB: float | tuple[float, float] = 67000.0
    c: float = -0.119
    d: float = 0.0024
    speed_max: float = 1047.2

    def toml(self) -> str:
        def kx(v: float | tuple[float, float]) -> str:
            return f"[{v[0]!r}, {v[1]!r}]" if isinstance(v, tuple) else repr(float(v))

        return (
            f"[rotor]\nmass = {self.m!r}\nIp = {self.Ip!r}\nIe = {self.Ie!r}\n"
            f"[bearing.A]\nposition = {self.a!r}\nki = {self.kiA!r}\nkx = {kx(self.kxA)}\n"
            f"[bearing.B]\nposition = {self.b!r}\nki = {self.kiB!r}\nkx = {kx(self.kxB)}\n"
            f"[sensor.A]\nposition = {self.c!r}\n[sensor.B]\nposition = {self.d!r}\n"
            f"[speed]\nmax = {self.speed_max!r}\n[sampling]\nTs = 100e-6\n"
        )

    def config(self) -> config.Config:
        return admit.parse(self.toml(), "test")

    def kx(self, which: str) -> tuple[float, float]:
        v = self.kxA if which == "A" else self.kxB
        return v if isinstance(v, tuple) else (v, v)


#: The paper's Table I: isotropic bearings (k_xA = 30 500 N/m in both directions).
TABLE_I = Rotor()


def roles(r: Rotor, mode: str) -> tuple[float, float, float]:
    """(working position w, dead position d, dead bearing's k_x) of a fault mode."""
    if mode == "fault_A":
        return r.b, r.a, r.kx("A")[0]
    return r.a, r.b, r.kx("B")[0]


def eq29(r: Rotor, mode: str) -> float | None:
    """|Omega_uc| of eq. (29) (roles swapped for fault_B); None when imaginary."""
    w, d, kd = roles(r, mode)
    radicand = w * kd * r.m * (d - w)
    if radicand <= 0.0:
        return None
    return abs((r.Ie + w * r.m * d) * math.sqrt(radicand) / (r.Ip * w * r.m))


def eq34(r: Rotor, mode: str) -> complex:
    """The eigenvalue of eq. (34) (the one with Im >= 0, Re >= 0)."""
    w, d, kd = roles(r, mode)
    return complex(np.sqrt(complex(-w * r.m * kd * (d - w)))) / abs(w * r.m)


def state_space(r: Rotor, mode: str, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """A(Omega), B of eq. (26) built here from M, G, the force geometry and the stiffnesses."""
    M = np.diag([r.Ie, r.m, r.Ie, r.m])
    G = np.zeros((4, 4))
    G[0, 2], G[2, 0] = r.Ip, -r.Ip
    (kax, kay), (kbx, kby) = r.kx("A"), r.kx("B")
    # Generalized forces of a force F at axial position z: torque z F and force F per plane.
    geo = np.array([[r.a, r.b, 0, 0], [1, 1, 0, 0], [0, 0, r.a, r.b], [0, 0, 1, 1]], float)
    K = geo @ np.diag([kax, kbx, kay, kby]) @ geo.T
    w, _, _ = roles(r, mode)
    ki = r.kiB if mode == "fault_A" else r.kiA
    Bw = ki * np.array([[w, 0], [1, 0], [0, w], [0, 1]], float)
    Mi = np.linalg.inv(M)
    Z = np.zeros((4, 4))
    A = np.block([[Z, np.eye(4)], [Mi @ K, -omega * Mi @ G]])
    return A, np.vstack([np.zeros((4, 2)), Mi @ Bw])


def left_eig_coupling(r: Rotor, mode: str, omega: float, target: complex) -> float:
    """|w^H B| / (|w| |B|) of the left eigenvector w of A(omega) nearest ``target``."""
    A, B = state_space(r, mode, omega)
    lam, W = scipy.linalg.eig(A, left=True, right=False)
    w = W[:, int(np.argmin(np.abs(lam - target)))]
    return float(np.linalg.norm(w.conj() @ B) / (np.linalg.norm(w) * np.linalg.norm(B, 2)))


def right_eig_node(r: Rotor, mode: str, omega: float, target: complex) -> complex:
    """Node -x_s / beta of the x-z shape of the right eigenvector nearest ``target``."""
    A, _ = state_space(r, mode, omega)
    lam, V = np.linalg.eig(A)
    beta, xs = V[:2, int(np.argmin(np.abs(lam - target)))]
    return complex(-xs / beta)


@pytest.fixture(scope="module")
def table_i() -> analysis.Analysis:
    return analysis.analyze(TABLE_I.config())


# ---------------------------------------------------------------------------------------------
# Table I, fault_A: the paper's unreachable speed
# ---------------------------------------------------------------------------------------------
def test_table_i_fault_a_one_unreachable_speed_at_eq29(table_i: analysis.Analysis) -> None:
    speed, lam = eq29(TABLE_I, "fault_A"), eq34(TABLE_I, "fault_A")
    assert speed is not None and 0.0 < speed < TABLE_I.speed_max
    assert lam.real == 0.0 and lam.imag > 0.0  # eq. 34: an undamped whirl
    fa = table_i.modes["fault_A"]
    assert fa.working_bearing == "B"
    assert len(fa.unreachable) == 1
    u = fa.unreachable[0]
    assert abs(u.speed_rad_s - speed) < SPEED_TOL
    assert abs(u.mode_rad_s - lam.imag) < FREQ_TOL
    # the closed forms reported for the cross-check are the same as the test's
    assert u.eq29_speed_rad_s == pytest.approx(speed, rel=1e-12)
    assert u.eq34_mode_rad_s == pytest.approx(lam.imag, rel=1e-12)
    assert u.margin < analysis.RANK_TOL
    assert not fa.reachable
    # the undamped unreachable whirl is marginally stable: not stabilizable (eq. 33)
    assert not u.stabilizable


def test_table_i_fault_a_left_eigenvector_is_blind_to_bearing_b() -> None:
    """Independent check: at eq. 29's speed a left eigenvector of A is orthogonal to B."""
    speed, lam = eq29(TABLE_I, "fault_A"), eq34(TABLE_I, "fault_A")
    assert speed is not None
    assert left_eig_coupling(TABLE_I, "fault_A", speed, lam) < LEFT_EIG_ZERO
    # an isolated rank drop: one rad/s away, and at half the speed, the mode is reachable
    for other in (speed - 1.0, speed + 1.0, speed / 2):
        A, _ = state_space(TABLE_I, "fault_A", other)
        near = complex(np.linalg.eigvals(A)[np.argmin(np.abs(np.linalg.eigvals(A) - lam))])
        assert left_eig_coupling(TABLE_I, "fault_A", other, near) > LEFT_EIG_NONZERO


def test_table_i_fault_a_node_at_working_bearing(table_i: analysis.Analysis) -> None:
    """Eq. 35: the unreachable mode's node lies at bearing B (computed here and reported)."""
    speed, lam = eq29(TABLE_I, "fault_A"), eq34(TABLE_I, "fault_A")
    assert speed is not None
    z0 = right_eig_node(TABLE_I, "fault_A", speed, lam)
    assert abs(z0 - TABLE_I.b) < NODE_TOL
    u = table_i.modes["fault_A"].unreachable[0]
    assert u.node_position_m is not None
    assert abs(u.node_position_m - TABLE_I.b) < NODE_TOL
    assert u.node_at_working_bearing
    assert "node" in u.cause and "bearing B" in u.cause


def test_table_i_remedy_is_anisotropy_of_the_dead_bearing(table_i: analysis.Analysis) -> None:
    u = table_i.modes["fault_A"].unreachable[0]
    assert u.remedy_bearings == ("A",)
    assert "dead bearing A anisotropic" in u.remedy


def test_table_i_fault_b_and_normal_reachable(table_i: analysis.Analysis) -> None:
    # fault_B: eq. 29 with a <-> b, k_xA -> k_xB is imaginary (A is not between COG and B)
    w, d, kd = roles(TABLE_I, "fault_B")
    assert w * kd * TABLE_I.m * (d - w) < 0.0
    assert eq29(TABLE_I, "fault_B") is None
    fb = table_i.modes["fault_B"]
    assert fb.working_bearing == "A"
    assert fb.unreachable == ()
    assert fb.min_reachability.value >= analysis.RANK_TOL
    # normal: both bearings drive every coordinate (the force geometry is invertible, a != b)
    assert table_i.modes["normal"].unreachable == ()


def test_every_mode_observable(table_i: analysis.Analysis) -> None:
    """c != d: the four sensors determine [beta, x_s, alpha, y_s] at every speed (eq. 20)."""
    for ma in table_i.modes.values():
        assert ma.observable
        assert ma.unobservable_speeds_rad_s == ()
        assert not ma.standstill.c_equals_d


# ---------------------------------------------------------------------------------------------
# Anisotropy
# ---------------------------------------------------------------------------------------------
def test_default_anisotropic_reachable_everywhere() -> None:
    """The default's bearing A is 20 % stiffer in x: no circular whirl, no rank drop."""
    cfg = admit.load(None)
    assert cfg.bearing_a.kx[0] != cfg.bearing_a.kx[1]
    an = analysis.analyze(cfg)
    assert set(an.modes) == {"normal", "fault_A", "fault_B"}
    for ma in an.modes.values():
        assert ma.unreachable == (), ma.mode
        assert ma.min_reachability.value >= analysis.RANK_TOL
    # eq. 29 / 34 assume an isotropic dead bearing: not applicable to fault_A here
    cf = an.modes["fault_A"].closed_form
    assert cf is not None and not cf.applies


def test_anisotropy_of_the_working_bearing_does_not_help() -> None:
    """kx_B anisotropic, kx_A isotropic: B acts at the node, so fault_A stays unreachable."""
    rotor = replace(TABLE_I, kxB=(80400.0, 67000.0))
    an = analysis.analyze(rotor.config(), modes=("fault_A",))
    fa = an.modes["fault_A"]
    assert len(fa.unreachable) == 1
    u = fa.unreachable[0]
    # the mode has its node at B, so B's stiffness cannot enter eq. 29 / 34
    speed = eq29(rotor, "fault_A")
    assert speed is not None
    assert abs(u.speed_rad_s - speed) < SPEED_TOL
    assert abs(u.mode_rad_s - eq34(rotor, "fault_A").imag) < FREQ_TOL
    assert u.remedy_bearings == ("A",)
    assert "bearing A" in u.remedy
    assert "dead bearing A anisotropic" in u.remedy


def test_anisotropy_of_the_dead_bearing_restores_reachability() -> None:
    """The remedy's claim, checked: 5 % anisotropy of bearing A, with B anisotropic too."""
    rotor = replace(TABLE_I, kxA=(1.05 * 30500.0, 30500.0), kxB=(80400.0, 67000.0))
    fa = analysis.analyze(rotor.config(), modes=("fault_A",)).modes["fault_A"]
    assert fa.unreachable == ()


# ---------------------------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------------------------
def test_cog_between_the_bearings_reachable() -> None:
    """Paper Fig. 8: b = +0.02 m puts the COG between the bearings; eq. 29 is imaginary."""
    rotor = replace(TABLE_I, b=0.02)
    assert eq29(rotor, "fault_A") is None
    fa = analysis.analyze(rotor.config(), modes=("fault_A",)).modes["fault_A"]
    assert fa.unreachable == ()


OTHER_ROTORS = [
    # heavier, longer rotor; B between the COG and A: fault_A loses reachability
    pytest.param(
        Rotor(
            m=10.0,
            Ip=0.03,
            Ie=0.1,
            a=-0.15,
            kxA=50000.0,
            b=-0.04,
            kxB=90000.0,
            c=-0.17,
            d=0.01,
            speed_max=2000.0,
        ),
        "fault_A",
        id="heavy-fault_A",
    ),
    # mirrored layout, bearings on the positive side; A between the COG and B: fault_B
    pytest.param(Rotor(a=0.03, b=0.12, c=0.01, d=0.14), "fault_B", id="mirrored-fault_B"),
]


@pytest.mark.parametrize(("rotor", "mode"), OTHER_ROTORS)
def test_other_rotor_unreachable_speed_matches_eq29(rotor: Rotor, mode: str) -> None:
    speed, lam = eq29(rotor, mode), eq34(rotor, mode)
    assert speed is not None and speed < rotor.speed_max
    ma = analysis.analyze(rotor.config(), modes=(mode,)).modes[mode]
    assert len(ma.unreachable) == 1
    u = ma.unreachable[0]
    assert abs(u.speed_rad_s - speed) < SPEED_TOL
    assert abs(u.mode_rad_s - lam.imag) < FREQ_TOL
    w, _, _ = roles(rotor, mode)
    assert u.node_position_m is not None and abs(u.node_position_m - w) < NODE_TOL
    assert left_eig_coupling(rotor, mode, speed, lam) < LEFT_EIG_ZERO
    dead = "A" if mode == "fault_A" else "B"
    assert u.remedy_bearings == (dead,)


def test_standstill_condition_eq20() -> None:
    """a = -Ie/(b m): the rigid mode with its node at B is an eigenmode, unreachable at rest."""
    a = -TABLE_I.Ie / (TABLE_I.b * TABLE_I.m)
    rotor = replace(TABLE_I, a=a)
    # Independent: at rest the x-z plane's shape [beta, x_s] = [1, -b] (node at b) is an
    # eigenvector of M^-1 B Kx B^T, and B's force on it, [b, 1] . [1, -b], is zero.
    A, B = state_space(rotor, "fault_A", 0.0)
    image = A[4:6, 0:2] @ np.array([1.0, -rotor.b])
    assert abs(image[1] + rotor.b * image[0]) < PARALLEL_RTOL * np.linalg.norm(image)
    _, W = scipy.linalg.eig(A, left=True, right=False)
    blind = [np.linalg.norm(W[:, k].conj() @ B) / np.linalg.norm(W[:, k]) for k in range(8)]
    assert min(blind) < LEFT_EIG_ZERO * np.linalg.norm(B, 2)

    an = analysis.analyze(rotor.config(), modes=("fault_A", "fault_B"))
    fa = an.modes["fault_A"]
    assert fa.standstill.node_condition is True
    assert not fa.standstill.reachable_by_eq20
    assert not fa.standstill.reachable
    assert len(fa.unreachable) >= 1
    assert fa.unreachable[0].speed_rad_s < SPEED_TOL
    # eq. 34 is real here (the COG lies between the bearings): the unreachable mode diverges
    lam34 = eq34(rotor, "fault_A")
    assert lam34.imag == 0.0 and lam34.real > 0.0
    assert abs(abs(fa.unreachable[0].eigenvalue) - lam34.real) < FREQ_TOL
    assert not fa.unreachable[0].stabilizable
    # eq. 20 is symmetric in a and b: b = -Ie/(a m) holds too, so fault_B is unreachable at rest
    fb = an.modes["fault_B"]
    assert fb.standstill.node_condition is True
    assert fb.unreachable and fb.unreachable[0].speed_rad_s < SPEED_TOL


def test_unreachable_speed_above_the_range_is_not_reported() -> None:
    """Eq. 29's 611 rad/s lies above a 500 rad/s range: reachable over [0, 500]."""
    rotor = replace(TABLE_I, speed_max=500.0)
    speed = eq29(rotor, "fault_A")
    assert speed is not None and speed > rotor.speed_max
    fa = analysis.analyze(rotor.config(), modes=("fault_A",)).modes["fault_A"]
    assert fa.unreachable == ()
    assert fa.closed_form is not None and not fa.closed_form.eq29_in_range


def test_coarse_grid_finds_the_same_speed() -> None:
    """The refinement, not the grid, fixes the speed: 100 points over 1047 rad/s suffice."""
    speed = eq29(TABLE_I, "fault_A")
    assert speed is not None
    fa = analysis.analyze(TABLE_I.config(), modes=("fault_A",), grid_points=100)
    (u,) = fa.modes["fault_A"].unreachable
    assert abs(u.speed_rad_s - speed) < SPEED_TOL


def test_dead_bearing_without_stiffness_is_unreachable_at_every_speed() -> None:
    """kx_A = 0: the tilt about B has no stiffness (lambda = 0) and B's force acts at its pivot.

    At lambda = 0 a left eigenvector w = [w1; w2] of A needs w2^H M^-1 K = 0 with
    K = kx_B [b; 1][b; 1]^T per plane, i.e. w2^H M^-1 [b; 1] = 0 - exactly w^H B = 0.
    """
    rotor = replace(TABLE_I, kxA=0.0)
    for omega in (0.0, 300.0, rotor.speed_max):
        A, B = state_space(rotor, "fault_A", omega)
        null = scipy.linalg.null_space(A.T)  # left eigenvectors of lambda = 0
        assert null.shape[1] >= 1
        assert np.linalg.norm(null.T @ B) < LEFT_EIG_ZERO * np.linalg.norm(B, 2)
    # a band needs no fine grid: 200 points keep the test fast
    an = analysis.analyze(rotor.config(), modes=("fault_A",), grid_points=200)
    fa = an.modes["fault_A"]
    assert len(fa.unreachable) == 1
    u = fa.unreachable[0]
    assert u.speed_rad_s < SPEED_TOL
    assert u.until_rad_s is not None and u.until_rad_s > rotor.speed_max - SPEED_TOL
    assert abs(u.eigenvalue) < FREQ_TOL
    assert not u.stabilizable


def test_table_i_standstill_reachable(table_i: analysis.Analysis) -> None:
    fa = table_i.modes["fault_A"].standstill
    assert fa.node_condition is False
    assert fa.node_condition_position_m == pytest.approx(-TABLE_I.Ie / (TABLE_I.b * TABLE_I.m))
    assert fa.reachable and fa.reachable_by_eq20


# ---------------------------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------------------------
def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def test_to_json_matches_the_contract(table_i: analysis.Analysis) -> None:
    doc = json.loads(json.dumps(analysis.to_json(table_i), allow_nan=False))
    assert set(doc["modes"]) == {"normal", "fault_A", "fault_B"}
    assert doc["modes"]["fault_A"]["working_bearing"] == "B"
    assert doc["modes"]["fault_B"]["working_bearing"] == "A"
    for entry in doc["modes"].values():
        assert isinstance(entry["unreachable"], list)
        for u in entry["unreachable"]:
            assert _is_number(u["speed_rad_s"]) and _is_number(u["mode_rad_s"])
            assert round(u["speed_rad_s"], 2) == u["speed_rad_s"]
    (u,) = doc["modes"]["fault_A"]["unreachable"]
    speed, lam = eq29(TABLE_I, "fault_A"), eq34(TABLE_I, "fault_A")
    assert speed is not None
    assert abs(u["speed_rad_s"] - speed) < SPEED_TOL
    assert abs(u["mode_rad_s"] - lam.imag) < FREQ_TOL + JSON_ROUNDING
    assert doc["modes"]["fault_B"]["unreachable"] == []
    assert doc["modes"]["normal"]["unreachable"] == []


def test_to_text_reports_cause_remedy_and_cross_checks(table_i: analysis.Analysis) -> None:
    speed = eq29(TABLE_I, "fault_A")
    assert speed is not None
    text = analysis.to_text(table_i)
    assert text.endswith("\n")
    for mode in ("normal", "fault_A", "fault_B"):
        assert mode in text
    assert f"{speed:.2f}" in text
    for word in ("eq. 29", "eq. 34", "eq. 20", "node", "cause", "remedy"):
        assert word in text
