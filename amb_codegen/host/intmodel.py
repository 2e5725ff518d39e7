"""The bit-exact Python model of the generated ``amb_step``: the tests' reference.

:class:`IntController` performs, in Python integers, exactly the arithmetic of
``templates/amb_controller.c.j2``, ``amb_fault.c.j2`` and ``amb_scheduler.c.j2``: input
clamping and flags (:mod:`.intinputs`), the fault detector (:mod:`.intfault`), the sub-rate
scheduler with its shadow set (:mod:`.intsched`), the recovery (:mod:`.intrecover`), and here
the period's order, the switchover and the law. The law itself is not written here: each row
runs the integer view of the mode's terms (:mod:`amb_codegen.law.terms`, whose C is
``templates/_term_*.j2``), then the output's saturation. Every value the C stores in an
``int32_t`` is checked against that type's range (:func:`~.intinputs.int32`), so a bound that
the quantizer failed to prove shows up as an ``OverflowError`` in the tests instead of silently
wrapping.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from amb_codegen.fixed import rshr, sat, sum_sat
from amb_codegen.host.intfault import IntFault
from amb_codegen.host.intinputs import clamp_inputs, int32
from amb_codegen.host.intrecover import FAULT_MODES, IntRecovery
from amb_codegen.host.intsched import IntScheduler, grid_position, nearest_index, select_index
from amb_codegen.interface import BEARINGS, FLAG_MASK, MODE_CODES, OFF
from amb_codegen.law.description import state_vars
from amb_codegen.law.term import RowEval, Term
from amb_codegen.quantize import ModeTable, Quantized
from amb_codegen.quantize.recovery import recovery

__all__ = [
    "IntController",
    "IntOutput",
    "grid_position",
    "nearest_index",
    "select_index",
]

_F = FLAG_MASK


@dataclass(frozen=True)
class IntOutput:
    """One period's raw outputs: ``i_ref`` [uA], ``mode`` and ``flags``."""

    i_ref: tuple[int, int, int, int]
    mode: int
    flags: int


class IntController:
    """State and step of the generated controller, in integers.

    The state is ``amb_state_t``'s: :attr:`first`, :attr:`mode`, the law's arrays
    (:attr:`state`), the detector (:attr:`fault`), the scheduler (:attr:`sched`) and the
    recovery (:attr:`recovery`).

    Parameters
    ----------
    q : Quantized
        The tables and formats the C was rendered from.

    Examples
    --------
    >>> from amb_codegen import config, design, quantize
    >>> cfg = config.load(None)
    >>> ctl = IntController(quantize.quantize(cfg, design.design(cfg)))
    >>> ctl.step((0, 0, 0, 0), (0, 0, 0, 0), 0, 0).mode
    0
    """

    def __init__(self, q: Quantized) -> None:
        self.q = q
        self.tables: dict[int, ModeTable] = {t.code: t for t in q.modes.values()}
        #: every term of every mode once (their per-period parts run whatever the mode)
        kinds: dict[type, Term] = {}
        for tab in sorted(self.tables.values(), key=lambda t: t.code):
            for term in tab.law.terms:
                kinds.setdefault(type(term), term)
        self._period_terms = tuple(kinds.values())
        self.rec = recovery(q.limits, q.Ts)
        self.init()

    def init(self) -> None:
        """``amb_init``: reset every state."""
        self.first = True
        self.mode = 0
        self.state: dict[str, list[int]] = {
            v.name: [0] * v.count for v in state_vars([t.law for t in self.tables.values()])
        }
        self.fault = IntFault(self.q.limits)
        self.sched = IntScheduler(
            self.q.sched, self.q.limits.divider, self.tables[MODE_CODES["NORMAL"]]
        )
        self.recovery = IntRecovery(self.rec, self.q.limits.pos_max, self.q.limits.protection)

    # -- the parts' state, read by the tests ---------------------------------------------------
    @property
    def primed(self) -> bool:
        """Every bearing's models hold a history (none starts afresh at the next update)."""
        return self.fault.primed

    @property
    def fallback(self) -> bool:
        """The fallback set is in force (more than the hold's periods without a valid speed)."""
        return self.sched.fallback

    @property
    def idx(self) -> int:
        """``nearest``: the scheduler's table index of the last sample."""
        return self.sched.idx

    @property
    def lin(self) -> list[int]:
        """The detector's linear-lag models [uA]."""
        return self.fault.lin

    @property
    def lin1(self) -> list[int]:
        """The detector's linear-lag models one period ago [uA]."""
        return self.fault.lin1

    @property
    def slw(self) -> list[int]:
        """The detector's slew-limited models [uA]."""
        return self.fault.slw

    @property
    def slw1(self) -> list[int]:
        """The detector's slew-limited models one period ago [uA]."""
        return self.fault.slw1

    @property
    def cusum(self) -> list[int]:
        """The detector's evidence per coil."""
        return self.fault.cusum

    @property
    def s(self) -> list[int]:
        """The integrators (``amb_st.s``)."""
        return self.state["s"]

    @property
    def x(self) -> list[int]:
        """The switchover transfers (``amb_st.x``)."""
        return self.state["x"]

    def _gains(self, table: ModeTable) -> Sequence[int]:
        """The full set of the law's layout in force for ``table``'s mode."""
        return self.sched.gains(table)

    def _record(self, ref: list[int]) -> None:
        """The detector's models take this period's references (``amb_fault_record``)."""
        self.fault.record(ref)

    # -----------------------------------------------------------------------------------------
    def step(
        self,
        pos: Sequence[int],
        cur: Sequence[int],
        omega: int,
        amp_fault: int,
        speed_ok: int = 1,
        command: int = 0,
    ) -> IntOutput:
        """``amb_step`` on raw inputs (pos [nm], cur [uA], omega [mrad/s], fault bits, speed
        validity, command bits)."""
        inp = clamp_inputs(self.q.limits, pos, cur, omega)
        flags = inp.flags
        y, c, w = list(inp.y), list(inp.cur), inp.omega
        sig: dict[str, list[int]] = {"y": y}
        for term in self._period_terms:  # the prefilters first, on y in place (amb_bend)
            if term.int_filter(self.state, sig, self.first, self.mode, w, speed_ok, self.sched.idx):
                flags |= _F["SENSOR_RANGE"]
        for term in self._period_terms:
            term.int_prepare(self.state, sig, self.first)
        for values in sig.values():
            for value in values:
                int32(value)

        dead, f = self.fault.update(c, amp_fault & 0xFFFF)
        flags |= f
        rcv = self.recovery
        dead = rcv.recover(
            self.fault, dead, command & 0xFFFF, amp_fault & 0xFFFF, c, y, self.first, self.mode
        )
        landed = rcv.down
        flags |= rcv.ramp_flags()
        # neither runs in OFF (no ramp there; the latched trip flags shown)
        lsig = rcv.lift_error(self.fault, sig) if dead != OFF else sig
        flags |= rcv.protect(dead, lsig["y"]) if dead != OFF else rcv.trip
        changed = dead != self.mode
        flags |= self.sched.update(w, self.tables.get(dead), changed, speed_ok)
        ref = [0, 0, 0, 0]
        if changed:
            was, self.mode = self.mode, dead
            if dead == 0:
                self._resume(was, lsig)
            elif dead != OFF:
                self._switch(self.tables[dead], lsig)
            if rcv.land:  # a mode change during a landing: the landing again, from the
                # next period (amb_recover starts it as after a trip); only into a fault mode
                # (the C tests the mode first: its cost walk counts no landing in a recovery's
                # end or a change into OFF)
                assert dead not in (0, OFF), "a landing in a change into NORMAL or OFF"
                rcv.land, rcv.fire = 0, 1
        if self.mode != OFF:
            flags |= self._law(self.tables[self.mode], lsig, ref)
        self.recovery.probe_refs(ref)
        self.fault.record(ref)
        self.first = False
        dead &= ~landed  # a declared fault (not a landing's OFF)
        for b in BEARINGS:
            if dead & b.bit:
                flags |= _F[f"FAULT_{b.name}_DETECTED"]
        return IntOutput((ref[0], ref[1], ref[2], ref[3]), self.mode, flags)

    def _switch(self, t: ModeTable, sig: dict[str, list[int]]) -> None:
        """Switchover into mode ``t`` (a fault mode from NORMAL, whose rows are the coils, or
        NORMAL from a recovery, :meth:`_resume`, which first puts the integrators by coil).

        Every term hands its state over (:meth:`Term.int_switch`): each row keeps the old
        integrator of its coil (the static-load estimate) and takes a transfer term that makes
        its first reference equal the last one.
        """
        g = self.sched.gains(t)
        old = {k: list(v) for k, v in self.state.items()}
        old["ref"] = list(self.fault.ref1)
        for r in range(t.rows):
            c = self._row(t, g, r, sig)
            acc = self._sum(t, c)
            for term in t.law.terms:
                acc = term.int_switch(c, acc, old)

    @staticmethod
    def _sum(t: ModeTable, c: RowEval) -> int:
        """``amb_sum``: the row's summed terms' products, rounded once into uA and narrowed
        to int32 (the accumulator's start)."""
        dot = sum(term.int_dot(c) for term in t.law.terms if term.summed)
        return int32(sum_sat(rshr(dot, t.sum_shift)))

    def _law(self, t: ModeTable, sig: dict[str, list[int]], ref: list[int]) -> int:
        lim = self.q.limits
        g = self.sched.gains(t)
        flags = 0
        iref_max = lim.iref_max
        for r in range(t.rows):
            c = self._row(t, g, r, sig)
            acc = self._sum(t, c)
            for term in t.law.terms:
                acc = int32(term.int_acc(c, acc))
            u = -acc
            hi = u > iref_max
            lo = u < -iref_max
            ref[t.actuators[r]] = int32(sat(u, iref_max))
            if hi or lo:
                flags |= _F["OUTPUT_SAT"]
            for term in t.law.terms:
                flags |= term.int_after(c, hi, lo, _F)
        for values in self.state.values():  # every term's state is an int32_t array
            for v in values:
                int32(v)
        return flags

    def _row(self, t: ModeTable, g: Sequence[int], r: int, sig: dict[str, list[int]]) -> RowEval:
        law = t.law
        offsets = {str(b.block): law.offset(str(b.block), r) for b in law.blocks}
        return RowEval(
            g, offsets, t.shifts, sig, self.state, self.q.limits, law, r, law.mode.actuators[r]
        )

    def _resume(self, was: int, sig: dict[str, list[int]]) -> None:
        """``amb_resume``: into NORMAL from mode ``was``; the integrators back by coil (a
        fault mode's rows are its working coils, every other coil 0), then the normal law's
        switchover (:meth:`_switch`)."""
        s = [0, 0, 0, 0]
        if was in FAULT_MODES:
            for r, coil in enumerate(self.tables[was].actuators):
                s[coil] = self.s[r]
        self.s[:] = s
        self._switch(self.tables[0], sig)
