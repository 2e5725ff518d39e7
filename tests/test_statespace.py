"""The closed loop with its inputs and outputs (:func:`amb_codegen.law.statespace.closed_loop_io`)
against the loop written out period by period."""

from __future__ import annotations

import numpy as np
import pytest

from amb_codegen import admit, design, model
from amb_codegen.law import statespace
from amb_codegen.law.description import describe
from amb_codegen.quantize.filter import configured
from tests import helpers

#: Same arithmetic in another order (matrix powers against a step-by-step loop), relative to
#: each signal's largest value over the run: the signals start at 0 and cross it, and a
#: state's error follows the states it is summed from, not its own size (2e-14 of that seen,
#: 5e-13 of the entry itself); 1e-9 leaves four decades.
RTOL = 1e-9
#: The negative stiffness accelerates the free rotor by (w Ts)^2 / 6 relative in one period,
#: w^2 = (k_xA + k_xB) / m = 2.2e4 1/s^2: 4e-5.
NEG_STIFFNESS_REL = 1e-4
#: Periods compared.
STEPS = 40


def assert_close_per_signal(got: list[np.ndarray], ref: list[np.ndarray]) -> None:
    """Each column of the runs ``got`` and ``ref`` (one row a period) agrees within
    :data:`RTOL` of that signal's largest magnitude in ``ref`` over the run."""
    g, r = np.asarray(got), np.asarray(ref)
    err, scale = np.abs(g - r).max(axis=0), np.abs(r).max(axis=0)
    assert np.all(err <= RTOL * scale), (err / scale).max()


@pytest.mark.parametrize("mode", model.MODE_NAMES)
@pytest.mark.parametrize("delay", [0, 1])
@pytest.mark.parametrize("firmware", [False, True])
def test_inputs_and_outputs_are_the_loop_written_out(mode: str, delay: int, firmware: bool) -> None:
    """``firmware``: the loop the verification closes (amplifier lag, filtered derivative),
    else the rigid plant with the raw difference."""
    cfg = helpers.default()
    ms = design.design(cfg).modes[mode]
    k = 7
    plant = model.loop_plant(cfg, mode) if firmware else model.continuous_plant(cfg, mode)
    p = model.discretize(plant, ms.speeds[k : k + 1], cfg.Ts)
    gains = {"P": ms.P[k : k + 1], "D": ms.D[k : k + 1], "I": ms.I[k : k + 1]}
    law = configured(cfg, ms.mode) if firmware else describe(ms.mode)
    ctl = statespace.controller(law, gains, cfg.Ts)
    cl = statespace.closed_loop_io(p.Phi, p.Gamma, p.Gd, p.C, ctl, delay, p.Gw)
    n = p.Phi.shape[1]
    rng = np.random.default_rng(11)
    nu = p.Gamma.shape[2]
    d = rng.normal(size=(STEPS, 4)) * np.array([1e-3, 1.0, 1e-3, 1.0])
    v = rng.normal(size=(STEPS, 4)) * 1e-6
    w = rng.normal(size=(STEPS, nu)) * 0.02
    # written out: the plant, the sensors with noise, the controller, the current with noise
    z = np.zeros(n)
    xi = np.zeros(ctl.A.shape[1])
    pending = np.zeros(nu)
    X = np.zeros(cl.A.shape[1])
    runs: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {
        "u": ([], []),
        "y": ([], []),
        "z": ([], []),
    }
    for j in range(STEPS):
        y = p.C @ z + v[j]
        u = -(ctl.C[0] @ xi + ctl.D[0] @ y)
        runs["u"][0].append(cl.Cu[0] @ X + cl.Dv[0] @ v[j])
        runs["u"][1].append(u)
        runs["y"][0].append(cl.Cy @ X + v[j])
        runs["y"][1].append(y)
        applied = u if delay == 0 else pending
        z = p.Phi[0] @ z + p.Gamma[0] @ applied + p.Gw[0] @ w[j] + p.Gd[0] @ d[j]
        xi = ctl.A[0] @ xi + ctl.B[0] @ y
        pending = u
        X = cl.A[0] @ X + cl.Bd[0] @ d[j] + cl.Bv[0] @ v[j] + cl.Bi[0] @ w[j]
        runs["z"][0].append(X[:n])
        runs["z"][1].append(z)
    for got, ref in runs.values():
        assert_close_per_signal(got, ref)


def test_closed_loop_is_the_io_loop_without_inputs() -> None:
    cfg = admit.load(None)
    ms = design.design(cfg).modes["fault_A"]
    p = model.discretize(model.continuous_plant(cfg, "fault_A"), ms.speeds[:3], cfg.Ts)
    ctl = statespace.controller(
        describe(ms.mode), {"P": ms.P[:3], "D": ms.D[:3], "I": ms.I[:3]}, cfg.Ts
    )
    for delay in (0, 1):
        A = statespace.closed_loop(p.Phi, p.Gamma, p.C, ctl, delay)
        assert np.array_equal(A, statespace.closed_loop_io(p.Phi, p.Gamma, p.Gd, p.C, ctl, delay).A)


def test_load_input_is_the_cog_force() -> None:
    """A constant F_x on the free rotor: x_s'' = F/m, so after one period x_s = F Ts^2 / (2 m)
    and x_s' = F Ts / m, to within the negative stiffness's share (:data:`NEG_STIFFNESS_REL`)."""
    cfg = admit.load(None)
    p = model.discretize(model.continuous_plant(cfg, "normal"), np.array([0.0]), cfg.Ts)
    dx = p.Gd[0] @ np.array([0.0, 1.0, 0.0, 0.0])
    expected = cfg.Ts**2 / (2 * cfg.rotor.mass)
    assert dx[1] == pytest.approx(expected, rel=NEG_STIFFNESS_REL)
    assert dx[5] == pytest.approx(cfg.Ts / cfg.rotor.mass, rel=NEG_STIFFNESS_REL)
