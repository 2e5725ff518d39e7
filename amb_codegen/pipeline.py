"""The pipeline as one function: config -> analysis -> design -> verification -> timing ->
quantization -> re-verification -> C -> cycle costs, returned as one frozen :class:`Run`.

Pure functions only: :func:`run` never raises for a refused design (the refusal is a value,
:class:`Rejection`); the CLI writes the files or prints the refusal, the report draws the same
value.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from amb_codegen import __version__, analysis, design, interface, quantize, remedies, verify
from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.emit import render
from amb_codegen.errors import DesignRejected
from amb_codegen.law import cycles
from amb_codegen.verify import cutoff as cutoff_choice
from amb_codegen.verify import noise as loop_noise
from amb_codegen.verify import text as verify_text
from amb_codegen.verify import touchdown

#: The stages, in order; :func:`run` stops after the one it is given.
STAGES: tuple[str, ...] = (
    "analysis",
    "design",
    "verification",
    "timing",
    "quantization",
    "re-verification",
    "render",
    "costs",
)


@dataclass(frozen=True)
class Rejection:
    """Why ``build`` refuses a configuration.

    Attributes
    ----------
    source : str
        The configuration file.
    stage : str
        The refusing stage: ``verification``, ``timing``, ``quantization`` (a number does not
        fit its format) or ``re-verification``.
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
        The floating-point gain schedules.
    cutoff : CutoffChoice or None
        The derivative's cutoff (chosen with the design when ``law.derivative_cutoff_hz`` is
        0, :func:`amb_codegen.verify.cutoff.resolve`).
    verification : Verification or None
        The verification of the floating-point gains.
    noise : dict of str to ModeNoise, or None
        The noise of the implemented loop per mode at ``noise.sensor_rms`` and
        ``noise.current_rms`` (:mod:`amb_codegen.verify.noise`).
    noise_lsb : dict of str to ModeNoise, or None
        The same for uniform noise of +-1 position ADC step and no current noise.
    timing : Timing or None
        Fault detection against the touchdown budget.
    quantized : Quantized or None
        The integer tables (None also when the gains do not quantize).
    implemented : dict of str to ModeSchedule, or None
        The gains the integer tables implement, read back from them.
    requantized : Verification or None
        The verification of ``implemented`` (only for a design whose floating-point gains pass).
    files : dict of str to bytes, or None
        The rendered C, the firmware shell and the manifest.
    costs : tuple of ModeCost, or None
        Worst-case operations and cycles per mode.
    rejections : tuple of Rejection
        Every refusal met, in pipeline order (empty: ``build`` accepts the configuration).
    """

    cfg: Config
    analysis: analysis.Analysis | None = None
    critical: dict[str, tuple[verify.Critical, ...]] | None = None
    design: design.Design | None = None
    cutoff: cutoff_choice.CutoffChoice | None = None
    verification: verify.Verification | None = None
    noise: dict[str, loop_noise.ModeNoise] | None = None
    noise_lsb: dict[str, loop_noise.ModeNoise] | None = None
    timing: touchdown.Timing | None = None
    quantized: quantize.Quantized | None = None
    implemented: dict[str, ModeSchedule] | None = None
    requantized: verify.Verification | None = None
    files: dict[str, bytes] | None = None
    costs: tuple[cycles.ModeCost, ...] | None = None
    rejections: tuple[Rejection, ...] = ()

    @property
    def rejection(self) -> Rejection | None:
        """The first refusal (what ``build`` prints), or None when accepted."""
        return self.rejections[0] if self.rejections else None

    @property
    def summary(self) -> str:
        """The text ``amb-codegen build`` prints for an accepted configuration."""
        return build_summary(self)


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


def _verification_rejection(
    cfg: Config, stage: str, ver: verify.Verification, lead: str = ""
) -> Rejection:
    bad = [m for m in ver.modes.values() if not m.passed]
    if len(bad) == 1:
        return Rejection(cfg.source, stage, lead + bad[0].summary, bad[0].details)
    details = [d for m in bad for d in (m.summary, *(f"  {x}" for x in m.details))]
    summary = "; ".join(f"{m.mode} at {verify.fmt_bands(m.bands)}" for m in bad)
    return Rejection(cfg.source, stage, f"{lead}{summary} miss their margins", tuple(details))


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


def checked_remedies(
    cfg: Config, ver: verify.Verification, an: analysis.Analysis
) -> tuple[str, ...]:
    """Design and verify the :func:`amb_codegen.remedies.candidates` of a refused ``ver``.

    In each group the candidates are tried in order until one passes, at most
    :data:`amb_codegen.remedies.MAX_TRIALS` in all. Returns the lines that say which change
    passes (the only ones printed as configuration changes) and which were tried and refused.
    """
    cands = remedies.candidates(cfg, ver, an)
    if not cands:
        return ()
    lines: list[str] = []
    tried: dict[str, list[str]] = {}
    passed: set[str] = set()
    n = 0
    for i, c in enumerate(cands):
        if c.group in passed:
            continue
        if n == remedies.MAX_TRIALS:
            rest = [x.toml for x in cands[i:] if x.group not in passed]
            lines.append(f"stopped after {n} trials; not tried: {', '.join(rest)}")
            break
        n += 1
        v2 = run(c.cfg, until="verification", remedies_=False).verification
        assert v2 is not None
        if v2.passed:
            passed.add(c.group)
            lines.append(
                f"remedy (checked: design and verification pass): {c.toml}"
                + (f" ({c.label})" if c.group.startswith("anisotropy") else "")
            )
        else:
            bad = "; ".join(
                f"{m.mode} at {verify.fmt_bands(m.bands)}, {verify.worst_text(m)}"
                for m in v2.modes.values()
                if not m.passed
            )
            tried.setdefault(c.group, []).append(f"{c.label}: {bad}")
    for group, fails in tried.items():
        lines.append(f"tried and refused ({group}): " + " | ".join(fails))
    if not passed:
        lines.append("no checked remedy: every configuration change tried is refused too")
    return tuple(lines)


def run(
    cfg: Config, *, until: str = STAGES[-1], keep_going: bool = False, remedies_: bool = True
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
    remedies_ : bool, optional
        On a refused verification, check the concrete remedies (:func:`checked_remedies`) and
        add what they found to the refusal's details.

    Returns
    -------
    Run
        The artifacts and the refusals (:attr:`Run.rejection` is the one ``build`` prints).
    """
    last = STAGES.index(until)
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
    des = design.design(cfg)
    choice = cutoff_choice.resolve(cfg)  # the cutoff every law of cfg uses from here on
    r = replace(r, design=des, cutoff=choice)
    if choice.problem:
        rej.append(Rejection(cfg.source, "design", choice.problem))
    if not go("verification"):
        return done(r)
    ver = verify.verify(cfg, des, crit)
    nz, nz_lsb = _noise(cfg, des)
    r = replace(r, verification=ver, noise=nz, noise_lsb=nz_lsb)
    if not ver.passed:
        rj = _verification_rejection(cfg, "verification", ver)
        if remedies_:
            rj = replace(rj, details=rj.details + checked_remedies(cfg, ver, an))
        rej.append(rj)
    if not go("timing"):
        return done(r)
    timing = touchdown.timing(cfg)
    r = replace(r, timing=timing)
    if not timing.ok:
        rej.append(Rejection(cfg.source, "timing", timing.text))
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
    if not go("render"):
        return done(r)
    r = replace(r, files=render.render(cfg, qz))
    if not go("costs"):
        return done(r)
    return done(replace(r, costs=tuple(cycles.mode_costs(qz))))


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
    """:func:`run` for a library user: the whole pipeline, a refusal raised.

    Raises
    ------
    DesignRejected
        A mode misses its margins (with the floating-point or the quantized gains), a number
        does not fit its fixed-point format, or detection is slower than the touchdown budget.
        (The tables' memory budget, :data:`~amb_codegen.quantize.TABLE_WORDS_MAX`, is checked
        when the configuration is loaded.)
    """
    r = run(cfg)
    if r.rejection is not None:
        raise DesignRejected(r.rejection.text)
    return r


def _abs_z(m: verify.ModeVerification) -> float:
    assert m.worst is not None  # a passing mode has gains, hence poles
    return m.worst.abs_z


def build_summary(b: Run) -> str:
    """Modes, table sizes, Q formats, memory, worst-case operations and cycles, timing."""
    cfg, qz, ver, qver, timing, costs = (
        b.cfg,
        b.quantized,
        b.verification,
        b.requantized,
        b.timing,
        b.costs,
    )
    assert qz is not None and ver is not None and qver is not None
    assert timing is not None and costs is not None and b.cutoff is not None
    lim = qz.limits
    f = lim.frac_bits
    lines = [
        f"amb-codegen {__version__}: {cfg.source} (configuration sha256 {cfg.digest[:16]})",
        verify_text.law_text(cfg, next(iter(qz.modes.values())).law, b.cutoff),
        verify_text.to_text(ver),
        *(verify_text.noise_lines(cfg, b.noise, b.noise_lsb) if b.noise and b.noise_lsb else []),
        "quantized gains re-verified: "
        + ", ".join(
            f"{n} {'PASS' if m.passed else 'FAIL'} (worst |z| {_abs_z(m):.7f})"
            for n, m in qver.modes.items()
        ),
        timing.text,
        "modes: "
        + ", ".join(
            f"{m.macro} {m.code}" + ("" if m.has_law else " (every reference 0)")
            for m in interface.MODES
        ),
    ]
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        words = 2 * len(t.sets) * t.stride
        lines.append(
            f"  {t.name:8s} {t.rows} currents x ("
            + " + ".join(f"{b.block} {t.law.width(str(b.block))}" for b in t.law.blocks)
            + f"): {len(t.sets)} sets x "
            f"{t.stride} int32 = {words} words; "
            + ", ".join(f"{x.name.split('.')[1]} Q{x.frac_bits}" for x in t.formats)
            + f"; relative gain error <= "
            f"{max(x.rel_error for x in t.formats):.1e}"
        )
    lines += [
        f"fixed point: int32 signals (pos nm, cur uA, omega mrad/s), int64 products and sums; "
        f"law and integrators in uA Q{f} (|s| <= {lim.s_max}); {len(qz.bounds)} bounds proven, "
        f"largest bounded value {max(x.value for x in qz.bounds):.3g} < 2^62",
        f"scheduler: {qz.sched.method}, {qz.sched.points} points, every {lim.divider} periods"
        + (f", {qz.sched.search_steps}-step search" if qz.sched.method == "nearest" else ""),
        f"memory: tables {qz.table_words} words (gains {qz.gain_words}, scheduler "
        f"{qz.sched.words}; budget {quantize.TABLE_WORDS_MAX}), "
        f"state {cycles.state_words(qz)} words RAM",
        "worst-case operations per amb_step (by construction) and C28x cycle estimate "
        f"(target {cycles.cycle_target(cfg.Ts)}, period {cycles.period_cycles(cfg.Ts)}):",
    ]
    for mc in costs:
        ops = ", ".join(f"{k} {mc.ops[k]}" for k in cycles.OP_CYCLES if mc.ops[k])
        lines.append(
            f"  {mc.mode:8s} {ops}: ~{mc.cycles} cycles (switch period ~{mc.switch_cycles})"
        )
    lines.append(
        "  cycle costs: " + "; ".join(f"{k} {c.cycles}" for k, c in cycles.OP_CYCLES.items())
    )
    return "\n".join(lines)
