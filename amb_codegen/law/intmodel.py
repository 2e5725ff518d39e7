"""The bit-exact Python model of the generated ``amb_step``: the tests' reference.

:class:`IntController` performs, in Python integers, exactly the arithmetic of
``templates/amb_controller.c.j2``, ``amb_fault.c.j2`` and ``amb_scheduler.c.j2``: input
clamping and flags, the fault detector, the sub-rate scheduler with its shadow set, the
switchover and the reference history. The law itself is not written here: each row runs the
integer view of the mode's terms (:mod:`amb_codegen.law.terms`, whose C is
``templates/_term_*.j2``), then the output's saturation. Every value the C stores in an
``int32_t`` is checked against that type's range here, so a bound that the quantizer failed
to prove shows up as an ``OverflowError`` in the tests instead of silently wrapping.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from amb_codegen.fixed import INT32_MAX, INT32_MIN, T_BITS, asr, rshr, sat, sum_sat
from amb_codegen.interface import BEARINGS, COMMAND_MASK, FLAG_MASK, MODE_CODES, MODES, OFF
from amb_codegen.law.description import state_vars
from amb_codegen.law.scheduler import fill_periods, split
from amb_codegen.law.term import RowEval, Term
from amb_codegen.quantize import ModeTable, Quantized
from amb_codegen.quantize.detector import ALPHA_BITS
from amb_codegen.quantize.recovery import recovery
from amb_codegen.quantize.thresholds import SchedTables

_F = FLAG_MASK
_OFF = OFF
#: The command bit of the recovery and the fault modes it acts in.
_CLEAR = COMMAND_MASK["CLEAR_FAULT"]
_FAULT_MODES = frozenset(m.code for m in MODES if m.entered_by_switch)
#: ``amb_sched_t.stage``: the nearest index is due (AMB_SCHED_NEAR), a new set is due
#: (AMB_SCHED_NEW).
_NEAR, _NEW = 0x1, 0x2
#: The bits of ``amp_fault`` the controller reads: one per bearing.
_AMP_BITS = sum(b.bit for b in BEARINGS)


def _i32(x: int) -> int:
    """``x`` stored in an int32_t: it must fit (proven by the quantizer's bounds)."""
    if not INT32_MIN <= x <= INT32_MAX:
        raise OverflowError(f"int32 store overflows: {x}")
    return x


def select_index(sc: SchedTables, idx: int, w: int, first: bool) -> int:
    """``nearest``: the table index after an update at clamped speed ``w`` [mrad/s].

    ``idx`` is held while ``w`` is in its band
    (:meth:`amb_codegen.law.scheduler.Scheduler.hold`); otherwise, and at the first update
    after ``amb_init``, the nearest index (:func:`nearest_index`).
    """
    if not first and sc.hold_lo[idx] <= w <= sc.hold_hi[idx]:
        return idx
    return nearest_index(sc, w)


def nearest_index(sc: SchedTables, w: int) -> int:
    """``nearest``: the number of ``mid`` entries below ``w`` [mrad/s], as the C finds it: the
    grid position rounded (:func:`grid_position`'s ``x``), then one comparison with the
    midpoint on either side (the rounded position is off by one at most, within a few LSB of
    a midpoint)."""
    x = _i32(rshr(w * sc.recip, sc.recip_shift))
    j = min(rshr(x, T_BITS), sc.points - 1)
    if j > 0 and w <= sc.mid[j - 1]:
        return j - 1
    return j + 1 if w > sc.mid[j] else j


def grid_position(sc: SchedTables, w: int) -> tuple[int, int]:
    """``interpolate``: lower index ``j`` and weight ``t`` (Q :data:`T_BITS`) at speed ``w``."""
    x = _i32(rshr(w * sc.recip, sc.recip_shift))
    j = min(asr(x, T_BITS), sc.points - 2)
    return j, min(x - j * (1 << T_BITS), 1 << T_BITS)


@dataclass(frozen=True)
class IntOutput:
    """One period's raw outputs: ``i_ref`` [uA], ``mode`` and ``flags``."""

    i_ref: tuple[int, int, int, int]
    mode: int
    flags: int


class IntController:
    """State and step of the generated controller, in integers.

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
        self.dead = 0
        self.amp = [0] * len(BEARINGS)
        #: bearings whose models start at the next update's currents (amb_init, a recovery)
        self.fresh = _AMP_BITS
        self.ref1 = [0, 0, 0, 0]
        self.ref2 = [0, 0, 0, 0]
        self.lin = [0, 0, 0, 0]
        self.lin1 = [0, 0, 0, 0]
        self.slw = [0, 0, 0, 0]
        self.slw1 = [0, 0, 0, 0]
        self.cusum = [0, 0, 0, 0]
        self.tick = 0
        self.idx = 0
        self.j = 0
        self.t = 0
        self.shadow: list[int] = []
        #: periods of the fill of a computed set so far (None: no fill), and its grid position
        self.pos: int | None = None
        self.fill_at: tuple[int, int] = (0, 0)
        #: nearest with the index found after the sample: what is due, and the sample's speed
        self.stage = 0
        self.w_sample = 0
        self.probe = 0
        self.probe_mask = 0
        self.lift = 0
        self.lift_ramp = [0, 0, 0, 0]
        self.lift_step = [0, 0, 0, 0]
        #: periods without a valid speed, saturating at hold + 1 (and that from amb_init until
        #: the first valid speed): the fallback set is in force above hold
        self.stale = self.q.sched.hold_periods + 1
        self.shadow = self._fallback_set(self.tables[MODE_CODES["NORMAL"]])

    @property
    def primed(self) -> bool:
        """Every bearing's models hold a history (none starts afresh at the next update)."""
        return self.fresh == 0

    @property
    def s(self) -> list[int]:
        """The integrators (``amb_st.s``)."""
        return self.state["s"]

    @property
    def x(self) -> list[int]:
        """The switchover transfers (``amb_st.x``)."""
        return self.state["x"]

    # -----------------------------------------------------------------------------------------
    def _fault(self, cur: Sequence[int], amp_fault: int) -> tuple[int, int]:
        """``amb_fault_update``: qualified flags, then each coil's CUSUM of its distance from
        the band of its expected-current models (:mod:`amb_codegen.quantize.detector`); a
        bearing whose detection starts afresh (after ``amb_init`` or its recovery) has its
        models put at the measured currents instead."""
        det = self.q.limits.detector
        dead = self.dead
        flags = 0
        for b, bearing in enumerate(BEARINGS):
            self.amp[b] = (
                0 if not amp_fault & bearing.bit else min(self.amp[b] + 1, det.amp_periods)
            )
            if self.amp[b] >= det.amp_periods:
                dead |= bearing.bit
        fresh, self.fresh = self.fresh, 0
        iref = self.q.limits.iref_max
        for bearing in BEARINGS:
            if fresh & bearing.bit:
                for k in bearing.coils:
                    v = sat(cur[k], iref)
                    self.lin[k] = self.lin1[k] = self.slw[k] = self.slw1[k] = v
                    self.cusum[k] = 0
                continue
            if dead & bearing.bit:
                continue
            evidence = False
            for k in bearing.coils:
                r = min(self._residual(k, cur[k]), det.clip)
                # not clamped at the threshold: the bearing is declared on reaching it
                s = max(_i32(self.cusum[k] + r - det.allowance), 0)
                self.cusum[k] = _i32(s)
                evidence = evidence or s > 0
                if s >= det.limit:
                    dead |= bearing.bit
            if evidence:
                flags |= _F["RESIDUAL_" + bearing.name]
        self.dead = dead
        return dead, flags

    def _residual(self, k: int, cur: int) -> int:
        """Distance of ``cur`` from the band of coil ``k``'s six expected values (the lag models
        and the references, now and one period ago)."""
        band = (self.lin[k], self.lin1[k], self.slw[k], self.slw1[k], self.ref1[k], self.ref2[k])
        lo, hi = min(band), max(band)
        return cur - hi if cur > hi else (lo - cur if cur < lo else 0)

    def _fallback_set(self, table: ModeTable) -> list[int]:
        """``amb_sched_fallback_set``: the mode's fallback set (its table row, or for a mode with
        affine entries the set ``amb_sched_init`` computed at that index)."""
        return table.storage.gain_set(self.q.sched.fallback_index(table.code))

    @property
    def fallback(self) -> bool:
        """The fallback set is in force (more than the hold's periods without a valid speed)."""
        return self.stale > self.q.sched.hold_periods

    def _validity(self, speed_ok: int) -> tuple[bool, int]:
        """``amb_sched_validity``: count the periods without a valid speed (the fallback in
        force above the hold); returns whether the scheduler selects from scratch now (a valid
        speed after the fallback, or after none since ``amb_init``), and the flags."""
        hold = self.q.sched.hold_periods
        if speed_ok:
            resync = self.fallback
            self.stale = 0
            return resync, 0
        self.stale = self.stale + 1 if self.stale <= hold else self.stale
        return False, _F["SPEED_INVALID"] | (_F["SPEED_FALLBACK"] if self.fallback else 0)

    # -- the scheduler (amb_sched_update): a sample, then a set in force or filled ----------
    def _schedule(self, w: int, mode: int, changed: bool, speed_ok: int = 1) -> int:
        """``amb_sched_update``: every ``update_divider`` periods, and at once at a mode switch
        or a valid speed again, the speed is sampled; a set that is a table row (``nearest``, a
        mode without affine entries) is in force at once, every other is filled over the
        following :func:`~amb_codegen.law.scheduler.fill_periods` periods and swapped in whole
        in the last (the fallback set in force meanwhile after a switch or a valid speed
        again); returns the speed flags."""
        sc = self.q.sched
        div = self.q.limits.divider
        if split(sc.method, div):
            return self._schedule_split(w, mode, changed, speed_ok)
        was_fallback = self.fallback
        resync, flags = self._validity(speed_ok)
        whole = changed or resync
        refresh = whole
        sampled = False
        if whole:
            self.tick = 0
        if self.tick == 0 and speed_ok:
            if sc.method == "interpolate":
                self.j, self.t = grid_position(sc, w)
                refresh = True
            else:
                held = self.idx
                self.idx = select_index(sc, held, w, resync)
                refresh = refresh or self.idx != held
            sampled = True
        self.tick = 0 if self.tick + 1 >= div else self.tick + 1
        if mode in self.tables:  # a law mode: not OFF (the C's bounds check)
            table = self.tables[mode]
            if self.fallback:
                if changed or not was_fallback:
                    self.shadow = self._fallback_set(table)
                    self.pos = None
            else:
                if refresh:
                    self._begin(table, whole)
                if div == 1 or not (refresh or sampled):
                    self._chunk(table)
        return flags

    def _schedule_split(self, w: int, mode: int, changed: bool, speed_ok: int) -> int:
        """``amb_sched_update`` of the ``nearest`` scheduler with ``update_divider >= 3``: the
        sample tests the hysteresis band and keeps the speed; the next period finds the
        nearest index if it left the band (``amb_sched_resolve``) and puts the new set in
        force or begins its fill; a mode switch or a valid speed again puts the row at the
        held index (a mode without affine entries, the speed sampled now or last inside its
        band) or the fallback set in force at once."""
        sc = self.q.sched
        div = self.q.limits.divider
        was_fallback = self.fallback
        resync, flags = self._validity(speed_ok)
        whole = changed or resync
        sampled = False
        if whole:
            self.tick = 0
        if self.tick == 0 and speed_ok:
            held = self.idx
            leave = resync or not sc.hold_lo[held] <= w <= sc.hold_hi[held]
            self.w_sample = w
            self.stage = (_NEAR if leave else 0) | (_NEW if whole else 0) | (self.stage & _NEW)
            sampled = True
        elif whole:
            self.stage |= _NEW
        self.tick = 0 if self.tick + 1 >= div else self.tick + 1
        if mode in self.tables:  # a law mode: not OFF (the C's bounds check)
            table = self.tables[mode]
            st = table.storage
            if self.fallback:
                if changed or not was_fallback:
                    self.shadow = self._fallback_set(table)
                    self.pos = None
            elif whole:
                # the row at the held index if the speed sampled now (or last) is in its band
                row = not self.stage & _NEAR and not st.affine and st.n_table
                self.shadow = st.gain_set(self.idx) if row else self._fallback_set(table)
                self.pos = None
            elif sampled:
                pass  # a sample: its index follows in the next period
            elif self.stage:
                if self.stage & _NEAR:
                    self.idx = nearest_index(sc, self.w_sample)
                self.stage = 0
                self._begin(table, False)  # the same set again when the index is kept
            else:
                self._chunk(table)
        return flags

    def _begin(self, table: ModeTable, whole: bool) -> None:
        """``amb_sched_begin``: the table row in force at once (``nearest``, no affine
        entries), or the fill of the set at the sample begins (the fallback set in force
        until it completes when ``whole``)."""
        st = table.storage
        if self.q.sched.method != "interpolate" and not st.affine and st.n_table:
            self.shadow = st.gain_set(self.idx)
            self.pos = None
            return
        self.fill_at = (self.j, self.t) if self.q.sched.method == "interpolate" else (self.idx, 0)
        if whole:
            self.shadow = self._fallback_set(table)
        self.pos = 0

    def _chunk(self, table: ModeTable) -> None:
        """``amb_sched_chunk``: one period of the fill; the set swapped in whole in its
        :func:`~amb_codegen.law.scheduler.fill_periods`-th period."""
        st = table.storage
        sc, div = self.q.sched, self.q.limits.divider
        periods = fill_periods(st.n_table, len(st.affine), div, sc.method)
        if self.pos is not None and self.pos < periods:
            self.pos += 1
            if self.pos >= periods:
                self.shadow = st.gain_set(*self.fill_at)
                self.pos = None

    def _gains(self, table: ModeTable) -> Sequence[int]:
        """The full set of the law's layout: the shadow with the zeros and constants."""
        return table.storage.expand(self.shadow)

    def _row(self, t: ModeTable, g: Sequence[int], r: int, sig: dict[str, list[int]]) -> RowEval:
        law = t.law
        offsets = {str(b.block): law.offset(str(b.block), r) for b in law.blocks}
        return RowEval(
            g, offsets, t.shifts, sig, self.state, self.q.limits, law, r, law.mode.actuators[r]
        )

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
        lim = self.q.limits
        flags = 0
        y = [0, 0, 0, 0]
        c = [0, 0, 0, 0]
        for k in range(4):
            v = pos[k]
            if v > lim.pos_max:
                v, flags = lim.pos_max, flags | _F["SENSOR_RANGE"]
            elif v < -lim.pos_max:
                v, flags = -lim.pos_max, flags | _F["SENSOR_RANGE"]
            y[k] = v
            v = cur[k]
            if v > lim.cur_max:
                v, flags = lim.cur_max, flags | _F["CURRENT_RANGE"]
            elif v < -lim.cur_max:
                v, flags = -lim.cur_max, flags | _F["CURRENT_RANGE"]
            c[k] = v
        w = omega
        if w < 0:
            w, flags = 0, flags | _F["SPEED_RANGE"]
        elif w > lim.omega_max:
            w, flags = lim.omega_max, flags | _F["SPEED_RANGE"]
        sig: dict[str, list[int]] = {"y": y}
        for term in self._period_terms:
            term.int_prepare(self.state, sig, self.first)
        for values in sig.values():
            for value in values:
                _i32(value)

        dead, f = self._fault(c, amp_fault & 0xFFFF)
        flags |= f
        dead = self._recover(dead, command & 0xFFFF, amp_fault & 0xFFFF, c, y)
        lsig = self._lift_error(sig)
        changed = dead != self.mode
        flags |= self._schedule(w, dead, changed, speed_ok)
        ref = [0, 0, 0, 0]
        if changed:
            was, self.mode = self.mode, dead
            if dead == 0:
                self._resume(was, lsig)
            elif dead != _OFF:
                self._switch(self.tables[dead], sig)
        if self.mode != _OFF:
            flags |= self._law(self.tables[self.mode], lsig, ref)
        self._probe_refs(ref)
        self._record(ref)
        self.first = False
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
        g = self._gains(t)
        old = {k: list(v) for k, v in self.state.items()}
        old["ref"] = list(self.ref1)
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
        return _i32(sum_sat(rshr(dot, t.sum_shift)))

    def _law(self, t: ModeTable, sig: dict[str, list[int]], ref: list[int]) -> int:
        lim = self.q.limits
        g = self._gains(t)
        flags = 0
        iref_max = lim.iref_max
        for r in range(t.rows):
            c = self._row(t, g, r, sig)
            acc = self._sum(t, c)
            for term in t.law.terms:
                acc = _i32(term.int_acc(c, acc))
            u = -acc
            hi = u > iref_max
            lo = u < -iref_max
            ref[t.actuators[r]] = _i32(sat(u, iref_max))
            if hi or lo:
                flags |= _F["OUTPUT_SAT"]
            for term in t.law.terms:
                flags |= term.int_after(c, hi, lo, _F)
        for values in self.state.values():  # every term's state is an int32_t array
            for v in values:
                _i32(v)
        return flags

    def _record(self, ref: list[int]) -> None:
        """The models take this period's references (``amb_fault_record`` records them; the
        C's models take them at the next update, only for the bearings it still judges: those
        of the others start afresh before they are judged again)."""
        det = self.q.limits.detector
        for k in range(4):
            lin = self.lin[k] + asr((ref[k] - self.lin[k]) * det.alpha_q, ALPHA_BITS)
            step = asr((ref[k] - self.slw[k]) * det.alpha_q, ALPHA_BITS)
            step = sat(step, det.slew)
            self.lin1[k], self.slw1[k] = self.lin[k], self.slw[k]
            self.lin[k] = _i32(lin)
            self.slw[k] = _i32(self.slw[k] + step)
        self.ref2 = list(self.ref1)
        self.ref1 = list(ref)

    # -- recovery (AMB_CMD_CLEAR_FAULT): amb_recover, amb_lift_error, amb_probe_refs, amb_resume
    def _fault_clear(self, mask: int) -> None:
        """``amb_fault_clear``: forget the declaration of the bearings in ``mask``."""
        self.dead &= ~mask
        self.fresh |= mask
        for b, bearing in enumerate(BEARINGS):
            if mask & bearing.bit:
                self.amp[b] = 0

    def _recover(
        self, dead: int, command: int, amp_fault: int, cur: Sequence[int], y: Sequence[int]
    ) -> int:
        """``amb_recover``: the probe of a fault mode's dead bearing, the lift-off from OFF."""
        rc = self.rec
        ask = bool(command & _CLEAR)
        if dead != 0:
            self.lift = 0
        if self.probe and (dead != self.probe_mask or amp_fault & self.probe_mask):
            self.probe = 0
        if self.probe:
            self.probe += 1
            if rc.probe_on - rc.probe_check < self.probe <= rc.probe_on:
                bearing = next(b for b in BEARINGS if b.bit == self.probe_mask)
                if not all(cur[k] >= rc.follow for k in bearing.coils):
                    self.probe = 0
            if self.probe > rc.probe_total:
                self._fault_clear(self.probe_mask)
                dead &= ~self.probe_mask
                self.probe = 0
        elif ask and dead in _FAULT_MODES and not amp_fault & dead:
            self.probe_mask = dead
            self.probe = 1
        elif ask and dead == _OFF and not amp_fault & _OFF:
            self._fault_clear(_OFF)
            dead = 0
            self.lift = rc.lift_periods
            starts = [rc.lift_start(v) for v in y]
            self.lift_ramp = [_i32(r) for r, _ in starts]
            self.lift_step = [_i32(d) for _, d in starts]
        return dead

    def _lift_error(self, sig: dict[str, list[int]]) -> dict[str, list[int]]:
        """``amb_lift_error``: the signals with ``y`` replaced by the lift-off's error (the P and
        I terms read ``y``; the derivative its own signals), and the ramp advanced."""
        if not self.lift:
            return sig
        pos_max = self.q.limits.pos_max
        e = [
            sat(y - self.rec.lift_reference(r), pos_max)
            for y, r in zip(sig["y"], self.lift_ramp, strict=True)
        ]
        self.lift_ramp = [_i32(r - d) for r, d in zip(self.lift_ramp, self.lift_step, strict=True)]
        self.lift -= 1
        return {**sig, "y": e}

    def _probe_refs(self, ref: list[int]) -> None:
        """``amb_probe_refs``: the probed bearing's coils carry the probe while it is on."""
        if self.probe and self.probe <= self.rec.probe_on:
            for b in BEARINGS:
                if b.bit == self.probe_mask:
                    for k in b.coils:
                        ref[k] = self.rec.probe

    def _resume(self, was: int, sig: dict[str, list[int]]) -> None:
        """``amb_resume``: into NORMAL from mode ``was``; the integrators back by coil (a
        fault mode's rows are its working coils, every other coil 0), then the normal law's
        switchover (:meth:`_switch`)."""
        s = [0, 0, 0, 0]
        if was in _FAULT_MODES:
            for r, coil in enumerate(self.tables[was].actuators):
                s[coil] = self.s[r]
        self.s[:] = s
        self._switch(self.tables[0], sig)
