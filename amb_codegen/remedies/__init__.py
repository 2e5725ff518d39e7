"""Remedies of a refused configuration: the candidate changes (:mod:`.changes`) and their
checked trials (:mod:`.checked`), a floor above the pipeline whose runs they are."""

from __future__ import annotations

from amb_codegen.remedies.changes import (
    ANISOTROPY_STEPS,
    MAX_TRIALS,
    Candidate,
    candidates,
    tolerance_candidates,
)
from amb_codegen.remedies.checked import (
    advise,
    build,
    checked_period,
    checked_remedies,
    run,
    tolerance_advice,
)

__all__ = [
    "ANISOTROPY_STEPS",
    "MAX_TRIALS",
    "Candidate",
    "advise",
    "build",
    "candidates",
    "checked_period",
    "checked_remedies",
    "run",
    "tolerance_advice",
    "tolerance_candidates",
]
