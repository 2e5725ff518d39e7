"""Model stage: the linearized radial rotor-bearing system (2020 paper, eqs. 4-10, 26-27).

Coordinates follow the paper: COG state ``x = [beta, x_s, alpha, y_s]``, sensor outputs
``y = [x_seA, x_seB, y_seA, y_seB]``, currents ``i = [i_xA, i_xB, i_yA, i_yB]``. The continuous
plant of every mode is ``z' = A(Omega) z + B_u u`` with ``z = [x, x']`` and ``y = C_s z``; a
mode keeps the columns of the currents whose actuator works, and a dead actuator keeps its
negative stiffness (hybrid/bias-flux bearings, paper Sec. V).

The rotor of the design is rigid (:func:`continuous_plant`); the rotor of the verification is
rigid body + bending modes (:func:`flexible_plant`, ``[[bending]]``): per mode an x and a y copy
of the modal coordinate ``q``, ``m q'' + 2 zeta m w0 q' + m w0^2 q + g Omega J q' = phi_a^T f``,
driven by the actuator forces through the shape's values at the actuator planes, the negative
stiffness acting at the actuator planes on the rigid plus flexible displacement, the sensors
reading rigid plus flexible motion. Without bending modes it is :func:`continuous_plant`.

The loop the firmware closes also holds the current amplifiers: :func:`with_amplifier` extends a
plant with one first-order lag per working coil (``amplifier.bandwidth_hz``), and
:func:`loop_plant` is the plant every consumer of the implemented loop uses (verification,
sensitivity, noise, simulation).
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.config.sections import Rotor
from amb_codegen.interface import LAW_MODES, Mode

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: A mode with a control law (:class:`amb_codegen.interface.Mode`): its actuators and the
#: sensors its integrators act on.
ModeSpec = Mode

#: The three modes with a law, by name, in the order the firmware numbers them (0, 1, 2).
MODES: dict[str, Mode] = LAW_MODES
MODE_NAMES: tuple[str, ...] = tuple(LAW_MODES)


@dataclass(frozen=True)
class RotorMatrices:
    """The matrices of eq. (9): ``M x'' + G(Omega) x' - B K_x B^T x = B K_i i``, ``y = C x``.

    ``G1`` is ``G(Omega) / Omega`` so that ``G(Omega) = Omega * G1``.
    """

    M: Array
    G1: Array
    B: Array
    Kx: Array
    Ki: Array
    C: Array

    def G(self, omega: float) -> Array:
        """Gyroscopic matrix G(Omega) of eq. (5)."""
        return omega * self.G1


def rotor_matrices(cfg: Config) -> RotorMatrices:
    """Build M, G/Omega, B, K_x (per direction), K_i and C from the configuration (eqs. 5-10)."""
    r, A, Bb = cfg.rotor, cfg.bearing_a, cfg.bearing_b
    a, b, c, d = A.position, Bb.position, cfg.sensor_a, cfg.sensor_b
    M = np.diag([r.Ie, r.mass, r.Ie, r.mass])
    G1 = np.zeros((4, 4))
    G1[0, 2] = r.Ip
    G1[2, 0] = -r.Ip
    B = np.array([[a, b, 0, 0], [1, 1, 0, 0], [0, 0, a, b], [0, 0, 1, 1]], dtype=float)
    Kx = np.diag([A.kx[0], Bb.kx[0], A.kx[1], Bb.kx[1]])
    Ki = np.diag([A.ki, Bb.ki, A.ki, Bb.ki])
    C = np.array([[c, 1, 0, 0], [d, 1, 0, 0], [0, 0, c, 1], [0, 0, d, 1]], dtype=float)
    return RotorMatrices(M=M, G1=G1, B=B, Kx=Kx, Ki=Ki, C=C)


@dataclass(frozen=True)
class ContinuousPlant:
    """``z' = A z + B u + E f + W w``, ``y = C z`` for one mode.

    ``z = [x, x']`` (8 states) for the rotor of :func:`continuous_plant`, followed by the coil
    currents once :func:`with_amplifier` adds them (then ``u`` is the current reference).
    ``f`` is the generalized load on the COG coordinates, ``[torque_beta N m, F_x N,
    torque_alpha N m, F_y N]`` (``M x'' = ... + f``): static load, unbalance. ``w`` is noise on
    the current each working coil carries (around what its amplifier delivers): its input
    ``W`` is the rotor's current input; ``None`` means ``B`` (no amplifier states).
    """

    A0: Array
    A1: Array
    B: Array
    C: Array
    mode: ModeSpec
    E: Array
    W: Array | None = None

    @property
    def current_input(self) -> Array:
        """Input matrix of the noise on the coil currents, ``W`` (``B`` without amplifier)."""
        return self.B if self.W is None else self.W

    def A(self, omega: float) -> Array:
        """Dynamic matrix at speed ``omega``: ``A0 + omega * A1`` (affine in Omega)."""
        return self.A0 + omega * self.A1


def continuous_plant(cfg: Config, mode: str) -> ContinuousPlant:
    """Continuous state space of ``mode`` (eqs. 9 and 26-27), affine in the speed."""
    spec = MODES[mode]
    rm = rotor_matrices(cfg)
    Minv = np.linalg.inv(rm.M)
    Z = np.zeros((4, 4))
    A0 = np.block([[Z, np.eye(4)], [Minv @ rm.B @ rm.Kx @ rm.B.T, Z]])
    A1 = np.block([[Z, Z], [Z, -Minv @ rm.G1]])
    Bfull = np.vstack([Z, Minv @ rm.B @ rm.Ki])
    Bu = Bfull[:, list(spec.actuators)]
    Cs = np.hstack([rm.C, Z])
    E = np.vstack([Z, Minv])
    return ContinuousPlant(A0=A0, A1=A1, B=Bu, C=Cs, mode=spec, E=E)


#: States before the first bending mode's: the rigid rotor's ``[x, x']``.
RIGID_STATES = 8
#: States per bending mode: ``[q_x, q_y, q_x', q_y']``.
MODE_STATES = 4


def bending_states(k: int) -> slice:
    """The states of bending mode ``k`` (``[q_x, q_y, q_x', q_y']``) in :func:`flexible_plant`'s
    state, before any coil current."""
    start = RIGID_STATES + MODE_STATES * k
    return slice(start, start + MODE_STATES)


def _shape(values: tuple[float, float]) -> Array:
    """A mode's x and y copies seen at the planes A, B of both directions, (4, 2): the
    columns ``q_x``, ``q_y``, the rows in the order ``[xA, xB, yA, yB]``."""
    out = np.zeros((4, 2))
    out[0:2, 0] = values
    out[2:4, 1] = values
    return out


def flexible_plant(cfg: Config, mode: str) -> ContinuousPlant:
    """:func:`continuous_plant` with the bending modes of ``[[bending]]`` appended to the state.

    The state is ``[x, x', (q_x, q_y, q_x', q_y') per mode]`` (:func:`bending_states`). With
    ``Phi_a`` and ``Phi_s`` the shapes at the actuator and the sensor planes (each mode's x copy
    in x, its y copy in y), the actuator forces are ``f = K_x (B^T x + Phi_a q) + K_i i`` and
    drive ``M x'' + G x' = B f`` and ``m_k q_k'' + 2 zeta_k m_k w_k q_k' + m_k w_k^2 q_k +
    g_k Omega J q_k' = Phi_ak^T f`` (``J = [[0, 1], [-1, 0]]`` as the rigid ``G`` couples beta
    and alpha); the sensors read ``y = C x + Phi_s q``. The COG load ``f`` of ``E`` does not
    drive the modes. Without bending modes the result is :func:`continuous_plant`'s.
    """
    rigid = continuous_plant(cfg, mode)
    if not cfg.bending:
        return rigid
    spec = MODES[mode]
    rm = rotor_matrices(cfg)
    Minv = np.linalg.inv(rm.M)
    nm = len(cfg.bending)
    n = RIGID_STATES + MODE_STATES * nm
    Pa = np.hstack([_shape(b.actuator) for b in cfg.bending])  # (4, 2 nm): [q_x, q_y] per mode
    Ps = np.hstack([_shape(b.sensor) for b in cfg.bending])
    disp = np.zeros((4, n))  # displacement at the actuator planes: B^T x + Phi_a q
    disp[:, :4] = rm.B.T
    q_at = [RIGID_STATES + MODE_STATES * k + j for k in range(nm) for j in (0, 1)]
    disp[:, q_at] = Pa
    force_x = rm.Kx @ disp  # actuator forces of the displacement (negative stiffness)
    A0 = np.zeros((n, n))
    A1 = np.zeros((n, n))
    A0[:8, :8] = rigid.A0
    A1[:8, :8] = rigid.A1
    A0[4:8] = Minv @ rm.B @ force_x
    Bfull = np.zeros((n, 4))
    Bfull[4:8] = Minv @ rm.B @ rm.Ki
    J = np.array([[0.0, 1.0], [-1.0, 0.0]])
    C = np.zeros((4, n))
    C[:, :4] = rm.C
    for k, b in enumerate(cfg.bending):
        s = bending_states(k)
        q, v = slice(s.start, s.start + 2), slice(s.start + 2, s.stop)
        w0 = 2.0 * math.pi * b.frequency_hz
        pa = Pa[:, 2 * k : 2 * k + 2]
        A0[q, v] = np.eye(2)
        A0[v] = pa.T @ force_x / b.modal_mass
        A0[v, q] -= w0**2 * np.eye(2)
        A0[v, v] -= 2.0 * b.damping * w0 * np.eye(2)
        A1[v, v] = -b.gyroscopic / b.modal_mass * J
        Bfull[v] = pa.T @ rm.Ki / b.modal_mass
        C[:, q] = Ps[:, 2 * k : 2 * k + 2]
    E = np.zeros((n, 4))
    E[4:8] = Minv
    return ContinuousPlant(A0=A0, A1=A1, B=Bfull[:, list(spec.actuators)], C=C, mode=spec, E=E)


def with_amplifier(plant: ContinuousPlant, bandwidth_hz: float) -> ContinuousPlant:
    """``plant`` with a first-order current loop per working coil: ``i' = w_a (u - i)``.

    The coil currents ``i`` are appended to the state; the reference ``u`` becomes the input,
    ``C`` and ``E`` get zero columns / rows, and the current noise ``w`` keeps acting where the
    current acts (``W``). ``bandwidth_hz = 0`` is the ideal amplifier: ``plant`` unchanged.
    """
    if bandwidth_hz == 0.0:
        return plant
    wa = 2.0 * math.pi * bandwidth_hz
    n, m = plant.B.shape
    A0 = np.zeros((n + m, n + m))
    A0[:n, :n] = plant.A0
    A0[:n, n:] = plant.B
    A0[n:, n:] = -wa * np.eye(m)
    A1 = np.zeros((n + m, n + m))
    A1[:n, :n] = plant.A1
    B = np.vstack([np.zeros((n, m)), wa * np.eye(m)])
    C = np.hstack([plant.C, np.zeros((plant.C.shape[0], m))])
    E = np.vstack([plant.E, np.zeros((m, plant.E.shape[1]))])
    W = np.vstack([plant.current_input, np.zeros((m, m))])
    return ContinuousPlant(A0=A0, A1=A1, B=B, C=C, mode=plant.mode, E=E, W=W)


def loop_plant(cfg: Config, mode: str) -> ContinuousPlant:
    """The plant of the implemented loop of ``mode``: the rotor with its bending modes
    (:func:`flexible_plant`; the rigid :func:`continuous_plant` without ``[[bending]]``) and
    the amplifiers of its working coils (:func:`with_amplifier`, ``amplifier.bandwidth_hz``)."""
    return with_amplifier(flexible_plant(cfg, mode), cfg.amplifier.bandwidth_hz)


@dataclass(frozen=True)
class DiscretePlants:
    """Zero-order-hold discretizations at period ``Ts`` for a vector of speeds.

    ``Phi[k]``, ``Gamma[k]`` (currents, or current references with amplifier states),
    ``Gd[k]`` (COG load ``f`` held over the period) and ``Gw[k]`` (current noise held over the
    period) belong to ``speeds[k]``; ``C`` is speed-independent.
    """

    speeds: Array
    Phi: Array
    Gamma: Array
    C: Array
    Ts: float
    mode: ModeSpec
    Gd: Array
    Gw: Array


#: Bytes of zero-order holds :func:`discretize` keeps for a repeated call (least recently used
#: out first): the nominal plants of every mode on the fine grid, which the verification, the
#: noise, the loads, the touchdown budget and the re-verification each discretize again.
ZOH_CACHE_BYTES = 24 * 2**20

_zoh_cache: OrderedDict[bytes, DiscretePlants] = OrderedDict()
_zoh_bytes = 0
_zoh_lock = threading.Lock()


def _zoh_key(plant: ContinuousPlant, speeds: Array, Ts: float) -> bytes:
    """A digest of everything :func:`discretize` reads: the arrays by content, the mode, ``Ts``."""
    h = hashlib.blake2b(digest_size=32)
    for a in (plant.A0, plant.A1, plant.B, plant.C, plant.E, plant.current_input, speeds):
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    h.update(repr((plant.mode, float(Ts))).encode())
    return h.digest()


def _copy(d: DiscretePlants) -> DiscretePlants:
    return DiscretePlants(
        speeds=d.speeds.copy(),
        Phi=d.Phi.copy(),
        Gamma=d.Gamma.copy(),
        C=d.C.copy(),
        Ts=d.Ts,
        mode=d.mode,
        Gd=d.Gd.copy(),
        Gw=d.Gw.copy(),
    )


def _nbytes(d: DiscretePlants) -> int:
    return sum(a.nbytes for a in (d.speeds, d.Phi, d.Gamma, d.C, d.Gd, d.Gw))


def discretize(
    plant: ContinuousPlant, speeds: Array, Ts: float, cache: bool = True
) -> DiscretePlants:
    """ZOH discretization of ``plant`` at every speed, batched in one ``scipy.linalg.expm``.

    Uses the augmented-matrix identity ``expm([[A, B], [0, 0]] Ts) = [[Phi, Gamma], [0, I]]``.

    The same plant on the same speeds is discretized by several stages; the last results
    (:data:`ZOH_CACHE_BYTES`) are kept, keyed by a digest of every input array's content, and
    returned as copies, equal to the bit to a new computation. ``cache=False`` neither looks
    up nor keeps (a plant met once, say a tolerance corner's).
    """
    global _zoh_bytes
    speeds = np.asarray(speeds, dtype=float).reshape(-1)
    if not cache:
        return _discretize(plant, speeds, Ts)
    key = _zoh_key(plant, speeds, Ts)
    with _zoh_lock:
        hit = _zoh_cache.get(key)
        if hit is not None:
            _zoh_cache.move_to_end(key)
            return _copy(hit)
    out = _discretize(plant, speeds, Ts)
    size = _nbytes(out)
    if size <= ZOH_CACHE_BYTES:
        with _zoh_lock:
            if key not in _zoh_cache:
                _zoh_cache[key] = _copy(out)
                _zoh_bytes += size
            while _zoh_bytes > ZOH_CACHE_BYTES:
                _, old = _zoh_cache.popitem(last=False)
                _zoh_bytes -= _nbytes(old)
    return out


def _discretize(plant: ContinuousPlant, speeds: Array, Ts: float) -> DiscretePlants:
    n, m = plant.B.shape
    inputs = np.hstack([plant.B, plant.E, plant.current_input])
    w = inputs.shape[1]
    nd = plant.E.shape[1]
    aug = np.zeros((speeds.size, n + w, n + w))
    aug[:, :n, :n] = plant.A0[None] + speeds[:, None, None] * plant.A1[None]
    aug[:, :n, n:] = inputs[None]
    E = scipy.linalg.expm(aug * Ts)
    return DiscretePlants(
        speeds=speeds,
        Phi=np.ascontiguousarray(E[:, :n, :n]),
        Gamma=np.ascontiguousarray(E[:, :n, n : n + m]),
        C=plant.C,
        Ts=Ts,
        mode=plant.mode,
        Gd=np.ascontiguousarray(E[:, :n, n + m : n + m + nd]),
        Gw=np.ascontiguousarray(E[:, :n, n + m + nd :]),
    )


def _coil_split(plant: ContinuousPlant) -> int:
    """States before the coil currents (:func:`with_amplifier`'s), or all of them without."""
    return int(plant.A0.shape[0] - (plant.B.shape[1] if plant.W is not None else 0))


def current_input(plant: ContinuousPlant) -> Array:
    """The columns through which the coils' current gains (k_i) enter ``plant``: ``B`` of the
    rotor, or the rotor's block of ``A0`` once :func:`with_amplifier` made the currents states."""
    r = _coil_split(plant)
    return plant.B if plant.W is None else plant.A0[:r, r:]


def gain_free_key(plant: ContinuousPlant) -> bytes:
    """A digest of ``plant`` without its :func:`current_input`: plants equal up to their
    current gains have the same key (:func:`rescaled`)."""
    r = _coil_split(plant)
    h = hashlib.blake2b(digest_size=32)
    parts = [plant.A1, plant.C, plant.E, plant.A0[:, :r]]
    if plant.W is not None:
        parts += [plant.A0[r:, r:], plant.B, plant.W[r:]]
    for a in parts:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    h.update(repr(plant.mode).encode())
    return h.digest()


def rescaled(
    base: ContinuousPlant, zoh: DiscretePlants, other: ContinuousPlant
) -> DiscretePlants | None:
    """The ZOH of ``other`` from ``zoh`` (``base``'s), when ``other`` is ``base`` with each
    working coil's current gain times a factor ``f`` (a tolerance corner's k_i); else None.

    Exact in exact arithmetic: without amplifier states ``Gamma`` is linear in the input's
    columns (``Gamma F``, ``F = diag(f)``); with them (the currents are the last states) the
    plant is ``T A T^-1`` with ``T = diag(I, F^-1)`` and the reference input unchanged, so
    ``Phi' = T Phi T^-1``, ``Gamma' = T Gamma F``, ``Gd' = T Gd`` and ``Gw' = T Gw F``. The
    entries differ from a new ``expm`` by its round-off (a few units in the last place).
    """
    if gain_free_key(base) != gain_free_key(other) or (base.W is None) != (other.W is None):
        return None
    b, o = current_input(base), current_input(other)
    if b.shape != o.shape or not np.all(np.any(b != 0.0, axis=0)):
        return None
    f = np.einsum("ij,ij->j", o, b) / np.einsum("ij,ij->j", b, b)
    if not np.allclose(o, b * f, rtol=1e-14, atol=0.0) or not np.all(f > 0.0):
        return None
    bw, ow = base.W, other.W
    if ow is not None and bw is not None:  # the current noise enters where the current does
        if not np.allclose(ow[: b.shape[0]], bw[: b.shape[0]] * f, rtol=1e-14, atol=0.0):
            return None
    if other.W is None:
        return replace(zoh, Gamma=zoh.Gamma * f, Gw=zoh.Gw * f)
    r = b.shape[0]
    n = zoh.Phi.shape[1]
    coil = (
        f[None, :] / f[:, None]
    )  # (T . F)[i, j] on the coils' rows and columns: 1 on the diagonal
    S = np.ones((n, n))
    S[:r, r:] = f[None, :]
    S[r:, :r] = 1.0 / f[:, None]
    S[r:, r:] = coil
    rows = np.ones((n, f.size))  # T (.) F for inputs scaled like the currents
    rows[:r] = f[None, :]
    rows[r:] = coil
    Gd = zoh.Gd.copy()
    Gd[:, r:] /= f[:, None]
    return replace(zoh, Phi=zoh.Phi * S, Gamma=zoh.Gamma * rows, Gd=Gd, Gw=zoh.Gw * rows)


def unbalance_load(rotor: Rotor, e: float, chi: float, omega: Array) -> tuple[CArray, CArray]:
    """Phasors of the rotating unbalance load on ``[torque_beta, F_x, torque_alpha, F_y]``:
    the static (``e`` [m]) and the couple (``chi`` [rad]) unbalance's, (S, 4) each.

    At phase 0 the COG's offset and the principal axis's tilt both point along x.
    """
    w2 = np.asarray(omega, dtype=float).reshape(-1) ** 2
    static = np.zeros((w2.size, 4), dtype=np.complex128)
    static[:, 1] = rotor.mass * e * w2
    static[:, 3] = -1j * static[:, 1]
    couple = np.zeros((w2.size, 4), dtype=np.complex128)
    couple[:, 0] = (rotor.Ie - rotor.Ip) * chi * w2
    couple[:, 2] = -1j * couple[:, 0]
    return static, couple
