"""The summary ``amb-codegen build`` prints for an accepted configuration (:class:`Run`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from amb_codegen import __version__, interface, quantize, verify
from amb_codegen.emit import cost, cycles
from amb_codegen.quantize.recovery import recovery
from amb_codegen.verify import landing, liftoff, notch, notch_ramp, period, unbalance
from amb_codegen.verify import load as static_load
from amb_codegen.verify import text as verify_text

if TYPE_CHECKING:
    from amb_codegen.pipeline import Run


def _abs_z(m: verify.ModeVerification) -> float:
    assert m.worst is not None  # a passing mode has gains, hence poles
    return m.worst.abs_z


def recovery_text(qz: quantize.Quantized) -> str:
    """The recovery's probe in one line (:mod:`amb_codegen.quantize.recovery`)."""
    rc = recovery(qz.limits, qz.Ts)
    ms = qz.Ts * 1e3
    return (
        f"recovery (AMB_CMD_CLEAR_FAULT) from a fault mode: probe {rc.probe / 1e6:g} A on the "
        f"repaired coils for {rc.probe_on * ms:g} ms (each must carry >= {rc.follow / 1e6:g} A "
        f"over its last {rc.probe_check * ms:g} ms), NORMAL {rc.probe_total * ms:g} ms after "
        f"the command, first references equal to the last ones"
    )


def protection_text(qz: quantize.Quantized) -> str:
    """The trips' thresholds and the landing in one line
    (:mod:`amb_codegen.quantize.protection`)."""
    pr, rc = qz.limits.protection, recovery(qz.limits, qz.Ts)
    unit = (1 << pr.shift) * 1e-3  # um per count
    return (
        f"trips: position beyond {unit * pr.trip_r2**0.5:.1f} um at a sensor for "
        f"{pr.trip_periods} periods, vibration (low-passed squared orbit radius, "
        f"{(1 << pr.vib_shift) * qz.Ts * 1e3:.3g} ms) above ({unit * pr.vib_r2**0.5:.1f} um)^2; "
        f"landing (AMB_CMD_LAND, a trip): ramp {rc.land_periods * qz.Ts:g} s to the rest "
        f"position, hold {rc.land_hold * qz.Ts * 1e3:g} ms, then OFF"
    )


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
    assert timing is not None and costs is not None
    assert b.load is not None and b.unbalance is not None and b.cutoff is not None
    lim = qz.limits
    f = lim.frac_bits
    lines = [
        f"amb-codegen {__version__}: {cfg.source} (configuration sha256 {cfg.digest[:16]})",
        verify_text.law_text(cfg, next(iter(qz.modes.values())).law, b.cutoff),
        verify_text.to_text(ver, b.corners),
        *(verify_text.noise_lines(cfg, b.noise, b.noise_lsb) if b.noise and b.noise_lsb else []),
        "quantized gains re-verified: "
        + ", ".join(
            f"{n} {'PASS' if m.passed else 'FAIL'} (worst |z| {_abs_z(m):.7f})"
            for n, m in qver.modes.items()
        ),
        *([b.fallback.line()] if b.fallback is not None else []),
        timing.text,
        static_load.text(b.load),
        unbalance.text(b.unbalance),
        *([notch.text(b.notch)] if b.notch is not None else []),
        *([notch_ramp.text(b.notch_ramps)] if b.notch_ramps is not None else []),
        *([liftoff.text(b.liftoff), recovery_text(qz)] if b.liftoff is not None else []),
        *([landing.text(b.landing)] if b.landing is not None else []),
        protection_text(qz),
        "modes: "
        + ", ".join(
            f"{m.macro} {m.code}" + ("" if m.has_law else " (every reference 0)")
            for m in interface.MODES
        ),
    ]
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        lines.append(
            f"  {t.name:8s} {t.rows} currents x ("
            + " + ".join(f"{b.block} {t.law.width(str(b.block))}" for b in t.law.blocks)
            + f"): {t.storage.text()} = {t.words} words; "
            + ", ".join(f"{x.name.split('.')[1]} Q{x.frac_bits}" for x in t.formats)
            + f"; relative gain error <= "
            f"{max(x.rel_error for x in t.formats):.1e}"
        )
    lines += [
        f"fixed point: int32 signals (pos nm, cur uA, omega mrad/s), int64 products and sums; "
        f"each row's P and D products summed and rounded once to uA, the law's accumulator int32 "
        f"in uA, integrators in uA Q{f} (|s| <= {lim.s_max}); {len(qz.bounds)} bounds proven, "
        f"largest bounded value {max(x.value for x in qz.bounds):.3g} < 2^62",
        f"scheduler: {qz.sched.method}, {qz.sched.points} points, every {lim.divider} periods"
        + (", index from the grid position" if qz.sched.method == "nearest" else ""),
        f"memory: tables {qz.table_words} words (gains {qz.gain_words}, scheduler "
        f"{qz.sched.words}"
        + (f", notch {qz.notch_words}" if qz.notch_words else "")
        + f"; budget {quantize.TABLE_WORDS_MAX}), "
        f"state {cycles.state_words(qz)} words RAM",
        f"control ISR {costs.isr}: an upper bound of its worst case on the C28x (counted from "
        f"the generated C and the shell, memories from F28335_amb.cmd; design target "
        f"{cycles.cycle_target(cfg.Ts)}, advisory; refused only beyond the "
        f"{cycles.period_cycles(cfg.Ts)}-cycle period less the ADC's sequence, "
        f"{period.isr_limit(cfg.Ts)}; run-time library calls: "
        f"{', '.join(costs.helpers) if costs.helpers else 'none'}):",
    ]
    target = cycles.cycle_target(cfg.Ts)
    for mc in costs.modes:
        paths = ", ".join(f"{p} {pc.cycles}" for p, pc in mc.paths.items())
        name, worst = max(mc.paths.items(), key=lambda kv: kv[1].cycles)
        top = ", ".join(f"{n} {c}" for n, c in worst.parts[:4])
        verdict = "within the target" if mc.worst <= target else f"over the {target} target"
        lines.append(
            f"  {mc.mode:8s} {mc.worst} cycles, {verdict} ({paths}); largest calls of the "
            f"{name} path, each with its callees: {top}"
        )
    lines.append("  cycle prices: " + "; ".join(f"{k} {p.cycles}" for k, p in cost.PRICES.items()))
    return "\n".join(lines)
