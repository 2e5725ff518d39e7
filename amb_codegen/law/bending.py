"""The 2014 paper's bending filter (eq. 23) as a series element of the law (:class:`BendingFilter`).

Eq. 23 is a second-order low-pass times a second-order lead-lag::

    T(s) = 1 / (s^2/w_f^2 + 2 D s/w_f + 1)
           * (s^2/w_n^2 + 2 D_n s/w_n + 1) / (s^2/w_d^2 + 2 D_d s/w_d + 1)

The firmware runs it on each of the four sensor signals as two biquads in direct form I, each
discretized by Tustin's rule prewarped at ``prewarp_hz`` (:func:`tustin`: the discrete response
equals eq. 23's at that frequency, and at 0 Hz: a unit DC gain). Unlike the additive terms of
:mod:`.terms` it is a *prefilter*: the filtered positions replace the raw ones for every term of
the law (P, the derivative, the integrator), the lift-off's error and the trips. Its integer
coefficients, formats and bounds are the quantizer's (:mod:`amb_codegen.quantize.bending`);
:func:`response` is the closed form the tests hold it to.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from amb_codegen.fixed import ACC_SUM_MAX, INT32_MAX, rshr, sat
from amb_codegen.law.term import BoundContext, BoundSpec, Linear, StateVar, Term

if TYPE_CHECKING:
    from amb_codegen.law.description import ModeLaw

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
#: A biquad ``(b0, b1, b2), (a1, a2)`` of ``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``.
Biquad = tuple[tuple[float, float, float], tuple[float, float]]


@dataclass(frozen=True)
class BendingParams:
    """Eq. 23's parameters [Hz, -] and the prewarping frequency of its discretization [Hz]."""

    lowpass_hz: float
    lowpass_damping: float
    numerator_hz: float
    numerator_damping: float
    denominator_hz: float
    denominator_damping: float
    prewarp_hz: float

    def text(self) -> str:
        """One line: the parameters as eq. 23 names them."""
        lp = (
            "no low-pass"
            if self.lowpass_hz == 0.0
            else f"f_f {self.lowpass_hz:g} Hz, D {self.lowpass_damping:g}"
        )
        return (
            f"{lp}; "
            f"f_n {self.numerator_hz:g} Hz, D_n {self.numerator_damping:g}; "
            f"f_d {self.denominator_hz:g} Hz, D_d {self.denominator_damping:g}; "
            f"Tustin prewarped at {self.prewarp_hz:g} Hz"
        )


def _quadratic(f_hz: float, damping: float) -> tuple[float, float, float]:
    """``s^2/w^2 + 2 D s/w + 1`` as coefficients of ``s^2, s, 1`` (1 for ``f_hz = 0``)."""
    if f_hz == 0.0:
        return (0.0, 0.0, 1.0)
    w = 2.0 * math.pi * f_hz
    return (1.0 / (w * w), 2.0 * damping / w, 1.0)


def sections_s(p: BendingParams) -> tuple[tuple[Sequence[float], Sequence[float]], ...]:
    """Eq. 23 as two sections (numerator, denominator in ``s^2, s, 1``): low-pass, lead-lag."""
    return (
        ((0.0, 0.0, 1.0), _quadratic(p.lowpass_hz, p.lowpass_damping)),
        (
            _quadratic(p.numerator_hz, p.numerator_damping),
            _quadratic(p.denominator_hz, p.denominator_damping),
        ),
    )


def tustin(num: Sequence[float], den: Sequence[float], Ts: float, prewarp_hz: float) -> Biquad:
    """The biquad of ``num(s) / den(s)`` (coefficients of ``s^2, s, 1``) by Tustin's rule
    prewarped at ``prewarp_hz``: ``s = k (1 - z^-1) / (1 + z^-1)``, ``k = w / tan(w Ts / 2)``
    (``w = 2 pi prewarp_hz``), normalised to ``a0 = 1``."""
    w = 2.0 * math.pi * prewarp_hz
    k = w / math.tan(w * Ts / 2.0)

    def poly(c: Sequence[float]) -> tuple[float, float, float]:
        s2, s1, s0 = (float(x) for x in c)
        return (s2 * k * k + s1 * k + s0, 2.0 * (s0 - s2 * k * k), s2 * k * k - s1 * k + s0)

    b, a = poly(num), poly(den)
    return (b[0] / a[0], b[1] / a[0], b[2] / a[0]), (a[1] / a[0], a[2] / a[0])


#: The identity section (``lowpass_hz = 0``: no low-pass).
IDENTITY: Biquad = ((1.0, 0.0, 0.0), (0.0, 0.0))


def biquads(p: BendingParams, Ts: float) -> tuple[Biquad, Biquad]:
    """The two discrete sections of eq. 23 (:func:`tustin` of :func:`sections_s`); the
    low-pass is the identity for ``lowpass_hz = 0``."""
    lp, ll = (tustin(n, d, Ts, p.prewarp_hz) for n, d in sections_s(p))
    return (IDENTITY if p.lowpass_hz == 0.0 else lp), ll


def response(p: BendingParams, f_hz: Array) -> CArray:
    """Eq. 23's frequency response ``T(j 2 pi f)`` (the continuous closed form)."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)

    def q(c: Sequence[float]) -> CArray:
        return np.asarray(c[0] * s * s + c[1] * s + c[2], dtype=np.complex128)

    out = np.ones_like(s)
    for k, (num, den) in enumerate(sections_s(p)):
        if k > 0 or p.lowpass_hz != 0.0:  # lowpass_hz = 0: no low-pass
            out = out * q(num) / q(den)
    return np.asarray(out, dtype=np.complex128)


def biquad_ss(b: Sequence[float], a: Sequence[float]) -> Linear:
    """One biquad as ``(A, B, C, D)`` (2 states, SISO; controllable canonical form)."""
    A = np.array([[-a[0], -a[1]], [1.0, 0.0]])
    B = np.array([[1.0], [0.0]])
    C = np.array([[b[1] - b[0] * a[0], b[2] - b[0] * a[1]]])
    D = np.array([[b[0]]])
    return A, B, C, D


@dataclass(frozen=True)
class IntBiquad:
    """One section in integers: ``acc = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2``, ``y =
    rshr(acc, q)``; coefficients of ``2^q`` (``a0 = 2^q``), ``b0 + b1 + b2 = 2^q + a1 + a2``
    exactly (a unit DC gain whatever the rounding of the coefficients)."""

    b: tuple[int, int, int]
    a: tuple[int, int]

    def real(self, q: int) -> Biquad:
        """The implemented coefficients (``/ 2^q``)."""
        s = 2.0**q
        return (self.b[0] / s, self.b[1] / s, self.b[2] / s), (self.a[0] / s, self.a[1] / s)

    def step(self, x: int, x1: int, x2: int, y1: int, y2: int, q: int) -> int:
        """One output: the C's ``amb_biquad``."""
        b, a = self.b, self.a
        return rshr(b[0] * x + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2, q)


@dataclass(frozen=True)
class FilterSet:
    """One mode's filter: its parameters and its two sections in integers."""

    params: BendingParams
    lowpass: IntBiquad
    leadlag: IntBiquad

    def coefficients(self) -> tuple[int, ...]:
        """The ten coefficients in ``amb_bf_coef``'s order (low-pass b0 b1 b2 a1 a2, then
        the lead-lag's)."""
        return (*self.lowpass.b, *self.lowpass.a, *self.leadlag.b, *self.leadlag.a)


#: The state arrays of the filter: per sensor the last two inputs (``x``, in ``2^frac`` nm),
#: the low-pass's and the lead-lag's last two outputs (the same format).
_STATE = (
    ("bf_x1", "the bending filter's input one period ago"),
    ("bf_x2", "... two periods ago"),
    ("bf_w1", "its low-pass's output one period ago"),
    ("bf_w2", "... two periods ago"),
    ("bf_v1", "its lead-lag's output (the filtered position) one period ago"),
    ("bf_v2", "... two periods ago"),
)
#: Coefficients per mode in ``amb_bf_coef``.
COEFS_PER_MODE = 10


@dataclass(frozen=True)
class BendingFilter(Term):
    """Eq. 23 on each sensor signal, in front of every other term (:mod:`.bending`), with one
    coefficient set per mode (:attr:`sets`, by mode code; OFF runs NORMAL's, so the filter is
    warm for the lift-off) on one state: the set of the mode in force at the period's start.

    Per sensor ``x = y 2^frac``; ``w`` = the low-pass of ``x``, ``v`` = the lead-lag of ``w``
    (:class:`IntBiquad`, both in nm with ``frac`` fraction bits, stored saturated at
    ``w_max``, ``v_max``); the law reads ``sat(rshr(v, frac), pos_max)`` instead of ``y``.
    A saturation raises ``AMB_FLAG_SENSOR_RANGE``. ``w_max``, ``v_max`` are the proven bounds
    of every set's filter in steady operation (a set in force since its start), so the
    stores saturate only in the transient of a mode switch, where the sets' histories differ;
    the sums' bounds hold whatever the histories. The first period after ``amb_init`` starts
    every history at the measured position: the filter is then at rest, its output exactly
    its input (unit DC gain), so it adds no kick.
    """

    sets: tuple[FilterSet, ...] = ()
    coef_bits: int = 0
    frac_bits: int = 0
    pos_max: int = 1
    #: proven steady bounds (the stores' saturation) of |w| and |v| [2^-frac nm]
    w_max: int = 0
    v_max: int = 0
    #: bounds of the two sections' int64 sums and of their rounded outputs before the stores
    acc_max: tuple[int, int] = (0, 0)
    raw_max: tuple[int, int] = (0, 0)

    kind: ClassVar[str] = "bending"
    fragment: ClassVar[str] = "_term_bending.j2"
    series: ClassVar[bool] = True
    update: ClassVar[str] = "y := T(z) y (eq. 23)"
    state: ClassVar[tuple[StateVar, ...]] = tuple(
        StateVar(n, 4, f"{d} [nm, AMB_BF_FRAC fraction bits]") for n, d in _STATE
    )

    def for_mode(self, code: int) -> FilterSet:
        """The set of mode ``code`` (NORMAL's for OFF)."""
        return self.sets[code if code < len(self.sets) else 0]

    # -- linear view: the four filtered signals from the four positions -------------------
    def n_states(self, law: ModeLaw) -> int:
        return 16

    def linear(self, law: ModeLaw, gains: Array | None, Ts: float, loops: int) -> Linear:
        """Series block ``y_f = T(z) y`` of the law's mode (16 states: 4 per sensor), with the
        implemented (quantized) coefficients; its output is the four signals the other terms
        read."""
        fs = self.for_mode(law.mode.code)
        A1, B1, C1, D1 = biquad_ss(*fs.lowpass.real(self.coef_bits))
        A2, B2, C2, D2 = biquad_ss(*fs.leadlag.real(self.coef_bits))
        A = np.block([[A1, np.zeros((2, 2))], [B2 @ C1, A2]])
        B = np.vstack([B1, B2 @ D1])
        C = np.hstack([D2 @ C1, C2])
        D = D2 @ D1
        eye = np.eye(4)
        blocks = (np.kron(eye, A), np.kron(eye, B), np.kron(eye, C), np.kron(eye, D))
        return (
            np.broadcast_to(blocks[0], (loops, 16, 16)).copy(),
            np.broadcast_to(blocks[1], (loops, 16, 4)).copy(),
            np.broadcast_to(blocks[2], (loops, 4, 16)).copy(),
            np.broadcast_to(blocks[3], (loops, 4, 4)).copy(),
        )

    def discrete_response(self, z: CArray, code: int = 0) -> CArray:
        """The implemented filter's ``T(z)`` of mode ``code`` (quantized coefficients)."""
        out = np.ones_like(z)
        fs = self.for_mode(code)
        for s in (fs.lowpass, fs.leadlag):
            b, a = s.real(self.coef_bits)
            zi = 1.0 / z
            out = out * (b[0] + b[1] * zi + b[2] * zi * zi) / (1.0 + a[0] * zi + a[1] * zi * zi)
        return np.asarray(out, dtype=np.complex128)

    # -- integer view ---------------------------------------------------------------------
    def int_filter(
        self,
        state: dict[str, list[int]],
        sig: dict[str, list[int]],
        first: bool,
        mode: int = 0,
        omega: int = 0,
        speed_ok: int = 1,
        idx: int = 0,
    ) -> bool:
        """Filter ``sig["y"]`` in place with the set of ``mode`` (the mode in force at the
        period's start; the C's ``amb_bend``); whether a store or an output saturated."""
        y = sig["y"]
        x1, x2, w1, w2, v1, v2 = (state[n] for n, _ in _STATE)
        fs = self.for_mode(mode)
        q, moved = self.coef_bits, False
        for k in range(4):
            x = y[k] << self.frac_bits
            if first:  # at rest at the measured position: no kick
                x1[k] = x2[k] = w1[k] = w2[k] = v1[k] = v2[k] = x
            wr = fs.lowpass.step(x, x1[k], x2[k], w1[k], w2[k], q)
            w = sat(wr, self.w_max)
            vr = fs.leadlag.step(w, w1[k], w2[k], v1[k], v2[k], q)
            v = sat(vr, self.v_max)
            x2[k], x1[k] = x1[k], x
            w2[k], w1[k] = w1[k], w
            v2[k], v1[k] = v1[k], v
            f = rshr(v, self.frac_bits)
            y[k] = sat(f, self.pos_max)
            moved = moved or y[k] != f or w != wr or v != vr
        return moved

    def own_bounds(self, law: ModeLaw, c: BoundContext, acc_others: int) -> tuple[BoundSpec, ...]:
        return self.bounds()

    def bounds(self) -> tuple[BoundSpec, ...]:
        """The filter's proven bounds (what, largest value, limit): they hold whatever the
        mode, the switches and the rest of the law."""
        x_max = self.pos_max << self.frac_bits
        half = (1 << self.frac_bits) // 2
        return (
            ("|x| = |y| 2^frac (int32)", x_max, INT32_MAX),
            ("|w| before its store's saturation (int32)", self.raw_max[0], INT32_MAX),
            ("|v| before its store's saturation (int32)", self.raw_max[1], INT32_MAX),
            ("|v| + 2^(frac-1), v rounded to nm (int32)", self.v_max + half, INT32_MAX),
            ("|low-pass sum of products| (int64)", self.acc_max[0], ACC_SUM_MAX),
            ("|lead-lag sum of products| (int64)", self.acc_max[1], ACC_SUM_MAX),
        )

    def constants(self) -> tuple[tuple[str, str, str], ...]:
        return (
            (
                "AMB_BF_Q",
                f"{self.coef_bits}u",
                "fraction bits of the bending filter's coefficients",
            ),
            ("AMB_BF_FRAC", f"{self.frac_bits}u", "fraction bits of its signals [nm]"),
            ("AMB_BF_ONE", f"INT32_C({1 << self.frac_bits})", "1 nm in its signals"),
            ("AMB_BF_W_MAX", f"INT32_C({self.w_max})", "saturation of its low-pass's store"),
            ("AMB_BF_V_MAX", f"INT32_C({self.v_max})", "saturation of its lead-lag's store"),
            ("AMB_BF_COEFS", f"{COEFS_PER_MODE}u", "coefficients per mode in amb_bf_coef"),
        )

    def table_rows(self, modes: Sequence[tuple[int, str]]) -> list[dict[str, object]]:
        """``amb_bf_coef``'s rows for the modes ``(code, macro)`` in code order: the ten
        coefficients each (C literals) with their values in a comment."""
        names = ("b0", "b1", "b2", "a1", "a2")
        rows: list[dict[str, object]] = []
        for code, macro in modes:
            fs = self.for_mode(code)
            vals = fs.coefficients()
            q = 2.0**self.coef_bits
            doc = ", ".join(
                f"{part} {n} {v / q:.9g}"
                for i, v in enumerate(vals)
                for part, n in ((("LP", "LL")[i // 5], names[i % 5]),)
            )
            src = "normal's" if code >= len(self.sets) else fs.params.text()
            rows.append(
                {
                    "macro": macro,
                    "values": [f"INT32_C({v})" for v in vals],
                    "doc": f"{src}: {doc}",
                }
            )
        return rows


def prefilters(laws: Sequence[ModeLaw]) -> tuple[Term, ...]:
    """The series terms of ``laws``, once each (by type), first use first."""
    seen: dict[type, Term] = {}
    for law in laws:
        for t in law.terms:
            if t.series:
                seen.setdefault(type(t), t)
    return tuple(seen.values())


__all__ = [
    "BendingFilter",
    "BendingParams",
    "FilterSet",
    "IntBiquad",
    "biquads",
    "prefilters",
    "response",
    "sections_s",
    "tustin",
]
