"""The integer model's recovery (``AMB_CMD_CLEAR_FAULT``), lift-off, trips and landing
(``AMB_CMD_LAND``): ``amb_recover_t`` and ``amb_recover``, ``amb_lift_error``,
``amb_probe_refs`` of ``templates/_controller_recovery.j2`` and ``amb_protect`` of
``templates/_controller_trips.j2``.

In a fault mode the command probes the dead bearing's coils (:attr:`Recovery.probe
<amb_codegen.quantize.recovery.Recovery.probe>` for ``probe_on`` periods, each coil must
follow); a passed probe clears the declaration and the controller resumes NORMAL. From OFF it
clears both bearings and lifts the rotor off along a ramp from where it rests to the centre,
as the first period after ``amb_init`` does. A landing (the command or a trip) ramps the
reference to the last lift-off's rest position, holds it, then OFF until a lift-off.
"""

from __future__ import annotations

from collections.abc import Sequence

from amb_codegen.fixed import rshr, sat
from amb_codegen.host.intfault import IntFault
from amb_codegen.host.intinputs import int32
from amb_codegen.interface import BEARINGS, COMMAND_MASK, FLAG_MASK, MODES, OFF
from amb_codegen.quantize.protection import Protection
from amb_codegen.quantize.recovery import Recovery

__all__ = ["CLEAR", "FAULT_MODES", "LAND", "IntRecovery"]

#: The command bit of the recovery.
CLEAR = COMMAND_MASK["CLEAR_FAULT"]
#: The command bit of the landing.
LAND = COMMAND_MASK["LAND"]
#: The codes of the fault modes (entered by a switch): the recovery probes in them.
FAULT_MODES = frozenset(m.code for m in MODES if m.entered_by_switch)


class IntRecovery:
    """State and per-period steps of the recovery, in integers.

    Parameters
    ----------
    rec : Recovery
        The recovery's raw constants.
    pos_max : int
        The positions' clamp [nm] (the lift-off's error is saturated at it).

    Attributes
    ----------
    probe : int
        The probe's period, 1 .. ``probe_total``; 0: no probe.
    probe_mask : int
        The probed bearing's bit (its fault mode's code).
    lift : int
        Lift-off periods left; 0: no lift-off.
    lift_ramp, lift_step : list of int
        The lift-off reference per sensor and its fall per period (``lift_frac`` fraction
        bits).
    """

    def __init__(self, rec: Recovery, pos_max: int, prot: Protection) -> None:
        self.rec = rec
        self.pos_max = pos_max
        self.prot = prot
        self.probe = 0
        self.probe_mask = 0
        self.lift = 0
        self.hold = 0
        self.land = 0
        self.down = 0
        self.fire = 0
        self.trip = 0
        self.over = 0
        self.lift_ramp = [0, 0, 0, 0]
        self.lift_step = [0, 0, 0, 0]
        self.target = [0, 0, 0, 0]
        self.rest = [0, 0, 0, 0]
        self.vib = [0, 0]

    def _ramp(self, y: Sequence[int], recip: int) -> None:
        """``amb_ramp_start``: the ramp from ``y - target`` to 0."""
        starts = [
            self.rec.ramp_start(sat(v - t, self.pos_max), recip)
            for v, t in zip(y, self.target, strict=True)
        ]
        self.lift_ramp = [int32(r) for r, _ in starts]
        self.lift_step = [int32(d) for _, d in starts]

    def _lift_start(self, y: Sequence[int]) -> None:
        """``amb_lift_start``: the lift-off from the rest position ``y``."""
        self.rest = list(y)
        self.target = [0, 0, 0, 0]
        self._ramp(y, self.rec.lift_recip)
        self.lift, self.hold, self.land, self.down = self.rec.lift_periods, 0, 0, 0
        self.trip = self.over = 0
        self.vib = [0, 0]

    def land_start(self, y: Sequence[int], mode: int) -> None:
        """``amb_land_start``: the landing in ``mode`` from ``y`` to the last lift-off's rest
        position; a dead bearing's sensors keep the reference 0."""
        start = list(y)
        self.target = list(self.rest)
        for b in BEARINGS:
            if mode & b.bit:
                for k in b.sensors:
                    start[k] = self.target[k] = 0
        self._ramp(start, self.rec.land_recip)
        self.lift, self.hold, self.land = self.rec.land_total, self.rec.land_hold, OFF

    def recover(
        self,
        fault: IntFault,
        dead: int,
        command: int,
        amp_fault: int,
        cur: Sequence[int],
        y: Sequence[int],
        first: bool = False,
        before: int | None = None,
    ) -> int:
        """``amb_recover``: the lift-off at the first period, the landing, the probe of a
        fault mode's dead bearing, the lift-off from OFF.

        Parameters
        ----------
        fault : IntFault
            The detector, whose declarations a passed probe or a lift-off clears.
        dead : int
            The declared bearings' bits after this period's detection.
        command, amp_fault : int
            The command bits and the amplifiers' fault bits.
        cur, y : sequences of 4 int
            This period's clamped currents [uA] and positions [nm].
        first : bool
            The first period after ``amb_init``.
        before : int, optional
            The mode in force before this period (``amb_st.mode``; default ``dead``: no
            switch).

        Returns
        -------
        int
            The mode after the recovery (``dead`` without the bearings it cleared, OFF once
            landed).
        """
        rc = self.rec
        ask = bool(command & CLEAR)
        # AMB_CMD_LAND (a CLEAR_FAULT in the same period wins) or a trip in the last period
        land = (bool(command & LAND) and not ask) or bool(self.fire)
        mode = dead
        before = mode if before is None else before
        out = mode
        if first:
            self._lift_start(y)
        if not (mode == 0 or self.land):
            self.lift = 0
        if mode == OFF:
            self.lift = self.land = 0
        if land and not self.land and mode != OFF and mode != before:
            # a landing asked in a period whose detection switches the mode starts in the
            # next one (as after a trip): no period both switches and starts a ramp
            self.fire = 1
            return out
        if land and not self.land and mode != OFF:
            self.land_start(y, mode)
        self.fire = 0
        # a probe ends without effect in another mode, with its bearing's flag, or in a
        # landing (one starting in this period included)
        if self.probe and (mode != self.probe_mask or amp_fault & self.probe_mask or self.land):
            self.probe = 0
        if self.probe:
            self.probe += 1
            if rc.probe_on - rc.probe_check < self.probe <= rc.probe_on:
                bearing = next(b for b in BEARINGS if b.bit == self.probe_mask)
                if not all(cur[k] >= rc.follow for k in bearing.coils):
                    self.probe = 0
            if self.probe > rc.probe_total:
                fault.clear(self.probe_mask)
                out = 0
                self.probe = 0
        elif ask and mode in FAULT_MODES and not amp_fault & mode and not self.land:
            self.probe_mask = mode
            self.probe = 1
        elif ask and mode == OFF and before == OFF and not amp_fault & OFF:
            fault.clear(OFF)
            out = 0
            self._lift_start(y)
        return out

    def lift_error(self, fault: IntFault, sig: dict[str, list[int]]) -> dict[str, list[int]]:
        """``amb_lift_error``: the signals with ``y`` replaced by the ramp's error (the P and I
        terms read ``y``; the derivative its own signals), the ramp advanced, stopped at its
        end and, at a landing's end, landed (both bearings declared in ``fault``: OFF from the
        next period until a lift-off)."""
        if not self.lift:
            return sig
        pos_max = self.pos_max
        e = [
            sat(int32((y - t) - self.rec.lift_reference(r)), pos_max)
            for y, t, r in zip(sig["y"], self.target, self.lift_ramp, strict=True)
        ]
        self.lift_ramp = [int32(r - d) for r, d in zip(self.lift_ramp, self.lift_step, strict=True)]
        self.lift -= 1
        if self.lift == self.hold:
            self.lift_step = [0, 0, 0, 0]
        if self.lift == 0:
            self.down, self.land = self.land, 0
            fault.dead |= self.down
        return {**sig, "y": e}

    def ramp_flags(self) -> int:
        """``AMB_FLAG_LANDING`` or ``AMB_FLAG_LIFTING`` while a ramp is in force."""
        if self.land:
            return FLAG_MASK["LANDING"]
        return FLAG_MASK["LIFTING"] if self.lift else 0

    def protect(self, mode: int, yl: Sequence[int]) -> int:
        """``amb_protect``: the position and vibration trips on the law's position input;
        the latched trip flags."""
        pr = self.prot
        armed = mode != OFF and self.lift == 0 and not self.down
        beyond = False
        for j, b in enumerate(BEARINGS):
            sx, sy = b.sensors
            q = int32(pr.square(yl[sx], yl[sy]))
            self.vib[j] = int32(self.vib[j] + rshr(int32(q - self.vib[j]), pr.vib_shift))
            beyond |= q > pr.trip_r2
        if beyond and armed:
            self.over = min(self.over + 1, pr.trip_periods)
        else:
            self.over = 0
        fired = FLAG_MASK["TRIP_POSITION"] if self.over >= pr.trip_periods else 0
        if any(v > pr.vib_r2 for v in self.vib):
            fired |= FLAG_MASK["TRIP_VIBRATION"]
        if not armed:
            fired = 0
        self.fire = 1 if fired else 0
        self.trip |= fired
        return self.trip

    def probe_refs(self, ref: list[int]) -> None:
        """``amb_probe_refs``: the probed bearing's coils carry the probe while it is on."""
        if self.probe and self.probe <= self.rec.probe_on:
            for b in BEARINGS:
                if b.bit == self.probe_mask:
                    for k in b.coils:
                        ref[k] = self.rec.probe
