"""Root loci and Campbell data: closed-loop poles over speed, and the open-loop rotor's split.

Pure numerics. The closed-loop poles are the eigenvalues of the verification's loop matrices
(:func:`amb_codegen.verify.loops.loop_matrices`) with the firmware's computation delay
(``verify.delay_periods``), mapped to continuous-time equivalents ``s = log(z) / Ts``; the
deadbeat poles of the delay and difference states (``z = 0``, :data:`amb_codegen.verify.DEADBEAT`)
have no continuous equivalent and are left out.

The open-loop reference of the Campbell diagram is the uncontrolled rotor ``z' = A(Omega) z``
(no bearing current, negative stiffness left). At standstill its modes are real (unstable);
with speed the gyroscopic coupling turns the conical (tilting) pair into a flutter pair and then
splits it into the nutation (rising towards ``Omega I_p / I_e``) and the precession (falling
towards 0) whirl: :func:`open_loop_split`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.model import continuous_plant
from amb_codegen.verify import DEADBEAT, REAL_POLE
from amb_codegen.verify.loops import Loops, loop_matrices

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Poles with |s| below this fraction of the Nyquist frequency pi/Ts [rad/s] are "slow": the
#: rigid-body and integrator poles the zoomed root locus and the Campbell diagram show. The
#: fast ones (derivative and delay poles, 2-5 kHz in the default) sit above 0.4 pi/Ts.
SLOW_FRACTION = 0.1
#: Share of the kinetic energy in the tilt coordinates above which an open-loop mode counts as
#: conical (the cylindrical modes couple to the tilt only through a != b and anisotropy).
CONICAL_SHARE = 0.5


@dataclass(frozen=True)
class ModeLocus:
    """Closed-loop poles of one mode over its fine grid.

    Attributes
    ----------
    mode : str
        Mode name.
    speeds : ndarray, shape (L,)
        Speed of each loop [rad/s] (a speed appears once per gain set in force there).
    s : ndarray of complex, shape (L, n)
        ``log(z) / Ts`` [1/s]; NaN for deadbeat poles.
    max_abs_z : ndarray, shape (L,)
        Spectral radius of each loop.
    stable : ndarray of bool, shape (L,)
        Finite gains and every ``|z| < 1``.
    nyquist_rad_s : float
        ``pi / Ts``.
    """

    mode: str
    speeds: Array
    s: CArray
    max_abs_z: Array
    stable: NDArray[np.bool_]
    nyquist_rad_s: float

    @property
    def slow(self) -> NDArray[np.bool_]:
        """Poles below ``SLOW_FRACTION * pi / Ts`` (finite ones only)."""
        return np.asarray(
            np.isfinite(self.s) & (np.abs(self.s) < SLOW_FRACTION * self.nyquist_rad_s)
        )


def mode_locus(mode: str, loops: Loops, Ts: float, delay: int) -> ModeLocus:
    """Closed-loop poles of every loop of ``loops`` with ``delay`` periods of delay."""
    z = np.linalg.eigvals(loop_matrices(loops, Ts, delay)).astype(np.complex128)
    dead = np.abs(z) < DEADBEAT
    s = np.where(dead, np.nan + 0j, np.log(np.where(dead, 1.0, z)) / Ts)
    rho = np.abs(z).max(axis=1)
    stable = loops.finite & (rho < 1.0)
    return ModeLocus(mode, loops.speeds, s, rho, stable, np.pi / Ts)


def campbell_points(locus: ModeLocus) -> tuple[Array, Array, Array]:
    """``(speed, frequency [Hz], damping)`` of every slow oscillatory closed-loop pole.

    One point per conjugate pair (``Im s > 0``); the frequency is the damped natural frequency
    ``Im s / 2 pi``.
    """
    s = locus.s
    keep = locus.slow & (s.imag > REAL_POLE)
    rows = np.nonzero(keep)[0]
    sel = s[keep]
    damping = -sel.real / np.abs(sel)
    return locus.speeds[rows], sel.imag / (2.0 * np.pi), np.asarray(damping, dtype=float)


def open_loop_split(cfg: Config, speeds: Array) -> tuple[Array, Array]:
    """Nutation and precession frequencies [Hz] of the uncontrolled rotor's conical modes.

    For each speed: the oscillatory (``Im > 0``) eigenvalues of ``A(Omega)`` whose mode is
    mostly tilt (:data:`CONICAL_SHARE` of ``I_e |tilt|^2 + m |translation|^2``); the highest
    frequency is the nutation, the lowest the precession. Where the conical modes are real
    (standstill) both are NaN; where they form an unstable flutter pair both equal its
    frequency, so the curve splits where gyroscopic stabilization sets in.
    """
    plant = continuous_plant(cfg, "normal")
    r = cfg.rotor
    weight = np.array([r.Ie, r.mass, r.Ie, r.mass])
    nut = np.full(speeds.size, np.nan)
    pre = np.full(speeds.size, np.nan)
    for k, w in enumerate(speeds):
        lam, V = np.linalg.eig(plant.A(float(w)))
        energy = weight[:, None] * np.abs(V[:4]) ** 2
        tilt = (energy[0] + energy[2]) / np.maximum(energy.sum(axis=0), np.finfo(float).tiny)
        f = lam.imag[(lam.imag > REAL_POLE) & (tilt > CONICAL_SHARE)] / (2.0 * np.pi)
        if f.size:
            nut[k], pre[k] = f.max(), f.min()
    return nut, pre


def nutation_asymptote_hz(cfg: Config, speeds: Array) -> Array:
    """The free rotor's nutation frequency ``Omega I_p / (2 pi I_e)`` [Hz]."""
    return np.asarray(speeds * cfg.rotor.Ip / (2.0 * np.pi * cfg.rotor.Ie), dtype=float)
