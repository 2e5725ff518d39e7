"""The integer model's fault detector: ``amb_fault_t`` and ``amb_fault_update`` /
``amb_fault_record`` / ``amb_fault_clear`` of ``templates/amb_fault.c.j2``.

Each bearing's amplifier flag is qualified over ``amp_periods`` periods; each coil's CUSUM
gathers its measured current's distance from the band of its expected-current models (linear
lag and slew-limited lag, now and one period ago, and the references of the last two periods;
:mod:`amb_codegen.quantize.detector`). A bearing is declared dead (its bit in :attr:`IntFault.dead`,
the fault mode's code) by its flag or by a coil's CUSUM reaching the threshold.
"""

from __future__ import annotations

from collections.abc import Sequence

from amb_codegen.fixed import asr, sat
from amb_codegen.host.intinputs import int32
from amb_codegen.interface import BEARINGS, FLAG_MASK
from amb_codegen.quantize.detector import ALPHA_BITS
from amb_codegen.quantize.limits import Limits

__all__ = ["AMP_BITS", "IntFault"]

#: The bits of ``amp_fault`` the controller reads: one per bearing.
AMP_BITS = sum(b.bit for b in BEARINGS)


class IntFault:
    """State and per-period steps of the fault detector, in integers (``amb_fault_init``).

    Parameters
    ----------
    lim : Limits
        The detector's constants (``lim.detector``) and the references' saturation.

    Attributes
    ----------
    dead : int
        The declared bearings' bits (the mode code of the defective actuators).
    fresh : int
        Bearings whose models start at the next update's currents (``amb_init``, a recovery).
    amp : list of int
        Consecutive periods of each bearing's ``amp_fault`` bit (saturating).
    ref1, ref2 : list of int
        The saturated references of the last period and of the one before [uA].
    lin, lin1, slw, slw1 : list of int
        The linear-lag and slew-limited models, now and one period ago [uA].
    cusum : list of int
        Each coil's evidence.
    """

    def __init__(self, lim: Limits) -> None:
        self.lim = lim
        self.dead = 0
        self.amp = [0] * len(BEARINGS)
        self.fresh = AMP_BITS
        self.ref1 = [0, 0, 0, 0]
        self.ref2 = [0, 0, 0, 0]
        self.lin = [0, 0, 0, 0]
        self.lin1 = [0, 0, 0, 0]
        self.slw = [0, 0, 0, 0]
        self.slw1 = [0, 0, 0, 0]
        self.cusum = [0, 0, 0, 0]

    @property
    def primed(self) -> bool:
        """Every bearing's models hold a history (none starts afresh at the next update)."""
        return self.fresh == 0

    def update(self, cur: Sequence[int], amp_fault: int) -> tuple[int, int]:
        """``amb_fault_update``: qualified flags, then each coil's CUSUM of its distance from
        the band of its expected-current models (:mod:`amb_codegen.quantize.detector`); a
        bearing whose detection starts afresh (after ``amb_init`` or its recovery) has its
        models put at the measured currents instead.

        Parameters
        ----------
        cur : sequence of 4 int
            This period's clamped currents [uA].
        amp_fault : int
            The amplifiers' fault bits.

        Returns
        -------
        dead : int
            The declared bearings' bits.
        flags : int
            ``RESIDUAL_A`` / ``RESIDUAL_B`` where a coil of the bearing holds evidence.
        """
        det = self.lim.detector
        dead = self.dead
        flags = 0
        for b, bearing in enumerate(BEARINGS):
            self.amp[b] = (
                0 if not amp_fault & bearing.bit else min(self.amp[b] + 1, det.amp_periods)
            )
            if self.amp[b] >= det.amp_periods:
                dead |= bearing.bit
        fresh, self.fresh = self.fresh, 0
        iref = self.lim.iref_max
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
                r = min(self.residual(k, cur[k]), det.clip)
                # not clamped at the threshold: the bearing is declared on reaching it
                s = max(int32(self.cusum[k] + r - det.allowance), 0)
                self.cusum[k] = int32(s)
                evidence = evidence or s > 0
                if s >= det.limit:
                    dead |= bearing.bit
            if evidence:
                flags |= FLAG_MASK["RESIDUAL_" + bearing.name]
        self.dead = dead
        return dead, flags

    def residual(self, k: int, cur: int) -> int:
        """Distance of ``cur`` from the band of coil ``k``'s six expected values (the lag models
        and the references, now and one period ago)."""
        band = (self.lin[k], self.lin1[k], self.slw[k], self.slw1[k], self.ref1[k], self.ref2[k])
        lo, hi = min(band), max(band)
        return cur - hi if cur > hi else (lo - cur if cur < lo else 0)

    def record(self, ref: list[int]) -> None:
        """The models take this period's references (``amb_fault_record`` records them; the
        C's models take them at the next update, only for the bearings it still judges: those
        of the others start afresh before they are judged again)."""
        det = self.lim.detector
        for k in range(4):
            lin = self.lin[k] + asr((ref[k] - self.lin[k]) * det.alpha_q, ALPHA_BITS)
            step = asr((ref[k] - self.slw[k]) * det.alpha_q, ALPHA_BITS)
            step = sat(step, det.slew)
            self.lin1[k], self.slw1[k] = self.lin[k], self.slw[k]
            self.lin[k] = int32(lin)
            self.slw[k] = int32(self.slw[k] + step)
        self.ref2 = list(self.ref1)
        self.ref1 = list(ref)

    def clear(self, mask: int) -> None:
        """``amb_fault_clear``: forget the declaration of the bearings in ``mask``."""
        self.dead &= ~mask
        self.fresh |= mask
        for b, bearing in enumerate(BEARINGS):
            if mask & bearing.bit:
                self.amp[b] = 0
