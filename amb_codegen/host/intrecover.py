"""The integer model's recovery (``AMB_CMD_CLEAR_FAULT``): ``amb_recover_t`` and
``amb_recover``, ``amb_lift_error`` and ``amb_probe_refs`` of ``templates/amb_controller.c.j2``.

In a fault mode the command probes the dead bearing's coils (:attr:`Recovery.probe
<amb_codegen.quantize.recovery.Recovery.probe>` for ``probe_on`` periods, each coil must
follow); a passed probe clears the declaration and the controller resumes NORMAL. From OFF it
clears both bearings and lifts the rotor off along a ramp from where it rests to the centre.
"""

from __future__ import annotations

from collections.abc import Sequence

from amb_codegen.fixed import sat
from amb_codegen.host.intfault import IntFault
from amb_codegen.host.intinputs import int32
from amb_codegen.interface import BEARINGS, COMMAND_MASK, MODES, OFF
from amb_codegen.quantize.recovery import Recovery

__all__ = ["CLEAR", "FAULT_MODES", "IntRecovery"]

#: The command bit of the recovery.
CLEAR = COMMAND_MASK["CLEAR_FAULT"]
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

    def __init__(self, rec: Recovery, pos_max: int) -> None:
        self.rec = rec
        self.pos_max = pos_max
        self.probe = 0
        self.probe_mask = 0
        self.lift = 0
        self.lift_ramp = [0, 0, 0, 0]
        self.lift_step = [0, 0, 0, 0]

    def recover(
        self,
        fault: IntFault,
        dead: int,
        command: int,
        amp_fault: int,
        cur: Sequence[int],
        y: Sequence[int],
    ) -> int:
        """``amb_recover``: the probe of a fault mode's dead bearing, the lift-off from OFF.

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

        Returns
        -------
        int
            The mode after the recovery (``dead`` without the bearings it cleared).
        """
        rc = self.rec
        ask = bool(command & CLEAR)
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
                fault.clear(self.probe_mask)
                dead &= ~self.probe_mask
                self.probe = 0
        elif ask and dead in FAULT_MODES and not amp_fault & dead:
            self.probe_mask = dead
            self.probe = 1
        elif ask and dead == OFF and not amp_fault & OFF:
            fault.clear(OFF)
            dead = 0
            self.lift = rc.lift_periods
            starts = [rc.lift_start(v) for v in y]
            self.lift_ramp = [int32(r) for r, _ in starts]
            self.lift_step = [int32(d) for _, d in starts]
        return dead

    def lift_error(self, sig: dict[str, list[int]]) -> dict[str, list[int]]:
        """``amb_lift_error``: the signals with ``y`` replaced by the lift-off's error (the P and
        I terms read ``y``; the derivative its own signals), and the ramp advanced."""
        if not self.lift:
            return sig
        pos_max = self.pos_max
        e = [
            sat(y - self.rec.lift_reference(r), pos_max)
            for y, r in zip(sig["y"], self.lift_ramp, strict=True)
        ]
        self.lift_ramp = [int32(r - d) for r, d in zip(self.lift_ramp, self.lift_step, strict=True)]
        self.lift -= 1
        return {**sig, "y": e}

    def probe_refs(self, ref: list[int]) -> None:
        """``amb_probe_refs``: the probed bearing's coils carry the probe while it is on."""
        if self.probe and self.probe <= self.rec.probe_on:
            for b in BEARINGS:
                if b.bit == self.probe_mask:
                    for k in b.coils:
                        ref[k] = self.rec.probe
