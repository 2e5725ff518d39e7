"""An independent model of the paper's equations, written out in the tests' own terms.

Used to check the package's model and design against a second computation: matrices from the
2020 paper's eqs. 5-10 and 26-27 typed in directly, ZOH by ``scipy.signal.cont2discrete`` and
LQR by ``control.dlqr`` point by point.
"""

from __future__ import annotations

import control
import numpy as np
import scipy.signal
from numpy.typing import NDArray

from amb_codegen.config import Config

Array = NDArray[np.float64]


def plant(cfg: Config, omega: float, working: str) -> tuple[Array, Array, Array]:
    """A(Omega), B, C of eq. (9) with only the currents of ``working`` ('AB', 'A' or 'B')."""
    m, Ip, Ie = cfg.rotor.mass, cfg.rotor.Ip, cfg.rotor.Ie
    a, b = cfg.bearing_a.position, cfg.bearing_b.position
    c, d = cfg.sensor_a, cfg.sensor_b
    (kAx, kAy), (kBx, kBy) = cfg.bearing_a.kx, cfg.bearing_b.kx
    kiA, kiB = cfg.bearing_a.ki, cfg.bearing_b.ki
    M = np.diag([Ie, m, Ie, m])
    G = np.array([[0, 0, Ip * omega, 0], [0, 0, 0, 0], [-Ip * omega, 0, 0, 0], [0, 0, 0, 0]])
    B = np.array([[a, b, 0, 0], [1, 1, 0, 0], [0, 0, a, b], [0, 0, 1, 1]])
    Kx = np.diag([kAx, kBx, kAy, kBy])
    Ki = np.diag([kiA, kiB, kiA, kiB])
    C = np.array([[c, 1, 0, 0], [d, 1, 0, 0], [0, 0, c, 1], [0, 0, d, 1]])
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [Mi @ B @ Kx @ B.T, -Mi @ G]])
    Bu = np.vstack([np.zeros((4, 4)), Mi @ B @ Ki])
    cols = {"AB": [0, 1, 2, 3], "A": [0, 2], "B": [1, 3]}[working]
    return A, Bu[:, cols], np.hstack([C, np.zeros((4, 4))])


def zoh(A: Array, B: Array, Ts: float) -> tuple[Array, Array]:
    """ZOH discretization by scipy.signal."""
    Phi, Gam, *_ = scipy.signal.cont2discrete((A, B, np.eye(A.shape[0]), 0), Ts, method="zoh")
    return np.asarray(Phi), np.asarray(Gam)


def fault_lqr(cfg: Config, omega: float, mode: str) -> tuple[Array, Array, Array]:
    """K (2x10) of eqs. 39-44 with control.dlqr, and the extended Phi_e, Gamma_e."""
    working = {"fault_A": "B", "fault_B": "A"}[mode]
    sensors = {"fault_A": [1, 3], "fault_B": [0, 2]}[mode]
    A, B, C = plant(cfg, omega, working)
    Phi, Gam = zoh(A, B, cfg.Ts)
    C2 = C[sensors]
    Pe = np.block([[Phi, np.zeros((8, 2))], [-C2, np.eye(2)]])
    Ge = np.vstack([Gam, np.zeros((2, 2))])
    r = cfg.fault_design.radius
    q = np.array(cfg.fault_design.q)
    q[8:] *= cfg.fault_design.integral_weight_factor[["fault_A", "fault_B"].index(mode)]
    K, _, _ = control.dlqr(Pe / r, Ge / r, np.diag(q), np.diag(cfg.fault_design.r))
    return np.asarray(K), Pe, Ge


def eq29(cfg: Config) -> float:
    """Omega_uc of eq. (29) for fault mode A (bearing B alone), isotropic k_xA."""
    m, Ip, Ie = cfg.rotor.mass, cfg.rotor.Ip, cfg.rotor.Ie
    a, b = cfg.bearing_a.position, cfg.bearing_b.position
    kxA = cfg.bearing_a.kx[0]
    return float(abs((Ie + b * m * a) * np.sqrt(b * kxA * m * (a - b)) / (Ip * b * m)))


def eq34(cfg: Config) -> float:
    """|lambda| of the unreachable mode, eq. (34), fault mode A."""
    m = cfg.rotor.mass
    a, b = cfg.bearing_a.position, cfg.bearing_b.position
    kxA = cfg.bearing_a.kx[0]
    return float(np.sqrt(-b * m * kxA * (a - b) + 0j).imag / abs(b * m))
