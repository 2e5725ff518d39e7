"""A scenario's events period by period: what the plant and the controller see in each.

:func:`timeline` samples a :class:`~amb_codegen.host.scenario.Scenario` at the start of every
period: the speed and the speed the controller reads (with ``speed_ok``), the dead coils and
the amplifier fault bits (after the faults and the repairs), the command bits, the COG load
(disturbances and unbalance, held over the period) and the harness's off window. An event at
time ``t`` acts from the period starting at or after ``t``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.host.plant import Plant
from amb_codegen.host.scenario import COILS, Scenario
from amb_codegen.model import unbalance_load

__all__ = ["Timeline", "timeline"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Timeline:
    """The events of a scenario, one row per period (at its start ``t``).

    Attributes
    ----------
    t : ndarray (n,)
        Start of each period [s].
    omega : ndarray (n,)
        The rotor's speed [rad/s] (the plant's).
    read : ndarray (n,)
        The speed the controller reads [rad/s] (held or replaced while invalid).
    speed_ok : ndarray of int (n,)
        ``amb_input_t.speed_ok``.
    dead : ndarray of bool (n, 4)
        The coils that carry no current, ``i = [i_xA, i_xB, i_yA, i_yB]``.
    flag : ndarray of int (n,)
        ``amp_fault`` (bit 0 A, bit 1 B).
    command : ndarray of int (n,)
        ``amb_input_t.command``.
    load : ndarray (n, 4)
        The COG load ``[torque_beta, F_x, torque_alpha, F_y]`` held over the period.
    off : ndarray of bool (n,)
        The harness has switched the controller off.
    """

    t: Array
    omega: Array
    read: Array
    speed_ok: NDArray[np.int64]
    dead: NDArray[np.bool_]
    flag: NDArray[np.int64]
    command: NDArray[np.int64]
    load: Array
    off: NDArray[np.bool_]


def timeline(plant: Plant, scenario: Scenario) -> Timeline:
    """The events of ``scenario`` in each of its ``round(duration / Ts)`` periods.

    Parameters
    ----------
    plant : Plant
        Its period, and the rotor that the unbalance acts on.
    scenario : Scenario

    Returns
    -------
    Timeline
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
    dead, flag = _repair(scenario, t, dead, flag)
    command = _commands(scenario, t)
    load = np.zeros((n, 4))
    for d in scenario.disturbances:
        load[t >= d.t - eps] += np.asarray(d.force, dtype=float)
    if scenario.unbalance is not None and n:
        u = scenario.unbalance
        static, couple = unbalance_load(plant.cfg.rotor, u.eccentricity, u.couple, omega)
        acts = (t >= u.start - eps)[:, None]
        load += np.real((static + couple) * np.exp(1j * scenario.angle_at(t))[:, None]) * acts
    off = np.zeros(n, dtype=bool)
    if scenario.off is not None:
        off = (t >= scenario.off[0] - eps) & (t < scenario.off[1] - eps)
    read, speed_ok = _speed_readings(scenario, t, omega, eps)
    return Timeline(
        t=t,
        omega=omega,
        read=read,
        speed_ok=speed_ok,
        dead=dead,
        flag=flag,
        command=command,
        load=load,
        off=off,
    )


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


def _repair(
    scenario: Scenario, t: Array, dead: NDArray[np.bool_], flag: NDArray[np.int64]
) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """``dead`` and ``flag`` after the repairs of ``scenario``."""
    dead, flag = dead.copy(), flag.copy()
    eps = _event_eps(scenario, t)
    for r in scenario.repairs:
        on = t >= r.t - eps
        for j in COILS[r.bearing] if r.coils else ():
            dead[on, j] = False
        flag[on] &= ~(1 if r.bearing == "A" else 2)
    return dead, flag


def _commands(scenario: Scenario, t: Array) -> NDArray[np.int64]:
    """The command bits of every period."""
    eps = _event_eps(scenario, t)
    command = np.zeros(t.size, dtype=np.int64)
    for c in scenario.commands:
        k = int(np.searchsorted(t, c.t - eps))
        command[k : k + c.periods] |= c.bits
    return command


def _event_eps(scenario: Scenario, t: Array) -> float:
    """The tolerance of the repairs' and commands' times [s]."""
    return 1e-9 * scenario.duration / max(t.size, 1)
