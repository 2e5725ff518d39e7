"""Time responses with the generated C in the loop (the host-test harness, reused).

The rendered sources are written to a temporary folder, compiled with
:func:`amb_codegen.host.library.compile_library` and loaded with
:class:`amb_codegen.host.harness.CController`; :func:`amb_codegen.host.simulate.run` closes
the loop with the ZOH rotor plant at the firmware's timing
(``verify.delay_periods``). Two scenarios, and a third with ``unbalance_rejection.enabled``:

* a disturbance-force step in normal mode (2014 paper, Fig. 5: 40 N at 3000 r/min), the rotor
  levitated at the centre;
* a fault of actuator A (2020 paper, Fig. 13 style, at 5000 r/min): its coils lose their
  current at t = 0 with the rotor at ``fault.initial_offset`` on every sensor (the deviation the
  touchdown budget assumes); no amplifier flag, so the controller must find the fault by its
  current residual (the CUSUM of its distance from the expected-current band,
  :mod:`amb_codegen.quantize.detector`), and switch to FAULT_A.
* the notch's run-up (:func:`runup`): the configured unbalance, the speed ramped at
  ``speed_validity.rate_max`` through the notch's fade-in into its band.

A scenario is run only when every mode it passes through is verified; otherwise it is skipped
with the reason.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amb_codegen.config import Config
from amb_codegen.files import write_tree
from amb_codegen.host.harness import MODE_CODES, CController
from amb_codegen.host.library import compile_library
from amb_codegen.host.plant import Plant
from amb_codegen.host.scenario import Disturbance, Fault, Scenario, Unbalance
from amb_codegen.host.simulate import Result, run
from amb_codegen.interface import FLAG_MASK
from amb_codegen.verify.unbalance import eccentricity

#: 2014 paper, Sec. IV (Fig. 5): a 40 N disturbance-force step at 3000 r/min.
DISTURBANCE_FORCE_N = 40.0
#: 3000 r/min [rad/s] (clipped to speed.max).
DISTURBANCE_SPEED_RAD_S = 3000.0 * 2.0 * math.pi / 60.0
#: Instant of the step [s]: a short stretch of undisturbed levitation first.
DISTURBANCE_T = 0.02
#: Run length [s]: the step settles with the normal mode's PD poles within ~20 ms; the integral
#: action (2 Hz corner, 12.6 1/s) pulls the offset back to ~1 % in 0.4 s.
DISTURBANCE_RUN = 0.42
#: 2020 paper, Fig. 13: 5000 r/min [rad/s] (clipped to speed.max).
FAULT_SPEED_RAD_S = 5000.0 * 2.0 * math.pi / 60.0
#: Run length of the fault scenario [s]: detection and recovery take tens of ms; the fault
#: mode's fast poles have settled after ~100 ms (its integrators, ~4 1/s, leave a slow tail).
FAULT_RUN = 0.15
#: The key of the notch's run-up.
RUNUP = "runup"
#: The notch's run-up (``unbalance_rejection.enabled``): from this far below the fade-in's
#: start [rad/s] to this far into the band, at ``speed_validity.rate_max``.
RUNUP_BELOW, RUNUP_INTO = 20.0, 100.0
#: Its holds [s]: before the ramp (the loop settles from the centre onto its unbalance orbit:
#: the normal mode's slowest pole, >= 12.6 1/s, to e^-4) and after it (the notch poles, at
#: -epsilon/2 = -10 1/s on the default, to e^-4).
RUNUP_SETTLE, RUNUP_HOLD = 0.3, 0.4


@dataclass(frozen=True)
class Response:
    """One simulated scenario.

    Attributes
    ----------
    key : str
        ``"disturbance"`` or ``"fault_A"``.
    title : str
        One line for the page.
    description : str
        What happens, with the numbers.
    modes : tuple of str
        The modes the scenario passes through.
    speed_rad_s : float
        Constant rotor speed.
    result : Result or None
        None when skipped.
    skipped : str
        Why it was not simulated (empty when it was).
    event_t : float
        Instant of the step or the fault [s].
    residual_t : float or None
        Fault scenario: start of the first period in which the detector holds evidence against
        A (its ``RESIDUAL_A`` flag).
    declared_t : float or None
        Fault scenario: start of the first period computed in FAULT_A.
    """

    key: str
    title: str
    description: str
    modes: tuple[str, ...]
    speed_rad_s: float
    result: Result | None
    skipped: str
    event_t: float
    residual_t: float | None = None
    declared_t: float | None = None


def scenarios(cfg: Config) -> list[tuple[str, str, str, tuple[str, ...], float, Scenario]]:
    """``(key, title, description, modes, speed, scenario)`` of the report's two runs."""
    d = cfg.verify.delay_periods
    w_d = min(DISTURBANCE_SPEED_RAD_S, cfg.speed_max)
    w_f = min(FAULT_SPEED_RAD_S, cfg.speed_max)
    o = cfg.fault.initial_offset
    step = Scenario(
        DISTURBANCE_RUN,
        ((0.0, w_d),),
        disturbances=(Disturbance(DISTURBANCE_T, (0.0, DISTURBANCE_FORCE_N, 0.0, 0.0)),),
        delay=d,
    )
    fault = Scenario(
        FAULT_RUN, ((0.0, w_f),), (o, o, o, -o), faults=(Fault("A", 0.0, dead=True),), delay=d
    )
    f = cfg.fault
    return [
        (
            "disturbance",
            f"Disturbance-force step, normal mode, {w_d:.1f} rad/s",
            f"A {DISTURBANCE_FORCE_N:g} N step of the x force at the centre of gravity at "
            f"t = {DISTURBANCE_T * 1e3:g} ms (2014 paper, Fig. 5), rotor levitated at the "
            f"centre, computation delay {d} period(s).",
            ("normal",),
            w_d,
            step,
        ),
        (
            "fault_A",
            f"Fault of actuator A at {w_f:.1f} rad/s",
            f"Actuator A's coils lose their current at t = 0 with the rotor resting at "
            f"{o * 1e6:g} um on every sensor, at the start of its lift-off; no amplifier "
            f"flag: the residual detector "
            f"(CUSUM, allowance {f.residual_allowance:g} A) must find it and "
            f"switch to FAULT_A (2020 paper, Fig. 13 style); computation delay {d} period(s).",
            ("normal", "fault_A"),
            w_f,
            fault,
        ),
        *runup(cfg),
    ]


def runup(cfg: Config) -> list[tuple[str, str, str, tuple[str, ...], float, Scenario]]:
    """The notch's run-up in normal mode with the configured unbalance, when the notch is
    enabled (else none): :data:`RUNUP_SETTLE` at :data:`RUNUP_BELOW` below the fade-in's
    start, the ramp at ``speed_validity.rate_max`` to :data:`RUNUP_INTO` into the band (within
    ``speed.max``), :data:`RUNUP_HOLD` there."""
    r = cfg.unbalance_rejection
    if not r.enabled:
        return []
    w0 = max(r.band[0] - r.fade - RUNUP_BELOW, 0.0)
    w1 = min(r.band[0] + RUNUP_INTO, r.band[1], cfg.speed_max)
    rate = cfg.speed_validity.rate_max
    t1 = RUNUP_SETTLE + (w1 - w0) / rate
    u = cfg.unbalance
    scen = Scenario(
        t1 + RUNUP_HOLD,
        ((0.0, w0), (RUNUP_SETTLE, w0), (t1, w1)),
        unbalance=Unbalance(eccentricity(cfg), u.couple),
        delay=cfg.verify.delay_periods,
    )
    return [
        (
            RUNUP,
            f"Run-up through the notch's fade-in, normal mode, {w0:.0f} to {w1:.0f} rad/s",
            f"{eccentricity(cfg) * 1e6:g} um static + {u.couple * 1e6:g} urad couple unbalance "
            f"(in phase), {RUNUP_SETTLE:g} s at {w0:.0f} rad/s, then {rate:g} rad/s^2 through "
            f"the fade-in ({r.band[0] - r.fade:g} to {r.band[0]:g} rad/s) to {w1:.0f} rad/s, "
            f"held {RUNUP_HOLD:g} s; the notch (force rejection, epsilon {r.epsilon:g} 1/s) "
            "fades in with the speed.",
            ("normal",),
            w1,
            scen,
        )
    ]


def first_evidence(res: Result, flag: int) -> int | None:
    """First period whose flags hold ``flag`` (the detector's evidence against an actuator)."""
    over = np.flatnonzero(res.flags & flag)
    return int(over[0]) if over.size else None


def _marks(cfg: Config, key: str, res: Result | None) -> tuple[float | None, float | None]:
    if res is None or not key.startswith("fault"):
        return None, None
    kr = first_evidence(res, FLAG_MASK["RESIDUAL_A"])
    kd = res.first_period(MODE_CODES["FAULT_A"])
    return (
        None if kr is None else float(res.t[kr]),
        None if kd is None else float(res.t[kd]),
    )


def _event(s: Scenario) -> float:
    if s.disturbances:
        return s.disturbances[0].t
    return s.faults[0].t if s.faults else 0.0


def simulate(
    cfg: Config, files: Mapping[str, bytes] | None, refused: Mapping[str, str], why_no_c: str = ""
) -> list[Response]:
    """Compile ``files`` and run every scenario whose modes are not in ``refused``.

    Parameters
    ----------
    cfg : Config
    files : mapping or None
        The rendered sources (:func:`amb_codegen.emit.render.render`); None: nothing is simulated.
    refused : mapping
        Mode name -> the speed bands where it misses its margins; a scenario through a refused
        mode is skipped (``build`` emits no controller for it, whatever the scenario's speed).
    why_no_c : str
        Why ``files`` is None (shown as the reason of every skip).

    Raises
    ------
    amb_codegen.host.library.CompileError
        The compiler is missing or fails.
    """
    todo = scenarios(cfg)
    out: list[Response] = []
    runnable = [t for t in todo if files is not None and not set(t[3]) & set(refused)]
    results: dict[str, Result] = {}
    if runnable and files is not None:
        with tempfile.TemporaryDirectory(prefix="amb-report-") as tmp:
            src = Path(tmp) / "amb"
            write_tree(src, files)
            manifest = json.loads(files["manifest.json"])
            lib = compile_library(src, Path(tmp) / f"amb_{cfg.digest[:12]}.so", manifest)
            ctl = CController.load(lib, manifest)
            plant = Plant.from_config(cfg)
            for key, *_, scen in runnable:
                results[key] = run(plant, ctl, scen)
    for key, title, desc, modes, w, scen in todo:
        if key in results:
            skipped = ""
        elif files is None:
            skipped = why_no_c or "no C was generated"
        else:
            bad = [m for m in modes if m in refused]
            skipped = "; ".join(
                f"mode {m} is refused: it misses its margins at {refused[m]}, and build emits no "
                f"controller for a refused design, so this run at {w:.1f} rad/s is skipped too"
                for m in bad
            )
        res = results.get(key)
        out.append(
            Response(key, title, desc, modes, w, res, skipped, _event(scen), *_marks(cfg, key, res))
        )
    return out


def peak_text(res: Result) -> str:
    """The peak radial displacement [um], or the time of the touchdown (a rotor that reaches
    the clearance has left the model's validity, and its peak means nothing)."""
    t = res.touchdown_t
    if t is None:
        return f"{res.peak_radial * 1e6:.1f} um"
    return f"touchdown at {t * 1e3:.2f} ms"
