"""Closed-loop simulation of the radial rotor with a controller in the loop.

Two parts, used by the C-level tests and by the design report:

* :class:`Plant`: the rotor of eq. (9) with all four currents and a COG force input, ZOH at
  ``Ts`` (re-discretized per speed, on a :data:`SPEED_RESOLUTION` grid), the sensor outputs and
  the radial displacement at the bearings and sensors (touchdown).
* :class:`~amb_codegen.host.harness.CController`: the generated C
  loaded with ctypes; structures, argument types and unit conversions come from
  ``manifest.json``.

Any :class:`~amb_codegen.host.harness.Controller` closes the loop (the tests also use a
floating-point reference of the law, which lives with them).

:func:`run` closes the loop for a :class:`Scenario` with the host timing of the C
interface (README, "C API"):
at period ``k`` the controller gets the positions sampled at ``k Ts`` and the coil currents of
period ``k - 1``; its references drive the coils for the rest of period ``k`` (``delay = 0``), or
from period ``k + 1`` on (``delay = 1``, the F28335's computation delay). With
``amplifier.bandwidth_hz`` > 0 each coil current follows its reference through the amplifier's
first-order lag (:func:`amb_codegen.model.with_amplifier`). A dead actuator's coils carry no
current whatever their reference. A scenario may add seeded white noise to the sensor signals
the controller reads and to the currents the coils carry (held over the period).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.host.harness import (
    MODE_CODES,
    NOT_RUNNING,
    CController,
    Controller,
    FieldSpec,
    StepOutput,
)
from amb_codegen.interface import BEARINGS
from amb_codegen.model import (
    MODES,
    ContinuousPlant,
    continuous_plant,
    discretize,
    unbalance_load,
    with_amplifier,
)

__all__ = [
    "COILS",
    "DIRECTIONS",
    "MODE_CODES",
    "NOT_RUNNING",
    "SPEED_RESOLUTION",
    "CController",
    "Command",
    "Contact",
    "Controller",
    "Disturbance",
    "Fault",
    "FieldSpec",
    "Plant",
    "Repair",
    "Result",
    "Scenario",
    "SpeedInvalid",
    "StepOutput",
    "Unbalance",
    "resting",
    "run",
]

Array = NDArray[np.float64]

#: Speed grid [rad/s] on which the plant is discretized (the speed given to the controller is
#: not rounded). The gyroscopic entries of A change by I_p dOmega / I_e = 0.18 1/s per 0.5 rad/s,
#: three orders below the 600 1/s loop bandwidth, and the grid is 7x finer than the
#: verification's (3.4 rad/s); a 1 s run-down needs 2 000 discretizations instead of 10 000.
SPEED_RESOLUTION = 0.5

#: Indices into ``i = [i_xA, i_xB, i_yA, i_yB]`` of each bearing's coils.
COILS: dict[str, tuple[int, int]] = {b.name: b.coils for b in BEARINGS}


# ---------------------------------------------------------------------------------------------
# Scenario
# ---------------------------------------------------------------------------------------------
#: The coils of a bearing by direction: ``COILS[b][DIRECTIONS.index(d)]``.
DIRECTIONS = ("x", "y")


@dataclass(frozen=True)
class Fault:
    """An amplifier failure of one bearing from time ``t`` [s] on.

    ``dead``: its coils carry no current (the period starting at or after ``t`` is the first);
    ``flag``: the amplifier raises its fault bit in ``amp_fault`` (bit 0 A, bit 1 B) from
    ``t`` on, or for ``flag_periods`` periods only (a glitch) when that is nonzero.
    ``coil``: ``"x"`` or ``"y"`` kills only that coil of the bearing (the other one keeps
    working); ``None`` (default) both.
    """

    bearing: str
    t: float
    dead: bool = True
    flag: bool = False
    coil: str | None = None
    flag_periods: int = 0

    def __post_init__(self) -> None:
        if self.bearing not in COILS:
            raise ValueError(f"bearing must be 'A' or 'B', got {self.bearing!r}")
        if self.coil is not None and self.coil not in DIRECTIONS:
            raise ValueError(f"coil must be 'x', 'y' or None, got {self.coil!r}")
        if self.flag_periods < 0:
            raise ValueError(f"flag_periods must be >= 0, got {self.flag_periods}")

    @property
    def coils(self) -> tuple[int, ...]:
        """Indices into ``i = [i_xA, i_xB, i_yA, i_yB]`` of the coils that die."""
        both = COILS[self.bearing]
        return both if self.coil is None else (both[DIRECTIONS.index(self.coil)],)


@dataclass(frozen=True)
class SpeedInvalid:
    """A window ``[start, end)`` [s] in which the shell reports the speed invalid
    (``speed_ok`` 0).

    ``omega`` is the speed [rad/s] the controller reads meanwhile: None for the shell's last
    valid value (held), a number for another (0: a restart before the first speed frame).
    """

    start: float
    end: float
    omega: float | None = None


@dataclass(frozen=True)
class Disturbance:
    """A step of the COG load ``[torque_beta N m, F_x N, torque_alpha N m, F_y N]`` at ``t``."""

    t: float
    force: tuple[float, float, float, float]


@dataclass(frozen=True)
class Unbalance:
    """A rotating unbalance: static ``eccentricity`` [m] and ``couple`` [rad], in phase.

    Its load on the COG (:func:`amb_codegen.model.unbalance_load`) turns with the
    rotor's angle ``phi(t)``, the integral of the speed profile from ``phi(0) = phase``; like
    every load it is sampled at the start of a period and held over it.
    """

    eccentricity: float
    couple: float
    phase: float = 0.0


# -- recovery events: commands, repairs, the touchdown contact --------------------------------
@dataclass(frozen=True)
class Command:
    """Command bits (``amb_input_t.command``, ``AMB_CMD_*``) given for ``periods`` periods
    from time ``t`` [s] on (the period starting at or after ``t`` is the first)."""

    t: float
    bits: int
    periods: int = 1


@dataclass(frozen=True)
class Repair:
    """The amplifier of ``bearing`` repaired at time ``t`` [s]: from then on its fault bit is
    down and, with ``coils``, its coils carry their references again (it ends every
    :class:`Fault` of it; ``coils=False``: the flag clears but the coils stay dead)."""

    bearing: str
    t: float
    coils: bool = True


@dataclass(frozen=True)
class Contact:
    """The touchdown bearings: one-sided spring and damper at the planes of bearing A and B.

    Where the rotor's radial displacement ``d`` at a bearing plane exceeds the clearance
    ``fault.touchdown_clearance`` it meets the retainer: a radial force
    ``-max(0, stiffness (d - c) + damping d')`` (towards the centre, never pulling), applied at
    that plane and held over the period like every load. It holds a rotor resting against the
    retainer with the controller off against the bearings' negative stiffness (the default's
    ``kx c`` is below 20 N: a fraction of a nanometre of penetration). Stiff enough to be a
    wall, soft enough for the explicit period-held force to be stable: the contact's frequency
    ``sqrt(stiffness / mass)`` is about 2 000 rad/s with the default's 4.5 kg, ``0.2 / Ts``, and
    the damping is about 0.8 of critical for the rotor's mass.
    """

    stiffness: float = 2e7
    damping: float = 1.5e4

    def load(self, plant: Plant, z: Array) -> Array:
        """The COG load ``[torque_beta, F_x, torque_alpha, F_y]`` of the contact at state ``z``."""
        f = np.zeros(4)
        c = plant.cfg.fault.touchdown_clearance
        for p in plant.axial[:2]:
            dx, dy = z[1] + p * z[0], z[3] + p * z[2]
            d = float(np.hypot(dx, dy))
            if d <= c:
                continue
            nx, ny = dx / d, dy / d
            vn = nx * (z[5] + p * z[4]) + ny * (z[7] + p * z[6])
            push = max(0.0, self.stiffness * (d - c) + self.damping * vn)
            f += np.array([p * nx, nx, p * ny, ny]) * -push
        return f


def resting(cfg: Config, angle: float, tilt: float = 0.0) -> tuple[float, float, float, float]:
    """Sensor positions ``y0`` of a rotor resting against the retainer at both bearing planes,
    displaced towards ``angle`` [rad, from x towards y] at bearing A and ``angle + tilt`` at
    bearing B (``tilt = 0``: a parallel offset; ``pi``: crossed)."""
    c = cfg.fault.touchdown_clearance
    pa, pb = cfg.bearing_a.position, cfg.bearing_b.position
    out = []
    for s in (cfg.sensor_a, cfg.sensor_b):
        w = (s - pb) / (pa - pb)  # linear along the axis through both bearing planes
        out.append(
            (
                c * (w * np.cos(angle) + (1 - w) * np.cos(angle + tilt)),
                c * (w * np.sin(angle) + (1 - w) * np.sin(angle + tilt)),
            )
        )
    (xa, ya), (xb, yb) = out
    return (float(xa), float(xb), float(ya), float(yb))


@dataclass(frozen=True)
class Scenario:
    """What happens in one closed-loop run.

    Attributes
    ----------
    duration : float
        Simulated time [s]; ``round(duration / Ts)`` periods.
    speed : tuple of (t, omega) pairs
        Piecewise-linear speed profile [s, rad/s], held beyond its ends.
    y0 : tuple of 4 floats
        Initial sensor positions ``[x_seA, x_seB, y_seA, y_seB]`` [m], rotor at rest.
    faults, disturbances : tuples
        Events, see :class:`Fault` and :class:`Disturbance` (disturbances add up).
    unbalance : Unbalance or None
        A rotating unbalance, added to the disturbances.
    off : (start, end) or None
        Window [s] in which the harness switches the controller off: all coils 0, the controller
        is not stepped, and it is re-initialized (``init``) before the first period after it.
    delay : int
        Actuation delay of the current loop in periods (0 host timing, 1 firmware timing).
    sensor_noise, current_noise : float
        rms of white noise [m] added to each sensor signal the controller reads, and [A] to
        the current each working coil carries (held over the period).
    seed : int
        Seed of the noise.
    slew_rate : float
        With amplifiers, the largest rate of change of each coil current [A/s] (0: none, the
        linear lag only). Within a period the current follows ``i' = w_a (u - i)`` limited to
        this rate (a ramp, then the exponential); the rotor is driven by the reference that
        gives the linear lag the same current at the end of the period.
    commands, repairs : tuples
        Recovery events, see :class:`Command` and :class:`Repair`.
    contact : Contact or None
        The touchdown bearings' contact (None: the rotor is free, the plant linear).
    speed_invalid : tuple of SpeedInvalid
        Windows with ``speed_ok`` 0 (outside them it is 1).
    """

    duration: float
    speed: tuple[tuple[float, float], ...] = ((0.0, 0.0),)
    y0: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    faults: tuple[Fault, ...] = ()
    disturbances: tuple[Disturbance, ...] = ()
    unbalance: Unbalance | None = None
    off: tuple[float, float] | None = None
    delay: int = 0
    sensor_noise: float = 0.0
    current_noise: float = 0.0
    seed: int = 0
    slew_rate: float = 0.0
    commands: tuple[Command, ...] = ()
    repairs: tuple[Repair, ...] = ()
    contact: Contact | None = None
    speed_invalid: tuple[SpeedInvalid, ...] = ()

    def speed_at(self, t: Array) -> Array:
        """The speed profile at times ``t``."""
        ts = np.array([p[0] for p in self.speed], dtype=float)
        ws = np.array([p[1] for p in self.speed], dtype=float)
        return np.asarray(np.interp(t, ts, ws), dtype=float)

    def angle_at(self, t: Array) -> Array:
        """The rotor's angle [rad] at times ``t`` (ascending, from 0): the integral of the
        speed profile (exact for the piecewise-linear profile at the points ``t``, trapezoids
        between them), plus the unbalance's phase."""
        fine = np.union1d(t, [p[0] for p in self.speed if 0.0 < p[0] < t[-1]])
        w = self.speed_at(fine)
        phi = np.concatenate([[0.0], np.cumsum(np.diff(fine) * (w[1:] + w[:-1]) / 2.0)])
        phase = self.unbalance.phase if self.unbalance is not None else 0.0
        return np.asarray(np.interp(t, fine, phi) + phase, dtype=float)


# ---------------------------------------------------------------------------------------------
# Plant
# ---------------------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------------------
# Closed loop
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Result:
    """Sampled closed-loop signals, one row per period (at its start ``t``).

    ``y`` sensor positions [m]; ``radial`` the radial displacement [m] at bearing A, bearing B,
    sensor A, sensor B; ``i_ref`` the controller's references and ``current`` the coil currents
    during the period [A]; ``mode`` (``NOT_RUNNING`` while switched off) and ``flags``.
    """

    t: Array
    y: Array
    radial: Array
    i_ref: Array
    current: Array
    mode: NDArray[np.int64]
    flags: NDArray[np.int64]
    clearance: float

    def __repr__(self) -> str:
        return (
            f"Result({self.t.size} periods, peak radial {self.peak_radial * 1e6:.1f} um, "
            f"modes {sorted(set(self.mode.tolist()))})"
        )

    @property
    def peak_radial(self) -> float:
        """Largest radial displacement at any bearing or sensor [m]."""
        return float(self.radial.max())

    @property
    def touched_down(self) -> bool:
        """True if the rotor reached the touchdown clearance anywhere."""
        return self.peak_radial >= self.clearance

    @property
    def touchdown_t(self) -> float | None:
        """Start [s] of the first period in which the rotor reached the clearance, or None."""
        idx = np.flatnonzero(self.radial.max(axis=1) >= self.clearance)
        return float(self.t[idx[0]]) if idx.size else None

    def first_period(self, mode: int, after: float = 0.0) -> int | None:
        """Index of the first period at or after ``after`` [s] reported in ``mode``."""
        idx = np.flatnonzero((self.mode == mode) & (self.t >= after - 1e-12))
        return int(idx[0]) if idx.size else None


class _Slew:
    """A slew-limited first-order amplifier over one period, as a linear lag's input.

    With the error ``e0 = u - i0`` the current ramps at the rate limit ``S`` while
    ``w_a |e| > S``, then decays exponentially: the error at the end of the period is
    ``|e0| - S Ts`` (ramp all period), or ``(S / w_a) exp(-w_a (Ts - t_r))`` after a ramp of
    ``t_r = (|e0| - S / w_a) / S``, or ``e0 exp(-w_a Ts)`` (no ramp). The linear lag reaches
    the same end current from ``u_eff = (i1 - a i0) / (1 - a)``, ``a = exp(-w_a Ts)``.
    """

    def __init__(self, cfg: Config, rate: float) -> None:
        self.wa = 2.0 * np.pi * cfg.amplifier.bandwidth_hz
        self.Ts = cfg.Ts
        self.S = rate
        self.a = float(np.exp(-self.wa * self.Ts))

    def effective(self, i0: Array, u: Array) -> Array:
        """The reference that drives the linear lag from ``i0`` to the slew-limited end."""
        e0 = u - i0
        mag = np.abs(e0)
        knee = self.S / self.wa
        tr = np.maximum(mag - knee, 0.0) / self.S
        ramped = np.where(
            tr >= self.Ts,
            mag - self.S * self.Ts,
            knee * np.exp(-self.wa * np.maximum(self.Ts - tr, 0.0)),
        )
        end = np.where(mag > knee, ramped, mag * self.a)
        i1 = u - np.sign(e0) * end
        return np.asarray((i1 - self.a * i0) / (1.0 - self.a), dtype=float)


def _speed_readings(
    scenario: Scenario, t: Array, omega: Array, eps: float
) -> tuple[Array, NDArray[np.int64]]:
    """The speed the controller reads and ``speed_ok`` in every period (the windows of
    ``scenario.speed_invalid``: the held last valid reading, or the window's value)."""
    read = omega.copy()
    ok = np.ones(t.size, dtype=np.int64)
    for win in scenario.speed_invalid:
        inside = (t >= win.start - eps) & (t < win.end - eps)
        if not inside.any():
            continue
        first = int(np.flatnonzero(inside)[0])
        held = float(read[first - 1]) if first > 0 else 0.0
        read[inside] = held if win.omega is None else win.omega
        ok[inside] = 0
    return read, ok


def run(plant: Plant, controller: Controller, scenario: Scenario) -> Result:
    """Simulate ``scenario`` with ``controller`` in the loop (host timing, see module doc).

    Parameters
    ----------
    plant : Plant
    controller : Controller
        Initialized here (``init``) before the first period.
    scenario : Scenario

    Returns
    -------
    Result
    """
    Ts = plant.Ts
    n = round(scenario.duration / Ts)
    t = np.arange(n, dtype=np.float64) * Ts
    omega = scenario.speed_at(t)
    eps = 1e-9 * Ts
    dead = np.zeros((n, 4), dtype=bool)
    flag = np.zeros(n, dtype=np.int64)
    for f in scenario.faults:
        on = t >= f.t - eps
        if f.dead:
            for j in f.coils:
                dead[on, j] = True
        if f.flag:
            raised = on & (t < f.t + (f.flag_periods - 0.5) * Ts) if f.flag_periods else on
            flag[raised] |= 1 if f.bearing == "A" else 2
    command = _commands(scenario, t, dead, flag)
    load = np.zeros((n, 4))
    for d in scenario.disturbances:
        load[t >= d.t - eps] += np.asarray(d.force, dtype=float)
    if scenario.unbalance is not None and n:
        u = scenario.unbalance
        static, couple = unbalance_load(plant.cfg.rotor, u.eccentricity, u.couple, omega)
        load += np.real((static + couple) * np.exp(1j * scenario.angle_at(t))[:, None])
    off = np.zeros(n, dtype=bool)
    if scenario.off is not None:
        off = (t >= scenario.off[0] - eps) & (t < scenario.off[1] - eps)

    read, speed_ok = _speed_readings(scenario, t, omega, eps)

    matrices = plant.prepare(omega)
    z = plant.state_at_rest(scenario.y0)
    C4 = plant.continuous.C[:, :4]
    zero = np.zeros(4)
    gate = ~(dead | off[:, None])  # coils that carry their applied reference
    rng = np.random.default_rng(scenario.seed)
    v = rng.standard_normal((n, 4)) * scenario.sensor_noise if scenario.sensor_noise else None
    w = rng.standard_normal((n, 4)) * scenario.current_noise if scenario.current_noise else None
    amp = plant.amplified
    slew = _Slew(plant.cfg, scenario.slew_rate) if amp and scenario.slew_rate > 0.0 else None
    Z = np.zeros((n, plant.n_states))
    i_ref = np.zeros((n, 4))
    coil = np.zeros((n, 4))
    mode = np.full(n, NOT_RUNNING, dtype=np.int64)
    flags = np.zeros(n, dtype=np.int64)
    prev_coil = np.zeros(4)
    pending = np.zeros(4)
    controller.init()
    forced = [Gamma[:, 4:8] @ load[j] for j, (_, Gamma) in enumerate(matrices)]
    omegas = read.tolist()
    flag_list = flag.tolist()
    cmd_list = command.tolist()
    commanded = bool(scenario.commands)
    contact = scenario.contact
    ok_list = speed_ok.tolist() if scenario.speed_invalid else None
    for k in range(n):
        Z[k] = z
        if off[k]:
            ref = zero
        else:
            if k > 0 and off[k - 1]:
                controller.init()
            y = C4 @ z[:4] if v is None else C4 @ z[:4] + v[k]
            args = (y.tolist(), prev_coil.tolist(), omegas[k], flag_list[k])
            # speed_ok and the command only where the scenario gives them (a test double may
            # not take them)
            if commanded and ok_list is not None:
                out = controller.step(*args, speed_ok=ok_list[k], command=cmd_list[k])
            elif commanded:
                out = controller.step(*args, command=cmd_list[k])
            elif ok_list is not None:
                out = controller.step(*args, speed_ok=ok_list[k])
            else:
                out = controller.step(*args)
            ref = np.array(out.i_ref)
            mode[k], flags[k] = out.mode, out.flags
        applied = pending if scenario.delay else ref
        pending = zero if off[k] else ref
        g = gate[k]
        noise = zero if w is None else w[k] * g
        Phi, Gamma = matrices[k]
        if amp:
            z[8:] *= g  # a dead coil carries no current whatever its reference
            cur = z[8:] + noise
            if slew is not None:
                applied = slew.effective(z[8:], applied)
            z = Phi @ z + Gamma[:, :4] @ (applied * g) + forced[k]
            prev_coil = z[8:] * g + noise
        else:
            cur = applied * g + noise
            z = Phi @ z + Gamma[:, :4] @ (applied * g) + forced[k]
            prev_coil = cur
        if w is not None:
            z = z + Gamma[:, 8:] @ noise
        if contact is not None:
            z = z + Gamma[:, 4:8] @ contact.load(plant, Z[k])
        i_ref[k], coil[k] = ref, cur
    return Result(
        t=t,
        y=plant.sensors(Z),
        radial=plant.radial(Z),
        i_ref=i_ref,
        current=coil,
        mode=mode,
        flags=flags,
        clearance=plant.cfg.fault.touchdown_clearance,
    )


def _commands(
    scenario: Scenario, t: Array, dead: NDArray[np.bool_], flag: NDArray[np.int64]
) -> NDArray[np.int64]:
    """The command bits of every period; applies the repairs to ``dead`` and ``flag``."""
    eps = 1e-9 * scenario.duration / max(t.size, 1)
    for r in scenario.repairs:
        on = t >= r.t - eps
        for j in COILS[r.bearing] if r.coils else ():
            dead[on, j] = False
        flag[on] &= ~(1 if r.bearing == "A" else 2)
    command = np.zeros(t.size, dtype=np.int64)
    for c in scenario.commands:
        k = int(np.searchsorted(t, c.t - eps))
        command[k : k + c.periods] |= c.bits
    return command
