"""Const-table memory: the bound of the 16-bit words of all tables from the configuration.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. Before the
design, the size of the tables is bounded by the configuration alone (points, scheduler
method) and the modes' law (:func:`amb_codegen.law.description.describe`: the gain set's
layout): :func:`table_words` counts every entry at every table speed and is checked against
:data:`TABLE_WORDS_MAX` when the configuration is loaded. The stored tables hold only what
varies (:mod:`amb_codegen.quantize.storage`) and are never larger
(:attr:`amb_codegen.quantize.Quantized.table_words`).
"""

from __future__ import annotations

from amb_codegen.fixed import WORDS_PER_ENTRY
from amb_codegen.interface import LAW_MODES
from amb_codegen.law.description import describe
from amb_codegen.quantize.thresholds import THRESHOLD_ARRAYS

#: Budget of the const tables in 16-bit words: one 8K-word block of flash, or the two SARAM
#: blocks L0-L1 of the F28335 (SPRS439, memory map).
TABLE_WORDS_MAX = 8192


def table_words(points: int, method: str) -> int:
    """Most 16-bit words of every const table (gain sets of all modes, every entry at every
    table speed; scheduler thresholds).

    Parameters
    ----------
    points : int
        Table speeds (``schedule.points``).
    method : str
        ``schedule.method``.
    """
    per_point = sum(describe(m).stride for m in LAW_MODES.values())
    sched = len(THRESHOLD_ARRAYS) if method == "nearest" else 0  # interpolate: no table
    return WORDS_PER_ENTRY * points * (per_point + sched)


def points_max(method: str) -> int:
    """Most table speeds whose tables fit :data:`TABLE_WORDS_MAX` with ``method``."""
    return TABLE_WORDS_MAX // table_words(1, method)
