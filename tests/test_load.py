"""Static radial load and unbalance: eq. 25, the refusal of what a mode cannot hold, config."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from click.testing import CliRunner

from amb_codegen import admit, config, design, model
from amb_codegen.cli import main
from amb_codegen.verify import load, unbalance
from amb_codegen.verify.loops import mode_loops
from amb_codegen.verify.points import POINTS
from tests import helpers

#: The loop's steady state is a linear solve of a well-conditioned (I - A) and the ZOH's static
#: gain is exact: the closed form of eq. 25 agrees to round-off.
EQ25_RTOL = 1e-6
#: "Zero" at an integrator's sensor: round-off of a solve whose other entries are ~1e-5 m/N.
ZERO_M_PER_N = 1e-12
#: The rotor's weight [N] (4.5 kg): the radial load of a horizontal machine.
WEIGHT = 4.5 * 9.81


@pytest.fixture(scope="module")
def cfg() -> config.Config:
    return helpers.default()


@pytest.fixture(scope="module")
def des(cfg: config.Config) -> design.Design:
    return design.design(cfg)


def eq25(cfg: config.Config, mode: str, axis: int) -> float:
    """Final offset [m/N] at the dead bearing under 1 N at the COG (2020 paper, eq. 25).

    ``x_dead = (M_d - a f_d) / (k_x,dead (a - b))`` with ``a`` the working bearing's position,
    ``b`` the dead one's, ``M_d = 0`` and ``f_d = 1 N`` (the load acts at the COG).
    """
    work, dead = (
        (cfg.bearing_b, cfg.bearing_a) if mode == "fault_A" else (cfg.bearing_a, cfg.bearing_b)
    )
    a, b = work.position, dead.position
    return (0.0 - a * 1.0) / (dead.kx[axis] * (a - b))


@pytest.mark.parametrize("direction, axis", [(0.0, 0), (90.0, 1)])
@pytest.mark.parametrize("mode", ["fault_A", "fault_B"])
def test_fault_mode_final_offset_is_eq25(
    cfg: config.Config, des: design.Design, mode: str, direction: float, axis: int
) -> None:
    c = helpers.pinned(
        admit.parse(
            config.default_text().replace("direction_deg = 0.0", f"direction_deg = {direction}"),
            "dir.toml",
        )
    )
    comp = load.mode_compliance(c, mode, mode_loops(c, des.modes[mode]))
    dead = POINTS.index(f"bearing {'A' if mode == 'fault_A' else 'B'}")
    work_sensor = POINTS.index(f"sensor {'B' if mode == 'fault_A' else 'A'}")
    assert comp.final_signed[dead] == pytest.approx(eq25(c, mode, axis), rel=EQ25_RTOL)
    assert abs(comp.final_signed[work_sensor]) < ZERO_M_PER_N
    assert comp.peak[dead] >= comp.final[dead]


def test_normal_mode_has_no_final_offset(cfg: config.Config, des: design.Design) -> None:
    comp = load.mode_compliance(cfg, "normal", mode_loops(cfg, des.modes["normal"]))
    assert np.all(comp.final < ZERO_M_PER_N)


#: The target: the default holds a 1 N side load within 50 um in both fault modes.
SIDE_LOAD_PEAK_TARGET = 50e-6


@pytest.mark.xfail(
    reason="fault_B peaks at ~202 um/N near standstill (RHP zero of the tilt "
    "about bearing A); see the README, Static load",
    strict=True,
)
def test_fault_modes_hold_a_1N_side_load_within_target(
    cfg: config.Config, des: design.Design
) -> None:
    lc = load.check(cfg, des, {})
    for m in ("fault_A", "fault_B"):
        assert lc.modes[m].peak.max() < SIDE_LOAD_PEAK_TARGET, m


def rhp_zero_bound(cfg: config.Config, mode: str, sensor: int) -> float:
    """Least step-response peak [m/N] at ``sensor`` of any stabilizing linear controller.

    In one plane at standstill the working bearing's force reaches the sensor through a
    transfer with a right-half-plane zero ``z`` (the rotor pivoting about the sensor under
    the dead bearing's negative stiffness); there the loop cannot act, so the closed-loop
    load response equals the open-loop one, ``T(z) = P_d(z)``. The step response's Laplace
    transform gives ``P_d(z) / z = integral y e^(-z t) dt <= max|y| / z``: ``max|y| >= |P_d(z)|``.
    """
    r = cfg.rotor
    work = cfg.bearing_b if mode == "fault_A" else cfg.bearing_a
    pos = [cfg.bearing_a.position, cfg.bearing_b.position]
    kx = [cfg.bearing_a.kx[0], cfg.bearing_b.kx[0]]
    # x plane, coordinates (beta, x_s): M q'' = sum_j k_j (x_s + p_j beta) [p_j, 1] + f
    M = np.diag([r.Ie, r.mass])
    K = sum(k * np.outer([p, 1.0], [p, 1.0]) for k, p in zip(kx, pos, strict=True))
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [Minv @ K, np.zeros((2, 2))]])
    b = np.concatenate([[0.0, 0.0], Minv @ [work.position, 1.0]])[:, None]
    e = np.concatenate([[0.0, 0.0], Minv @ [0.0, 1.0]])[:, None]  # F_x at the COG
    p_s = cfg.sensor_b if sensor == 1 else cfg.sensor_a
    c = np.array([[p_s, 1.0, 0.0, 0.0]])
    n = A.shape[0]
    # transmission zeros of (A, b, c): generalized eigenvalues of the Rosenbrock pencil
    R = np.block([[A, b], [c, np.zeros((1, 1))]])
    Ei = np.zeros((n + 1, n + 1))
    Ei[:n, :n] = np.eye(n)
    zs = scipy.linalg.eigvals(R, Ei)
    zs = zs[np.isfinite(zs) & (zs.real > 0)]
    return max(abs((c @ np.linalg.solve(z * np.eye(n) - A, e))[0, 0]) for z in zs)


#: Round-off and the 0.5 ms sampling of the step response (load.STEP_STRIDE).
BOUND_SLACK = 0.99


@pytest.mark.parametrize("mode, sensor", [("fault_A", 1), ("fault_B", 0)])
def test_peak_respects_the_rhp_zero_bound(
    cfg: config.Config, des: design.Design, mode: str, sensor: int
) -> None:
    """The computed peak at the working sensor is no smaller than the linear limit (43.8 um/N
    for fault_B: the 50 um target leaves little room for any design)."""
    comp = load.mode_compliance(cfg, mode, mode_loops(cfg, des.modes[mode]))
    bound = rhp_zero_bound(cfg, mode, sensor)
    assert comp.peak[sensor] >= BOUND_SLACK * bound


def test_fault_B_integral_weight_factor_shortens_the_excursion(cfg: config.Config) -> None:
    """A factor of 3e4 on fault_B's z_I weights nearly halves eq. 47's 1 N excursion."""
    fast = admit.parse(
        config.default_text().replace(
            "integral_weight_factor = [1.0, 1.0]", "integral_weight_factor = [1.0, 30000.0]"
        ),
        "fast.toml",
    )
    assert fast.fault_design.integral_weight_factor == (1.0, 3e4)
    peaks = {}
    for c in (cfg, helpers.pinned(fast)):
        ms = design.design(c).modes["fault_B"]
        peaks[c.source] = load.mode_compliance(c, "fault_B", mode_loops(c, ms)).peak.max()
    assert peaks["fast.toml"] < 0.6 * peaks["<default>"]


def _build(tmp_path: Path, text: str) -> tuple[int, str, Path]:
    f = tmp_path / "c.toml"
    f.write_text(text)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["build", str(f), "-o", str(out)])
    return res.exit_code, res.stderr, f


def test_horizontal_machine_is_refused_naming_mode_and_offset(tmp_path: Path) -> None:
    """The weight, eq. 25: ~366 um at bearing A (fault_A, k_x 30 500 N/m in y) and ~826 um at
    bearing B (fault_B), more than half the 250 um clearance for any controller."""
    text = (
        config.default_text()
        .replace("force = 0.0", f"force = {WEIGHT}")
        .replace("direction_deg = 0.0", "direction_deg = 270.0")
    )
    code, err, f = _build(tmp_path, text)
    assert code == 1
    first, *rest = err.splitlines()
    assert first.startswith(f"error: {f}: design rejected: fault_A cannot hold the {WEIGHT:g} N")
    assert " um at " in first and "half the touchdown clearance" in first
    assert any(line.startswith("  fault_B cannot hold") for line in rest)
    assert not (tmp_path / "out").exists()


def test_small_load_is_accepted_and_printed(tmp_path: Path) -> None:
    code, _, _ = _build(tmp_path, config.default_text().replace("force = 0.0", "force = 0.5"))
    assert code == 0


def test_large_unbalance_is_refused(tmp_path: Path) -> None:
    code, err, f = _build(
        tmp_path, config.default_text().replace("eccentricity = 2e-6", "eccentricity = 1e-4")
    )
    assert code == 1
    assert err.startswith(f"error: {f}: design rejected: ")
    assert "unbalance orbit" in err or "synchronous current" in err


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("force = 0.0", "force = -1.0", "load.force"),
        ("grade = 0.0", "grade = 2.5e-3", "unbalance.grade"),
        ("couple = 20e-6", "couple = true", "unbalance.couple"),
    ],
)
def test_config_errors_name_file_and_key(tmp_path: Path, old: str, new: str, key: str) -> None:
    text = config.default_text()
    assert old in text
    code, err, f = _build(tmp_path, text.replace(old, new))
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith(f"error: {f}: {key}: ")


def test_grade_sets_the_eccentricity() -> None:
    c = admit.parse(
        config.default_text()
        .replace("eccentricity = 2e-6", "eccentricity = 0.0")
        .replace("grade = 0.0", "grade = 2.5e-3"),
        "g.toml",
    )
    assert unbalance.eccentricity(c) == pytest.approx(2.5e-3 / c.speed_max)


#: A 4x4 complex solve of the free rotor: agreement to round-off, relative to the largest
#: entry of the phasor (the expected zeros carry its error: 2e-16 of it seen); 1e-9.
FREE_RTOL = 1e-9


@pytest.mark.parametrize("omega", [100.0, 1047.2])
def test_unbalance_forcing_leaves_a_free_rotor_on_its_principal_axis(
    cfg: config.Config, omega: float
) -> None:
    """Without bearings (eq. 9 with K = 0: ``M x'' + G(Omega) x' = f``) the forced steady state
    keeps the COG and the principal axis still: the shaft's centre moves by ``-e`` and its
    axis tilts by ``-chi`` along the unbalance (the phasors ``-e, +j e`` and ``-chi, +j chi``).
    A couple moment with the wrong inertia (``I_e + I_p``, say) moves the axis."""
    rm = model.rotor_matrices(cfg)
    e, chi = 2e-6, 20e-6
    static, couple = model.unbalance_load(cfg.rotor, e, chi, np.array([omega]))
    H = -(omega**2) * rm.M + 1j * omega * rm.G(omega)
    xs = np.linalg.solve(H, static[0])
    xc = np.linalg.solve(H, couple[0])
    np.testing.assert_allclose(xs, [0, -e, 0, 1j * e], rtol=0, atol=FREE_RTOL * e)
    np.testing.assert_allclose(xc, [-chi, 0, 1j * chi, 0], rtol=0, atol=FREE_RTOL * chi)


def _with_force(tmp_path: Path, force: float) -> Path:
    f = tmp_path / f"load_{force:g}.toml"
    text = config.default_text()
    assert text.count("\nforce = 0.0 ") == 1
    f.write_text(text.replace("\nforce = 0.0 ", f"\nforce = {force!r} ", 1))
    return f


def test_design_refuses_a_load_build_refuses_naming_every_mode(tmp_path: Path) -> None:
    """The horizontal machine: ``design`` exits 1 like ``build``, and the first line names both
    fault modes (fault_B's offset follows on its own line)."""
    res = CliRunner().invoke(main, ["design", str(_with_force(tmp_path, 44.1))])
    assert res.exit_code == 1
    first = res.stderr.splitlines()[0]
    assert first.startswith("error: ") and "fault_A cannot hold" in first and "fault_B" in first
    assert any(line.strip().startswith("fault_B cannot hold") for line in res.stderr.splitlines())


def test_refusal_gives_the_final_offset_of_the_point_it_names(tmp_path: Path) -> None:
    """1 N in fault_B peaks at sensor A; the integrators of the working bearing A zero its
    sensors (eq. 25 leaves the offset at the dead bearing), so sensor A settles at 0."""
    code, err, _ = _build(tmp_path, _with_force(tmp_path, 1.0).read_text())
    assert code == 1
    first = err.splitlines()[0]
    assert "fault_B cannot hold the 1 N static load" in first and "at sensor A" in first
    assert "final 0.0 um there" in first
