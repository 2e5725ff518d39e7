"""Unbalance rejection (issue 22): the generalized notch of Herzog et al. 1996 as a series
block (:mod:`amb_codegen.law.notch`) against its recurrence simulated here, its notch at the
synchronous frequency, its poles at ``-eps/2`` in the default's loop, the synchronous current and
orbit with it against the physics (the rotor's own eccentricity and tilt), the verification
refusing a destabilizing gain, and the configuration's checks."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from amb_codegen import config, pipeline
from amb_codegen.config import UnbalanceRejectionConfig
from amb_codegen.errors import ConfigError
from amb_codegen.law.notch import Notch, fade_weight, gain_matrix, reads_position
from amb_codegen.quantize import notch as qn
from amb_codegen.verify import notch as vn
from amb_codegen.verify import unbalance as vu
from amb_codegen.verify.loops import loop_matrices, mode_loops, table_loops
from amb_codegen.verify.points import axial_positions
from amb_codegen.verify.poles import pole_metrics
from tests import helpers
from tests.sequences import SEED

TS = 100e-6


def _cfg(run: pipeline.Run, objective: str = "force", **kw: object) -> config.Config:
    """The default (cutoff pinned) with the notch on."""
    r = UnbalanceRejectionConfig(True, objective, (300.0, 1047.2), 50.0, 20.0)
    return replace(run.pinned, unbalance_rejection=replace(r, **kw))


def _notch(
    objective: str,
    rng: np.random.Generator,
    L: int = 3,
    w: float = 1.0,
    reads_y: tuple[int, ...] = (),
) -> Notch:
    T = rng.normal(size=(L, 4, 4)) + 1j * rng.normal(size=(L, 4, 4))
    return Notch(
        objective=objective,
        mu=20.0 * TS,
        theta=rng.uniform(0.01, 0.1, L),
        weight=np.full(L, w),
        T=T,
        reads_y=reads_y,
    )


@pytest.mark.parametrize(
    ("objective", "reads_y"),
    [("force", ()), ("displacement", (0, 1, 2, 3)), ("displacement", (1, 3))],
)
def test_block_is_the_recurrence(objective: str, reads_y: tuple[int, ...]) -> None:
    """The state-space block against the notch's recurrence (module docstring) run here on
    complex numbers: ``c+ = e^(j theta) ((1 - lam) c + mu w T x)``, ``n = w Re{D (c -
    c_{k-1})}``, ``x`` the position on the ``reads_y`` channels and the law's input on the
    others."""
    rng = np.random.default_rng(SEED)
    nt = _notch(objective, rng, L=1, w=0.7, reads_y=reads_y)
    A, B, C, D = (m[0] for m in nt.linear(None, None, TS, 1))  # type: ignore[arg-type]
    y = rng.normal(size=(200, 4))
    th, w, mu = float(nt.theta[0]), float(nt.weight[0]), nt.mu
    lam = (1.0 - w * w) * mu / 2.0
    T = nt.T[0]
    d = 1.0 / (1.0 - np.exp(-1j * th))
    c = np.zeros(4, dtype=complex)
    c_prev = np.zeros(4, dtype=complex)
    x_ss = np.zeros(A.shape[0])
    for yk in y:
        n = w * (d * (c - c_prev)).real
        e = yk - n if objective == "force" else yk + n
        x = np.array([yk[k] if k in reads_y else e[k] for k in range(4)])
        e_ss = C @ x_ss + D @ yk
        # double precision of a few hundred operations on O(10) values
        assert np.allclose(e_ss, e, rtol=1e-9, atol=1e-9)
        c, c_prev = np.exp(1j * th) * ((1.0 - lam) * c + mu * w * (T @ x)), c
        x_ss = A @ x_ss + B @ yk


def test_force_notch_zero_at_synchronous_and_unit_at_dc() -> None:
    """Force rejection is a series filter with a zero at ``e^(j Omega Ts)`` (the law's input
    has no synchronous component) and, the output being differenced, unit gain at DC (the
    static stiffness and the integrators untouched); at ``w = 0`` it is the identity."""
    rng = np.random.default_rng(SEED)
    nt = _notch("force", rng)
    z0 = np.exp(1j * nt.theta)[:, None]
    F0 = nt.response(z0)[:, 0]
    F1 = nt.response(np.ones((3, 1), dtype=complex))[:, 0]
    assert np.abs(F0).max() < 1e-9  # a zero, up to the solve's round-off
    assert np.allclose(F1, np.eye(4), atol=1e-9)
    off = replace(nt, weight=np.zeros(3))
    zz = np.exp(1j * np.array([[0.02, 0.05, 0.3]] * 3))
    assert np.allclose(off.response(zz), np.eye(4), atol=1e-12)


def test_fade_weight_and_channels() -> None:
    """The fade; the channels reading the position; Herzog's T the inverse of the loop the
    notch sees, row by row (force: S; displacement: I - S on the channels reading y, -S on
    those reading the law's input)."""
    w = fade_weight(np.array([200.0, 250.0, 275.0, 300.0, 1047.2, 1100.0]), (300.0, 1047.2), 50.0)
    assert np.allclose(w, [0.0, 0.0, 0.5, 1.0, 1.0, 0.0])
    assert reads_position("force", (1, 3)) == ()
    assert reads_position("displacement", (3, 1)) == (1, 3)  # one bearing: its own sensors
    assert reads_position("displacement", (0, 1, 2, 3)) == (0, 1, 2, 3)
    rng = np.random.default_rng(SEED)
    S = rng.normal(size=(4, 4)) + 1j * rng.normal(size=(4, 4))
    L = np.eye(4) - S
    L[[0, 2]] = -S[[0, 2]]
    # a product of two O(1) random 4 x 4 matrices: round-off of a few eps times cond(L)
    assert np.allclose(L @ gain_matrix(S, "displacement", (1, 3)), np.eye(4), atol=1e-9)
    assert np.allclose(S @ gain_matrix(S, "force"), np.eye(4), atol=1e-9)


def _notch_poles(cfg: config.Config, loops_on: object) -> np.ndarray:
    """Decay [1/s] of the poles within eps/2 of the designed notch pole, per loop."""
    z = np.linalg.eigvals(loop_matrices(loops_on, cfg.Ts, cfg.verify.delay_periods))  # type: ignore[arg-type]
    decay, _, freq = pole_metrics(z, cfg.Ts)
    eps = cfg.unbalance_rejection.epsilon
    near = np.hypot(freq - loops_on.speeds[:, None], decay - eps / 2) < eps / 2  # type: ignore[attr-defined]
    return np.where(near, decay, np.nan)


@pytest.mark.parametrize("objective", ["force", "displacement"])
def test_poles_at_minus_half_epsilon(default_build: pipeline.Run, objective: str) -> None:
    """Herzog's choice ``T = L^-1`` puts every notch pole at ``-eps/2`` to first order in
    ``eps``: at the table speeds of the band, where ``T`` is exactly that loop's, every
    mode's 8 notch poles (real ones: 4 complex pairs) decay at
    ``eps/2`` within 10 % (the second-order terms: ``eps/2 = 10 1/s`` against the loop's
    poles, which lie 60 1/s and more from the synchronous frequency)."""
    cfg = _cfg(default_build, objective)
    assert default_build.design is not None
    for ms in default_build.design.modes.values():
        lp = table_loops(cfg, ms)
        on = vn.on(cfg, lp, ms, vn.table(cfg, ms))
        band = on.speeds >= 300.0
        d = _notch_poles(cfg, on)[band]
        count = np.isfinite(d).sum(axis=1)
        assert np.all(count == 8), ms.name
        ideal = -math.log(1.0 - 20.0 * cfg.Ts / 2.0) / cfg.Ts
        assert np.nanmin(d) > 0.9 * ideal and np.nanmax(d) < 1.1 * ideal, ms.name


@pytest.fixture(scope="module")
def responses(default_build: pipeline.Run) -> dict[str, tuple[vu.SyncResponse, ...]]:
    """Per objective and mode: the synchronous response without and with the notch."""
    assert default_build.design is not None
    out = {}
    for objective in ("force", "displacement"):
        cfg = _cfg(default_build, objective)
        for name, ms in default_build.design.modes.items():
            lp = mode_loops(cfg, ms)
            on = vn.on(cfg, lp, ms, vn.table(cfg, ms))
            out[f"{objective} {name}"] = (
                vu.mode_response(cfg, name, lp),
                vu.mode_response(cfg, name, on),
            )
    return out


def test_force_rejection_current_and_orbit(
    default_build: pipeline.Run, responses: dict[str, tuple[vu.SyncResponse, ...]]
) -> None:
    """Force rejection: in the band the synchronous current falls by >= 20 dB (the issue's
    target) in every mode, and the rotor, spinning about its principal axis, orbits within its
    own unbalance plus 10 %: at a point at axial position ``p`` the geometric axis circles the
    COG at ``e + chi |p|`` at most (eccentricity plus tilt; the negative stiffness of the
    bearings only pulls the orbit below that above the rigid modes). Outside band and fade the
    response is the one without the notch."""
    cfg = _cfg(default_build)
    own = cfg.unbalance.eccentricity + cfg.unbalance.couple * np.abs(axial_positions(cfg))
    for name in ("normal", "fault_A", "fault_B"):
        base, on = responses[f"force {name}"]
        idx = np.searchsorted(base.speeds, on.speeds)
        assert np.allclose(base.speeds[idx], on.speeds)
        band = on.speeds >= 300.0
        assert np.all(on.current[band] <= 0.1 * base.current[idx][band]), name
        assert np.all(on.orbit[band] <= 1.1 * own), name
        off = base.speeds < 250.0
        # nothing of the notch there: the same solve of the same loop
        assert off.any() and not np.any(np.isin(base.speeds[off], on.speeds)), name


def test_displacement_rejection_orbit_and_current(
    default_build: pipeline.Run, responses: dict[str, tuple[vu.SyncResponse, ...]]
) -> None:
    """Displacement rejection: the orbit at the sensors the notch reads falls by >= 20 dB in
    the band (both in the normal mode; the working bearing's with one bearing: two forces
    null one plane), with the current within ``limits.current_max``."""
    cfg = _cfg(default_build, "displacement")
    for name, read in (("normal", (0, 1)), ("fault_A", (1,)), ("fault_B", (0,))):
        base, on = responses[f"displacement {name}"]
        idx = np.searchsorted(base.speeds, on.speeds)
        band = on.speeds >= 300.0
        for k in read:  # POINTS: sensor A, sensor B
            assert np.all(on.orbit[band, k] <= 0.1 * base.orbit[idx][band, k]), (name, k)
        assert on.current_max <= cfg.limits.current_max, name


def test_verification_passes_default_and_refuses_a_destabilizing_gain(
    default_build: pipeline.Run,
) -> None:
    """fault_A's force notch passes at every corner of its box; the same notch with ``-T``
    (its poles pushed out to ``e^(j theta) (1 + mu/2)``) is refused, naming the band."""
    cfg = _cfg(default_build)
    assert default_build.design is not None
    ms = default_build.design.modes["fault_A"]
    assert default_build.corners is not None
    ok = vn.check_mode(cfg, ms, screen=default_build.corners["fault_A"].screen)
    assert ok.passed and len(ok.corner_labels) > 1
    assert ok.notch_decay_min >= vn.NOTCH_DECAY_SHARE * 10.0
    tab = vn.table(cfg, ms)
    bad = vn.check_mode(cfg, ms, tolerance=False, tab=replace(tab, T=-tab.T))
    assert not bad.passed and bad.judged.margin.min() < 0.0  # unstable poles
    nc = vn.NotchCheck(cfg.unbalance_rejection.band, {"fault_A": bad})
    (line,) = nc.refusals()
    assert "unbalance_rejection.band [300, 1047.2] rad/s" in line and "fault_A" in line
    assert "fault_A" in vn.text(nc) and "FAIL" in vn.text(nc)


def test_configuration_checks_and_digest() -> None:
    text = config.default_text()
    assert "[unbalance_rejection]" in text
    base = helpers.from_text(text, "x.toml")
    assert base.unbalance_rejection.enabled is False
    for old, new, key in (
        ('objective = "force"', 'objective = "orbit"', "objective"),
        ("band = [300.0, 1047.2]", "band = [900.0, 300.0]", "band"),
        ("band = [300.0, 1047.2]", "band = [300.0]", "band"),
        ("band = [300.0, 1047.2]", "band = [40.0, 1000.0]", "band"),  # fade below 0
        ("fade = 50.0", "fade = 0.0", "fade"),
        ("epsilon = 20.0", "epsilon = 0.0", "epsilon"),
        ("epsilon = 20.0", "epsilon = 5000.0", "epsilon"),
    ):
        assert old in text
        with pytest.raises(ConfigError, match=re.escape(f"x.toml: unbalance_rejection.{key}")):
            helpers.from_text(text.replace(old, new, 1), "x.toml")
    # off, its keys change nothing (the generated C of the default is the tool's without it)
    other = helpers.from_text(text.replace("epsilon = 20.0", "epsilon = 30.0"), "x.toml")
    assert other.digest == base.digest
    section = text[text.index("[unbalance_rejection]") :]
    on = helpers.from_text(
        text.replace(section, section.replace("enabled = false", "enabled = true", 1)), "x.toml"
    )
    assert on.unbalance_rejection.enabled and on.digest != base.digest
    # the band's end beyond speed.max: refused with the notch on, accepted with it off (a
    # lower speed.max builds without touching the section)
    beyond = ("band = [300.0, 1047.2]", "band = [300.0, 2000.0]")
    on_text = text.replace(section, section.replace("enabled = false", "enabled = true", 1))
    with pytest.raises(ConfigError, match=re.escape("x.toml: unbalance_rejection.band")):
        helpers.from_text(on_text.replace(*beyond, 1), "x.toml")
    assert helpers.from_text(text.replace(*beyond, 1), "x.toml").digest == base.digest


def test_integer_notch_follows_the_linear_one(default_build: pipeline.Run) -> None:
    """The fixed-point period (:func:`amb_codegen.quantize.notch.step`) against the linear
    block with the same quantized output gain, at three speeds (one in the fade), driven by a
    synchronous 3 um sine on every channel plus seeded noise: the law's inputs agree within
    2 nm over 3000 periods (the state's rounding, 2^-8 nm a period, and the rotation's 1.2e-9
    error grow at most linearly with the 1/(1 - |z|) = 500-period memory of the notch), and
    the synchronous part of the law's input decays like e^(-eps t / 2) (T = I: the notch alone
    sees L = I): after 0.3 s below 10 % of its amplitude (e^-3 = 5 %)."""
    cfg = _cfg(default_build)
    rng = np.random.default_rng(SEED)
    for speed in (275.0, 600.0, 1040.0):
        T = np.eye(4, dtype=complex) * (1.0 + 0.05j)
        q_t = qn.table_q([T[None]])
        fmt = qn.notch_format(cfg, q_t)
        re, im = qn.quantize_gain(T, q_t)
        omega = round(speed * 1000)
        w = fmt.weight(omega) / qn.ONE
        assert abs(w - fade_weight(np.array([speed]), (300.0, 1047.2), 50.0)[0]) < 1e-6
        nt = Notch(
            objective="force",
            mu=fmt.mu / qn.ONE,
            theta=np.array([fmt.theta(omega) / qn.ONE]),
            weight=np.array([w]),
            T=((re + 1j * im) / 2.0**q_t)[None],
        )
        A, B, C, D = (m[0] for m in nt.linear(None, None, cfg.Ts, 1))  # type: ignore[arg-type]
        st = qn.NotchState.zero(4)
        st.w = fmt.weight(omega)  # faded in already, as the linear block
        x = np.zeros(A.shape[0])
        k = np.arange(3000)
        y = 3000.0 * np.cos(speed * cfg.Ts * k[:, None] + np.arange(4) * 0.7)
        y = np.round(y + rng.normal(0.0, 30.0, y.shape)).astype(int)
        worst, es = 0.0, []
        for yk in y:
            e, _ = qn.step(fmt, st, [int(v) for v in yk], omega, re.tolist(), im.tolist(), ())
            ef = C @ x + D @ yk
            x = A @ x + B @ yk
            worst = max(worst, float(np.abs(np.array(e) - ef).max()))
            es.append(e)
        assert worst < 2.0, (speed, worst)
        if w == 1.0:
            tail = np.array(es[-200:], dtype=float)
            ph = np.exp(-1j * speed * cfg.Ts * k[-200:])
            amp = 2.0 * np.abs((tail * ph[:, None]).mean(axis=0))
            assert amp.max() < 300.0, (speed, amp)  # 10 % of 3 um


def _judged_at(speeds: np.ndarray) -> vn.NotchJudged:
    n = speeds.size
    z = np.zeros(n, dtype=np.intp)
    return vn.NotchJudged(speeds, np.full(n, 10.0), np.ones(n), z, z, z)


def test_narrowed_band_keeps_the_longest_side_clear_of_the_failures() -> None:
    """A failure at 600-620 rad/s inside [300, 1047.2] with 50 rad/s fades: the notch may run
    (fades included) up to 600 less a grid step, or from 620 plus one: [300, 548] or
    [672, 1047.2] on a 2 rad/s grid; the longer is proposed. Failures at both ends leave the
    middle; a failure over the whole band leaves nothing."""
    cfg = helpers.from_text(config.default_text(), "x.toml")
    grid = np.arange(250.0, 1097.3, 2.0)
    tab = vn.NotchTable("normal", grid, np.zeros((grid.size, 4, 4), dtype=complex), ())

    def with_bad(*bad: tuple[float, float]) -> vn.NotchCheck:
        m = vn.NotchModeCheck("normal", tab, _judged_at(grid), ("nominal",), 5.0, bad)
        return vn.NotchCheck((300.0, 1047.2), {"normal": m})

    assert vn.narrowed_band(cfg, with_bad((600.0, 620.0))) == (672.0, 1047.2)
    assert vn.narrowed_band(cfg, with_bad((250.0, 280.0), (1000.0, 1097.2))) == (332.0, 948.0)
    assert vn.narrowed_band(cfg, with_bad((250.0, 1097.2))) is None
    assert vn.narrowed_band(cfg, with_bad()) is None


def test_a_refused_notch_comes_with_a_checked_band(default_build: pipeline.Run) -> None:
    """Displacement rejection on the default band fails normal's corners above 1020 rad/s
    (README): ``build`` refuses it naming the band and the failing speeds, and its last line
    is a narrower band clear of them (fades included) that the same verification passed."""
    cfg = _cfg(default_build, "displacement")
    r = pipeline.run(cfg)
    assert r.rejection is not None
    rej = r.rejection
    assert "unbalance_rejection.band [300, 1047.2] rad/s fails at 1023.6-1047.2" in rej.summary
    m = re.fullmatch(
        r"checked: unbalance_rejection\.band = \[300, ([\d.]+)\] passes every mode "
        r"\(slowest notch pole ([\d.]+) 1/s\)",
        rej.details[-1],
    )
    assert m is not None, rej.details
    hi, decay = float(m.group(1)), float(m.group(2))
    assert 900.0 < hi and hi + cfg.unbalance_rejection.fade < 1023.6
    assert decay >= vn.NOTCH_DECAY_SHARE * cfg.unbalance_rejection.epsilon / 2.0
