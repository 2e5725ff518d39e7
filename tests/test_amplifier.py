"""The current amplifier as a first-order lag in the loop (:func:`amb_codegen.model.with_amplifier`)
and in the simulation, against the lag's own discrete pole."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np
import pytest

from amb_codegen import admit, config, model
from amb_codegen.errors import ConfigError
from amb_codegen.host import simulate
from amb_codegen.host.harness import StepOutput

#: ZOH of the lag by expm against the closed form (and against the rigid plant's ZOH), relative
#: to the largest entry compared: round-off of 12 x 12 and 8 x 8 matrix exponentials, a few
#: machine epsilons of the largest entry (4e-16 seen). The lag's entries are at most 1; the
#: input matrix's span 13 decades (1e-2 down to 1e-15 at speed), so there entry by entry is
#: no measure. 1e-12 is 2500 times what is seen.
ZOH_TOL = 1e-12


def assert_close_to_scale(got: np.ndarray, ref: np.ndarray) -> None:
    """``got`` equals ``ref`` within :data:`ZOH_TOL` of the largest entry of ``ref`` (of 1 for
    a zero ``ref``: the lag's entries are at most 1)."""
    scale = float(np.max(np.abs(ref))) or 1.0
    np.testing.assert_allclose(got, ref, rtol=0, atol=ZOH_TOL * scale)


def _with(key: str, value: str) -> str:
    """The default file with the line of ``key`` (a unique key name) set to ``value``."""
    return re.sub(rf"^{key} = .*$", f"{key} = {value}", config.default_text(), count=1, flags=re.M)


def _cfg(bandwidth_hz: float) -> config.Config:
    return admit.parse(_with("bandwidth_hz", repr(bandwidth_hz)), "amp.toml")


@pytest.mark.parametrize("mode", ["normal", "fault_A"])
def test_lag_pole_is_exp_of_minus_omega_ts(mode: str) -> None:
    cfg = _cfg(1500.0)
    rigid = model.continuous_plant(cfg, mode)
    plant = model.loop_plant(cfg, mode)
    n, nu = rigid.A0.shape[0], rigid.B.shape[1]
    assert plant.A0.shape == (n + nu, n + nu) and plant.C.shape == (4, n + nu)
    d = model.discretize(plant, np.array([0.0, 800.0]), cfg.Ts)
    pole = math.exp(-2.0 * math.pi * 1500.0 * cfg.Ts)
    for k in range(2):
        assert_close_to_scale(d.Phi[k, n:, n:], pole * np.eye(nu))
        assert_close_to_scale(d.Phi[k, n:, :n], np.zeros((nu, n)))
        assert_close_to_scale(d.Gamma[k, n:], (1.0 - pole) * np.eye(nu))
    # the current noise acts where the current acts: on the rotor, as the ideal plant's input
    ideal = model.discretize(rigid, np.array([0.0, 800.0]), cfg.Ts)
    assert_close_to_scale(d.Gw[:, :n], ideal.Gamma)
    np.testing.assert_allclose(d.Gw[:, n:], 0.0)


def test_zero_bandwidth_is_the_ideal_amplifier() -> None:
    cfg = _cfg(0.0)
    lp, rigid = model.loop_plant(cfg, "normal"), model.continuous_plant(cfg, "normal")
    for name in ("A0", "A1", "B", "C", "E"):
        assert np.array_equal(getattr(lp, name), getattr(rigid, name)), name


class _Constant:
    """A controller that asks every coil for the same current from the first period on."""

    def __init__(self, amps: float) -> None:
        self.amps = amps

    def init(self) -> None:
        pass

    def step(
        self, pos: Sequence[float], cur: Sequence[float], omega: float, amp_fault: int
    ) -> StepOutput:
        return StepOutput((self.amps,) * 4, 0, 0)


def test_simulated_coil_follows_the_lag_and_a_dead_coil_carries_nothing() -> None:
    cfg = _cfg(1500.0)
    plant = simulate.Plant.from_config(cfg)
    res = simulate.run(
        plant, _Constant(1.0), simulate.Scenario(0.0005, faults=(simulate.Fault("B", 0.0),))
    )
    pole = math.exp(-2.0 * math.pi * 1500.0 * cfg.Ts)
    k = np.arange(res.t.size)
    assert_close_to_scale(res.current[:, 0], 1.0 - pole**k)  # i_xA
    np.testing.assert_allclose(res.current[:, [1, 3]], 0.0)  # bearing B dead


@pytest.mark.parametrize(
    ("section", "key", "value", "why"),
    [
        ("amplifier", "bandwidth_hz", "-1.0", ">= 0"),
        ("law", "derivative_cutoff_hz", "0.5", "0 or in [1, 1e6]"),
        ("noise", "sensor_rms", '"loud"', "number"),
        ("noise", "reference_rms_max", "0.0", "> 0"),
    ],
)
def test_new_keys_are_checked_by_name(section: str, key: str, value: str, why: str) -> None:
    with pytest.raises(ConfigError) as info:
        admit.parse(_with(key, value), "bad.toml")
    err = info.value
    assert (err.file, err.key) == ("bad.toml", f"{section}.{key}")
    assert why in err.why and "\n" not in str(err)
    assert str(err).startswith(f"bad.toml: {section}.{key}: ")
