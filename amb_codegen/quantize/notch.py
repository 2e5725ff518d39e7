"""The generalized notch (:mod:`amb_codegen.law.notch`) in fixed point: its formats, its
coefficients, its tables, its bounds, and one period in the C's integer arithmetic.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. Per period,
from the measured speed ``omega`` [mrad/s, int32, clamped to ``[0, omega_max]``]:

* ``theta = rshr(omega K, THETA_SHIFT)`` in Q30 (``K = Ts / 1000 2^(30 + THETA_SHIFT)``);
* ``cos theta``, ``sin theta`` in Q30 by their Taylor polynomials to ``theta^6`` and
  ``theta^5`` (:func:`cos_sin`: truncation below ``theta^8 / 8!`` and ``theta^7 / 7!``,
  2.7e-11 at 0.105 rad, the default's ``speed.max Ts``; each rounding half an LSB);
* the fade ``w`` in Q30 from ``omega`` (:meth:`NotchFormat.weight`), the gains ``g = mu w`` and
  ``keep = 1 - (1 - w^2) mu / 2`` in Q30;

* the output factor ``D = 1 / (1 - e^(-j theta)) = 1/2 - (j/2) cot(theta/2)`` in Q20,
  ``Im D = theta/12 - 1/theta`` (truncation ``theta^3/720 <= 1.7e-6``), ``1/theta`` by one
  int32 division ``INT32_MAX / (theta >> 10)`` (Q11), ``theta`` held at the fade's start from
  below (where ``w = 0`` anyway);

then per channel the state ``(a, b)`` [nm with ``F`` fraction bits, int32, saturated at
``C_MAX``] and its last value, the output ``d = Re{D (c - c_{k-1})}`` (saturated at ``R_MAX``),
``n = rshr(w d, 30)`` and the law's input ``e = sat(y -+ rshr(n, F), pos_max)``; the notch's
input ``x`` (``y`` or ``e`` per channel) through the tabulated gain ``T`` (Q ``q_t``, int64 sums
of 32 x 32-bit products), ``v = T x`` in nm with ``F`` fraction bits (saturated at ``V_MAX``),
and the state turned: ``c := e^(j theta) (keep c + g v)``.
:func:`step` is that period; every product is of two operands that are int32 values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.fixed import ACC_SUM_MAX, INT32_MAX, T_BITS, round_half_up, rshr, sat
from amb_codegen.interface import OMEGA_PER_RAD_S, POS_PER_M

CArray = NDArray[np.complex128]

#: Fraction bits of the angle, the rotation, the fade and the gains.
Q = 30
ONE = 1 << Q
#: Extra bits of the speed-to-angle constant ``K``.
THETA_SHIFT = 20
#: Extra bits of the fade's slope ``inv_fade`` (``fade >= 1 rad/s``: ``2^40 / 1000 < 2^31``).
FADE_SHIFT = 10
#: Fraction bits of the state and of ``r`` [nm].
FRAC = 8
#: Saturation of the state's stores: ``keep a + g x 2^F`` stays below 2^31.
C_MAX = 1 << 29
#: Saturation of the output ``d`` before the fade's product.
R_MAX = 1 << 30
#: Saturation of the notch's input through its gain, ``v = T x`` [nm 2^F].
V_MAX = 1 << 30
#: Largest ``|x|`` [nm] the gains' format is sized for: the law's input and the clamped
#: positions are int32 with ``F`` fraction bits to spare (``|e| 2^F`` fits an int32).
X_MAX = INT32_MAX >> FRAC
#: Fraction bits of the output factor ``D``.
QD = 20
#: Most fraction bits of the output gain's entries.
QT_MAX = 30
#: Time of a whole fade-in or fade-out at a fixed speed [s]: the weight moves towards its
#: target (the speed's, 0 while ``speed_ok`` is 0) by at most ``Ts / FADE_TIME`` a period,
#: so switching the notch on, a lost speed and its return are bumpless.
FADE_TIME = 0.1


#: 1/6, 1/12, 1/20, 1/30 in Q30 (the polynomials' nested factors).
INV6, INV12, INV20, INV30 = (round_half_up(ONE / d) for d in (6, 12, 20, 30))


def cos_sin(theta: int) -> tuple[int, int]:
    """``cos theta``, ``sin theta`` in Q30 from ``theta`` in Q30 (``0 <= theta <= 0.2``): the
    C's polynomials, nested in ``t2 = theta^2``: ``cos = 1 - t2/2 (1 - t2/12 (1 - t2/30))``,
    ``sin = theta (1 - t2/6 (1 - t2/20))``."""
    t2 = rshr(theta * theta, Q)
    u = ONE - rshr(t2 * INV30, Q)
    v = ONE - rshr(t2 * rshr(u * INV12, Q), Q)
    c = ONE - rshr(t2 * v, Q + 1)
    us = ONE - rshr(t2 * INV20, Q)
    vs = ONE - rshr(t2 * rshr(us * INV6, Q), Q)
    return c, rshr(theta * vs, Q)


@dataclass(frozen=True)
class NotchFormat:
    """The notch's constants in integers (see the module docstring)."""

    k_theta: int
    omega_max: int
    mu: int
    mu_half: int
    fade_lo: int
    fade_hi: int
    inv_fade: int
    q_t: int
    pos_max: int
    objective: str
    w_step: int
    theta_min: int

    def theta(self, omega: int) -> int:
        """``theta`` in Q30 at ``omega`` [mrad/s]."""
        return rshr(max(0, min(omega, self.omega_max)) * self.k_theta, THETA_SHIFT)

    def weight(self, omega: int) -> int:
        """The fade ``w`` in Q30 at ``omega`` [mrad/s]: ``min(omega - lo, hi - omega) /
        fade`` clipped to [0, 1] (``lo``, ``hi`` the ends of the fades)."""
        up = rshr((omega - self.fade_lo) * self.inv_fade, FADE_SHIFT)
        down = rshr((self.fade_hi - omega) * self.inv_fade, FADE_SHIFT)
        return max(0, min(up, down, ONE))

    def factor(self, theta: int) -> tuple[int, int]:
        """``D = 1 / (1 - e^(-j theta))`` in Q20 (real, imaginary part) at ``theta`` (Q30)."""
        th = max(theta, self.theta_min)
        inv = INT32_MAX // (th >> 10)  # 1/theta in Q11
        return 1 << (QD - 1), rshr(th * INV12, Q + Q - QD) - (inv << (QD - 11))

    def gains(self, w: int) -> tuple[int, int]:
        """``g = mu w`` and ``keep = 1 - (1 - w^2) mu / 2``, Q30."""
        w2 = rshr(w * w, Q)
        return rshr(self.mu * w, Q), ONE - rshr((ONE - w2) * self.mu_half, Q)


def notch_format(cfg: Config, q_t: int) -> NotchFormat:
    """The constants of ``cfg``'s notch with output gains in Q ``q_t``."""
    r = cfg.unbalance_rejection
    omega_max = round_half_up(cfg.speed_max * OMEGA_PER_RAD_S)
    fade_mrad = r.fade * OMEGA_PER_RAD_S
    return NotchFormat(
        k_theta=round_half_up(cfg.Ts / OMEGA_PER_RAD_S * 2.0 ** (Q + THETA_SHIFT)),
        omega_max=omega_max,
        mu=round_half_up(r.epsilon * cfg.Ts * ONE),
        mu_half=round_half_up(r.epsilon * cfg.Ts / 2.0 * ONE),
        fade_lo=round_half_up((r.band[0] - r.fade) * OMEGA_PER_RAD_S),
        fade_hi=round_half_up((r.band[1] + r.fade) * OMEGA_PER_RAD_S),
        inv_fade=round_half_up(2.0 ** (Q + FADE_SHIFT) / fade_mrad),
        q_t=q_t,
        pos_max=round_half_up(cfg.limits.sensor_range * POS_PER_M),
        objective=r.objective,
        w_step=round_half_up(ONE * cfg.Ts / FADE_TIME),
        theta_min=round_half_up((r.band[0] - r.fade) * cfg.Ts * ONE),
    )


def table_q(tables: Sequence[CArray]) -> int:
    """The most fraction bits (<= :data:`QT_MAX`) with which every entry of the gains
    ``tables`` (each (N, 4, 4)), real and imaginary parts, fits an int32 and every sum of
    products ``T x`` fits :data:`ACC_SUM_MAX` with ``|x|`` at :data:`X_MAX`."""
    big = max(float(np.abs(np.concatenate([t.real.ravel(), t.imag.ravel()])).max()) for t in tables)
    l1 = max(float((np.abs(t.real) + np.abs(t.imag)).sum(axis=2).max()) for t in tables)
    q = QT_MAX
    while q > 0 and (big * 2.0**q > INT32_MAX or l1 * 2.0**q * X_MAX > ACC_SUM_MAX):
        q -= 1
    return q


def quantize_gain(T: CArray, q_t: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The real and imaginary parts of ``T`` (.., 4, 4) in Q ``q_t``."""
    s = 2.0**q_t
    re = np.vectorize(lambda v: round_half_up(v * s))(T.real).astype(np.int64)
    im = np.vectorize(lambda v: round_half_up(v * s))(T.imag).astype(np.int64)
    return re, im


@dataclass
class NotchState:
    """One notch's state: ``a``, ``b`` and their last values ``a1``, ``b1`` (four channels)
    and the weight ``w`` (Q30) of the last period, all int32."""

    a: list[int]
    b: list[int]
    a1: list[int]
    b1: list[int]
    w: int = 0

    @staticmethod
    def zero(m: int) -> NotchState:
        """At rest, faded out."""
        return NotchState([0] * m, [0] * m, [0] * m, [0] * m, 0)


def mix(v0: int, v1: int, t: int) -> int:
    """``(1 - t) v0 + t v1``, ``t`` the upper table point's grid weight (Q ``T_BITS``, in ``[0,
    2^T_BITS]``): ``rshr(v0 (2^T_BITS - t) + v1 t, T_BITS)``, between ``v0`` and ``v1``."""
    return rshr(v0 * ((1 << T_BITS) - t) + v1 * t, T_BITS)


#: One table point's gains in integers: ``Re T`` and ``Im T`` (4 x 4 each).
Rows = tuple[Sequence[Sequence[int]], Sequence[Sequence[int]]]


def step(
    fmt: NotchFormat,
    st: NotchState,
    y: Sequence[int],
    omega: int,
    t_re: Sequence[Sequence[int]],
    t_im: Sequence[Sequence[int]],
    reads_y: Sequence[int] = (),
    speed_ok: int = 1,
    upper: Rows | None = None,
    t: int = 0,
) -> tuple[list[int], bool]:
    """One period: the law's input ``e`` (4, nm) from the positions ``y`` (nm) at ``omega``
    [mrad/s] with the gain ``T`` in force (``t_re``, ``t_im``: 4 x 4, Q ``q_t``), the channels
    ``reads_y`` reading ``y`` (the others ``e``); ``upper`` (None: none) the gain of the upper
    table point around the speed and ``t`` its grid weight (Q ``T_BITS``): then ``v`` is
    :func:`mix` of both points' ``T x`` (the interpolating scheduler's notch); whether a store
    saturated. Advances ``st``; the weight moves towards the speed's (0 while ``speed_ok`` is
    0) by at most ``w_step``."""
    target = fmt.weight(omega) if speed_ok else 0
    w = max(st.w - fmt.w_step, min(target, st.w + fmt.w_step))
    st.w = w
    g, keep = fmt.gains(w)
    theta = fmt.theta(omega)
    c, s = cos_sin(theta)
    d_re, d_im = fmt.factor(theta)
    sat_any = False
    sign = -1 if fmt.objective == "force" else 1
    e = []
    for k in range(4):
        da, db = st.a[k] - st.a1[k], st.b[k] - st.b1[k]
        r = rshr(d_re * da - d_im * db, QD)
        d = sat(r, R_MAX)
        v = y[k] + sign * rshr(rshr(w * d, Q), FRAC)
        e.append(sat(v, fmt.pos_max))
        sat_any = sat_any or d != r or e[k] != v
    x = [y[k] if k in reads_y else e[k] for k in range(4)]
    st.a1, st.b1 = list(st.a), list(st.b)
    shift = fmt.q_t - FRAC
    for i in range(4):
        ra = rshr(sum(t_re[i][j] * x[j] for j in range(4)), shift)
        rb = rshr(sum(t_im[i][j] * x[j] for j in range(4)), shift)
        va, vb = sat(ra, V_MAX), sat(rb, V_MAX)
        if upper is not None:
            sat_any = sat_any or va != ra or vb != rb
            ra1 = rshr(sum(upper[0][i][j] * x[j] for j in range(4)), shift)
            rb1 = rshr(sum(upper[1][i][j] * x[j] for j in range(4)), shift)
            va1, vb1 = sat(ra1, V_MAX), sat(rb1, V_MAX)
            sat_any = sat_any or va1 != ra1 or vb1 != rb1
            va, vb = mix(va, va1, t), mix(vb, vb1, t)
            ra, rb = va, vb  # no saturation of the mix (between its saturated ends)
        p = rshr(keep * st.a1[i] + g * va, Q)
        q = rshr(keep * st.b1[i] + g * vb, Q)
        a_new = rshr(c * p - s * q, Q)
        b_new = rshr(s * p + c * q, Q)
        st.a[i], st.b[i] = sat(a_new, C_MAX), sat(b_new, C_MAX)
        sat_any = sat_any or va != ra or vb != rb or st.a[i] != a_new or st.b[i] != b_new
    return e, sat_any


def theta_error_max(fmt: NotchFormat, Ts: float) -> float:
    """Largest ``|cos_sin(theta(omega)) - (cos, sin)(omega Ts)|`` over a grid of speeds up
    to ``omega_max`` (the firmware's rotation against the exact one) [-]."""
    worst = 0.0
    for omega in np.linspace(0, fmt.omega_max, 257):
        c, s = cos_sin(fmt.theta(int(omega)))
        th = int(omega) / OMEGA_PER_RAD_S * Ts
        worst = max(worst, abs(c / ONE - math.cos(th)), abs(s / ONE - math.sin(th)))
    return worst


__all__ = [
    "C_MAX",
    "FADE_TIME",
    "FRAC",
    "ONE",
    "QD",
    "R_MAX",
    "V_MAX",
    "X_MAX",
    "NotchFormat",
    "NotchState",
    "Q",
    "Rows",
    "cos_sin",
    "mix",
    "notch_format",
    "quantize_gain",
    "step",
    "table_q",
    "theta_error_max",
]
