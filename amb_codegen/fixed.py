"""The C's integer arithmetic and unit scales (the C: ``amb_fixed.h``).

The floor under the law's integer model (:mod:`amb_codegen.law.terms`), the quantizer
(:mod:`amb_codegen.quantize`, the one package that converts physical numbers to the C's
integers) and the host's harness: every integer primitive lives here. This module holds the
int32/uint16 and int64 accumulator limits, the unit scale of a gain, the primitives
(:func:`asr`, :func:`rshr`, :func:`sat`, :func:`round_half_up`, :func:`raw_limit`) that the C
helpers implement and :mod:`amb_codegen.host.intmodel` reuses, and the switchover transfer's decay
(:func:`transfer_shift`, :func:`decay`).
"""

from __future__ import annotations

import math
from fractions import Fraction

from amb_codegen.interface import CUR_PER_A, POS_PER_M

UINT16_MAX = 2**16 - 1
INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1

#: Largest fraction-bit count of a gain: a shift of up to 62 stays defined for int64.
Q_CAP = 56
#: Bound of each int64 dot product (and so of each term of the law's sum): three such terms
#: plus the rounding halves stay below 2^62, so negating the sum cannot overflow either.
ACC_TERM_MAX = 2**60
#: Bound of every int64 sum of terms (law output, switchover transfer, integrator update).
ACC_SUM_MAX = 2**62
#: Fraction bits of the interpolation weight t in [0, 1].
T_BITS = 16
#: Conversion of a gain in A/m to output counts per input count (uA per nm).
GAIN_PER_A_M = Fraction(CUR_PER_A, POS_PER_M)


# ---------------------------------------------------------------------------------------------
# Integer primitives (the C: amb_fixed.h)
# ---------------------------------------------------------------------------------------------
def asr(x: int, n: int) -> int:
    """Arithmetic right shift (floor division by 2^n), as ``amb_asr64`` on gcc and cl2000."""
    return x >> n


def rshr(x: int, n: int) -> int:
    """Right shift rounding half up: ``asr(x + 2^(n-1), n)``; ``n = 0`` is the identity."""
    return x if n == 0 else (x + (1 << (n - 1))) >> n


def sat(x: int, lim: int) -> int:
    """``x`` saturated to ``[-lim, lim]``."""
    return lim if x > lim else -lim if x < -lim else x


#: A row's sum of products, rounded into uA, is saturated at +-SUM_MAX before the int32
#: accumulator takes it (:func:`sum_sat`): the integrator and the transfer add at most
#: integrator_max + 2 current_max to it, far below the int32 headroom left above 2^30.
SUM_BITS = 30
SUM_MAX = 2**SUM_BITS - 1


def sum_sat(v: int) -> int:
    """``amb_sum``'s narrowing of the rounded sum ``v`` (int64) to int32: ``v`` saturated at
    +-SUM_MAX (the C forms it from ``v``'s high word and bits 30-31, without a branch).

    A value it moves lies beyond +-(2^30 - 1) uA, so the row's reference saturates at
    +-current_max with the same sign either way.
    """
    return sat(v, SUM_MAX)


def round_half_up(x: float | Fraction) -> int:
    """The project's one rounding to an integer (tables, scalings, the host harness): nearest,
    halves towards +inf, exact.

    For a float the fractional part ``x - floor(x)`` is exact in binary floating point, so
    no :class:`~fractions.Fraction` is needed on that (hot) path.
    """
    if isinstance(x, Fraction):
        return math.floor(x + Fraction(1, 2))
    r = math.floor(x)
    return r + 1 if x - r >= 0.5 else r


def raw_limit(value: float, per_unit: int) -> int:
    """A declared range in raw counts: ``floor(value * per_unit)``, never wider than declared."""
    return math.floor(Fraction(value) * per_unit)


def describe_raw(raw: int, per_unit: int, unit: str) -> str:
    """Physical value of ``raw`` counts (``per_unit`` counts per ``unit``), for a C comment."""
    return f"{raw / per_unit:.9g} {unit}"


#: Largest decay shift of the switchover transfer (time constant 2^15 periods).
TRANSFER_SHIFT_MAX = 15


def transfer_shift(tau: float, Ts: float) -> int:
    """Shift n whose per-period decay ``x -= x / 2^n`` has time constant nearest ``tau``.

    The decay factor is ``1 - 2^-n`` per period, a time constant of about ``Ts 2^n``; ``tau``
    at or below one period gives n = 0 (the transfer acts in the switch period only).
    """
    if tau <= Ts:
        return 0
    return min(TRANSFER_SHIFT_MAX, round(math.log2(tau / Ts)))


def decay(x: int, n: int) -> int:
    """One period of the transfer's decay: ``x - rshr(x, n)``, and exactly 0 once |x| < 2^n."""
    return 0 if -(1 << n) < x < (1 << n) else x - rshr(x, n)


#: 16-bit words of one table entry (an int32; the C28x's char is 16 bit).
WORDS_PER_ENTRY = 2
