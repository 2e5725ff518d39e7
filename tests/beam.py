"""The free-free uniform Euler-Bernoulli beam in closed form, for the bending-entry tests.

phi(x) = cosh bx + cos bx - sigma (sinh bx + sin bx), x from one end, with
sigma = (cosh bL - cos bL) / (sinh bL - sin bL) and bL the roots of cos bL cosh bL = 1
(4.730041, 7.853205 for the first two bending modes); its mean square over the beam is 1, so
its modal mass is the beam's mass. omega = (bL)^2 sqrt(EI / (rho A L^4)).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import quad
from scipy.optimize import brentq

#: bL of the first two free-free bending modes (the roots of cos x cosh x = 1).
BETA_L = (4.730041, 7.853205)


def beta_l(mode: int) -> float:
    """bL of bending mode ``mode`` (1, 2), refined from :data:`BETA_L`."""
    x0 = BETA_L[mode - 1]
    return float(brentq(lambda x: np.cos(x) * np.cosh(x) - 1, x0 - 0.01, x0 + 0.01, xtol=1e-14))


def phi(x: float | NDArray[np.float64], length: float, mode: int = 1, d: int = 0) -> NDArray:
    """The ``d``-th derivative of the mode shape at ``x`` (from the end) of a beam ``length``."""
    bl = beta_l(mode)
    b = bl / length
    s = (np.cosh(bl) - np.cos(bl)) / (np.sinh(bl) - np.sin(bl))
    bx = b * np.asarray(x, dtype=float)
    ch, c, sh, sn = np.cosh(bx), np.cos(bx), np.sinh(bx), np.sin(bx)
    terms = (
        ch + c - s * (sh + sn),
        sh - sn - s * (ch + c),
        ch - c - s * (sh - sn),
        sh + sn - s * (ch - c),
    )
    return np.asarray(b**d * terms[d])


def integral(length: float, mode: int, d: int) -> float:
    """The integral of (phi^(d))^2 over the beam."""
    return float(quad(lambda x: float(phi(x, length, mode, d)) ** 2, 0, length, limit=200)[0])


def omega(mode: int, length: float, ei: float, rho_a: float) -> float:
    """Euler-Bernoulli natural frequency [rad/s]."""
    return beta_l(mode) ** 2 * np.sqrt(ei / (rho_a * length**4))


def g_uniform(length: float, mode: int, ip: float) -> float:
    """Modal gyroscopic coefficient of the beam's own polar inertia, (Ip / L) int phi'^2."""
    return ip / length * integral(length, mode, 1) / (integral(length, mode, 0) / length)


def zeros(length: float, mode: int = 1) -> list[float]:
    """The shape's nodes (zero crossings) along the beam, from its end."""
    x = np.linspace(0, length, 2001)
    f = phi(x, length, mode)
    return [
        float(brentq(lambda t: float(phi(t, length, mode)), x[i], x[i + 1], xtol=1e-15))
        for i in np.nonzero(np.sign(f[:-1]) != np.sign(f[1:]))[0]
    ]
