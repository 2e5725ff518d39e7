"""The verification's verdict as the ``design --json`` document and as text; the law's
filter, the amplifier and the noise figures ``build`` prints."""

from __future__ import annotations

from collections.abc import Mapping

from amb_codegen import jsondoc
from amb_codegen.config import Config
from amb_codegen.law.description import ModeLaw
from amb_codegen.law.terms import FilteredDifference
from amb_codegen.verify import (
    Pole,
    Verification,
    worst_text,
)
from amb_codegen.verify.cutoff import CutoffChoice
from amb_codegen.verify.noise import ModeNoise


def to_json(ver: Verification) -> dict[str, object]:
    """Per-mode verdict, worst |z| with its decay rate, and the least damped pole.

    A non-finite number (the infinite decay rate of a deadbeat pole) is ``null``.
    """

    def pole(p: Pole | None) -> object:
        if p is None:
            return None
        return {
            "speed_rad_s": jsondoc.number(round(p.speed_rad_s, 3)),
            "delay": p.delay,
            "abs_z": jsondoc.number(p.abs_z),
            "decay_rate": jsondoc.number(p.decay_rate),
            "damping": jsondoc.number(p.damping),
            "freq_rad_s": jsondoc.number(p.freq_rad_s),
        }

    return {
        "passed": ver.passed,
        "decay_rate_min": jsondoc.number(ver.decay_rate_min),
        "damping_min": jsondoc.number(ver.damping_min),
        "delays": list(ver.delays),
        "modes": {
            n: {
                "passed": m.passed,
                "speeds": m.n_speeds,
                "loops": m.n_loops,
                "worst": pole(m.worst),
                "least_damped": pole(m.least_damped),
                "failing_bands_rad_s": [[jsondoc.number(x) for x in b] for b in m.bands],
                "no_lqr_bands_rad_s": [[jsondoc.number(x) for x in b] for b in m.no_lqr],
                "message": m.message,
            }
            for n, m in ver.modes.items()
        },
    }


def to_text(ver: Verification) -> str:
    """Human-readable verdict: one block per mode."""
    lines = [
        f"verification (implemented loop, delays {', '.join(map(str, ver.delays))} periods; "
        f"decay >= {ver.decay_rate_min:g} 1/s, damping >= {ver.damping_min:g}):"
    ]
    for name, m in ver.modes.items():
        verdict = "PASS" if m.passed else "FAIL"
        lines.append(
            f"  {name:8s} {verdict}  {m.n_speeds} speeds, {m.n_loops} loops; {worst_text(m)}"
        )
        if m.least_damped is not None:
            p = m.least_damped
            lines.append(
                f"           least damped: zeta = {p.damping:.3f} at {p.speed_rad_s:.1f} rad/s "
                f"({p.freq_rad_s:.1f} rad/s)"
            )
        if m.summary:  # the details (cause, remedy) follow the error line of the refusal
            lines.append(f"           {m.summary}")
    return "\n".join(lines)


def law_text(cfg: Config, law: ModeLaw, choice: CutoffChoice) -> str:
    """The derivative's filter in force and the amplifier in the verified loop, one line."""
    term = next(t for t in law.terms if t.block == "D")
    how = "chosen for the noise target" if choice.chosen else "law.derivative_cutoff_hz"
    amp = cfg.amplifier.bandwidth_hz
    if isinstance(term, FilteredDifference):
        fc = term.cutoff_hz(cfg.Ts)
        d = f"derivative low-passed at {fc:.1f} Hz ({how}; a = {term.alpha:.6f})"
    else:
        d = f"derivative as the raw backward difference ({how})"
    ampl = f"amplifier lag {amp:g} Hz per coil" if amp > 0.0 else "ideal amplifier"
    return f"law: {d}; {ampl} in the verified loop"


def noise_lines(
    cfg: Config, noise: Mapping[str, ModeNoise], noise_lsb: Mapping[str, ModeNoise]
) -> list[str]:
    """The worst reference and position noise per mode, at the configured noise and at +-1
    ADC step."""
    n = cfg.noise
    lines = [
        f"noise (exact, delay {cfg.verify.delay_periods}): worst reference rms at "
        f"{n.sensor_rms * 1e6:g} um + {n.current_rms * 1e3:g} mA rms (max "
        f"{n.reference_rms_max:g} A) and at +-1 ADC step uniform; worst rotor rms at a sensor"
    ]
    for name, m in noise.items():
        lines.append(
            f"  {name:8s} {m.worst_ref:.3f} A, {noise_lsb[name].worst_ref:.3f} A; "
            f"{m.worst_pos * 1e6:.2f} um"
        )
    return lines
