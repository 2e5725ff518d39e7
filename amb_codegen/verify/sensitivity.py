"""Sensitivity of the implemented discrete loop, broken at each current reference (ISO 14839-3).

Pure numerics, no plotting. The loop is the one :mod:`amb_codegen.verify.loops` closes for the
verification: the ZOH plant at the loop's speed, ``G(z) = C (zI - Phi)^-1 Gamma``, and the
firmware's law ``u = -K(z) y``, its frequency response assembled from the law's terms
(:meth:`amb_codegen.law.statespace.Controller.response`); for the firmware's terms::

    K(z) = P + D H(z) (1 - z^-1) / Ts - I E / (z - 1),   H(z) = a / (1 - (1 - a) z^-1),

``H`` the derivative's low-pass (1 for the raw difference), ``E`` selecting the integrator
sensors, and the computation delay ``z^-d``; the plant is the loop's
(:func:`amb_codegen.model.loop_plant`, with the amplifiers' lag). Broken at the
current references the loop transfer is ``L(z) = z^-d K(z) G(z)`` (``nu x nu``) and the input
sensitivity ``S_i(z) = (I + L(z))^-1``. Its diagonal entry ``j`` is the sensitivity of actuator
axis ``j`` with every other axis closed: ``1 / (1 + G_o,j)`` with ``G_o,j`` the open loop seen
at reference ``j`` alone, which is what ISO 14839-3 measures by injecting at one control axis.

:func:`sweep` evaluates ``|S_jj|`` on a log grid up to the Nyquist frequency and refines each
axis' maximum by local grids (:data:`REFINE_POINTS`, :data:`REFINE_PASSES`); :func:`iso_zone`
classifies a peak.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from amb_codegen.law.statespace import Controller
from amb_codegen.verify.loops import Loops

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: ISO 14839-3 zone limits of the sensitivity peak (magnitude): A/B 3.0 (9.5 dB), B/C 4.0
#: (12 dB), C/D 5.0 (14 dB). A peak equal to a limit belongs to the worse zone.
ZONE_LIMITS: tuple[tuple[str, float], ...] = (("A", 3.0), ("B", 4.0), ("C", 5.0))
#: The zone of a peak at or beyond the last limit.
WORST_ZONE = "D"
#: The zones, best first.
ZONES: tuple[str, ...] = (*(z for z, _ in ZONE_LIMITS), WORST_ZONE)

#: Lowest frequency of the grid [Hz]: below the 2 Hz integral corner of the default, where the
#: integrators make ``|S|`` vanish (``S -> 0`` at ``z = 1``).
F_MIN_HZ = 1.0
#: Points of the log frequency grid from F_MIN_HZ to Nyquist (both included). 600 points over
#: the 3.7 decades of the default are 1.4 % apart; a resonance of damping 0.05 is 10 % wide at
#: half power, so the grid cannot step over a peak, and the refinement finds its top.
FREQ_POINTS = 600
#: Points of each local refinement grid between the neighbours of the current maximum.
REFINE_POINTS = 16
#: Refinement passes: each narrows the bracket by (REFINE_POINTS - 1) / 2, so two passes locate
#: the maximum to 1.4 % / 56 = 0.025 % of its frequency, where |S| is flat to ~1e-7 of its top.
REFINE_PASSES = 2
#: Loops evaluated per batch: bounds the memory of the (loops, frequencies, n, n) solve to a few
#: tens of MB.
CHUNK = 32


class LoopTransfer(Protocol):
    """A stack of discrete loops broken at their inputs: ``L(z)`` per loop."""

    @property
    def n_loops(self) -> int:
        """Number of loops in the stack."""
        ...

    @property
    def n_axes(self) -> int:
        """Inputs (= outputs) of each loop: the actuator axes."""
        ...

    def response(self, batch: slice, z: CArray) -> CArray:
        """``L(z)`` of the loops ``batch`` at ``z`` (shape (b, F)) -> (b, F, nu, nu)."""
        ...


@dataclass(frozen=True)
class ImplementedLoop:
    """The firmware's loop of :mod:`amb_codegen.verify.loops`, broken at the current references.

    Attributes
    ----------
    loops : Loops
        Plants and gains in force (one loop per gain set and speed).
    Ts : float
        Sampling period [s].
    delay : int
        Computation delay in periods (``verify.delay_periods``).
    """

    loops: Loops
    Ts: float
    delay: int

    @property
    def n_loops(self) -> int:
        """Number of loops."""
        return int(self.loops.rows.size)

    @property
    def n_axes(self) -> int:
        """Driven currents of the mode."""
        return int(self.loops.Gamma.shape[2])

    def plant(self, batch: slice, z: CArray) -> CArray:
        """``G(z) = C (zI - Phi)^-1 Gamma`` -> (b, F, 4, nu)."""
        Phi, Gamma = self.loops.Phi[batch], self.loops.Gamma[batch]
        n = Phi.shape[1]
        M = z[:, :, None, None] * np.eye(n) - Phi[:, None]
        X = np.linalg.solve(M, np.broadcast_to(Gamma[:, None], (*M.shape[:2], *Gamma.shape[1:])))
        return np.asarray(np.einsum("ij,bfjk->bfik", self.loops.C, X), dtype=np.complex128)

    @cached_property
    def _law(self) -> Controller:
        return self.loops.controller(self.Ts)

    def controller(self, batch: slice, z: CArray) -> CArray:
        """``K(z)`` of the law (:meth:`amb_codegen.law.statespace.Controller.response`) ->
        (b, F, nu, 4); for the firmware's law ``P + D H(z) (1 - 1/z)/Ts - I E/(z - 1)``."""
        c = self._law
        part = Controller(c.A[batch], c.B[batch], c.C[batch], c.D[batch])
        return part.response(z)

    def response(self, batch: slice, z: CArray) -> CArray:
        """``L(z) = z^-d K(z) G(z)`` -> (b, F, nu, nu)."""
        L = self.controller(batch, z) @ self.plant(batch, z)
        return np.asarray(L * z[:, :, None, None] ** (-self.delay), dtype=np.complex128)


@dataclass(frozen=True)
class Sweep:
    """``|S_jj|`` of a stack of loops on a frequency grid and its refined maxima.

    Attributes
    ----------
    freqs_hz : ndarray, shape (F,)
        The grid [Hz].
    mag : ndarray, shape (L, F, nu)
        ``|S_jj(e^{j 2 pi f Ts})|`` per loop, frequency and axis.
    peak : ndarray, shape (L, nu)
        Refined maximum of ``|S_jj|`` over the grid's range per loop and axis.
    peak_hz : ndarray, shape (L, nu)
        Its frequency [Hz].
    """

    freqs_hz: Array
    mag: Array
    peak: Array
    peak_hz: Array


def frequency_grid(Ts: float, points: int = FREQ_POINTS, f_min: float = F_MIN_HZ) -> Array:
    """Log-spaced frequencies [Hz] from ``f_min`` to the Nyquist frequency ``1/(2 Ts)``."""
    f_max = 0.5 / Ts
    if not 0.0 < f_min < f_max or points < 2:
        raise ValueError(f"need 0 < f_min < {f_max:g} Hz and 2 or more points")
    return np.geomspace(f_min, f_max, points)


def unit_circle(freqs_hz: Array, Ts: float) -> CArray:
    """``z = exp(j 2 pi f Ts)``."""
    return np.asarray(np.exp(2j * np.pi * np.asarray(freqs_hz) * Ts), dtype=np.complex128)


def axis_sensitivity(L: CArray) -> CArray:
    """Diagonal of ``S = (I + L)^-1`` for ``L`` of shape (..., nu, nu) -> (..., nu)."""
    nu = L.shape[-1]
    S = np.linalg.inv(np.eye(nu) + L)
    return np.asarray(np.diagonal(S, axis1=-2, axis2=-1), dtype=np.complex128)


def sweep(
    loop: LoopTransfer,
    Ts: float,
    freqs_hz: Array,
    refine_points: int = REFINE_POINTS,
    refine_passes: int = REFINE_PASSES,
    chunk: int = CHUNK,
) -> Sweep:
    """``|S_jj|`` of every loop of ``loop`` on ``freqs_hz`` and each axis' refined maximum.

    Parameters
    ----------
    loop : LoopTransfer
        The stack of loops, e.g. :class:`ImplementedLoop`.
    Ts : float
        Sampling period [s] (``z = exp(j 2 pi f Ts)``).
    freqs_hz : ndarray
        Ascending grid [Hz], at most the Nyquist frequency.
    refine_points, refine_passes : int
        Local grid size and passes around each maximum (0 passes: the grid maximum).
    chunk : int
        Loops per batch.

    Returns
    -------
    Sweep

    Notes
    -----
    The result is meaningful only for loops whose closed loop is stable; the caller masks the
    others (:mod:`amb_codegen.report.data` uses the verification's eigenvalues).
    """
    f = np.asarray(freqs_hz, dtype=float)
    n, nu = loop.n_loops, loop.n_axes
    mag = np.empty((n, f.size, nu))
    peak = np.empty((n, nu))
    peak_hz = np.empty((n, nu))
    z_grid = unit_circle(f, Ts)
    for start in range(0, n, chunk):
        sl = slice(start, min(start + chunk, n))
        b = sl.stop - sl.start
        m = np.abs(axis_sensitivity(loop.response(sl, np.broadcast_to(z_grid, (b, f.size)))))
        mag[sl] = m
        j = np.argmax(m, axis=1)  # (b, nu)
        best = np.take_along_axis(m, j[:, None, :], axis=1)[:, 0, :]
        best_f = f[j]
        lo = f[np.maximum(j - 1, 0)]
        hi = f[np.minimum(j + 1, f.size - 1)]
        for _ in range(refine_passes):
            t = np.linspace(0.0, 1.0, refine_points)
            fr = lo[:, :, None] + (hi - lo)[:, :, None] * t  # (b, nu, R)
            z = unit_circle(fr.reshape(b, nu * refine_points), Ts)
            s = np.abs(axis_sensitivity(loop.response(sl, z)))  # (b, nu * R, nu)
            s = s.reshape(b, nu, refine_points, nu)
            own = np.stack([s[:, a, :, a] for a in range(nu)], axis=1)  # (b, nu, R)
            k = np.argmax(own, axis=2)
            top = np.take_along_axis(own, k[:, :, None], axis=2)[:, :, 0]
            top_f = np.take_along_axis(fr, k[:, :, None], axis=2)[:, :, 0]
            better = top > best
            best = np.where(better, top, best)
            best_f = np.where(better, top_f, best_f)
            step = (hi - lo) / (refine_points - 1)
            lo = np.maximum(best_f - step, f[0])
            hi = np.minimum(best_f + step, f[-1])
        peak[sl] = best
        peak_hz[sl] = best_f
    return Sweep(freqs_hz=f, mag=mag, peak=peak, peak_hz=peak_hz)


def iso_zone(peak: float) -> str:
    """ISO 14839-3 zone (``"A"`` ... ``"D"``) of a sensitivity peak (magnitude, not dB).

    Raises
    ------
    ValueError
        ``peak`` is not a finite number >= 0 (an unstable loop has no zone).

    Examples
    --------
    >>> iso_zone(2.9), iso_zone(3.0), iso_zone(4.5), iso_zone(5.0)
    ('A', 'B', 'C', 'D')
    """
    if not math.isfinite(peak) or peak < 0.0:
        raise ValueError(f"a sensitivity peak must be finite and >= 0, got {peak}")
    for zone, limit in ZONE_LIMITS:
        if peak < limit:
            return zone
    return WORST_ZONE


def db(x: float | Array) -> Array:
    """``20 log10 |x|``."""
    return np.asarray(20.0 * np.log10(np.abs(x)), dtype=float)
