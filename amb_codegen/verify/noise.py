"""Noise propagation through the implemented loop, computed exactly (discrete Lyapunov).

White noise of variance ``sigma_v^2`` on each of the four sensor signals the law reads and of
``sigma_w^2`` on the current each working coil carries (held over the period, around what its
amplifier delivers; ``noise.sensor_rms``, ``noise.current_rms``) drives the closed loop of
:func:`amb_codegen.law.statespace.closed_loop_io`, ``X+ = A X + Bv v + Bi w``. Its stationary
state covariance solves ``S = A S A^T + sigma_v^2 Bv Bv^T + sigma_w^2 Bi Bi^T``; the reference
``u = Cu X + Dv v`` then has the variance ``diag(Cu S Cu^T + sigma_v^2 Dv Dv^T)`` per coil and
the rotor at the sensors ``y = Cy X`` the variance ``diag(Cy S Cy^T)``.

:func:`lyapunov` solves a stack of loops at once by the doubling (Smith) iteration
``S <- S + A_k S A_k^T``, ``A_k <- A_k^2``, which after ``k`` steps sums the first ``2^k``
periods of the impulse response.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.law.statespace import ClosedLoop
from amb_codegen.verify.loops import Loops, eigvals_kept, loop_io, mode_loops

Array = NDArray[np.float64]

#: Doubling steps at most: 2^40 periods, far beyond the slowest admissible pole (|z| = 1 -
#: Ts decay_rate_min, a time constant of 10^4 periods at the default margins).
MAX_DOUBLINGS = 40
#: The iteration stops once the added term is below this fraction of the sum (round-off).
REL_TOL = 1e-13


def lyapunov(A: Array, Q: Array) -> Array:
    """Solve ``S = A S A^T + Q`` for a stack of stable ``A`` (L, n, n), ``Q`` (L, n, n).

    The stability check's eigenvalues are the verification's when ``A`` are its loops
    (:func:`~amb_codegen.verify.loops.eigvals_kept`).

    Raises
    ------
    ValueError
        A loop whose sum does not converge (an unstable or marginally stable loop).
    """
    if A.shape[0] and float(np.abs(eigvals_kept(A)).max()) >= 1.0:
        raise ValueError("the noise of an unstable loop has no stationary variance")
    S = np.array(Q, dtype=float)
    Ak = np.array(A, dtype=float)
    for _ in range(MAX_DOUBLINGS):
        add = Ak @ S @ np.swapaxes(Ak, 1, 2)
        S = S + add
        Ak = Ak @ Ak
        scale = np.abs(S).max(axis=(1, 2), keepdims=True)
        if np.all(np.abs(add) <= REL_TOL * scale):
            return np.asarray(S, dtype=np.float64)
    raise ValueError("the noise of a loop did not converge (a pole too close to |z| = 1)")


@dataclass(frozen=True)
class LoopNoise:
    """Stationary noise of each loop: ``ref`` rms per driven coil [A] (L, nu), ``pos`` rms of
    the rotor at each sensor [m] (L, 4)."""

    ref: Array
    pos: Array


def loop_noise(cl: ClosedLoop, sensor_rms: float, current_rms: float) -> LoopNoise:
    """The reference and position rms of every loop of ``cl`` (see the module docstring)."""
    Bv, Bi = cl.Bv, cl.Bi
    Q = sensor_rms**2 * Bv @ np.swapaxes(Bv, 1, 2) + current_rms**2 * Bi @ np.swapaxes(Bi, 1, 2)
    S = lyapunov(cl.A, Q)
    ref = np.einsum("lij,ljk,lik->li", cl.Cu, S, cl.Cu) + sensor_rms**2 * np.einsum(
        "lij,lij->li", cl.Dv, cl.Dv
    )
    pos = np.einsum("ij,ljk,ik->li", cl.Cy, S, cl.Cy)
    return LoopNoise(ref=np.sqrt(np.maximum(ref, 0.0)), pos=np.sqrt(np.maximum(pos, 0.0)))


@dataclass(frozen=True)
class ModeNoise:
    """The noise of one mode over the fine grid, at the firmware's delay.

    ``speeds`` (S,) [rad/s]; ``ref`` (S, nu) [A] and ``pos`` (S, 4) [m]: the largest rms
    over the gain sets in force at each speed.
    """

    mode: str
    speeds: Array
    ref: Array
    pos: Array
    sensor_rms: float
    current_rms: float

    @property
    def worst_ref(self) -> float:
        """Largest reference rms of any coil at any speed [A]."""
        return float(self.ref.max())

    @property
    def worst_pos(self) -> float:
        """Largest position rms at any sensor and speed [m]."""
        return float(self.pos.max())


def loops_noise(
    loops: Loops, Ts: float, delay: int, sensor_rms: float, current_rms: float
) -> ModeNoise:
    """:func:`loop_noise` of ``loops``, the worst gain set per grid speed."""
    ok = loops.finite
    n = loop_noise(_subset(loop_io(loops, Ts, delay), ok), sensor_rms, current_rms)
    S = loops.grid.size
    ref = np.zeros((S, n.ref.shape[1]))
    pos = np.zeros((S, 4))
    rows = loops.rows[ok]
    np.maximum.at(ref, rows, n.ref)
    np.maximum.at(pos, rows, n.pos)
    return ModeNoise(loops.law.mode.name, loops.grid, ref, pos, sensor_rms, current_rms)


def mode_noise(
    cfg: Config,
    sched: ModeSchedule,
    sensor_rms: float | None = None,
    current_rms: float | None = None,
) -> ModeNoise:
    """The noise of mode ``sched`` on the fine grid at ``verify.delay_periods`` (rms default:
    ``noise.sensor_rms`` and ``noise.current_rms``)."""
    sv = cfg.noise.sensor_rms if sensor_rms is None else sensor_rms
    sw = cfg.noise.current_rms if current_rms is None else current_rms
    return loops_noise(mode_loops(cfg, sched), cfg.Ts, cfg.verify.delay_periods, sv, sw)


def adc_step_rms(cfg: Config) -> float:
    """rms of uniform noise of +-1 step of the coarsest position ADC channel,
    ``2 LSB / sqrt(12)`` [m] (``board.position_gain``)."""
    lsb = max(abs(g) for g in cfg.board.position_gain)
    return float(2.0 * lsb / np.sqrt(12.0))


def _subset(cl: ClosedLoop, keep: NDArray[np.bool_]) -> ClosedLoop:
    return ClosedLoop(
        A=cl.A[keep],
        Bd=cl.Bd[keep],
        Bv=cl.Bv[keep],
        Bi=cl.Bi[keep],
        Cy=cl.Cy,
        Cu=cl.Cu[keep],
        Dv=cl.Dv[keep],
    )


#: A reference whose noise reaches this share of ``limits.current_max`` (rms) saturates in
#: 4.6 % of its periods (a Gaussian beyond 2 sigma): the verified loop, which is the
#: unsaturated one, no longer describes the machine, and ``build`` refuses.
SATURATION_SHARE = 0.5


def saturation_refusals(cfg: Config, noise: dict[str, ModeNoise]) -> tuple[str, ...]:
    """One line per mode whose reference noise reaches :data:`SATURATION_SHARE` of
    ``limits.current_max`` somewhere on the grid, with the speed band (empty: none does)."""
    limit = SATURATION_SHARE * cfg.limits.current_max
    out = []
    for name, m in noise.items():
        over = m.speeds[m.ref.max(axis=1) >= limit]
        if over.size:
            out.append(
                f"{name}: reference noise {m.worst_ref:.2f} A rms at {cfg.noise.sensor_rms * 1e6:g}"
                f" um + {cfg.noise.current_rms * 1e3:g} mA between {over.min():.0f} and "
                f"{over.max():.0f} rad/s reaches {limit:g} A, half of limits.current_max: the "
                "references saturate in more than 4.6 % of the periods there"
            )
    return tuple(out)
