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

from amb_codegen.interface import POS_PER_M
from amb_codegen.law.term import Term
from amb_codegen.law.terms import Difference, FilteredDifference
from amb_codegen.quantize.arith import INT32_MAX, raw_limit, round_half_up

#: Fraction bits of the coefficient ``a``: a resolution of 1.5e-5, so the implemented cutoff
#: is within 0.01 % of the requested one down to 3 Hz at 10 kHz.
COEF_BITS = 16
#: Fraction bits of the filtered difference ``f`` [nm] at most. Its rounding, half a count a
#: period, the filter keeps at most ``1 / (2 a)`` of: 0.16 nm at a 20 Hz cutoff, far below an
#: ADC step (244 nm). More bits cost the D block as many bits of its format: its dot product's
#: bound (the l1 norm of a row times ``2 pos_max 2^q``) sets it, so each bit of ``f`` is one
#: bit less of the gains' resolution per nm; with 8 the D block keeps the precision it has on
#: the raw difference at the default gains.
STATE_FRAC_BITS = 8


def filter_frac_bits(pos_max: int) -> int:
    """Fraction bits of the filtered difference ``f`` [nm]: :data:`STATE_FRAC_BITS`, fewer if
    the error ``dy 2^q - f``, up to ``4 pos_max 2^q`` in magnitude, would not fit an int32."""
    return max(0, min(STATE_FRAC_BITS, math.floor(math.log2(INT32_MAX / (4 * pos_max)))))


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
