"""The detection phase: a dead coil against the loop that runs while the detector gathers evidence.

When one coil dies (its current is 0 whatever its reference) the controller keeps running the
normal-mode law with the other three coils until the detector
(:mod:`amb_codegen.quantize.detector`) declares the actuator defective; only then does the
fault mode's law take over. :func:`phases` simulates, for each of the four coils and each speed
of the normal mode's fine grid (:func:`amb_codegen.verify.loops.mode_loops`, the gain sets in
force, the amplifier lag on the working coils, the firmware's ``verify.delay_periods``):

* the **detection-phase loop**: the implemented normal loop with that coil's current forced to
  0 (its column of the plant's input removed, its amplifier current 0);
* the **operating envelope**: the rotor at rest with each sensor at ``+-fault.initial_offset``
  (the 8 sign patterns up to a common sign; the loop is linear), the law's states at rest there
  (integrators 0, no derivative kick), no coil current yet; the coil dies at ``t = 0`` and the
  other three follow the law's references through their amplifiers (the start of every
  closed-loop test of the generated C);
* the **detection time**: the dead coil's references drive the detector's expected-current
  models (linear lag and slew-limited lag, now and one period ago, exactly as the C); the
  residual is the distance of the zero current from their band, and the CUSUM with the
  quantized allowance and threshold declares at period ``k_d``. The time budgeted is
  ``(k_d + DECLARE_PERIODS) Ts`` plus ``delay_periods Ts`` until the fault mode's references
  drive the coils. Noise is left out: it moves the dead coil's band with the noisy
  references, which may widen it across 0 as well as push it away, so the noiseless figure is
  no bound under noise; the closed-loop tests of the generated C under the default noise
  (``tests/test_detector.py``) cover that case;
* the **time to touchdown**: the first period at which the detection-phase loop's radial
  displacement at a bearing or sensor reaches half of ``fault.touchdown_clearance``
  (:data:`amb_codegen.verify.load.CLEARANCE_SHARE`): half, not all of it, because every other
  check (static load, unbalance) keeps the rotor inside half the clearance and the fault mode
  must still catch a rotor that is moving at the switch.

The touchdown budget (:mod:`amb_codegen.verify.touchdown`) is judged on these phases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import Design
from amb_codegen.host.plant import Plant
from amb_codegen.interface import CUR_PER_A, CURRENTS
from amb_codegen.quantize.detector import ALPHA_BITS, Detector
from amb_codegen.verify.load import CLEARANCE_SHARE
from amb_codegen.verify.loops import Loops, loop_io, mode_loops

__all__ = [
    "DECLARE_PERIODS",
    "HORIZON_S",
    "Cusum",
    "Phase",
    "controller_at_rest",
    "ctl_size",
    "declared",
    "detection_phase",
    "envelope",
    "phases",
]

Array = NDArray[np.float64]

#: Periods between the sample in which the detector declares an actuator dead and the first
#: period whose references are computed by the fault-mode law. The generated C switches within
#: the declaring call; one period is counted so that a firmware that applies the switch at the
#: next call is covered too.
DECLARE_PERIODS = 1

#: Longest detection phase simulated [s]: a case that neither declares nor touches down within
#: it is a stable detection-phase loop (no touchdown).
HORIZON_S = 0.5


@dataclass(frozen=True)
class Phase:
    """The detection phase of one dead coil: one row per (loop, initial state).

    ``declared`` is the period (from the failure) in which the detector declares, ``touchdown``
    the first period at the limit (``-1``: not within the run); ``exact`` is False where the
    run stopped before touchdown because that row could no longer be the worst case (its
    margin is then larger than reported). ``speeds`` is each row's speed.
    """

    coil: int
    speeds: Array
    declared: NDArray[np.int64]
    touchdown: NDArray[np.int64]
    exact: NDArray[np.bool_]


class Cusum:
    """The detector's models and CUSUM (:mod:`amb_codegen.quantize.detector`) for a coil whose
    measured current is 0, on a batch of rows, in floating point.

    :meth:`step` is one period ``k``: it first evaluates the band of the models fed with the
    references up to ``k - 1`` (from ``k = 1`` on: the current measured in period 0 is the
    one before the failure), then feeds the reference of period ``k``. The C's integer models
    stay below these by less than :attr:`~amb_codegen.quantize.detector.Detector.model_error`,
    so the band's lower edge is taken that much lower where it is a model's: the residual of 0
    here is never above the C's, and the declaration never earlier.
    """

    def __init__(self, det: Detector, start: Array) -> None:
        self.det = det
        self.a = det.alpha_q / (1 << ALPHA_BITS)
        self.lin, self.slw = start.copy(), start.copy()
        self.lin1, self.slw1 = start.copy(), start.copy()
        self.r1, self.r2 = start.copy(), start.copy()  # the references (a faster amplifier)
        self.s = np.zeros(start.shape)
        self.k = 0

    def step(self, ref: Array) -> NDArray[np.bool_]:
        """Feed this period's references [uA]; True where the CUSUM reaches the threshold."""
        d = self.det
        hit = np.zeros(ref.shape, dtype=bool)
        if self.k > 0:
            lo = np.minimum(np.minimum(self.lin, self.lin1), np.minimum(self.slw, self.slw1))
            lo = lo - d.model_error
            hi = np.maximum(np.maximum(self.lin, self.lin1), np.maximum(self.slw, self.slw1))
            lo = np.minimum(lo, np.minimum(self.r1, self.r2))
            hi = np.maximum(hi, np.maximum(self.r1, self.r2))
            r = np.minimum(np.maximum(np.maximum(lo, -hi), 0.0), d.clip)
            self.s = np.clip(self.s + r - d.allowance, 0.0, d.limit)
            hit = self.s >= d.limit
        self.lin1, self.slw1 = self.lin, self.slw
        self.r2, self.r1 = self.r1, ref.copy()
        self.lin = self.lin + self.a * (ref - self.lin)
        self.slw = self.slw + np.clip(self.a * (ref - self.slw), -d.slew, d.slew)
        self.k += 1
        return hit


def declared(ref: Array, det: Detector) -> NDArray[np.int64]:
    """First period at which the detector declares a dead coil with references ``ref``
    (rows, periods) [uA], the models starting at 0; ``-1``: not within ``ref``."""
    c = Cusum(det, np.zeros(ref.shape[0]))
    out = np.full(ref.shape[0], -1, dtype=np.int64)
    for k in range(ref.shape[1]):
        hit = c.step(ref[:, k])
        out[hit & (out < 0)] = k
    return out


def envelope(offset: float) -> Array:
    """The initial sensor positions: every sign pattern of ``offset`` up to a common sign."""
    signs = [(1.0, a, b, c) for a in (1, -1) for b in (1, -1) for c in (1, -1)]
    return np.asarray(offset * np.array(signs, dtype=float), dtype=float)


def detection_phase(cfg: Config, loops: Loops, coil: int, plant: Plant, det: Detector) -> Phase:
    """Simulate the normal loop of ``loops`` with ``coil`` dead from every envelope state.

    A row stops when it has touched down, or when it is declared and its margin can no longer
    be below the smallest margin of a finished row (its margin is then a lower bound).
    """
    Ts, delay = cfg.Ts, cfg.verify.delay_periods
    gam = loops.Gamma.copy()
    gam[:, :, coil] = 0.0
    cl = loop_io(replace(loops, Gamma=gam), Ts, delay)
    L, size = cl.A.shape[0], cl.A.shape[1]
    y0 = envelope(cfg.fault.initial_offset)  # (P, 4)
    P = y0.shape[0]
    X = np.zeros((L, size, P))
    X[:, :8] = np.stack([plant.state_at_rest(y)[:8] for y in y0], axis=1)[None]
    n = loops.Phi.shape[1]
    X[:, n : n + ctl_size(loops, Ts)] = controller_at_rest(loops, Ts, y0)
    limit = CLEARANCE_SHARE * cfg.fault.touchdown_clearance
    td = np.full((L, P), -1, dtype=np.int64)
    kd = np.full((L, P), -1, dtype=np.int64)
    cusum = Cusum(det, np.zeros((L, P)))
    Cu = cl.Cu[:, coil] * CUR_PER_A  # (L, size): the dead coil's reference [uA]
    extra = DECLARE_PERIODS + delay
    best = math.inf  # smallest margin of a row that has touched down
    for k in range(round(HORIZON_S / Ts)):
        hit = cusum.step(np.einsum("ls,lsp->lp", Cu, X))
        kd[hit & (kd < 0)] = k
        z = np.moveaxis(X[:, :4], 1, 2)  # (L, P, 4): the rotor's coordinates
        reached = (plant.radial(z).max(axis=-1) >= limit) & (td < 0)
        td[reached] = k
        done = td >= 0
        if np.any(reached):
            with np.errstate(divide="ignore"):
                m = np.where(kd[reached] >= 0, k / (kd[reached] + extra), 0.0)
            best = min(best, float(m.min()))
        # an open row declared at kd has margin > k / (kd + extra) from here on
        beyond = (kd >= 0) & (k >= best * (kd + extra))
        if np.all(done | beyond):
            break
        X = cl.A @ X
    exact = td >= 0
    speeds = np.repeat(loops.speeds, P)
    return Phase(coil, speeds, kd.reshape(-1), td.reshape(-1), exact.reshape(-1))


def ctl_size(loops: Loops, Ts: float) -> int:
    """Number of states of the law's linear view."""
    return int(loops.controller(Ts).A.shape[1])


def controller_at_rest(loops: Loops, Ts: float, y0: Array) -> Array:
    """The law's states after a long time at rest at sensor positions ``y0`` (P, 4), with the
    integrators at 0: every other state solves ``xi = A xi + B y0`` (the C's first period
    after ``amb_init``: no derivative kick). Shape (L, nc, P)."""
    ctl = loops.controller(Ts)
    L, nc = ctl.A.shape[0], ctl.A.shape[1]
    out = np.zeros((L, nc, y0.shape[0]))
    M = np.eye(nc)[None] - ctl.A
    for i in range(L):
        # integrators: columns of I - A = 0 (no other state reads them; a prefilter in front
        # feeds their rows, so their rows need not be 0)
        keep = np.flatnonzero(np.any(M[i] != 0.0, axis=0))
        if keep.size:
            rhs = ctl.B[i][keep] @ y0.T
            out[i, keep] = np.linalg.solve(M[i][np.ix_(keep, keep)], rhs)
    return out


def phases(cfg: Config, des: Design, det: Detector) -> list[Phase]:
    """:func:`detection_phase` of each of the four coils with the normal law of ``des``."""
    loops = mode_loops(cfg, des.modes["normal"])
    plant = Plant.from_config(cfg)
    return [detection_phase(cfg, loops, c, plant, det) for c in range(len(CURRENTS))]
