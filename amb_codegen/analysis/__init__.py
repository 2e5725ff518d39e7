"""Analysis stage: reachability and observability of every mode over the speed range.

Implements the 2020 paper's Sections IV-V (eqs. 16-35) numerically, so that anisotropic
bearings and any geometry are covered, and cross-checks the closed forms where they apply:

* eq. (20): the standstill conditions ``a = b``, ``a = -I_e/(b m)`` (fault_A; the mirror
  ``b = -I_e/(a m)`` for fault_B) and ``c = d``;
* eq. (29): the speed ``Omega_uc`` at which an underactuated rotor with an *isotropic* dead
  bearing loses reachability, real only while the working bearing lies between the centre of
  gravity (COG) and the dead bearing;
* eq. (34): the frequency of the unreachable mode, set by the dead bearing's negative stiffness;
* eq. (35): the unreachable mode is a circular whirl whose node lies at the working bearing.

Modules
-------
``results``
    The frozen result dataclasses (:class:`Analysis`, :class:`ModeAnalysis`, ...).
``pbh``
    The scaled Popov-Belevitch-Hautus margins, the speed scan and its refinement.
``physics``
    Eq. (20) at standstill, the closed forms of eqs. (29)/(34), the mode node (eq. 35), the
    remedy trials and the cause and remedy texts.
``core``
    :func:`analyze`, which puts them together.
``report``
    :func:`to_json` and :func:`to_text`.
"""

from __future__ import annotations

from amb_codegen.analysis.core import MAX_TRIAL_ENTRIES, analyze
from amb_codegen.analysis.pbh import (
    DIP_FACTOR,
    MAX_CANDIDATES,
    MERGE_RAD_S,
    REFINE_FRACTION,
    SUSPECT_LEVEL,
    ZERO_EIG,
)
from amb_codegen.analysis.physics import (
    ANISOTROPY_STEP,
    COG_GRID_POINTS,
    EQ20_RTOL,
    NODE_RTOL,
    REMEDY_GRID_POINTS,
    REMEDY_WINDOW,
    kx_step,
)
from amb_codegen.analysis.results import (
    GRID_POINTS,
    RANK_TOL,
    Analysis,
    ClosedForm,
    Margin,
    ModeAnalysis,
    RemedyTrial,
    StandstillConditions,
    Unreachable,
)
from amb_codegen.analysis.text import to_json, to_text

__all__ = [
    "ANISOTROPY_STEP",
    "COG_GRID_POINTS",
    "DIP_FACTOR",
    "EQ20_RTOL",
    "GRID_POINTS",
    "MAX_CANDIDATES",
    "MAX_TRIAL_ENTRIES",
    "MERGE_RAD_S",
    "NODE_RTOL",
    "RANK_TOL",
    "REFINE_FRACTION",
    "REMEDY_GRID_POINTS",
    "REMEDY_WINDOW",
    "SUSPECT_LEVEL",
    "ZERO_EIG",
    "Analysis",
    "ClosedForm",
    "Margin",
    "ModeAnalysis",
    "RemedyTrial",
    "StandstillConditions",
    "Unreachable",
    "analyze",
    "kx_step",
    "to_json",
    "to_text",
]
