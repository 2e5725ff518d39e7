"""The bending filter in fixed point: its integer coefficients, its signals' format, its bounds.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. The filter
(:class:`amb_codegen.law.bending.BendingFilter`, the 2014 paper's eq. 23) runs on each sensor
signal as two direct-form-I biquads: ``x = y 2^F`` (nm with ``F`` fraction bits), the low-pass
``w`` of ``x`` and the lead-lag ``v`` of ``w`` in the same format, each output
``rshr(acc, Q)`` of an int64 sum of five products of 32-bit values, with one coefficient set
per mode on one state. :func:`bending_term` is a
pure function from the parameters to the term, cheap enough for a search to call per
candidate (:mod:`amb_codegen.search.bending`).

Bounds (proven, :func:`l1_norm`): with ``|y| <= pos_max`` the input is at most
``X = pos_max 2^F``; a section's output is its exact response to its input plus the response
of ``1/A(z)`` to the rounding error (at most 1/2 a period), so ``|w| <= N_lp X + M_lp / 2``
and ``|v| <= N_ll |w|_max + M_ll / 2``, ``N`` the l1 norm of the section's impulse response
(implemented coefficients) and ``M`` that of ``1/A(z)``. Each sum of products is at most the
sum of ``|coefficient| x bound`` of its five operands. ``F`` is the most fraction bits, then
``Q`` the most coefficient bits (<= :data:`Q_MAX`) with which every bound fits its type.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.errors import ConfigError
from amb_codegen.fixed import ACC_SUM_MAX, INT32_MAX, raw_limit, round_half_up
from amb_codegen.interface import POS_PER_M
from amb_codegen.law.bending import (
    BendingFilter,
    BendingParams,
    Biquad,
    FilterSet,
    IntBiquad,
    biquads,
)

#: Most fraction bits of the coefficients (|a1| < 2 and the lead-lag's b up to its
#: high-frequency gain must fit an int32).
Q_MAX = 30
#: Fewest: a resolution of 2^-20 keeps the implemented poles within 1e-4 Hz-scale of the
#: designed ones at 10 kHz; a parameter set that needs fewer is refused.
Q_MIN = 20
#: Most fraction bits of the signals tried.
FRAC_MAX = 16
#: Periods of the impulse response summed exactly by :func:`l1_norm` before its tail bound.
L1_PERIODS = 4000

Array = NDArray[np.float64]


def params(cfg: Config) -> tuple[BendingParams, ...]:
    """The configured eq. 23 parameters per mode (``[bending_filter]``: normal, fault_A,
    fault_B)."""
    b = cfg.bending_filter
    return tuple(
        BendingParams(
            b.lowpass_hz[m],
            b.lowpass_damping[m],
            b.numerator_hz[m],
            b.numerator_damping[m],
            b.denominator_hz[m],
            b.denominator_damping[m],
            b.prewarp_hz,
        )
        for m in range(3)
    )


def quantize_biquad(bq: Biquad, q: int) -> IntBiquad:
    """``bq``'s coefficients rounded to ``q`` fraction bits, ``b1`` chosen so that
    ``b0 + b1 + b2 = 2^q + a1 + a2`` exactly (the unit DC gain of eq. 23 kept exactly: a
    filter at rest at ``x`` outputs ``x``)."""
    (b0, _, b2), (a1, a2) = bq
    s = 2.0**q
    A1, A2 = round_half_up(a1 * s), round_half_up(a2 * s)
    B0, B2 = round_half_up(b0 * s), round_half_up(b2 * s)
    return IntBiquad((B0, (1 << q) + A1 + A2 - B0 - B2, B2), (A1, A2))


def impulse_response(b: tuple[float, float, float], a: tuple[float, float], n: int) -> Array:
    """The first ``n`` terms of the impulse response of ``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1
    z^-1 + a2 z^-2)``, by the transposed direct form II recursion ``scipy.signal.lfilter`` runs
    (the same operations in the same order: equal to the bit). Not through scipy.signal, whose
    import alone (with scipy.stats) took about a second of every command's start-up."""
    b0, b1, b2 = (float(x) for x in b)
    a1, a2 = (float(x) for x in a)
    h = np.empty(n)
    z1 = z2 = 0.0
    x = 1.0
    for k in range(n):
        y = b0 * x + z1
        z1 = b1 * x - a1 * y + z2
        z2 = b2 * x - a2 * y
        h[k] = y
        x = 0.0
    return h


def l1_norm(b: tuple[float, float, float], a: tuple[float, float]) -> float:
    """An upper bound of ``sum |h_k|`` of ``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2
    z^-2)``: the first :data:`L1_PERIODS` terms summed (a relative margin of 1e-9 for the
    float sums, K 2^-53 of each term at most), plus the tail. From period K on the response is
    ``h_k = e^T A^(k-K) s_K`` (``A`` the companion matrix, ``s_K = (h_K, h_K-1)``), so the
    tail is at most ``|s_K| sum_j |A^j|``, and with ``|A^J| <= 1/2`` (infinity norms)
    ``sum_j |A^j| <= sum_(j<J) |A^j| / (1 - |A^J|)`` by submultiplicativity.

    Raises ``ValueError`` for a pole on or outside the unit circle.
    """
    if float(np.max(np.abs(np.roots([1.0, a[0], a[1]])))) >= 1.0 - 1e-9:
        raise ValueError("a pole on or outside the unit circle")
    K = L1_PERIODS
    h = impulse_response(b, a, K + 1)
    A = np.array([[-a[0], -a[1]], [1.0, 0.0]])
    P, power_sum = np.eye(2), 0.0
    for _ in range(100 * K):
        norm = float(np.max(np.sum(np.abs(P), axis=1)))
        if norm <= 0.5:
            break
        power_sum += norm
        P = P @ A
    else:
        raise ValueError("the filter's response decays too slowly")
    tail = float(max(abs(h[K]), abs(h[K - 1]))) * power_sum / (1.0 - norm)
    return float(np.sum(np.abs(h[:K]))) * (1.0 + 1e-9) + tail


_Norms = tuple[IntBiquad, IntBiquad, tuple[float, float, float, float]] | None


def _norms(p: BendingParams, Ts: float, q: int) -> _Norms:
    """The sections with ``q`` coefficient bits and their l1 norms ``N_lp, N_ll, M_lp,
    M_ll``; None if a coefficient does not fit an int32 or a pole is not inside."""
    lp_f, ll_f = biquads(p, Ts)
    lp, ll = quantize_biquad(lp_f, q), quantize_biquad(ll_f, q)
    if any(abs(v) > INT32_MAX for s in (lp, ll) for v in (*s.b, *s.a)):
        return None
    try:
        n_lp, n_ll = (l1_norm(*s.real(q)) for s in (lp, ll))
        m_lp, m_ll = (l1_norm((1.0, 0.0, 0.0), s.real(q)[1]) for s in (lp, ll))
    except ValueError:
        return None
    return lp, ll, (n_lp, n_ll, m_lp, m_ll)


def _fit(
    ps: tuple[BendingParams, ...], pos_max: int, frac: int, q: int, norms: list[_Norms]
) -> BendingFilter | None:
    """The term with ``frac`` signal and ``q`` coefficient bits, or None if a bound fails.

    Steady bounds per set (``w``: ``N_lp X + M_lp / 2``, ``v``: ``N_ll |w| + M_ll / 2``);
    the stores saturate at the largest over the sets, so whatever the switches every stored
    value is within them, and each sum of products within ``sum |c| x bound`` of its
    operands."""
    x_max = pos_max << frac
    sets: list[FilterSet] = []
    w_each: list[int] = []
    v_each: list[int] = []
    for p, n in zip(ps, norms, strict=True):
        if n is None:
            return None
        lp, ll, (n_lp, n_ll, m_lp, m_ll) = n
        w = math.ceil(n_lp * x_max + m_lp / 2.0) + 1
        w_each.append(w)
        v_each.append(math.ceil(n_ll * w + m_ll / 2.0) + 1)
        sets.append(FilterSet(p, lp, ll))
    w_max, v_max = max(w_each), max(v_each)
    acc_lp = max(
        sum(abs(c) for c in s.lowpass.b) * x_max + sum(abs(c) for c in s.lowpass.a) * w_max
        for s in sets
    )
    acc_ll = max(
        sum(abs(c) for c in s.leadlag.b) * w_max + sum(abs(c) for c in s.leadlag.a) * v_max
        for s in sets
    )
    raw = ((acc_lp >> q) + 1, (acc_ll >> q) + 1)
    if max(x_max, *raw, v_max + (1 << frac) // 2) > INT32_MAX:
        return None
    if max(acc_lp, acc_ll) + (1 << q) > ACC_SUM_MAX:
        return None
    return BendingFilter(
        sets=tuple(sets),
        coef_bits=q,
        frac_bits=frac,
        pos_max=pos_max,
        w_max=w_max,
        v_max=v_max,
        acc_max=(acc_lp, acc_ll),
        raw_max=raw,
    )


def bending_term(ps: tuple[BendingParams, ...], Ts: float, pos_max: int) -> BendingFilter:
    """The filter with the sets ``ps`` (by mode code) at period ``Ts`` for positions up to
    ``pos_max`` [nm]: the most signal fraction bits, then the most coefficient bits, whose
    bounds all fit.

    Raises
    ------
    ValueError
        No format fits (a filter whose gain or coefficients are too large for int32).
    """
    cache: dict[int, list[_Norms]] = {}
    for frac in range(FRAC_MAX, -1, -1):
        for q in range(Q_MAX, Q_MIN - 1, -1):
            if q not in cache:
                cache[q] = [_norms(p, Ts, q) for p in ps]
            term = _fit(ps, pos_max, frac, q, cache[q])
            if term is not None:
                return term
    raise ValueError(
        "the bending filter ("
        + " / ".join(p.text() for p in ps)
        + ") does not fit the fixed point: its gain or its coefficients are too large for "
        f"int32 with {Q_MIN} coefficient bits"
    )


def configured_term(cfg: Config) -> BendingFilter | None:
    """The configured filter (None: ``bending_filter.enabled`` is false).

    Raises
    ------
    ConfigError
        The parameters do not fit the fixed point (naming ``bending_filter.lowpass_hz``).
    """
    if not cfg.bending_filter.enabled:
        return None
    try:
        return bending_term(params(cfg), cfg.Ts, raw_limit(cfg.limits.sensor_range, POS_PER_M))
    except ValueError as exc:
        raise ConfigError(cfg.source, "bending_filter.lowpass_hz", str(exc)) from None
