"""The verification's verdict as the ``design --json`` document and as text."""

from __future__ import annotations

from amb_codegen import jsondoc
from amb_codegen.verify import (
    Pole,
    Verification,
    worst_text,
)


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
