"""The simulated plant: the rotor of eq. (9) with its amplifiers, discretized per speed.

:class:`Plant` is the rotor driven by all four currents and a COG load, ZOH at ``Ts``
(re-discretized per speed, on a :data:`SPEED_RESOLUTION` grid), with the sensor outputs and the
radial displacement at the bearings and sensors (touchdown). With ``amplifier.bandwidth_hz`` > 0
each coil current follows its reference through the amplifier's first-order lag
(:func:`amb_codegen.model.with_amplifier`); :class:`SlewLimit` adds a slew-rate limit to that
lag, as the linear lag's equivalent input over one period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.model import MODES, ContinuousPlant, continuous_plant, discretize, with_amplifier

__all__ = ["SPEED_RESOLUTION", "Plant", "SlewLimit"]

Array = NDArray[np.float64]

#: Speed grid [rad/s] on which the plant is discretized (the speed given to the controller is
#: not rounded). The gyroscopic entries of A change by I_p dOmega / I_e = 0.18 1/s per 0.5 rad/s,
#: three orders below the 600 1/s loop bandwidth, and the grid is 7x finer than the
#: verification's (3.4 rad/s); a 1 s run-down needs 2 000 discretizations instead of 10 000.
SPEED_RESOLUTION = 0.5


@dataclass(frozen=True)
class Plant:
    """The rotor of eq. (9) driven by all four currents and a COG load, at period ``Ts``.

    The state is the rotor's 8 followed, with amplifiers (``amplifier.bandwidth_hz`` > 0), by
    the four coil currents. ``continuous.B`` has twelve columns: the current references (the
    currents themselves with ideal amplifiers), the COG load ``f`` (``M x'' = ... + f``), then
    the noise on the coil currents. ``axial`` holds the axial positions of bearing A, bearing B,
    sensor A and sensor B, where :meth:`radial` measures the displacement.
    """

    cfg: Config
    continuous: ContinuousPlant
    axial: tuple[float, float, float, float]
    _cache: dict[int, tuple[Array, Array]] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_config(cls, cfg: Config) -> Plant:
        """Build the plant of ``cfg``."""
        p = with_amplifier(continuous_plant(cfg, "normal"), cfg.amplifier.bandwidth_hz)
        cont = ContinuousPlant(
            A0=p.A0,
            A1=p.A1,
            B=np.hstack([p.B, p.E, p.current_input]),
            C=p.C,
            mode=MODES["normal"],
            E=p.E[:, :0],
        )
        axial = (cfg.bearing_a.position, cfg.bearing_b.position, cfg.sensor_a, cfg.sensor_b)
        return cls(cfg=cfg, continuous=cont, axial=axial)

    @property
    def Ts(self) -> float:
        """The sampling period [s]."""
        return self.cfg.Ts

    @property
    def n_states(self) -> int:
        """Rotor states and, with amplifiers, the four coil currents."""
        return int(self.continuous.A0.shape[0])

    @property
    def amplified(self) -> bool:
        """The coil currents are states (amplifiers with a lag)."""
        return self.n_states > 8

    def discrete(self, omega: float) -> tuple[Array, Array]:
        """``(Phi, Gamma)`` at ``omega`` rounded to :data:`SPEED_RESOLUTION`, cached.

        ``z_{k+1} = Phi z_k + Gamma [u_k, f_k, w_k]`` with the references (currents) ``u_k``,
        the load ``f_k`` and the current noise ``w_k`` held over the period.
        """
        return self.prepare(np.array([omega]))[0]

    def prepare(self, omegas: Array) -> list[tuple[Array, Array]]:
        """``(Phi, Gamma)`` at every speed of ``omegas`` (rounded to :data:`SPEED_RESOLUTION`);
        the speeds not yet cached are discretized in one batch."""
        keys = [round(float(w) / SPEED_RESOLUTION) for w in np.asarray(omegas).ravel()]
        todo = sorted({k for k in keys if k not in self._cache})
        if todo:
            d = discretize(self.continuous, np.array(todo) * SPEED_RESOLUTION, self.Ts)
            for j, k in enumerate(todo):
                self._cache[k] = (d.Phi[j], d.Gamma[j])
        return [self._cache[k] for k in keys]

    def sensors(self, z: Array) -> Array:
        """Sensor outputs ``y = C z`` [m] of one state (n,) or a stack (k, n)."""
        return np.asarray(z @ self.continuous.C.T, dtype=float)

    def state_at_rest(self, y: Sequence[float]) -> Array:
        """The state with sensor outputs ``y``, zero velocity and no coil current."""
        x = np.linalg.solve(self.continuous.C[:, :4], np.asarray(y, dtype=float))
        return np.concatenate([x, np.zeros(self.n_states - 4)])

    def radial(self, z: Array) -> Array:
        """Radial displacement [m] at bearing A, bearing B, sensor A, sensor B, shape (..., 4).

        At axial position ``p`` the rotor axis is displaced by ``x_s + p beta`` and
        ``y_s + p alpha`` (the rows of C).
        """
        p = np.asarray(self.axial)
        zz = np.asarray(z)
        dx = zz[..., 1, None] + p * zz[..., 0, None]
        dy = zz[..., 3, None] + p * zz[..., 2, None]
        return np.asarray(np.hypot(dx, dy), dtype=float)


@dataclass(frozen=True)
class SlewLimit:
    """A slew-limited first-order amplifier over one period, as a linear lag's input.

    With the error ``e0 = u - i0`` the current ramps at the rate limit ``S`` while
    ``w_a |e| > S``, then decays exponentially: the error at the end of the period is
    ``|e0| - S Ts`` (ramp all period), or ``(S / w_a) exp(-w_a (Ts - t_r))`` after a ramp of
    ``t_r = (|e0| - S / w_a) / S``, or ``e0 exp(-w_a Ts)`` (no ramp). The linear lag reaches
    the same end current from ``u_eff = (i1 - a i0) / (1 - a)``, ``a = exp(-w_a Ts)``.

    Attributes
    ----------
    wa : float
        The amplifier's bandwidth [rad/s].
    Ts : float
        The period [s].
    S : float
        The rate limit [A/s].
    a : float
        ``exp(-wa Ts)``.
    """

    wa: float
    Ts: float
    S: float
    a: float

    @classmethod
    def from_config(cls, cfg: Config, rate: float) -> SlewLimit:
        """The amplifier of ``cfg`` limited to ``rate`` [A/s]."""
        wa = 2.0 * np.pi * cfg.amplifier.bandwidth_hz
        return cls(wa=wa, Ts=cfg.Ts, S=rate, a=float(np.exp(-wa * cfg.Ts)))

    def effective(self, i0: Array, u: Array) -> Array:
        """The reference that drives the linear lag from ``i0`` to the slew-limited end (per
        coil, in scalar arithmetic: four coils, once a period in the closed loop)."""
        S, Ts, wa, a = self.S, self.Ts, self.wa, self.a
        knee = S / wa
        out = []
        for c0, cu in zip(i0.tolist(), u.tolist(), strict=True):
            e0 = cu - c0
            mag = abs(e0)
            if mag > knee:
                tr = (mag - knee) / S
                end = mag - S * Ts if tr >= Ts else knee * math.exp(-wa * (Ts - tr))
            else:
                end = mag * a
            i1 = cu - math.copysign(end, e0) if e0 != 0.0 else cu
            out.append((i1 - a * c0) / (1.0 - a))
        return np.array(out)
