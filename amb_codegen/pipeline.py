"""The pipeline as one function: config -> analysis -> design -> verification -> timing ->
static load and unbalance ->
quantization -> re-verification -> speed-validity fallback -> C -> cycle costs, returned as
one frozen :class:`Run`. The design and its searches take the rigid rotor; with bending modes
(``[[bending]]``) every verification closes the loop on the flexible one
(:mod:`amb_codegen.verify.bending`).

Pure functions only: :func:`run` never raises for a refused design (the refusal is a value,
:class:`Rejection`); the CLI writes the files or prints the refusal, the report draws the same
value.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from amb_codegen import analysis, design, quantize, verify
from amb_codegen.config import Config
from amb_codegen.design import Design, ModeSchedule
from amb_codegen.emit import cost, render
from amb_codegen.errors import DesignRejected
from amb_codegen.quantize import notch_term
from amb_codegen.search import cutoff as cutoff_choice
from amb_codegen.search import fallback as fallback_search
from amb_codegen.search import robust
from amb_codegen.verify import fallback as speed_fallback
from amb_codegen.verify import landing, liftoff, notch_ramp, touchdown, unbalance
from amb_codegen.verify import load as static_load
from amb_codegen.verify import noise as loop_noise
from amb_codegen.verify import notch as notch_check
from amb_codegen.verify import period as isr_period
from amb_codegen.verify import tolerance as verify_corners
from amb_codegen.verify.bending import BendingVerdict
from amb_codegen.verify.corners import Screen

#: The stages, in order; :func:`run` stops after the one it is given.
STAGES: tuple[str, ...] = (
    "analysis",
    "design",
    "verification",
    "timing",
    "loads",
    "quantization",
    "re-verification",
    "fallback",
    "render",
    "costs",
)


def _notch_trial(
    cfg: Config,
    nc: notch_check.NotchCheck,
    des: Design,
    extra: Mapping[str, Sequence[float]],
    screens: Mapping[str, Screen],
) -> str:
    """The refused notch's remedy, checked: the band narrowed clear of its failing speeds
    (:func:`~amb_codegen.verify.notch.narrowed_band`) verified like the configured one."""
    band = notch_check.narrowed_band(cfg, nc)
    if band is None:
        return "no narrower unbalance_rejection.band avoids the failing speeds (none tried)"
    r = replace(cfg.unbalance_rejection, band=band)
    trial = notch_check.check(replace(cfg, unbalance_rejection=r), des, extra, screens)
    key = f"unbalance_rejection.band = [{band[0]:g}, {band[1]:g}]"
    if trial.ok:
        worst = min(m.notch_decay_min for m in trial.modes.values())
        return f"checked: {key} passes every mode (slowest notch pole {worst:.2f} 1/s)"
    return f"tried {key}: it fails too ({trial.refusals()[0]})"


@dataclass(frozen=True)
class Rejection:
    """Why ``build`` refuses a configuration.

    Attributes
    ----------
    source : str
        The configuration file.
    stage : str
        The refusing stage: ``verification``, ``tolerance`` (a mode misses its margins at a
        corner of the tolerance box), ``timing``, ``loads`` (a static load or the unbalance the
        modes cannot hold), ``liftoff`` (the lift-off from OFF needs more than
        ``limits.current_max`` or 0.5 s), ``noise`` (the reference noise saturates the references),
        ``quantization`` (a number does not
        fit its format), ``re-verification`` or ``fallback`` (speed validity: no gain set
        stable over the whole speed range, or a held set that misses its margins within the
        drift of the hold time), ``costs`` (the control ISR's
        worst case does not fit the period, :mod:`amb_codegen.verify.period`).
    summary : str
        One short line: what fails, where, the worst figure.
    details : tuple of str
        Cause, remedy and figures, one line each.
    """

    source: str
    stage: str
    summary: str
    details: tuple[str, ...] = ()

    @property
    def text(self) -> str:
        """``<file>: design rejected: <summary>``, then the details on indented lines."""
        return f"{self.source}: design rejected: {self.summary}" + "".join(
            f"\n  {d}" for d in self.details
        )


@dataclass(frozen=True)
class Run:
    """Every artifact of one pipeline run; each is None when the run stopped before it.

    Attributes
    ----------
    cfg : Config
    analysis : Analysis or None
    critical : dict or None
        Per mode, the speeds where the analysis found reachability lost (added to the
        verification grid, with cause and remedy).
    design : Design or None
        The floating-point gain schedules (fault-mode weights that hold the tolerances where
        the configured ones do not, :mod:`amb_codegen.search.robust`).
    search : dict of str to ModeSearch, or None
        The fault modes' weight search.
    cutoff : CutoffChoice or None
        The derivative's cutoff (chosen with the design when ``law.derivative_cutoff_hz`` is
        0, :func:`amb_codegen.search.cutoff.resolve`).
    verification : Verification or None
        The verification of the floating-point gains.
    noise : dict of str to ModeNoise, or None
        The noise of the implemented loop per mode at ``noise.sensor_rms`` and
        ``noise.current_rms`` (:mod:`amb_codegen.verify.noise`).
    noise_lsb : dict of str to ModeNoise, or None
        The same for uniform noise of +-1 position ADC step and no current noise.
    corners : dict of str to CornerVerification, or None
        The same at every corner of the tolerance box (:mod:`amb_codegen.verify.corners`).
    timing : Timing or None
        Fault detection against the touchdown budget.
    load : LoadCheck or None
        Every mode's static compliance and the verdict for ``[load]``.
    unbalance : UnbalanceCheck or None
        Every mode's synchronous response to ``[unbalance]`` over the speed range.
    notch : NotchCheck or None
        With ``unbalance_rejection.enabled``: every mode's notch table and its verification
        (:mod:`amb_codegen.verify.notch`).
    notch_ramps : RampCheck or None
        With a verified notch: every mode's run-up and run-down through it at
        ``speed.validity.rate_max`` (:mod:`amb_codegen.verify.notch_ramp`).
    liftoff : LiftCheck or None
        The lift-off from the retainer at every start and after ``AMB_CMD_CLEAR_FAULT`` in OFF
        (the normal law's linear loop at the table speeds, :mod:`amb_codegen.verify.liftoff`).
    landing : LandCheck or None
        The landing (``AMB_CMD_LAND``, a trip) onto the retainer (the normal law's linear
        loop at the table speeds, :mod:`amb_codegen.verify.landing`).
    quantized : Quantized or None
        The integer tables (None also when the gains do not quantize).
    implemented : dict of str to ModeSchedule, or None
        The gains the integer tables implement, read back from them.
    requantized : Verification or None
        The verification of ``implemented`` (only for a design whose floating-point gains pass).
    fallback : FallbackCheck or None
        Speed validity: each mode's fallback set over the whole speed range and the held
        sets against the drift during the hold (:mod:`amb_codegen.verify.fallback`); its
        choice is in ``quantized.sched.fallback``.
    fallback_choice : dict of str to FallbackChoice, or None
        The fallback set the search chose per mode on the design's gains
        (:mod:`amb_codegen.search.fallback`; the verification checks that one).
    files : dict of str to bytes, or None
        The rendered C, the firmware shell and the manifest.
    costs : IsrCost, or None
        The control ISR's worst-case C28x cycles per mode and path, counted from ``files``.
    rejections : tuple of Rejection
        Every refusal met, in pipeline order (empty: ``build`` accepts the configuration).
    """

    cfg: Config
    analysis: analysis.Analysis | None = None
    critical: dict[str, tuple[verify.Critical, ...]] | None = None
    design: design.Design | None = None
    search: dict[str, robust.ModeSearch] | None = None
    cutoff: cutoff_choice.CutoffChoice | None = None
    verification: verify.Verification | None = None
    corners: dict[str, verify_corners.CornerVerification] | None = None
    noise: dict[str, loop_noise.ModeNoise] | None = None
    noise_lsb: dict[str, loop_noise.ModeNoise] | None = None
    timing: touchdown.Timing | None = None
    load: static_load.LoadCheck | None = None
    unbalance: unbalance.UnbalanceCheck | None = None
    notch: notch_check.NotchCheck | None = None
    notch_ramps: notch_ramp.RampCheck | None = None
    liftoff: liftoff.LiftCheck | None = None
    landing: landing.LandCheck | None = None
    quantized: quantize.Quantized | None = None
    implemented: dict[str, ModeSchedule] | None = None
    requantized: verify.Verification | None = None
    fallback: speed_fallback.FallbackCheck | None = None
    fallback_choice: dict[str, fallback_search.FallbackChoice] | None = None
    files: dict[str, bytes] | None = None
    costs: cost.IsrCost | None = None
    rejections: tuple[Rejection, ...] = ()

    @property
    def pinned(self) -> Config:
        """:attr:`cfg` with the derivative's cutoff resolved (:attr:`cutoff`), as every stage
        after the design took it (:func:`amb_codegen.search.cutoff.pin`)."""
        if self.cutoff is None:
            raise ValueError("the run stopped before the design: no cutoff was chosen")
        return cutoff_choice.pin(self.cfg, self.cutoff)

    @property
    def rejection(self) -> Rejection | None:
        """The first refusal (what ``build`` prints), or None when accepted."""
        return self.rejections[0] if self.rejections else None


def critical_speeds(an: analysis.Analysis) -> dict[str, tuple[verify.Critical, ...]]:
    """The speeds where the analysis found reachability lost, with cause and remedy."""
    out: dict[str, tuple[verify.Critical, ...]] = {}
    for name, ma in an.modes.items():
        out[name] = tuple(
            verify.Critical(
                speed_rad_s=u.speed_rad_s,
                mode_rad_s=u.mode_rad_s,
                cause=u.cause,
                remedy=u.remedy,
            )
            for u in ma.unreachable
        )
    return out


def _bending_summary(
    bad: Sequence[verify.ModeVerification | verify_corners.CornerVerification],
) -> str:
    """The first line when bending modes miss ``verify.bending_damping_min`` in several modes:
    each failing bending mode with, per operating mode, its worst damping, speed and corner."""
    per: dict[int, list[tuple[str, BendingVerdict]]] = {}
    for m in bad:
        for b in m.bending:
            if not b.passed:
                per.setdefault(b.index, []).append((m.mode, b))
    parts = []
    for items in per.values():
        b0 = items[0][1]
        where = ", ".join(
            f"{mode} {b.damping:.4f} at {verify.fmt_bands(b.bands)} (worst "
            f"{b.speed_rad_s:.1f} rad/s, {b.corner})"
            for mode, b in items
        )
        parts.append(
            f"{b0.name} misses verify.bending_damping_min {b0.minimum:g}: closed-loop damping "
            + where
        )
    return "; ".join(parts)


def _verification_rejection(
    cfg: Config, stage: str, ver: verify.Verification, lead: str = ""
) -> Rejection:
    bad = [m for m in ver.modes.values() if not m.passed]
    if len(bad) == 1:
        return Rejection(cfg.source, stage, lead + bad[0].summary, bad[0].details)
    details = [d for m in bad for d in (m.summary, *(f"  {x}" for x in m.details))]
    bend = _bending_summary(bad)
    if bend:
        return Rejection(cfg.source, stage, lead + bend, tuple(details))
    summary = "; ".join(f"{m.mode} at {verify.fmt_bands(m.bands)}" for m in bad)
    return Rejection(cfg.source, stage, f"{lead}{summary} miss their margins", tuple(details))


def _corner_rejection(cfg: Config, cv: dict[str, verify_corners.CornerVerification]) -> Rejection:
    bad = [m for m in cv.values() if not m.passed]
    if len(bad) == 1:
        return Rejection(cfg.source, "tolerance", bad[0].summary, bad[0].details)
    details = [d for m in bad for d in (m.summary, *(f"  {x}" for x in m.details))]
    bend = _bending_summary(bad)
    if bend:
        lead = f"at the tolerance corners, {bend}"
        return Rejection(cfg.source, "tolerance", lead, tuple(details))
    summary = "; ".join(f"{m.mode} at {verify.fmt_bands(m.bands)}" for m in bad)
    return Rejection(
        cfg.source,
        "tolerance",
        f"{summary} miss their margins at tolerance corners",
        tuple(details),
    )


def verify_implemented(
    cfg: Config,
    implemented: dict[str, ModeSchedule],
    critical: dict[str, tuple[verify.Critical, ...]],
    margins: verify.Verification,
) -> verify.Verification:
    """Verify the gains the integer tables implement like the design (``margins``' margins)."""
    modes = {
        name: verify.verify_mode(cfg, ms, critical.get(name, ()))
        for name, ms in implemented.items()
    }
    return verify.Verification(modes, margins.decay_rate_min, margins.damping_min, margins.delays)


def run(
    cfg: Config, *, until: str = STAGES[-1], keep_going: bool = False, trial: bool = False
) -> Run:
    """Run the pipeline on ``cfg`` up to the stage ``until``; never raises on a refusal.

    Parameters
    ----------
    cfg : Config
        The validated configuration.
    until : str, optional
        The last stage to run (one of :data:`STAGES`; default: all).
    keep_going : bool, optional
        After a refusal, still run every later stage whose inputs exist (the report shows
        them); by default the run stops at the first refusal, as ``build`` does. The quantized
        gains are re-verified only when the floating-point gains pass.
    trial : bool, optional
        A remedy's trial (:mod:`amb_codegen.remedies`), which reads the verification's verdict
        only: the noise is not computed, and a mode that misses its nominal margins is not
        judged at the tolerance corners (the trial is refused by it; the corners add to the
        verdict only for the modes that pass). Only up to ``"verification"``.

    Returns
    -------
    Run
        The artifacts and the refusals (:attr:`Run.rejection` is the one ``build`` prints).
    """
    last = STAGES.index(until)
    if trial and last > STAGES.index("verification"):
        raise ValueError("a trial runs up to the verification")
    rej: list[Rejection] = []

    def go(stage: str) -> bool:
        return STAGES.index(stage) <= last and (keep_going or not rej)

    def done(r: Run) -> Run:
        return replace(r, rejections=tuple(rej))

    an = analysis.analyze(cfg)
    crit = critical_speeds(an)
    r = Run(cfg=cfg, analysis=an, critical=crit)
    if not go("design"):
        return done(r)
    # the design and its searches see the rigid rotor; every verification the flexible one
    rigid = replace(cfg, bending=()) if cfg.bending else cfg
    base = design.design(rigid)
    choice = cutoff_choice.choose(rigid, base)
    if choice.problem:
        rej.append(Rejection(cfg.source, "design", choice.problem))
    user, cfg = cfg, cutoff_choice.pin(cfg, choice)  # the cutoff every law uses from here on
    rigid = replace(cfg, bending=()) if cfg.bending else cfg
    des, search = robust.harden(rigid, base, crit)
    des, fb_choice = fallback_search.choose(
        rigid, des, crit, {n: s.screen for n, s in search.items()}
    )
    r = replace(r, design=des, search=search, cutoff=choice, fallback_choice=fb_choice)
    if not go("verification"):
        return done(r)
    ver = verify.verify(cfg, des, crit)
    nz, nz_lsb = _noise(cfg, des) if not trial else (None, None)
    r = replace(r, verification=ver, noise=nz, noise_lsb=nz_lsb)
    saturating = loop_noise.saturation_refusals(cfg, nz) if nz is not None else ()
    if saturating:
        rej.append(Rejection(cfg.source, "noise", saturating[0], saturating[1:]))
    if not ver.passed:
        rej.append(_verification_rejection(cfg, "verification", ver))
    # the search's screens are the rigid rotor's: with bending modes the corners close anew
    prior = {n: s.screen for n, s in search.items()} if not cfg.bending else {}
    judged = [n for n, m in ver.modes.items() if m.passed] if trial else None
    cv = verify_corners.verify_corners(cfg, des, crit, prior, judged)
    r = replace(r, corners=cv)
    if ver.passed and not all(m.passed for m in cv.values()):
        rej.append(_corner_rejection(cfg, cv))
    if not go("timing"):
        return done(r)
    timing = touchdown.timing(cfg, des)
    r = replace(r, timing=timing)
    if not timing.ok:
        rej.append(Rejection(cfg.source, "timing", timing.refusal))
    if not go("loads"):
        return done(r)
    extra = {n: tuple(c.speed_rad_s for c in cs) for n, cs in crit.items()}
    lc = static_load.check(cfg, des, extra)
    uc = unbalance.check(cfg, des, extra)
    r = replace(r, load=lc, unbalance=uc)
    for lines in (lc.refusals(), uc.refusals()):
        if lines:
            more = sorted({x.split()[0] for x in lines[1:]} - {lines[0].split()[0]})
            also = f" (also {', '.join(more)}: below)" if more else ""
            rej.append(Rejection(cfg.source, "loads", lines[0] + also, lines[1:]))
    if cfg.unbalance_rejection.enabled:
        screens = {n: c.screen for n, c in cv.items() if c.screen is not None}
        nc = notch_check.check(cfg, des, extra, screens)
        r = replace(r, notch=nc)
        if not nc.ok:
            lines = nc.refusals()
            rej.append(
                Rejection(
                    cfg.source,
                    "loads",
                    lines[0],
                    (*lines[1:], _notch_trial(cfg, nc, des, extra, screens)),
                )
            )
        else:
            rc = notch_ramp.check(cfg, des, nc, extra)
            r = replace(r, notch_ramps=rc)
            if not rc.ok:
                lines = rc.refusals()
                rej.append(Rejection(cfg.source, "loads", lines[0], lines[1:]))
    lift = liftoff.check(cfg, des)
    r = replace(r, liftoff=lift)
    if not lift.ok:
        lines = lift.refusals()
        rej.append(Rejection(cfg.source, "liftoff", lines[0], lines[1:]))
    land = landing.check(cfg, des)
    r = replace(r, landing=land)
    if not land.ok:
        lines = land.refusals()
        rej.append(Rejection(cfg.source, "landing", lines[0], lines[1:]))
    if not go("quantization"):
        return done(r)
    try:
        qz = quantize.quantize(cfg, des)
    except DesignRejected as exc:
        rej.append(Rejection(cfg.source, "quantization", str(exc)))
        return done(r)
    implemented = {n: quantize.dequantize(qz.modes[n], ms) for n, ms in des.modes.items()}
    r = replace(r, quantized=qz, implemented=implemented)
    if go("re-verification") and ver.passed:
        qver = verify_implemented(cfg, implemented, crit, ver)
        r = replace(r, requantized=qver)
        if not qver.passed:
            rej.append(
                _verification_rejection(cfg, "re-verification", qver, "with the quantized gains: ")
            )
    if go("fallback"):
        boxes = {n: c.screen for n, c in cv.items() if c.screen is not None}
        fb = speed_fallback.check(
            cfg, implemented, crit, boxes, {n: c.index for n, c in fb_choice.items()}
        )
        qz = replace(qz, sched=replace(qz.sched, fallback=fb.fallback))
        r = replace(r, fallback=fb, quantized=qz)
        lines = fb.refusals()
        if lines:
            rej.append(Rejection(cfg.source, "fallback", lines[0], lines[1:]))
    if not go("render"):
        return done(r)
    if r.notch is not None:
        tabs = {n: (m.table.speeds, m.table.T, m.table.reads_y) for n, m in r.notch.modes.items()}
        try:
            qz = notch_term.attach(cfg, qz, tabs)
        except DesignRejected as exc:
            rej.append(Rejection(cfg.source, "quantization", str(exc)))
            return done(r)
        r = replace(r, quantized=qz)
        full = quantize.memory.refusal(cfg, qz.table_words, qz.gain_words)
        if full is not None:
            rej.append(Rejection(cfg.source, "quantization", full))
            return done(r)
    files = render.render(user, qz)  # the user's configuration: its digest, its keys
    r = replace(r, files=files)
    if not go("costs"):
        return done(r)
    costs = cost.isr_costs(files)
    r = replace(r, costs=costs)
    lines = isr_period.refusal(cfg.Ts, costs)
    if lines:
        rej.append(Rejection(cfg.source, "costs", lines[0], lines[1:]))
    return done(r)


NoiseByMode = dict[str, loop_noise.ModeNoise]


def _noise(cfg: Config, des: design.Design) -> tuple[NoiseByMode | None, NoiseByMode | None]:
    """The noise of every mode at the configured noise and at +-1 ADC step (None: a mode's
    loop is unstable somewhere, which the verification refuses)."""
    try:
        lsb = loop_noise.adc_step_rms(cfg)
        ms = des.modes.items()
        return (
            {n: loop_noise.mode_noise(cfg, m) for n, m in ms},
            {n: loop_noise.mode_noise(cfg, m, lsb, 0.0) for n, m in ms},
        )
    except ValueError:
        return None, None


def build(cfg: Config) -> Run:
    """:func:`run` for a library user: the whole pipeline, a refusal raised (without the
    checked remedies a floor up, :func:`amb_codegen.remedies.build`).

    Raises
    ------
    DesignRejected
        A mode misses its margins (with the floating-point or the quantized gains), a number
        does not fit its fixed-point format, or detection is slower than the touchdown budget.
        (The tables' memory budget, :data:`~amb_codegen.quantize.TABLE_WORDS_MAX`, is checked
        when the configuration is loaded; with the notch the built tables are checked too.)
    """
    r = run(cfg)
    if r.rejection is not None:
        raise DesignRejected(r.rejection.text)
    return r
