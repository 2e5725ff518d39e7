"""Fault timing: a dead coil against the loop that runs while the detector gathers evidence.

When one coil dies (its current is 0 whatever its reference) the controller keeps running the
normal-mode law with the other three coils until the detector
(:mod:`amb_codegen.quantize.detector`) declares the actuator defective; only then does the
fault mode's law take over. :func:`timing` computes, for each of the four coils and each speed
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

The build refuses a configuration whose worst case has ``time_to_touchdown / (detection +
switch) < TOUCHDOWN_MARGIN``. The amplifier-flag path (``fault.amp_fault_periods``) is budgeted
against the shortest time to touchdown of any case. A second failure in a fault mode leaves
no working bearing (mode OFF): the touchdown bearings take the rotor, and no budget applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config, FaultConfig
from amb_codegen.design import Design
from amb_codegen.host.plant import Plant
from amb_codegen.interface import CUR_PER_A, CURRENTS
from amb_codegen.quantize.detector import ALPHA_BITS, Detector, detector
from amb_codegen.verify.load import CLEARANCE_SHARE
from amb_codegen.verify.loops import Loops, loop_io, mode_loops

Array = NDArray[np.float64]

#: Required ratio of the time to touchdown to the time detection plus switch take: the rotor
#: has moved at most about half the way to the limit when the fault mode takes over (for an
#: exponential drift, a deviation of sqrt(offset * limit)).
TOUCHDOWN_MARGIN = 2.0

#: Periods between the sample in which the detector declares an actuator dead and the first
#: period whose references are computed by the fault-mode law. The generated C switches within
#: the declaring call; one period is counted so that a firmware that applies the switch at the
#: next call is covered too.
DECLARE_PERIODS = 1

#: Longest detection phase simulated [s]: a case that neither declares nor touches down within
#: it is a stable detection-phase loop (no touchdown).
HORIZON_S = 0.5

#: Trials per key of the checked remedy (each simulates the detection phases once).
REMEDY_TRIALS = 6
#: Allowance candidates of the checked remedy: the configured one divided by this, in turn ...
REMEDY_STEP = 1.5
#: ... if it stays above this many times the mean current-noise magnitude.
REMEDY_FLOOR = 1.5


@dataclass(frozen=True)
class Case:
    """One dead coil at one speed, the worst of the envelope's initial states.

    ``detection_s`` and ``touchdown_s`` are ``inf`` when the detector does not declare, or the
    rotor does not reach the limit, within :data:`HORIZON_S`.
    """

    coil: str
    speed_rad_s: float
    detection_s: float
    touchdown_s: float
    margin: float


@dataclass(frozen=True)
class Timing:
    """The fault-timing budget of one configuration.

    Attributes
    ----------
    worst : Case
        The case of least margin (normal mode, a dead coil, a speed).
    time_to_touchdown_s : float
        The worst case's time from the failure to half the clearance [s].
    detection_time_s : float
        The worst case's detection time ``(k_d + DECLARE_PERIODS) Ts`` [s].
    worst_detection_s : float
        The longest detection time of any coil, speed and initial state that is declared [s]
        (one that is not never touched down within :data:`HORIZON_S`, else its margin is 0).
    flag_detection_time_s : float
        Through the amplifier's fault flag, ``(amp_fault_periods + DECLARE_PERIODS) Ts``.
    switch_time_s : float
        From the first fault-mode period until its references drive the coil,
        ``delay_periods * Ts``.
    shortest_touchdown_s : float
        The shortest time to touchdown of any case [s] (the flag path's budget).
    margin : float
        ``time_to_touchdown_s / (detection_time_s + switch_time_s)`` of the worst case.
    flag_margin : float
        ``shortest_touchdown_s / (flag_detection_time_s + switch_time_s)``.
    ok : bool
        Both margins at least ``TOUCHDOWN_MARGIN``.
    text : str
        One paragraph for the build summary (with the checked remedy when not ok).
    refusal : str
        One line for a refusal (empty when ok): mode, coil, speed, figures, checked remedy.
    cases : tuple of Case
        The worst initial state of every coil and speed.
    """

    worst: Case
    time_to_touchdown_s: float
    detection_time_s: float
    worst_detection_s: float
    flag_detection_time_s: float
    switch_time_s: float
    shortest_touchdown_s: float
    margin: float
    flag_margin: float
    ok: bool
    text: str
    refusal: str
    cases: tuple[Case, ...]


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
    return offset * np.array(signs, dtype=float)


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
        keep = np.flatnonzero(np.any(M[i] != 0.0, axis=1))  # integrators: rows of I - A = 0
        if keep.size:
            rhs = ctl.B[i][keep] @ y0.T
            out[i, keep] = np.linalg.solve(M[i][np.ix_(keep, keep)], rhs)
    return out


def cases(cfg: Config, phases: list[Phase]) -> list[Case]:
    """The worst envelope state of every coil and speed."""
    Ts = cfg.Ts
    t_sw = cfg.verify.delay_periods * Ts
    out: list[Case] = []
    for ph in phases:
        kd = ph.declared
        t_det = np.where(kd >= 0, (kd + DECLARE_PERIODS) * Ts, math.inf)
        t_td = np.where(ph.touchdown >= 0, ph.touchdown * Ts, math.inf)
        with np.errstate(invalid="ignore"):
            margin = np.where(np.isinf(t_td), math.inf, t_td / (t_det + t_sw))
        for w in np.unique(ph.speeds):
            rows = np.flatnonzero(ph.speeds == w)
            j = rows[int(np.argmin(margin[rows]))]
            out.append(
                Case(CURRENTS[ph.coil], float(w), float(t_det[j]), float(t_td[j]), float(margin[j]))
            )
    return out


def phases(cfg: Config, des: Design, det: Detector) -> list[Phase]:
    """:func:`detection_phase` of each of the four coils with the normal law of ``des``."""
    loops = mode_loops(cfg, des.modes["normal"])
    plant = Plant.from_config(cfg)
    return [detection_phase(cfg, loops, c, plant, det) for c in range(len(CURRENTS))]


def timing(cfg: Config, des: Design) -> Timing:
    """The fault-timing budget of ``cfg`` with the normal mode of ``des`` (module docstring).

    Parameters
    ----------
    cfg : Config
        Uses the rotor and bearings, the amplifier, ``sampling.Ts``, ``fault.*``,
        ``noise.current_rms`` and ``verify.delay_periods``.
    des : Design
        Its normal-mode schedule is the law of the detection phase.

    Returns
    -------
    Timing
        With ``ok`` False the controller cannot be trusted to switch before touchdown.
    """
    det = detector(cfg)
    ph = phases(cfg, des, det)
    cs = cases(cfg, ph)
    kd = np.concatenate([p.declared for p in ph])
    # rows never declared did not touch down either (else their margin is 0): not counted
    longest = (int(kd.max()) + DECLARE_PERIODS) * cfg.Ts if np.any(kd >= 0) else math.inf
    worst = min(cs, key=lambda c: c.margin)
    Ts = cfg.Ts
    t_sw = cfg.verify.delay_periods * Ts
    t_flag = (det.amp_periods + DECLARE_PERIODS) * Ts
    # the flag path's budget: the first touchdown of any row (no row stops before the first
    # touchdown, see detection_phase); a case is only the worst row of its speed, which may
    # have been stopped once declared, so its own time can be unknown
    tds = np.concatenate([p.touchdown for p in ph])
    shortest = float(tds[tds >= 0].min()) * Ts if np.any(tds >= 0) else math.inf
    flag_margin = shortest / (t_flag + t_sw)
    ok = worst.margin >= TOUCHDOWN_MARGIN and flag_margin >= TOUCHDOWN_MARGIN
    remedy = "" if ok else _remedy(cfg, des, det, worst, flag_margin)
    text = _paragraph(cfg, det, worst, cs, longest, t_flag, t_sw, shortest, flag_margin, ok, remedy)
    return Timing(
        worst=worst,
        time_to_touchdown_s=worst.touchdown_s,
        detection_time_s=worst.detection_s,
        worst_detection_s=longest,
        flag_detection_time_s=t_flag,
        switch_time_s=t_sw,
        shortest_touchdown_s=shortest,
        margin=worst.margin,
        flag_margin=flag_margin,
        ok=ok,
        text=text,
        refusal="" if ok else _refusal(worst, t_flag, t_sw, flag_margin, remedy, cfg),
        cases=tuple(cs),
    )


def _remedy(cfg: Config, des: Design, det: Detector, worst: Case, flag_margin: float) -> str:
    """A checked remedy: fewer periods to declare, or a smaller allowance, whose budget passes."""
    f = cfg.fault
    room = (
        f"the rotor starts at fault.initial_offset = {f.initial_offset:g} m on every sensor "
        f"({math.sqrt(2) * f.initial_offset:g} m radially) with half of "
        f"fault.touchdown_clearance = {CLEARANCE_SHARE * f.touchdown_clearance:g} m to go"
    )
    if flag_margin < TOUCHDOWN_MARGIN:
        fewer = "fault.amp_fault_periods or " if f.amp_fault_periods > 1 else ""
        return (
            f"no checked remedy: even the amplifier flag comes too late ({room}); lower "
            f"{fewer}sampling.Ts, or give the rotor more room"
        )
    tried: list[str] = []

    def attempt(key: str, value: float, fault: FaultConfig) -> tuple[float, str]:
        """The margin with ``fault``, and the remedy's text when it passes ("" if not)."""
        trial = replace(cfg, fault=fault)
        d = detector(trial)
        margin = min(c.margin for c in cases(trial, phases(trial, des, d)))
        tried.append(f"fault.{key} = {value:g}")
        ok = margin >= TOUCHDOWN_MARGIN
        text = (
            f"set fault.{key} = {value:g} (checked: margin {margin:.2f} then; CUSUM threshold "
            f"{d.limit_a:.3g} A periods)"
        )
        return margin, text if ok else ""

    # fewer periods to declare: the detection time scales with them once they dominate, so
    # each trial rescales by its own margin, until one passes or one period is left
    m, margin = f.residual_min_periods, worst.margin
    for _ in range(REMEDY_TRIALS):
        if m <= 1:
            break
        m = max(1, min(m - 1, int(m * margin / TOUCHDOWN_MARGIN) - 1))
        margin, text = attempt("residual_min_periods", m, replace(f, residual_min_periods=m))
        if text:
            return text
    # a smaller allowance, in steps, while it stays above the current noise's mean magnitude
    floor = REMEDY_FLOOR * det.sigma * math.sqrt(2.0 / math.pi)
    allowance = f.residual_allowance
    for _ in range(REMEDY_TRIALS):
        allowance = float(f"{allowance / REMEDY_STEP:.3g}")
        if allowance <= floor:
            break
        _, text = attempt("residual_allowance", allowance, replace(f, residual_allowance=allowance))
        if text:
            return text
    return (
        "no checked remedy among "
        + (", ".join(tried) or "the detector's keys")
        + f": the current residual cannot declare coil {worst.coil} in time at "
        f"{worst.speed_rad_s:.1f} rad/s ({room}); the amplifier flag's margin passes"
    )


def _refusal(
    worst: Case, t_flag: float, t_sw: float, flag_margin: float, remedy: str, cfg: Config
) -> str:
    lim = CLEARANCE_SHARE * cfg.fault.touchdown_clearance
    if worst.margin >= TOUCHDOWN_MARGIN:  # the flag path fails
        what = (
            f"amplifier flag {(t_flag + t_sw) * 1e3:.2f} ms, margin {flag_margin:.2f} < "
            f"{TOUCHDOWN_MARGIN:g}"
        )
    else:
        det = "never" if math.isinf(worst.detection_s) else f"{worst.detection_s * 1e3:.2f} ms"
        what = (
            f"declared {det} + switch {t_sw * 1e3:.2f} ms against {worst.touchdown_s * 1e3:.2f} "
            f"ms to {lim * 1e6:g} um, margin {worst.margin:.2f} < {TOUCHDOWN_MARGIN:g}"
        )
    return (
        f"fault timing too late: mode NORMAL, dead coil {worst.coil} at "
        f"{worst.speed_rad_s:.1f} rad/s: {what}; {remedy}"
    )


def _paragraph(
    cfg: Config,
    det: Detector,
    worst: Case,
    cs: list[Case],
    det_worst: float,
    t_flag: float,
    t_sw: float,
    shortest: float,
    flag_margin: float,
    ok: bool,
    remedy: str,
) -> str:
    f = cfg.fault
    lim = CLEARANCE_SHARE * f.touchdown_clearance
    head = (
        f"fault timing: a dead coil while the normal law still runs, from the rotor at rest at "
        f"{f.initial_offset * 1e6:g} um on every sensor, every sign and every coil, over "
        f"{len({c.speed_rad_s for c in cs})} speeds; the current-residual CUSUM (allowance "
        f"{det.allowance_a:g} A, threshold {det.limit_a:.3g} A periods, false alarm <= "
        f"{det.false_alarm_bound:.1g} in {f.false_alarm_periods} periods) declares within "
        f"{det_worst * 1e3:.2f} ms at worst; "
    )
    if math.isinf(worst.margin):
        body = f"no case reaches {lim * 1e6:g} um within {HORIZON_S:g} s"
    else:
        body = (
            f"tightest margin: coil {worst.coil} at {worst.speed_rad_s:.1f} rad/s, declared and "
            f"switched in {(worst.detection_s + t_sw) * 1e3:.2f} ms (incl. {DECLARE_PERIODS} "
            f"period to switch and {t_sw * 1e3:.2f} ms until the fault-mode references reach "
            f"the coils) against {worst.touchdown_s * 1e3:.2f} ms to {lim * 1e6:g} um (half the "
            f"touchdown clearance)"
        )
    flag = (
        f"; by amplifier flag ({f.amp_fault_periods} periods) {(t_flag + t_sw) * 1e3:.2f} ms "
        f"against the shortest {shortest * 1e3:.2f} ms (margin {flag_margin:.2f})"
    )
    verdict = (
        f"; margin {worst.margin:.2f} >= {TOUCHDOWN_MARGIN:g}: ok"
        if ok
        else f"; margin {min(worst.margin, flag_margin):.2f} < {TOUCHDOWN_MARGIN:g}: the fault "
        f"mode would come too late (mode NORMAL, coil {worst.coil}, {worst.speed_rad_s:.1f} "
        f"rad/s); {remedy}"
    )
    return head + body + flag + verdict + "."
