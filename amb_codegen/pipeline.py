"""Wiring of the stages: config -> analysis -> design -> verification (-> C, see ``build``).

Pure functions only; the CLI calls these and writes files.
"""

from __future__ import annotations

from dataclasses import dataclass

from amb_codegen import __version__, analysis, design, quantize, verify
from amb_codegen.config import Config
from amb_codegen.emit import render
from amb_codegen.errors import DesignRejected
from amb_codegen.law import cycles
from amb_codegen.quantize import TABLE_WORDS_MAX as TABLE_WORDS_MAX  # owner: quantize.memory
from amb_codegen.verify import touchdown


@dataclass(frozen=True)
class DesignRun:
    """Artifacts of the design half of the pipeline."""

    cfg: Config
    analysis: analysis.Analysis
    design: design.Design
    verification: verify.Verification


def critical_speeds(an: analysis.Analysis) -> dict[str, tuple[verify.Critical, ...]]:
    """The speeds where the analysis found reachability lost, with cause and remedy."""
    out: dict[str, tuple[verify.Critical, ...]] = {}
    for name, ma in an.modes.items():
        out[name] = tuple(
            verify.Critical(
                speed_rad_s=u.speed_rad_s,
                mode_rad_s=u.mode_rad_s,
                explanation=(
                    f"cause: reachability is lost at {u.speed_rad_s:.2f} rad/s (a mode at "
                    f"{u.mode_rad_s:.2f} rad/s): {u.cause}; remedy: {u.remedy}"
                ),
            )
            for u in ma.unreachable
        )
    return out


def run_design(cfg: Config) -> DesignRun:
    """Analyze, design and verify ``cfg``; never raises on a rejected design."""
    an = analysis.analyze(cfg)
    des = design.design(cfg)
    ver = verify.verify(cfg, des, critical_speeds(an))
    return DesignRun(cfg=cfg, analysis=an, design=des, verification=ver)


# ---------------------------------------------------------------------------------------------
# Build: design -> quantize -> re-verify -> timing -> render
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BuildRun:
    """Artifacts of ``build``: the design, its quantized form and verdicts, the output files."""

    run: DesignRun
    quantized: quantize.Quantized
    verification: verify.Verification
    timing: touchdown.Timing
    costs: tuple[cycles.ModeCost, ...]
    files: dict[str, bytes]

    @property
    def summary(self) -> str:
        """The text ``amb-codegen build`` prints."""
        return build_summary(self)


def _rejected(cfg: Config, why: str) -> DesignRejected:
    return DesignRejected(f"{cfg.source}: design rejected: {why}")


def verify_quantized(run: DesignRun, qz: quantize.Quantized) -> verify.Verification:
    """Verify the gains the integer tables implement (read back from them) like the design."""
    crit = critical_speeds(run.analysis)
    modes = {
        name: verify.verify_mode(
            run.cfg, quantize.dequantize(qz.modes[name], ms), crit.get(name, ())
        )
        for name, ms in run.design.modes.items()
    }
    v = run.verification
    return verify.Verification(modes, v.decay_rate_min, v.damping_min, v.delays)


def build(cfg: Config) -> BuildRun:
    """Design, verify, quantize, re-verify, check the fault timing and render ``cfg``.

    Raises
    ------
    DesignRejected
        A mode misses its margins (with the floating-point or the quantized gains), a number
        does not fit its fixed-point format, or detection is slower than the touchdown budget.
        (The tables' memory budget, :data:`~amb_codegen.quantize.TABLE_WORDS_MAX`, is checked
        when the configuration is loaded.)
    """
    run = run_design(cfg)
    if not run.verification.passed:
        raise _rejected(
            cfg, "; ".join(m.message for m in run.verification.modes.values() if not m.passed)
        )
    timing = touchdown.timing(cfg)
    if not timing.ok:
        raise _rejected(cfg, timing.text)
    try:
        qz = quantize.quantize(cfg, run.design)
    except DesignRejected as exc:
        raise _rejected(cfg, str(exc)) from None
    qver = verify_quantized(run, qz)
    if not qver.passed:
        raise _rejected(
            cfg,
            "with the quantized gains: "
            + "; ".join(m.message for m in qver.modes.values() if not m.passed),
        )
    files = render.render(cfg, qz)
    return BuildRun(run, qz, qver, timing, tuple(cycles.mode_costs(qz)), files)


def build_summary(b: BuildRun) -> str:
    """Modes, table sizes, Q formats, memory, worst-case operations and cycles, timing."""
    cfg, qz = b.run.cfg, b.quantized
    lim = qz.limits
    f = lim.frac_bits
    lines = [
        f"amb-codegen {__version__}: {cfg.source} (configuration sha256 {cfg.digest[:16]})",
        verify.to_text(b.run.verification),
        "quantized gains re-verified: "
        + ", ".join(
            f"{n} {'PASS' if m.passed else 'FAIL'} (worst |z| {m.worst.abs_z:.7f})"
            for n, m in b.verification.modes.items()
        ),
        b.timing.text,
        "modes: NORMAL 0, FAULT_A 1, FAULT_B 2, OFF 3 (every reference 0)",
    ]
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        words = 2 * len(t.sets) * t.stride
        lines.append(
            f"  {t.name:8s} {t.rows} currents x (P 4 + D 4 + I {t.n_int}): {len(t.sets)} sets x "
            f"{t.stride} int32 = {words} words; "
            + ", ".join(f"{x.name.split('.')[1]} Q{x.frac_bits}" for x in (t.p, t.d, t.i))
            + f"; relative gain error <= "
            f"{max(x.rel_error for x in (t.p, t.d, t.i)):.1e}"
        )
    lines += [
        f"fixed point: int32 signals (pos nm, cur uA, omega mrad/s), int64 products and sums; "
        f"law and integrators in uA Q{f} (|s| <= {lim.s_max}); {len(qz.bounds)} bounds proven, "
        f"largest bounded value {max(x.value for x in qz.bounds):.3g} < 2^62",
        f"scheduler: {qz.sched.method}, {qz.sched.points} points, every {lim.divider} periods"
        + (f", {qz.sched.search_steps}-step search" if qz.sched.method == "nearest" else ""),
        f"memory: tables {qz.table_words} words (gains {qz.gain_words}, scheduler "
        f"{qz.sched.words}; budget {TABLE_WORDS_MAX}), state {cycles.state_words(qz)} words RAM",
        "worst-case operations per amb_step (by construction) and C28x cycle estimate "
        f"(target {cycles.CYCLE_TARGET}, period {cycles.CYCLES_PER_PERIOD_10KHZ}):",
    ]
    for mc in b.costs:
        ops = ", ".join(f"{k} {mc.ops[k]}" for k in cycles.OP_CYCLES if mc.ops[k])
        lines.append(
            f"  {mc.mode:8s} {ops}: ~{mc.cycles} cycles (switch period ~{mc.switch_cycles})"
        )
    lines.append(
        "  cycle costs: " + "; ".join(f"{k} {c.cycles}" for k, c in cycles.OP_CYCLES.items())
    )
    return "\n".join(lines)
