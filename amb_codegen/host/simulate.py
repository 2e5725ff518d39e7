"""Closed-loop simulation of the radial rotor with a controller in the loop.

Used by the C-level tests and by the design report. The pieces:

* :class:`~amb_codegen.host.plant.Plant` (:mod:`.plant`): the rotor of eq. (9) with all four
  currents and a COG force input, ZOH at ``Ts`` per speed, its sensors and the radial
  displacement at the bearings and sensors (touchdown);
* :class:`~amb_codegen.host.scenario.Scenario` and its events (:mod:`.scenario`), sampled
  period by period by :func:`~amb_codegen.host.timeline.timeline` (:mod:`.timeline`);
* :class:`~amb_codegen.host.harness.CController`: the generated C loaded with ctypes;
  structures, argument types and unit conversions come from ``manifest.json``.

Any :class:`~amb_codegen.host.harness.Controller` closes the loop (the tests also use a
floating-point reference of the law, which lives with them). Every name of those modules that
the simulation's users need is importable from here.

:func:`run` closes the loop for a :class:`Scenario` with the host timing of the C
interface (README, "C API"):
at period ``k`` the controller gets the positions sampled at ``k Ts`` and the coil currents of
period ``k - 1``; its references drive the coils for the rest of period ``k`` (``delay = 0``), or
from period ``k + 1`` on (``delay = 1``, the F28335's computation delay). With
``amplifier.bandwidth_hz`` > 0 each coil current follows its reference through the amplifier's
first-order lag (:func:`amb_codegen.model.with_amplifier`). A dead actuator's coils carry no
current whatever their reference. A scenario may add seeded white noise to the sensor signals
the controller reads and to the currents the coils carry (held over the period); it records a
:class:`Result`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.host.harness import (
    MODE_CODES,
    NOT_RUNNING,
    CController,
    Controller,
    FieldSpec,
    StepOutput,
)
from amb_codegen.host.plant import SPEED_RESOLUTION, Plant, SlewLimit
from amb_codegen.host.scenario import (
    COILS,
    DIRECTIONS,
    Command,
    Contact,
    Disturbance,
    Fault,
    Repair,
    Scenario,
    SpeedInvalid,
    Unbalance,
    resting,
)
from amb_codegen.host.timeline import timeline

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
    tl = timeline(plant, scenario)
    n = tl.t.size
    off = tl.off
    matrices = plant.prepare(tl.omega)
    z = plant.state_at_rest(scenario.y0)
    C4 = plant.continuous.C[:, :4]
    zero = np.zeros(4)
    gate = ~(tl.dead | off[:, None])  # coils that carry their applied reference
    rng = np.random.default_rng(scenario.seed)
    v = rng.standard_normal((n, 4)) * scenario.sensor_noise if scenario.sensor_noise else None
    w = rng.standard_normal((n, 4)) * scenario.current_noise if scenario.current_noise else None
    amp = plant.amplified
    slew = (
        SlewLimit.from_config(plant.cfg, scenario.slew_rate)
        if amp and scenario.slew_rate > 0.0
        else None
    )
    Z = np.zeros((n, plant.n_states))
    i_ref = np.zeros((n, 4))
    coil = np.zeros((n, 4))
    mode = np.full(n, NOT_RUNNING, dtype=np.int64)
    flags = np.zeros(n, dtype=np.int64)
    prev_coil = np.zeros(4)
    pending = np.zeros(4)
    controller.init()
    forced = [Gamma[:, 4:8] @ tl.load[j] for j, (_, Gamma) in enumerate(matrices)]
    omegas = tl.read.tolist()
    flag_list = tl.flag.tolist()
    cmd_list = tl.command.tolist()
    commanded = bool(scenario.commands)
    contact = scenario.contact
    ok_list = tl.speed_ok.tolist() if scenario.speed_invalid else None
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
        t=tl.t,
        y=plant.sensors(Z),
        radial=plant.radial(Z),
        i_ref=i_ref,
        current=coil,
        mode=mode,
        flags=flags,
        clearance=plant.cfg.fault.touchdown_clearance,
    )
