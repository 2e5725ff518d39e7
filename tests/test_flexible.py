"""Issue 21: the flexible rotor in the model and in the verification.

The plant's bending mode against its closed form (open-loop poles, the gyroscopic whirl split);
the configuration's ``[[bending]]`` entries; a rigid configuration unchanged; the default plus
the 840 Hz mode of a uniform beam (``tests/data/bending_840.toml``) refused without a bending
filter, naming the mode, its closed-loop damping and the speeds; and the generated C in closed
loop with a flexible plant written here (not the product's model): an impulse on the bending
mode grows without the filter, at standstill and at top speed, nominal and at a corner.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from amb_codegen import admit, config, design, model, pipeline, verify
from amb_codegen.config import BendingMode, ConfigError
from amb_codegen.host import simulate
from amb_codegen.verify import bending, corners
from tests import helpers, reference
from tests.sim_fixtures import c_controller, default_cfg, default_design

__all__ = ["c_controller", "default_cfg", "default_design"]

DATA = Path(__file__).parent / "data" / "bending_840.toml"
#: The mode of the issue (COMMON's free-free uniform beam: L = 0.25245 m, beta L = 4.730041).
MODE = BendingMode(840.0, 0.002, 4.5, (1.0027, -1.1051), (1.7339, -1.2140), 0.0)


def _with_modes(cfg: config.Config, *modes: BendingMode) -> config.Config:
    return replace(cfg, bending=tuple(modes))


def _no_negative_stiffness(cfg: config.Config) -> config.Config:
    """The rotor with k_x = 0: the modes decouple from the rigid body (their closed form)."""
    return replace(
        cfg,
        bearing_a=replace(cfg.bearing_a, kx=(0.0, 0.0)),
        bearing_b=replace(cfg.bearing_b, kx=(0.0, 0.0)),
    )


def _contains(got: np.ndarray, want: np.ndarray, rtol: float) -> None:
    """Every ``want`` eigenvalue is among ``got`` to ``rtol`` of its magnitude."""
    for w in want:
        assert np.min(np.abs(got - w)) <= rtol * abs(w), (w, got)


def test_open_loop_poles_are_the_modes() -> None:
    # without negative stiffness the mode is m q'' + 2 zeta m w q' + m w^2 q = 0, twice (x, y):
    # s = w (-zeta +- j sqrt(1 - zeta^2)); 1e-9 of |s| is far above eig's round-off (1e-13)
    cfg = _no_negative_stiffness(_with_modes(admit.load(None), MODE))
    w, z = 2 * math.pi * MODE.frequency_hz, MODE.damping
    s = w * (-z + 1j * math.sqrt(1 - z * z))
    for mode in model.MODE_NAMES:
        lam = np.linalg.eigvals(model.flexible_plant(cfg, mode).A(0.0))
        near = lam[np.abs(lam - s) < 1e-6 * w]
        assert near.size == 2, lam  # the x and the y copy
        _contains(lam, np.array([s, s.conjugate()]), 1e-9)


def test_whirl_split_matches_the_modal_gyroscopic_closed_form() -> None:
    # with p = q_x + j q_y the pair is m p'' + (c - j g Omega) p' + k p = 0 (and its conjugate)
    g, omega = 0.3, 1000.0
    b = replace(MODE, gyroscopic=g)
    cfg = _no_negative_stiffness(_with_modes(admit.load(None), b))
    m, w = b.modal_mass, 2 * math.pi * b.frequency_hz
    c, k = 2 * b.damping * m * w, m * w * w
    roots = np.roots([m, c - 1j * g * omega, k])
    want = np.concatenate([roots, roots.conjugate()])
    lam = np.linalg.eigvals(model.flexible_plant(cfg, "normal").A(omega))
    _contains(lam, want, 1e-9)
    split = np.sort(np.abs(roots.imag))
    assert split[1] - split[0] == pytest.approx(g * omega / m, rel=1e-6)  # forward - backward


def test_shapes_enter_at_the_planes() -> None:
    # sensors read C x + phi_s q; the currents drive q'' by phi_a k_i / m
    cfg = _with_modes(admit.load(None), MODE)
    p = model.flexible_plant(cfg, "normal")
    s = model.bending_states(0)
    assert np.array_equal(
        p.C[:, s.start : s.start + 2], [[1.7339, 0], [-1.2140, 0], [0, 1.7339], [0, -1.2140]]
    )
    ki = np.array([cfg.bearing_a.ki, cfg.bearing_b.ki])
    want = np.array([1.0027, -1.1051]) * ki / 4.5
    np.testing.assert_allclose(p.B[s.start + 2, [0, 1]], want, rtol=1e-15)
    np.testing.assert_allclose(p.B[s.start + 3, [2, 3]], want, rtol=1e-15)


def test_a_rigid_configuration_is_unchanged() -> None:
    cfg = admit.load(None)
    rigid, flex = model.continuous_plant(cfg, "fault_A"), model.flexible_plant(cfg, "fault_A")
    for f in ("A0", "A1", "B", "C", "E"):
        assert np.array_equal(getattr(rigid, f), getattr(flex, f)), f
    # the keys only bending modes read do not enter a rigid configuration's digest (its C)
    text = config.default_text().replace(
        "bending_damping_min = 0.005", "bending_damping_min = 0.01"
    )
    assert helpers.from_text(text).digest == cfg.digest
    assert admit.load(DATA).digest != cfg.digest


@pytest.mark.parametrize(
    ("entry", "key", "why"),
    [
        ("frequency_hz = 840.0\nfrequency = 1.0", "bending[1].frequency", "unknown key"),
        ("frequency_hz = -1.0", "bending[1].frequency_hz", "must be > 0"),
        ("frequency_hz = 840.0\ndamping = 1.0", "bending[1].damping", "in [0, 1)"),
        ("modal_mass = 4.5", "bending[1].frequency_hz", "missing"),
    ],
)
def test_bad_bending_entries_name_file_and_key(entry: str, key: str, why: str) -> None:
    full = "modal_mass = 4.5\nactuator = [1.0, -1.0]\nsensor = [1.0, -1.0]\n"
    text = (
        config.default_text() + "\n[[bending]]\n" + full.replace("modal_mass = 4.5\n", "") + entry
    )
    with pytest.raises(ConfigError) as err:
        helpers.from_text(text, "b.toml")
    assert str(err.value).startswith(f"b.toml: {key}: ") and why in str(err.value)


@pytest.fixture(scope="module")
def refused(
    default_cfg: config.Config, default_design: design.Design
) -> tuple[config.Config, verify.Verification]:
    """The default's design (the design sees the rigid rotor) verified on the default + 840 Hz
    mode: the nominal verification the build's first refusal comes from."""
    cfg = admit.load(DATA)
    # the design stage takes the rigid rotor: the bending configuration's design is the default's
    assert replace(cfg, bending=(), source=config.DEFAULT_NAME) == admit.load(None)
    pinned = replace(default_cfg, bending=cfg.bending, source=cfg.source)
    return pinned, verify.verify(pinned, default_design)


def test_default_with_840_hz_mode_is_refused_naming_mode_damping_speeds(
    refused: tuple[config.Config, verify.Verification],
) -> None:
    cfg, ver = refused
    assert not ver.passed
    for name, m in ver.modes.items():
        (b,) = m.bending
        assert b.frequency_hz == 840.0 and not b.passed, name
        assert b.damping < cfg.verify.bending_damping_min
        # the summary names the mode, the figure and the speeds
        assert m.summary.startswith(f"{name}: bending mode 1 (840 Hz): closed-loop damping ")
        assert re.search(
            r"damping -?\d\.\d{4} < verify\.bending_damping_min 0\.005 at [\d.]+-", m.summary
        )
    rej = pipeline._verification_rejection(cfg, "verification", ver)
    assert "bending mode 1 (840 Hz)" in rej.summary and "rad/s" in rej.summary


def test_bending_poles_are_found_by_participation_too(
    refused: tuple[config.Config, verify.Verification], default_design: design.Design
) -> None:
    # the assignment from the open-loop poles and the modal participation agree where the
    # assignment is unambiguous (a few loops of the nominal verification)
    cfg, _ = refused
    lp = verify.mode_loops(cfg, default_design.modes["normal"]).take(np.arange(0, 400, 40))
    z = verify.loop_poles(lp, cfg.Ts, 1)
    col, ambiguous = bending._assign(bending.reference_poles(cfg, lp), z)
    part = bending._participation(cfg, verify.loop_matrices(lp, cfg.Ts, 1), z)
    ok = ~ambiguous
    assert ok.any()
    assert np.array_equal(np.sort(col[ok], axis=1), np.sort(part[ok], axis=1))


# --- the C in the loop with a flexible plant written here ------------------------------------

#: A corner of the tolerance box: the bending frequency -10 %, the negative stiffness +20 %.
CORNER = {"bending_frequency": -0.1, "kx": 0.2}
CASES = {
    "standstill": (0.0, {}),
    "top speed": (1.0, {}),
    "standstill, corner": (0.0, CORNER),
    "top speed, corner": (1.0, CORNER),
}
#: The bending filter's term (another branch) adds "filter": then the impulse must decay.
FILTERS = ("none",)
#: Periods simulated: 8 ms, about 7 cycles of the mode.
PERIODS = 80
#: Initial modal displacement [m]: 1 um at sensor A (shape 1.73), 100 ADC steps of the position
#: input, far from its range (500 um) and the current limit at the start.
Q0 = 1e-6 / 1.7339


def flexible_plant(
    cfg: config.Config, omega: float, errors: dict[str, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rotor of eq. 9 (``tests.reference``) + one bending mode + the amplifiers' lag,
    typed in here: state ``[x (4), x' (4), q_x, q_y, q_x', q_y', i (4)]``, ZOH at Ts."""
    f = 1.0 + errors.get("kx", 0.0)
    ka, kb = cfg.bearing_a.kx, cfg.bearing_b.kx
    c2 = replace(
        cfg,
        bearing_a=replace(cfg.bearing_a, kx=(ka[0] * f, ka[1] * f)),
        bearing_b=replace(cfg.bearing_b, kx=(kb[0] * f, kb[1] * f)),
    )
    A8, B8, C8 = reference.plant(c2, omega, "AB")
    b = MODE
    w = 2 * math.pi * b.frequency_hz * (1.0 + errors.get("bending_frequency", 0.0))
    pa, ps = np.array(b.actuator), np.array(b.sensor)
    lever = np.array([cfg.bearing_a.position, cfg.bearing_b.position])
    ki = np.array([cfg.bearing_a.ki, cfg.bearing_b.ki])
    m, Ie = cfg.rotor.mass, cfg.rotor.Ie
    n = 16
    A = np.zeros((n, n))
    A[:8, :8] = A8
    A[:8, 12:16] = B8
    # per direction: the modal coordinate, its rate, the rigid (tilt, shift) and the currents
    for kx, q, v, tilt, shift, cur in (
        (np.array([c2.bearing_a.kx[0], c2.bearing_b.kx[0]]), 8, 10, 0, 1, slice(12, 14)),
        (np.array([c2.bearing_a.kx[1], c2.bearing_b.kx[1]]), 9, 11, 2, 3, slice(14, 16)),
    ):
        # the negative stiffness on the modal displacement phi_a q at the actuator planes
        A[4 + tilt, q] = np.sum(lever * kx * pa) / Ie
        A[4 + shift, q] = np.sum(kx * pa) / m
        # m q'' = phi_a . (kx (x_s + p beta + phi_a q) + ki i) - 2 zeta m w q' - m w^2 q
        A[q, v] = 1.0
        A[v, q] = np.sum(pa * kx * pa) / m - w * w
        A[v, v] = -2 * b.damping * w
        A[v, tilt] = np.sum(pa * kx * lever) / m
        A[v, shift] = np.sum(pa * kx) / m
        A[v, cur] = pa * ki / m
    wa = 2 * math.pi * cfg.amplifier.bandwidth_hz
    A[12:, 12:] = -wa * np.eye(4)
    B = np.zeros((n, 4))
    B[12:] = wa * np.eye(4)
    C = np.zeros((4, n))
    C[:, :8] = C8
    C[0:2, 8] = ps
    C[2:4, 9] = ps
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((4, n + 4))]]) * cfg.Ts)
    return E[:n, :n], E[:n, n:], C


def modal_amplitude(c: simulate.CController, cfg: config.Config, case: str) -> tuple[float, float]:
    """Peak |q| over the first and the last 10 periods after an impulse on the mode (q_x = Q0
    at rest), the default's C in the loop (normal mode, the F28335's one-period delay)."""
    frac, errors = CASES[case]
    omega = frac * cfg.speed_max
    Phi, Gam, C = flexible_plant(cfg, omega, errors)
    z = np.zeros(Phi.shape[0])
    z[8] = Q0
    c.init()
    pending = np.zeros(4)
    q = np.zeros(PERIODS)
    for k in range(PERIODS):
        out = c.step((C @ z).tolist(), z[12:].tolist(), omega, 0)
        z = Phi @ z + Gam @ pending
        pending = np.array(out.i_ref)
        q[k] = math.hypot(z[8], z[9])
    return float(q[:10].max()), float(q[-10:].max())


@pytest.mark.parametrize("filt", FILTERS)
@pytest.mark.parametrize("case", list(CASES))
def test_c_in_loop_impulse_on_the_bending_mode(
    c_controller: simulate.CController, default_cfg: config.Config, case: str, filt: str
) -> None:
    first, last = modal_amplitude(c_controller, default_cfg, case)
    if filt == "none":
        # growth: the verification's damping is < -0.05 (e^(0.05 w t) > 4 over 7 ms)
        assert last > 3.0 * first, (case, first, last)
    else:
        assert last < 0.5 * first, (case, first, last)


def test_tolerance_corners_vary_the_bending_frequency() -> None:
    cfg = admit.load(DATA)
    assert ("bending_frequency", 0.1) in corners.varied(cfg, "fault_B")
    assert "bending_frequency" not in dict(corners.varied(admit.load(None), "fault_B"))
    low = corners.perturb(cfg, {"bending_frequency": -0.1})
    assert low.bending[0].frequency_hz == pytest.approx(756.0, rel=1e-15)


def test_the_remedy_names_the_filter_only_where_there_is_none() -> None:
    """Without a bending filter the refusal advises one; with the filter enabled (it is in the
    verified loop) it advises other filter parameters, not the filter it already has."""
    text = DATA.read_text(encoding="utf-8")
    plain = admit.parse(text, "bending.toml")
    filtered = admit.parse(text + "\n[bending_filter]\nenabled = true\n", "filtered.toml")
    assert not plain.bending_filter.enabled and filtered.bending_filter.enabled
    assert bending.remedy(plain).startswith("a bending filter ([bending_filter]")
    assert bending.remedy(filtered).startswith("other [bending_filter] parameters")
