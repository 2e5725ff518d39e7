"""Unbalance rejection: the generalized notch of Herzog et al. (1996) as a series element of
the law (:class:`Notch`).

Herzog's notch on the four sensor channels is ``N(s) = eps (T_r s - T_i Omega) / (s^2 +
Omega^2)`` (a 4 x 4 complex ``T = T_r + j T_i``) in a feedback loop around the controller's
input. Near ``s = j Omega`` it is ``eps T / (2 (s - j Omega))``: closed with the loop it sees,
``L(j Omega)`` (the transfer from its output back to its input, negative feedback), its poles
sit at ``j Omega - (eps / 2) T L(j Omega)``, so ``T = L(j Omega)^-1`` puts all of them at
``-eps/2`` whatever the loop.

The firmware runs it discretized per period ``Ts`` at ``theta = Omega Ts`` (the measured
speed), with the gain in front of the integration: per output channel one complex state ``c``
(two real ones), rotated by ``theta`` each period::

    c+ = e^(j theta) ((1 - lam) c + mu w T x)

with ``x`` the notch's input and ``n = w Re{D (c - c_{k-1})}`` its output (four channels
each), ``D = 1 / (1 - e^(-j theta))`` (:func:`output_factor`: the state's difference has no DC
gain, and ``D`` makes it the state itself at the synchronous frequency). For a
constant ``T`` this is the same filter as ``T`` behind the integration (``c = T c'``), but the
output is the state: where ``T`` changes (a table point or a mode switch) the output does not
jump, and the notch moves on from where it was (bumpless). :func:`gain_matrix` gives ``T`` from
``L`` per objective:

* **force** rejection: ``x`` is the law's input ``e = y - n``: the law no longer sees the
  synchronous component, its synchronous current goes to 0 and the rotor spins about its
  principal axis; ``L = S`` (the sensitivity at the law's input);
* **displacement** rejection: the law reads ``e = y + n`` and ``x`` is the measured ``y``: the
  synchronous orbit at the sensors goes to 0; ``L = I - S``. With one bearing two forces null
  one plane: the working bearing's sensors read ``y``, the other two ``e`` (their rows of
  ``L`` are ``-S``'s: the law stops seeing the synchronous motion there), so ``T`` is square in
  every mode (:func:`reads_position`).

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


def reads_position(objective: str, actuators: tuple[int, ...]) -> tuple[int, ...]:
    """The sensor channels whose measured position ``y`` the notch reads (and so nulls; the
    others read the law's input ``e``): none for force rejection; all four for displacement
    rejection, except in a mode with one bearing (``actuators``: its two coils), which can null
    the orbit at one plane only: that bearing's sensors (the same indices in the C interface's
    order), the law's input at the other two."""
    if objective == "force":
        return ()
    return tuple(sorted(actuators)) if len(actuators) < 4 else (0, 1, 2, 3)


def gain_matrix(loop: CArray, objective: str, reads_y: tuple[int, ...] = ()) -> CArray:
    """Herzog's ``T = L^-1`` (..., 4, 4) from the sensitivity ``S`` (..., 4, 4) at the law's
    input at ``z = e^(j Omega Ts)``. ``L`` is the loop the notch sees, from its output ``n``
    back to its input ``x`` with negative feedback, row by row: the law reads ``e = y + sigma
    n`` (``sigma = -1`` for force, ``+1`` for displacement rejection) and ``e = S sigma n``, so a
    channel reading ``e`` has ``L_k = -sigma S_k`` and one reading ``y = e - sigma n`` (the
    ``reads_y`` channels) ``L_k = sigma (I - S)_k``: ``S`` (force), ``I - S`` (displacement)."""
    S = np.asarray(loop, dtype=np.complex128)
    sigma = -1.0 if objective == "force" else 1.0
    on_y = np.zeros(4, dtype=bool)
    on_y[list(reads_y)] = True
    L = np.where(on_y[:, None], sigma * (np.eye(4) - S), -sigma * S)
    return np.asarray(np.linalg.inv(L), dtype=np.complex128)


def interpolates(method: str) -> bool:
    """Whether the notch's ``T`` is linear in the measured speed between the two table points
    around it: with the ``interpolate`` scheduler (``method``, ``schedule.method``), whose
    gains are linear in the speed too (it holds no table index). With ``nearest`` gains ``T``
    is the table point's of the index in force: each point's ``T`` is made for its own gains,
    and a ``T`` interpolated while ``nearest`` holds one point's gains mixes in the
    neighbour's, made for other gains (tried on the default with force rejection: fault_A's
    notch poles decayed at 4.5 1/s at 483 and 787-790 rad/s, and at the corners the other
    poles' margin fell to 0.72, where the held point's ``T`` keeps 9.05 1/s and every
    margin)."""
    return method == "interpolate"


def output_factor(theta: Array) -> CArray:
    """``1 / (1 - e^(-j theta)) = 1/2 - (j/2) cot(theta/2)``: the factor of the differenced
    output ``n = w Re{T D (c_k - c_{k-1})}``, which makes it ``T`` at ``z0`` (the difference
    has no DC gain: the notch leaves the static stiffness and the integrators alone). A scalar
    per speed: the firmware computes it from the measured speed and tabulates ``T`` only."""
    return np.asarray(1.0 / (1.0 - np.exp(-1j * np.asarray(theta))), dtype=np.complex128)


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
    (L, 4, m) Herzog's gain in force (the table's at the table speed, as the firmware holds
    it), ``mu`` the gain ``eps Ts``, ``reads_y`` the sensor channels whose input is the
    measured position (:func:`reads_position`; the others read the law's input). State per
    loop: ``[Re c, Im c, Re c_{k-1}, Im c_{k-1}]`` (four each, one per output channel).
    Compared by identity (it holds arrays).
    """

    objective: str = "force"
    mu: float = 0.0
    theta: Array = field(default_factory=_empty)
    weight: Array = field(default_factory=_empty)
    T: CArray = field(default_factory=_empty_c)
    reads_y: tuple[int, ...] = ()

    kind: ClassVar[str] = "notch"
    series: ClassVar[bool] = True
    update: ClassVar[str] = "c := e^(j theta) ((1 - lam) c + mu w T x), n = w Re{D (c - c_k-1)}"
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

    def n_states(self, law: ModeLaw) -> int:
        return 16

    def linear(self, law: ModeLaw, gains: Array | None, Ts: float, loops: int) -> Linear:
        """Series block from the four positions to the four signals the law reads (16 states
        per loop: ``[Re c, Im c, Re c_{k-1}, Im c_{k-1}]``, four each)."""
        if loops != self.loops:
            raise ValueError(f"the notch holds {self.loops} loops, asked for {loops}")
        L = loops
        eye = np.eye(4)
        sigma = -1.0 if self.objective == "force" else 1.0
        on_e = np.ones(4)
        on_e[list(self.reads_y)] = 0.0
        w = self.weight[:, None, None]
        g = (self.mu * self.weight)[:, None, None]
        keep = (1.0 - leak(self.mu, self.weight))[:, None, None]
        d = output_factor(self.theta)[:, None, None]
        # n = w Re{D (c - c_{k-1})} = w (Re D (a - a_p) - Im D (b - b_p))
        R = np.concatenate([d.real * eye, -d.imag * eye], axis=2)
        out = np.concatenate([w * R, -w * R], axis=2)  # (L, 4, 16)
        # the law reads e = y + sigma n; the notch x = y + sigma M n (M: the channels reading
        # e), through T: [Re T x; Im T x] = TE x
        TE = np.concatenate([self.T.real, self.T.imag], axis=1)  # (L, 8, 4)
        inner = np.zeros((L, 8, 16))
        inner[:, :, :8] = keep * np.eye(8)
        inner += g * sigma * (TE @ (on_e[:, None] * out))
        B_in = g * TE
        C = sigma * out
        c, s = np.cos(self.theta)[:, None, None], np.sin(self.theta)[:, None, None]
        rot = np.zeros((L, 8, 8))
        rot[:, :4, :4] = c * eye
        rot[:, :4, 4:] = -s * eye
        rot[:, 4:, :4] = s * eye
        rot[:, 4:, 4:] = c * eye
        A = np.zeros((L, 16, 16))
        A[:, :8] = rot @ inner
        A[:, 8:, :8] = np.eye(8)
        B = np.zeros((L, 16, 4))
        B[:, :8] = rot @ B_in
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
    "fade_weight",
    "gain_matrix",
    "interpolates",
    "leak",
    "output_factor",
    "pole_radius",
    "reads_position",
    "table_points",
    "with_notch",
]
