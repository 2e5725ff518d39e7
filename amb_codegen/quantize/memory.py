"""Const-table memory: the bound of the 16-bit words of all tables from the configuration.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. Before the
design, the size of the tables is bounded by the configuration alone (points, scheduler
method) and the modes' law (:func:`amb_codegen.law.description.describe`: the gain set's
layout): :func:`table_words` counts every entry at every table speed and is checked against
:data:`TABLE_WORDS_MAX` when the configuration is loaded. The stored tables hold only what
varies (:mod:`amb_codegen.quantize.storage`) and are never larger
(:attr:`amb_codegen.quantize.Quantized.table_words`).

The notch's gain table (``amb_nf_t``, with ``unbalance_rejection.enabled``) does not depend on
the design's values: :func:`notch_words` is its exact size from the configuration (a zero row
and every table point :func:`amb_codegen.law.notch.table_points` tabulates, 4 x 4 complex
int32 per mode). With it the uncompressed bound no longer fits the budget on the default
(5824 + 4992 words), so with the notch the configuration is refused when the part known
before the design (the notch's table and the scheduler's thresholds, :func:`least_words`)
does not fit, and the build refuses the built tables beyond the budget (:func:`refusal`).
"""

from __future__ import annotations

from amb_codegen.config import Config
from amb_codegen.design import table_speeds
from amb_codegen.fixed import WORDS_PER_ENTRY
from amb_codegen.interface import LAW_MODES
from amb_codegen.law.description import describe
from amb_codegen.law.notch import table_points
from amb_codegen.quantize.notch_term import ROW
from amb_codegen.quantize.thresholds import THRESHOLD_ARRAYS

#: Budget of the const tables in 16-bit words: one 8K-word block of flash, or the two SARAM
#: blocks L0-L1 of the F28335 (SPRS439, memory map).
TABLE_WORDS_MAX = 8192
#: The keys that set the notch's table, named by a refusal of the tables' memory.
NOTCH_KEYS = "schedule.points and unbalance_rejection.enabled"


def sched_words(points: int, method: str) -> int:
    """16-bit words of the scheduler's threshold tables (``"nearest"``; none to interpolate)."""
    return WORDS_PER_ENTRY * points * (len(THRESHOLD_ARRAYS) if method == "nearest" else 0)


def table_words(points: int, method: str) -> int:
    """Most 16-bit words of the gain tables and the scheduler's thresholds (gain sets of all
    modes, every entry at every table speed).

    Parameters
    ----------
    points : int
        Table speeds (``schedule.points``).
    method : str
        ``schedule.method``.
    """
    per_point = sum(describe(m).stride for m in LAW_MODES.values())
    return WORDS_PER_ENTRY * points * per_point + sched_words(points, method)


def points_max(method: str) -> int:
    """Most table speeds whose tables fit :data:`TABLE_WORDS_MAX` with ``method``."""
    return TABLE_WORDS_MAX // table_words(1, method)


def notch_rows(cfg: Config) -> int:
    """Rows of the notch's table per law mode: a zero row and the table points whose gains are
    tabulated (0 without the notch)."""
    r = cfg.unbalance_rejection
    if not r.enabled:
        return 0
    return 1 + int(table_points(table_speeds(cfg), r.band, r.fade).sum())


def notch_words(cfg: Config) -> int:
    """16-bit words of the notch's table ``amb_nf_t``: every law mode's rows of
    :data:`~amb_codegen.quantize.notch_term.ROW` int32 (0 without the notch)."""
    return WORDS_PER_ENTRY * len(LAW_MODES) * notch_rows(cfg) * ROW


def least_words(cfg: Config) -> int:
    """The tables' words known before the design: the notch's table and the thresholds (the
    gain tables, compressed by the design, add to it)."""
    return notch_words(cfg) + sched_words(cfg.schedule.points, cfg.schedule.method)


def refusal(cfg: Config, words: int, gains: int) -> str | None:
    """One line if the built tables (``words`` in all, ``gains`` of them the gain tables) exceed
    :data:`TABLE_WORDS_MAX` (None: they fit)."""
    if words <= TABLE_WORDS_MAX:
        return None
    return (
        f"schedule.points: the const tables need {words} 16-bit words (gains {gains}, the "
        f"notch's {notch_words(cfg)}, thresholds "
        f"{sched_words(cfg.schedule.points, cfg.schedule.method)}), more than the "
        f"{TABLE_WORDS_MAX} budget; the keys that set it: {NOTCH_KEYS}"
    )
