"""The generated C in a closed loop with its integer model in lockstep (:class:`Lockstep`).

The C drives the plant alone; every period the integer model
(:class:`~amb_codegen.host.intmodel.IntController`) gets the same raw inputs, and the two must
give the same raw outputs (the bit-exact suites' rule, here in closed loop on the physics
tests' trajectories). The model's state is there to read (the notch's fade weight, its
state), which the C keeps private.
"""

from __future__ import annotations

from collections.abc import Sequence

from amb_codegen.host.harness import CController, StepOutput
from amb_codegen.host.intmodel import IntController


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


__all__ = ["Lockstep"]
