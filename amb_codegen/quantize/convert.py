"""The board's integer conversions: affine maps from ADC codes and references, and their
exact 32-bit forms.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. An
:class:`Affine` is ``round(x * slope + intercept)`` per channel in int64 (:func:`affine`); where
one exists, :func:`exact32` / :func:`affine32` find the 32-bit form equal to it on every 12-bit
ADC code (:class:`Affine32`) and :func:`ref32` the reference PWM's form with one 32x32 product
(:class:`Ref32`). :func:`amb_codegen.quantize.board.board` builds the shell's maps with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from amb_codegen.fixed import ACC_SUM_MAX, INT32_MAX, asr, round_half_up

__all__ = [
    "ADC_CODES",
    "Affine",
    "Affine32",
    "Ref32",
    "affine",
    "affine32",
    "affine_max",
    "exact32",
    "ref32",
]

#: Codes of the 12-bit ADC.
ADC_CODES = 4096


@dataclass(frozen=True)
class Affine:
    """``y = (x * gain[k] + offset[k]) >> shift`` (floor) per channel ``k``, in int64.

    The integer form of ``y = round(x * slope[k] + intercept[k])`` for integer ``x`` with
    ``|x| <= x_max``; ``shift`` is chosen for the most precision with ``|gain| < 2^30``.
    """

    gain: tuple[int, ...]
    offset: tuple[int, ...]
    shift: int

    def apply(self, k: int, x: int) -> int:
        """Channel ``k`` of ``x``, as the C computes it."""
        return asr(x * self.gain[k] + self.offset[k], self.shift)


@dataclass(frozen=True)
class Affine32:
    """``y = (x * gain[k] + offset[k]) >> shift[k]`` (floor) per channel ``k``, all in int32.

    The exact 32-bit form of an ADC channel's :class:`Affine` (:func:`exact32`): equal to it
    for every 12-bit code, and no intermediate of the C expression leaves int32.
    """

    gain: tuple[int, ...]
    offset: tuple[int, ...]
    shift: tuple[int, ...]

    def apply(self, k: int, x: int) -> int:
        """Channel ``k`` of ``x``, as the C computes it."""
        return asr(x * self.gain[k] + self.offset[k], self.shift[k])


@dataclass(frozen=True)
class Ref32:
    """``c = (((i * gain) >> 32) + add) >> shift``: the reference conversion with one 32x32
    product whose high word is the result (QMPYL, SPRU430) and 32-bit arithmetic after it,
    before the clamp to ``[0, TBPRD]`` (:func:`ref32`)."""

    gain: int
    add: int
    shift: int

    def apply(self, i: int) -> int:
        """The compare count before the clamp, as the C computes it."""
        return asr(asr(i * self.gain, 32) + self.add, self.shift)


def affine(
    slope: tuple[float, ...], intercept: tuple[float, ...], x_max: int, shift_max: int = 40
) -> Affine:
    """:class:`Affine` form of ``round(x * slope + intercept)`` with |gain| < 2^30."""
    peak = max(abs(Fraction(v)) for v in slope)
    shift = shift_max
    while shift > 0 and round_half_up(peak * 2**shift) >= 2**30:
        shift -= 1
    gain = tuple(round_half_up(Fraction(v) * 2**shift) for v in slope)
    offset = tuple(round_half_up((Fraction(b) + Fraction(1, 2)) * 2**shift) for b in intercept)
    # |x * gain + offset| < 2^62 and the result fits int32 (checked by the caller's bounds)
    assert all(abs(x_max * g) + abs(o) < ACC_SUM_MAX for g, o in zip(gain, offset, strict=True))
    return Affine(gain, offset, shift)


def exact32(a: Affine, k: int) -> tuple[int, int, int] | None:
    """The exact 32-bit form ``(gain, offset, shift)`` of channel ``k`` of ``a`` on 12-bit codes.

    Returns ``(g, o, s)`` with ``(x * g + o) >> s == a.apply(k, x)`` for every code
    ``x = 0 ... ADC_CODES - 1``, the smallest ``s`` that has one, or ``None``.

    Range proof of the C (``(int32_t)code * g + o``, then an arithmetic shift by ``s``):
    ``x * g`` and ``x * g + o`` are linear in ``x``, so over ``0 <= x <= 4095`` their
    magnitudes are largest at ``x = 0`` or ``x = 4095``; both ends are checked to be at most
    ``INT32_MAX``, so neither the product nor the sum leaves int32 for any code. Exactness:
    ``floor((x * g + o) / 2^s) = y_x`` holds exactly when
    ``y_x 2^s - x g <= o <= y_x 2^s + 2^s - 1 - x g``; ``o`` is taken from the intersection
    of these intervals over all 4096 codes (empty: no form with this ``g`` and ``s``), the
    candidates ``g`` being the two integers next to ``a.gain[k] / 2^(a.shift - s)``.
    """
    x = np.arange(ADC_CODES, dtype=np.int64)
    # |x * gain| < 2^42 and |offset| < 2^62 - 2^42 (affine's assertion): no int64 overflow
    y = (x * a.gain[k] + a.offset[k]) >> a.shift
    x_max = ADC_CODES - 1
    for s in range(31):
        base = Fraction(a.gain[k], 2**a.shift) * 2**s
        for g in sorted({math.floor(base), math.ceil(base)}, key=lambda v: abs(v - base)):
            if abs(x_max * g) > INT32_MAX:
                continue
            lo = int(np.max(y * 2**s - x * g))
            hi = int(np.min(y * 2**s + (2**s - 1) - x * g))
            if lo > hi:
                continue
            near = round_half_up(Fraction(a.offset[k], 2**a.shift) * 2**s)
            o = min(max(near, lo), hi)
            if max(abs(o), abs(x_max * g + o)) > INT32_MAX:
                continue
            assert np.array_equal((x * g + o) >> s, y)
            return g, o, s
    return None


def affine32(a: Affine) -> Affine32 | None:
    """:class:`Affine32` of every channel of ``a`` (:func:`exact32`); ``None`` if one has none."""
    forms = [exact32(a, k) for k in range(len(a.gain))]
    if any(f is None for f in forms):
        return None
    g, o, s = zip(*[f for f in forms if f is not None], strict=True)
    return Affine32(tuple(g), tuple(o), tuple(s))


def ref32(a: Affine) -> Ref32 | None:
    """The reference conversion ``a`` (one channel) as :class:`Ref32`, or ``None``.

    Exact for every int32 ``i`` when ``a.shift >= 32`` and ``2^32`` divides ``a.offset``:
    with ``i * G = q 2^32 + r`` (``q = (i * G) >> 32``, ``0 <= r < 2^32``) and
    ``O = A 2^32``, ``i * G + O = (q + A) 2^32 + r``, and for the integer ``N = q + A``
    ``floor((N 2^32 + r) / 2^S) = floor(N / 2^(S - 32))`` because ``r / 2^32 < 1``. So
    ``(i * G + O) >> S == ((q + A) >> (S - 32))``. Ranges: ``|G| < 2^30`` (:func:`affine`)
    gives ``|q| <= 2^31 2^30 / 2^32 = 2^29``, and ``|A| < 2^29`` is checked, so ``q + A`` is
    an int32; the int64 form's result is then an int32 too (no saturation happens).
    ``affine`` makes ``O = (TBPRD + 1) 2^(S - 1)``, so both hold whenever ``S >= 33``, i.e.
    for every reference PWM with fewer than 1/8 counts per uA.
    """
    g, o, s = a.gain[0], a.offset[0], a.shift
    if s < 32 or o % 2**32 != 0 or abs(o >> 32) >= 2**29 or abs(g) >= 2**30:
        return None
    return Ref32(gain=g, add=o >> 32, shift=s - 32)


def affine_max(a: Affine, x_lo: int, x_hi: int) -> int:
    """Largest ``|a.apply(k, x)|`` over every channel and ``x`` in ``[x_lo, x_hi]``."""
    return max(abs(a.apply(k, x)) for k in range(len(a.gain)) for x in (x_lo, x_hi))
