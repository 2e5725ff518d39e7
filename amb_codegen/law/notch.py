"""Unbalance rejection: the generalized notch of Herzog et al. (1996) as a series element of
the law (:class:`Notch`).

Herzog's notch on the four sensor channels is ``N(s) = eps (T_r s - T_i Omega) / (s^2 +
Omega^2)`` (a 4 x 4 complex ``T = T_r + j T_i``) in a feedback loop around the controller's
input. Near ``s = j Omega`` it is ``eps T / (2 (s - j Omega))``: closed with the loop it sees,
``L(j Omega)`` (the transfer from its output back to its input, negative feedback), its poles
sit at ``j Omega - (eps / 2) T L(j Omega)``, so ``T = L(j Omega)^-1`` puts all of them at
``-eps/2`` whatever the loop.

The firmware runs it discretized per period ``Ts`` at ``theta = Omega Ts`` (the measured
speed): per channel one complex state ``c`` (two real ones), rotated by ``theta`` each period::

    c+ = e^(j theta) ((1 - lam) c + mu w x),   mu = eps Ts

with ``x`` the notch's input and ``n = w Re{T D (c - c_{k-1})}`` its output, ``D = 1 / (1 -
e^(-j theta))`` (:func:`output_factor`: the state's difference has no DC gain, and ``D`` makes
it ``T`` at the synchronous frequency; the block holds ``T' = T D``, :func:`output_gain`).
:func:`gain_matrix` gives ``T`` from ``L`` per objective:

* **force** rejection: ``x`` is the law's input ``e = y - n``: the law no longer sees the
  synchronous component, its synchronous current goes to 0 and the rotor spins about its
  principal axis; ``L = S`` (the sensitivity at the law's input);
* **displacement** rejection: ``x`` is the measured ``y`` and the law reads ``e = y + n``: the
  synchronous orbit at the sensors goes to 0; ``L = I - S``.

``w`` in [0, 1] is the fade (:func:`fade_weight`: 1 inside the band, 0 beyond ``fade`` from
it), on the input and the output; the leak ``lam = (1 - w^2) mu / 2`` keeps the poles at
``e^(j theta) (1 - mu/2)`` (a decay of ``-ln(1 - mu/2) / Ts ~ eps / 2``) at every ``w``: the fade
moves no pole, and at ``w = 0`` the state decays to 0 on its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from amb_codegen.law.term import Linear, StateVar, Term

if TYPE_CHECKING:
    from amb_codegen.law.description import ModeLaw

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: The two objectives (``unbalance_rejection.objective``).
OBJECTIVES = ("force", "displacement")


def fade_weight(speed: Array, band: tuple[float, float], fade: float) -> Array:
    """The notch's weight ``w`` at ``speed`` [rad/s]: 1 on ``band``, falling linearly to 0 at
    ``fade`` below and above it."""
    lo, hi = band
    w = np.minimum((np.asarray(speed) - (lo - fade)) / fade, ((hi + fade) - speed) / fade)
    return np.asarray(np.clip(w, 0.0, 1.0), dtype=np.float64)


def table_points(speeds: Array, band: tuple[float, float], fade: float) -> NDArray[np.bool_]:
    """The table points whose notch gains are tabulated: those the scheduler can hold where the
    notch runs, within one table spacing below the fade-in's start (below, ``T = 0``: near
    standstill ``S -> 0`` and ``T`` would be huge)."""
    s = np.asarray(speeds, dtype=np.float64)
    spacing = float(np.diff(s).max()) if s.size > 1 else 0.0
    return np.asarray(s >= band[0] - fade - spacing, dtype=np.bool_)


def channels(objective: str, actuators: tuple[int, ...]) -> tuple[int, ...]:
    """The sensor channels the notch reads: all four, except for displacement rejection in a
    mode with one bearing (``actuators``: its two coils), which can null the orbit at one plane
    only: that bearing's sensors (the same indices in the C interface's order)."""
    if objective == "displacement" and len(actuators) < 4:
        return tuple(sorted(actuators))
    return (0, 1, 2, 3)


def gain_matrix(loop: CArray, objective: str, chans: tuple[int, ...] = (0, 1, 2, 3)) -> CArray:
    """Herzog's ``T`` (..., 4, m) from the sensitivity ``S`` (..., 4, 4) at the law's input at
    ``z = e^(j Omega Ts)``: ``L = S`` (force) or ``I - S`` (displacement), read at the notch's
    channels (``L_E``, m x 4), and ``T`` its right inverse (``L_E T = I``; ``L^-1`` for m = 4)."""
    S = np.asarray(loop, dtype=np.complex128)
    L = S if objective == "force" else np.eye(4) - S
    LE = L[..., list(chans), :]
    LH = np.conj(np.swapaxes(LE, -1, -2))
    return np.asarray(LH @ np.linalg.inv(LE @ LH), dtype=np.complex128)


def output_factor(theta: Array) -> CArray:
    """``1 / (1 - e^(-j theta)) = 1/2 - (j/2) cot(theta/2)``: the factor of the differenced
    output ``n = w Re{T D (c_k - c_{k-1})}``, which makes it ``T`` at ``z0`` (the difference
    has no DC gain: the notch leaves the static stiffness and the integrators alone). A scalar
    per speed: the firmware computes it from the measured speed and tabulates ``T`` only."""
    return np.asarray(1.0 / (1.0 - np.exp(-1j * np.asarray(theta))), dtype=np.complex128)


def output_gain(T: CArray, theta: Array) -> CArray:
    """``T' = T / (1 - e^(-j theta))`` (:func:`output_factor`)."""
    return np.asarray(T * output_factor(theta)[..., None, None], dtype=np.complex128)


def leak(mu: float, w: Array) -> Array:
    """The leak ``lam = (1 - w^2) mu / 2`` that keeps the poles in place during the fade."""
    return np.asarray((1.0 - np.asarray(w) ** 2) * mu / 2.0, dtype=np.float64)


def pole_radius(mu: float) -> float:
    """``|z|`` of every notch pole in the ideal loop (``T = L^-1`` exactly): ``1 - mu/2``."""
    return 1.0 - mu / 2.0


def _empty() -> Array:
    return np.zeros(0)


def _empty_c() -> CArray:
    return np.zeros((0, 4, 4), dtype=np.complex128)


@dataclass(frozen=True, eq=False)
class Notch(Term):
    """The generalized notch in front of every other term, one set of figures per loop.

    ``theta`` (L,) is ``Omega Ts`` of each loop, ``weight`` (L,) its fade ``w``, ``T``
    (L, 4, m) the output gain ``T'`` in force (the table's, :func:`output_gain` of Herzog's
    ``T`` at the table speed, as the scheduler holds it), ``mu`` the
    gain ``eps Ts``, ``channels`` the m sensor channels it reads (:func:`channels`). State per
    loop: ``[Re c, Im c, Re c_{k-1}, Im c_{k-1}]`` (m each). Compared by identity (it holds arrays).
    """

    objective: str = "force"
    mu: float = 0.0
    theta: Array = field(default_factory=_empty)
    weight: Array = field(default_factory=_empty)
    T: CArray = field(default_factory=_empty_c)
    channels: tuple[int, ...] = (0, 1, 2, 3)

    kind: ClassVar[str] = "notch"
    series: ClassVar[bool] = True
    update: ClassVar[str] = "c := e^(j theta) ((1 - lam) c + mu w x), n = w Re{T' (c - c_k-1)}"
    state: ClassVar[tuple[StateVar, ...]] = (
        StateVar("nf_re", 4, "the notch's state, real part"),
        StateVar("nf_im", 4, "the notch's state, imaginary part"),
        StateVar("nf_re1", 4, "... one period ago, real part"),
        StateVar("nf_im1", 4, "... one period ago, imaginary part"),
    )

    @property
    def loops(self) -> int:
        """Loops the figures are given for."""
        return int(self.theta.size)

    @property
    def m(self) -> int:
        """Channels the notch reads."""
        return len(self.channels)

    def n_states(self, law: ModeLaw) -> int:
        return 4 * self.m

    def linear(self, law: ModeLaw, gains: Array | None, Ts: float, loops: int) -> Linear:
        """Series block from the four positions to the four signals the law reads (``4 m``
        states per loop: ``[Re c, Im c, Re c_{k-1}, Im c_{k-1}]``)."""
        if loops != self.loops:
            raise ValueError(f"the notch holds {self.loops} loops, asked for {loops}")
        L, m = loops, self.m
        eye, im = np.eye(4), np.eye(m)
        E = eye[list(self.channels)]
        w = self.weight[:, None, None]
        g = (self.mu * self.weight)[:, None, None]
        keep = (1.0 - leak(self.mu, self.weight))[:, None, None]
        # n = w Re{T' (c - c_{k-1})} = w (Tr' (a - a_p) - Ti' (b - b_p))
        R = np.concatenate([self.T.real, -self.T.imag], axis=2)
        out = np.concatenate([w * R, -w * R], axis=2)
        inner = np.zeros((L, 2 * m, 4 * m))
        inner[:, :m, :m] = keep * im
        inner[:, m:, m : 2 * m] = keep * im
        B_in = np.zeros((L, 2 * m, 4))
        B_in[:, :m] = g * E
        if self.objective == "force":  # x = e = y - n
            inner[:, :m] -= g * (E @ out)
            C = -out
        else:  # x = y, e = y + n
            C = out
        c, s = np.cos(self.theta)[:, None, None], np.sin(self.theta)[:, None, None]
        rot = np.zeros((L, 2 * m, 2 * m))
        rot[:, :m, :m] = c * im
        rot[:, :m, m:] = -s * im
        rot[:, m:, :m] = s * im
        rot[:, m:, m:] = c * im
        n = 4 * m
        A = np.zeros((L, n, n))
        A[:, : 2 * m] = rot @ inner
        A[:, 2 * m :, : 2 * m] = np.eye(2 * m)
        B = np.zeros((L, n, 4))
        B[:, : 2 * m] = rot @ B_in
        D = np.broadcast_to(eye, (L, 4, 4)).copy()
        return A, B, C, D

    def response(self, z: CArray) -> CArray:
        """The block's ``F(z)`` (law input per position) at ``z`` (L, F) -> (L, F, 4, 4)."""
        A, B, C, D = self.linear(None, None, 0.0, self.loops)  # type: ignore[arg-type]
        n = A.shape[1]
        M = z[:, :, None, None] * np.eye(n) - A[:, None]
        X = np.linalg.solve(M, np.broadcast_to(B[:, None], (*M.shape[:2], n, 4)))
        return np.asarray(D[:, None] + np.einsum("lij,lfjk->lfik", C, X), dtype=np.complex128)


def with_notch(law: ModeLaw, notch: Notch) -> ModeLaw:
    """``law`` with ``notch`` in front of every term (it reads the raw positions)."""
    return type(law)(law.mode, (notch, *law.terms))


__all__ = [
    "OBJECTIVES",
    "Notch",
    "channels",
    "fade_weight",
    "gain_matrix",
    "leak",
    "output_factor",
    "output_gain",
    "pole_radius",
    "table_points",
    "with_notch",
]
