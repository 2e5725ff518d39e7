"""The verification's verdict as the ``design --json`` document and as text; the law's
filter, the amplifier and the noise figures ``build`` prints."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from amb_codegen import jsondoc
from amb_codegen.config import Config
from amb_codegen.law.description import ModeLaw
from amb_codegen.law.terms import FilteredDifference
from amb_codegen.verify import (
    Pole,
    Verification,
    worst_text,
)
from amb_codegen.verify.bending import BendingVerdict
from amb_codegen.verify.corners import Corner
from amb_codegen.verify.noise import ModeNoise
from amb_codegen.verify.tolerance import CornerVerification

if TYPE_CHECKING:  # the search's result, which this text formats (the search is a floor up)
    from amb_codegen.search.cutoff import CutoffChoice


def _pole(p: Pole | None) -> object:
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


def _corner(c: Corner | None) -> object:
    return None if c is None else {n: jsondoc.number(e) for n, e in c.errors}


def corners_json(cv: Mapping[str, CornerVerification]) -> dict[str, object]:
    """Per mode: the verdict at the tolerance corners, the parameters varied and the worst
    pole (smallest margin), the slowest and the least damped pole, each with its corner (the
    signed relative error of every varied parameter)."""
    return {
        n: {
            "passed": m.passed,
            "varied": {p: jsondoc.number(t) for p, t in m.varied},
            "corners": m.n_corners,
            "loops": m.n_loops,
            "worst": _pole(m.worst),
            "worst_corner": _corner(m.worst_corner),
            "slowest": _pole(m.slowest),
            "slowest_corner": _corner(m.slowest_corner),
            "least_damped": _pole(m.least_damped),
            "least_damped_corner": _corner(m.least_corner),
            "failing_bands_rad_s": [[jsondoc.number(x) for x in b] for b in m.bands],
            "message": m.message,
            **_bending(m.bending),
        }
        for n, m in cv.items()
    }


def _bending(verdicts: tuple[BendingVerdict, ...]) -> dict[str, object]:
    """``{"bending": [...]}``: each bending mode's least closed-loop damping, where, and its
    failing speeds; nothing for a rigid rotor (its document is the rigid tool's)."""
    if not verdicts:
        return {}
    return {
        "bending": [
            {
                "frequency_hz": jsondoc.number(b.frequency_hz),
                "passed": b.passed,
                "damping": jsondoc.number(b.damping),
                "damping_min": jsondoc.number(b.minimum),
                "speed_rad_s": jsondoc.number(b.speed_rad_s),
                "delay": b.delay,
                "pole_hz": jsondoc.number(b.pole_hz),
                "corner": b.corner,
                "failing_bands_rad_s": [[jsondoc.number(x) for x in r] for r in b.bands],
            }
            for b in verdicts
        ]
    }


def to_json(
    ver: Verification, corners: Mapping[str, CornerVerification] | None = None
) -> dict[str, object]:
    """Per-mode verdict, worst |z| with its decay rate, and the least damped pole; with
    ``corners``, the verdict at the tolerance corners under ``"tolerance"`` and ``passed``
    only when both pass.

    A non-finite number (the infinite decay rate of a deadbeat pole) is ``null``.
    """
    pole = _pole
    out: dict[str, object] = {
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
                **_bending(m.bending),
            }
            for n, m in ver.modes.items()
        },
    }
    if corners is not None:
        out["passed"] = ver.passed and all(m.passed for m in corners.values())
        out["tolerance"] = corners_json(corners)
    return out


def to_text(ver: Verification, corners: Mapping[str, CornerVerification] | None = None) -> str:
    """Human-readable verdict: one block per mode, then the tolerance corners (if given)."""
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
        lines += [f"           {b.text}" for b in m.bending]  # none for a rigid rotor
        if m.summary:  # the details (cause, remedy) follow the error line of the refusal
            lines.append(f"           {m.summary}")
    if corners:
        lines += corners_text(corners)
    return "\n".join(lines)


def corners_text(corners: Mapping[str, CornerVerification]) -> list[str]:
    """The tolerance corners' verdict: per mode, the worst pole and its corner."""
    lines = [
        "tolerance corners (nominal and every corner of the parameter box, same grid, gain "
        "sets and delays):"
    ]
    for name, m in corners.items():
        verdict = "PASS" if m.passed else "FAIL"
        varied = ", ".join(f"{p} +-{100 * t:.3g} %" for p, t in m.varied) or "none"
        lines.append(f"  {name:8s} {verdict}  {m.n_corners} points ({varied}), {m.n_loops} loops")
        for what, p, c in (
            ("worst (smallest margin)", m.worst, m.worst_corner),
            ("slowest", m.slowest, m.slowest_corner),
            ("least damped", m.least_damped, m.least_corner),
        ):
            repeated = what.startswith("worst") and p in (m.slowest, m.least_damped)
            if p is not None and c is not None and not repeated:
                lines.append(
                    f"           {what}: |z| = {p.abs_z:.7f} at {p.speed_rad_s:.1f} rad/s "
                    f"(decay {p.decay_rate:.3g} 1/s, zeta = {p.damping:.3f}) with {c.label}"
                )
        if m.summary:
            lines.append(f"           {m.summary}")
    return lines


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
        f"{n.sensor_rms * 1e6:g} um + {n.current_rms * 1e3:g} mA rms (target "
        f"{n.reference_rms_max:g} A, noise.reference_rms_max) and at +-1 ADC step uniform; "
        "worst rotor rms at a sensor"
    ]
    for name, m in noise.items():
        over = m.speeds[m.ref.max(axis=1) > n.reference_rms_max]
        where = (
            f" (over the {n.reference_rms_max:g} A target between {over.min():.0f} and "
            f"{over.max():.0f} rad/s)"
            if over.size
            else ""
        )
        lines.append(
            f"  {name:8s} {m.worst_ref:.3f} A, {noise_lsb[name].worst_ref:.3f} A; "
            f"{m.worst_pos * 1e6:.2f} um{where}"
        )
    return lines
