"""What happens in one closed-loop run: the :class:`Scenario` and its events.

A scenario gives the speed profile, the rotor's start, the actuator failures (:class:`Fault`)
and repairs (:class:`Repair`), commands (:class:`Command`), loads (:class:`Disturbance`,
:class:`Unbalance`), the touchdown bearings' :class:`Contact`, windows of invalid speed
(:class:`SpeedInvalid`), the harness's off window, the actuation delay and the noise;
:func:`amb_codegen.host.simulate.run` runs it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.host.plant import Plant
from amb_codegen.interface import BEARINGS

__all__ = [
    "COILS",
    "DIRECTIONS",
    "Command",
    "Contact",
    "Disturbance",
    "Fault",
    "Repair",
    "Scenario",
    "SpeedInvalid",
    "Unbalance",
    "resting",
]

Array = NDArray[np.float64]

#: Indices into ``i = [i_xA, i_xB, i_yA, i_yB]`` of each bearing's coils.
COILS: dict[str, tuple[int, int]] = {b.name: b.coils for b in BEARINGS}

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
    every load it is sampled at the start of a period and held over it. It acts from ``start``
    [s] on (a step of the unbalance: a balancing weight lost, a deposit that breaks off).
    """

    eccentricity: float
    couple: float
    phase: float = 0.0
    start: float = 0.0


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
