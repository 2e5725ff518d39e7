"""The generalized notch's integer model in front of a controller (:class:`NotchedController`).

Until the notch has its C, the closed-loop runs put its integer period
(:func:`amb_codegen.quantize.notch.step`) in front of any
:class:`~amb_codegen.host.harness.Controller` (the generated C without the notch): the notch
reads the positions in nm, the controller gets the law's input ``e`` in their place (a
prefilter, as the firmware's notch in front of every term would be). The output gain in force is
the table's of the mode in force at the period's start (NORMAL's while OFF) at the table
point nearest to the measured speed (the gains' scheduler without its hysteresis and
sub-rate); the notch is held faded out for the first ``start_period``
periods after ``init`` (an enabling at that period). A switch between notches of different
channels (displacement rejection into a fault mode) restarts it at rest, faded out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.host.harness import Controller, StepOutput
from amb_codegen.interface import OMEGA_PER_RAD_S, POS_PER_M
from amb_codegen.quantize.notch import NotchFormat, NotchState, step


@dataclass(frozen=True)
class IntNotchTable:
    """One mode's notch gains ``T`` in integers: ``re``, ``im`` (N, 4, m) at ``speeds`` (N,)
    [rad/s], reading ``chans``."""

    speeds: NDArray[np.float64]
    re: NDArray[np.int64]
    im: NDArray[np.int64]
    chans: tuple[int, ...]


class NotchedController:
    """``inner`` with the notch's integer model in front (see the module docstring)."""

    def __init__(
        self,
        inner: Controller,
        fmt: NotchFormat,
        tables: Mapping[int, IntNotchTable],
        start_period: int = 0,
    ) -> None:
        self.inner, self.fmt, self.tables = inner, fmt, tables
        self.start_period = start_period
        self.st = NotchState.zero(4)
        self.mode = 0
        self.saturated = 0
        self.weights: list[int] = []

    def init(self) -> None:
        """Reset the controller and the notch (at rest, faded out)."""
        self.inner.init()
        self.st = NotchState.zero(len(self.tables[0].chans))
        self.mode = 0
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
        """One period: the notch on the positions, then ``inner`` on its output."""
        tab = self.tables.get(self.mode, self.tables[0])
        w_mrad = round(omega * OMEGA_PER_RAD_S)
        k = int(np.argmin(np.abs(tab.speeds - omega)))  # the scheduler's nearest point
        re, im = tab.re[k].tolist(), tab.im[k].tolist()
        y = [round(p * POS_PER_M) for p in pos]
        if len(tab.chans) != len(self.st.a):  # a notch of other channels: restarted, faded out
            self.st = NotchState.zero(len(tab.chans))
        on = speed_ok if len(self.weights) >= self.start_period else 0
        e, sat = step(
            self.fmt,
            self.st,
            y,
            w_mrad,
            re,
            im,
            tab.chans,
            on,
        )
        self.saturated += int(sat)
        self.weights.append(self.st.w)
        out = self.inner.step(
            [v / POS_PER_M for v in e], cur, omega, amp_fault, speed_ok=speed_ok, command=command
        )
        self.mode = out.mode if out.mode in self.tables else 0
        return out


__all__ = ["IntNotchTable", "NotchedController"]
