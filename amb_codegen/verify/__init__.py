"""Verification stage: the loop *as implemented*, closed on a speed grid finer than the table.

For each mode, each speed of the fine grid (both ends, plus every speed where the analysis
found reachability lost) and each gain set the scheduler can have in force there
(:mod:`amb_codegen.law.scheduler`), the discrete plant at that speed (with the amplifiers' lag,
:func:`amb_codegen.model.loop_plant`) is closed with the firmware's control law: the derivative
on low-passed differences, integrators that integrate after the gain, and a
computation delay of 0 and of ``verify.delay_periods`` periods (the host harness applies the
references in the same period, the F28335 at the next PWM period). Every eigenvalue must decay at
least at ``decay_rate_min`` and every oscillatory one be damped at least ``damping_min``.

The stage's verdict on the fine grid is :mod:`.margins`; the loops it closes are :mod:`.loops`'
(shared with the report); this package hands their names on.
"""

from __future__ import annotations

from amb_codegen.verify.loops import (
    Loops,
    loop_matrices,
    loop_poles,
    mode_loops,
)
from amb_codegen.verify.margins import (
    DEADBEAT,
    REAL_POLE,
    Critical,
    ModeVerification,
    Pole,
    Verification,
    alternating,
    bands,
    fmt_bands,
    generic_remedy,
    pole_metrics,
    pole_text,
    verify,
    verify_mode,
    worst_text,
)

__all__ = [
    "DEADBEAT",
    "REAL_POLE",
    "Critical",
    "Loops",
    "ModeVerification",
    "Pole",
    "Verification",
    "alternating",
    "bands",
    "fmt_bands",
    "generic_remedy",
    "loop_matrices",
    "loop_poles",
    "mode_loops",
    "pole_metrics",
    "pole_text",
    "verify",
    "verify_mode",
    "worst_text",
]
