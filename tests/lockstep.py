"""The generated C in a closed loop with its integer model in lockstep (:class:`Lockstep`), and
the synchronous figures of a closed-loop run (:func:`sync_amplitude`) and of the linear loop
(:func:`linear_sync_current`).

The C drives the plant alone; every period the integer model
(:class:`~amb_codegen.host.intmodel.IntController`) gets the same raw inputs, and the two must
give the same raw outputs (the bit-exact suites' rule, here in closed loop on the physics
tests' trajectories). The model's state is there to read (the notch's fade weight, its
state), which the C keeps private.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from amb_codegen import config, design
from amb_codegen.host import simulate
from amb_codegen.host.harness import CController, StepOutput
from amb_codegen.host.intmodel import IntController
from amb_codegen.verify import unbalance as vu
from amb_codegen.verify.loops import mode_loops

#: Periods of one demodulation window (0.02 s: 1.9 revolutions at 600 rad/s, enough to
#: separate the synchronous part from the loop's transients of >= 60 rad/s).
WINDOW = 200


class Lockstep:
    """``c`` driving the loop, ``model`` checked against it every period; ``weights`` the
    model's notch fade weight after every period (when the law has a notch)."""

    def __init__(self, c: CController, model: IntController) -> None:
        self.c, self.model = c, model
        self.periods = 0
        self.weights: list[int] = []
        self.flags = c.flags
        self._p, self._i = c.spec("pos").to_raw_float, c.spec("cur").to_raw_float
        self._w, self._r = c.spec("omega").to_raw_float, c.spec("i_ref").to_phys

    def init(self) -> None:
        """``amb_init`` on both."""
        self.c.init()
        self.model.init()
        self.weights = []

    def step(
        self,
        pos: Sequence[float],
        cur: Sequence[float],
        omega: float,
        amp_fault: int,
        speed_ok: int = 1,
        command: int = 0,
    ) -> StepOutput:
        """One period of the C (physical units, as :meth:`CController.step`), and of the
        model on the raw inputs the C received; fails at the first difference."""
        out = self.c.step(pos, cur, omega, amp_fault, speed_ok=speed_ok, command=command)
        p, i = self._p, self._i
        exp = self.model.step(
            [p(float(v)) for v in pos],
            [i(float(v)) for v in cur],
            self._w(float(omega)),
            int(amp_fault) & 0xFFFF,
            speed_ok=int(speed_ok) & 0xFFFF,
            command=int(command) & 0xFFFF,
        )
        want = (tuple(self._r(v) for v in exp.i_ref), exp.mode, exp.flags)
        assert (out.i_ref, out.mode, out.flags) == want, f"period {self.periods}"
        self.periods += 1
        if "nf_w" in self.model.state:
            self.weights.append(self.model.state["nf_w"][0])
        return out


def sync_amplitude(
    res: simulate.Result,
    scen: simulate.Scenario,
    w: float,
    Ts: float = 100e-6,
    signal: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """Synchronous amplitude of each column of ``signal`` (default: the coil references [A])
    per window (rows) of whole revolutions at the constant speed ``w`` (about :data:`WINDOW`
    periods: a window of whole revolutions leaves no leak of the negative frequency), and the
    window's periods."""
    sig = res.i_ref if signal is None else signal
    rev = 2.0 * np.pi / (w * Ts)
    win = round(max(1, round(WINDOW / rev)) * rev)
    phi = scen.angle_at(res.t)
    n = res.t.size // win * win
    z = (sig[:n] * np.exp(-1j * phi[:n, None])).reshape(-1, win, sig.shape[1])
    return np.asarray(2.0 * np.abs(z.mean(axis=1)), dtype=float), win


def linear_sync_current(
    cfg: config.Config, ms: design.ModeSchedule, w: float
) -> tuple[float, float]:
    """The fine-grid speed nearest ``w`` (whose plants the build's verification discretized
    already) and the linear loop's synchronous current amplitude there without the notch
    (largest coil), static and couple in phase (as the plant's :class:`~simulate.Unbalance`)."""
    loops = mode_loops(cfg, ms)
    row = int(np.argmin(np.abs(loops.speeds - w)))
    static, couple = vu.forcing(cfg, loops.speeds)
    _, _, U = vu.phasors(
        cfg, loops.take(np.array([row])), cfg.verify.delay_periods, (static + couple)[[row]]
    )
    return float(loops.speeds[row]), float(np.abs(U[0]).max())


def linear_sync_sensors(cfg: config.Config, ms: design.ModeSchedule, w: float) -> np.ndarray:
    """The linear loop's synchronous amplitude without the notch at the fine-grid speed nearest
    ``w`` of each sensor signal in the C interface's order (x_A, x_B, y_A, y_B) [m]."""
    loops = mode_loops(cfg, ms)
    row = int(np.argmin(np.abs(loops.speeds - w)))
    static, couple = vu.forcing(cfg, loops.speeds)
    X, Y, _ = vu.phasors(
        cfg, loops.take(np.array([row])), cfg.verify.delay_periods, (static + couple)[[row]]
    )
    return np.abs(np.array([X[0, 0], X[0, 1], Y[0, 0], Y[0, 1]]))  # POINTS: sensor A, B first


__all__ = [
    "WINDOW",
    "Lockstep",
    "linear_sync_current",
    "linear_sync_sensors",
    "sync_amplitude",
]
