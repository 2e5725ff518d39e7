"""The derivative's low-pass in fixed point: its coefficient and its state's format.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. The law's
derivative (:class:`amb_codegen.law.terms.FilteredDifference`) filters each sensor's backward
difference with ``f_k = f_k-1 + a (dy_k - f_k-1)``, ``a = 1 - exp(-2 pi f_c Ts)`` (the ZOH
equivalent of a first-order low-pass of cutoff ``f_c``). This module rounds ``a`` to
:data:`COEF_BITS` fraction bits and chooses the fraction bits of ``f`` so that the filter's
error ``dy 2^frac - f`` fits an int32.
"""

from __future__ import annotations

import math
from dataclasses import replace

from amb_codegen.config import Config
from amb_codegen.fixed import INT32_MAX, raw_limit, round_half_up
from amb_codegen.interface import POS_PER_M, Mode
from amb_codegen.law.description import ModeLaw, describe
from amb_codegen.law.term import Term
from amb_codegen.law.terms import Difference, FilteredDifference
from amb_codegen.quantize.bending import configured_term

#: Fraction bits of the coefficient ``a``: a resolution of 1.5e-5, so the implemented cutoff
#: is within 0.01 % of the requested one down to 3 Hz at 10 kHz.
COEF_BITS = 16


def filter_frac_bits(pos_max: int) -> int:
    """Most fraction bits of the filtered difference ``f`` [nm]: the error ``dy 2^q - f``, up
    to ``4 pos_max 2^q + 1`` in magnitude, must fit an int32 (10 for the +-500 um default).

    The state's truncation, under a count a period, is what the filter adds to the law's
    error: the filter keeps up to ``1 / a`` counts of it, which ``D / Ts`` turns into current
    (at most 10 uA per sensor at the default's 368 Hz with 10 bits). It outweighs what the bits cost
    the D block, whose dot product's bound (the row's l1 norm times ``2 pos_max 2^q``) takes
    a fraction bit of its format for each bit of ``f`` beyond the entries' int32 range.
    """
    return max(0, math.floor(math.log2((INT32_MAX - 1) / (4 * pos_max))))


def derivative_term(cutoff_hz: float, Ts: float, sensor_range: float) -> Term:
    """The derivative term for ``cutoff_hz``: the filtered difference with its quantized
    coefficient, or the raw backward difference at or beyond the Nyquist frequency (where
    the coefficient rounds to 1)."""
    coef = round_half_up((1.0 - math.exp(-2.0 * math.pi * cutoff_hz * Ts)) * 2**COEF_BITS)
    coef = max(1, coef)
    if cutoff_hz * Ts >= 0.5 or coef >= 1 << COEF_BITS:
        return Difference()
    frac = filter_frac_bits(raw_limit(sensor_range, POS_PER_M))
    return FilteredDifference(coef=coef, coef_bits=COEF_BITS, frac_bits=frac)


def with_cutoff(cfg: Config, cutoff_hz: float) -> Config:
    """``cfg`` with ``law.derivative_cutoff_hz`` set (a cutoff resolved: pinned)."""
    return replace(cfg, law=replace(cfg.law, derivative_cutoff_hz=cutoff_hz))


def configured(cfg: Config, mode: Mode) -> ModeLaw:
    """The firmware's law of ``mode`` for ``cfg``: the derivative low-passed at
    ``law.derivative_cutoff_hz`` (:func:`derivative_term`), behind the bending filter when
    ``bending_filter.enabled`` (:func:`amb_codegen.quantize.bending.configured_term`).

    A description, with no search in it: a cutoff of 0 ("the tool chooses") must have been
    resolved before (:func:`amb_codegen.search.cutoff.pinned`, as the pipeline does once).

    Raises
    ------
    ValueError
        ``cfg``'s cutoff is 0: not resolved.
    """
    fc = cfg.law.derivative_cutoff_hz
    if fc == 0.0:
        raise ValueError(
            f"{cfg.source}: law.derivative_cutoff_hz = 0 is not resolved; "
            "pin the chosen cutoff first (amb_codegen.search.cutoff.pinned)"
        )
    return describe(
        mode,
        derivative=derivative_term(fc, cfg.Ts, cfg.limits.sensor_range),
        prefilter=configured_term(cfg),  # the bending filter ([bending_filter]), if enabled
    )
