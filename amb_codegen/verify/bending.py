"""The bending modes in the verified loop: which closed-loop poles are a bending mode's, and
their damping against ``verify.bending_damping_min``.

Every loop of :mod:`amb_codegen.verify.loops` is closed on the flexible plant
(:func:`amb_codegen.model.loop_plant`): the rigid rotor's 8 states, then per bending mode its
4 (:func:`amb_codegen.model.bending_states`). The damping ratio of a bending mode's poles is
held to ``verify.bending_damping_min`` (a structural damping of 0.002 is far below the rigid
loop's ``verify.damping_min``; the rigid margins judge every other pole).

Identification, by continuity from the open loop (:func:`identify`): the reference poles of a
loop are the eigenvalues of the diagonal block of its ``Phi`` on each mode's states (the mode
at that speed and corner with its own stiffness, damping and gyroscopic split, uncoupled from
the rigid body and the controller); the closed loop moves each by the spillover, so each
reference is assigned one-to-one, nearest first, to the closed-loop pole it moved to. The
assignment is trusted when every assigned pole is nearer its reference by a factor
:data:`UNAMBIGUOUS` than any pole left unassigned; for the loops where it is not, the modal
participation decides (right and left eigenvectors of the closed-loop matrix: the poles whose
eigenvectors live most on the mode's states), so a pole that the controller moved far, or a
rigid pole that comes near the bending frequency, is not mistaken for the mode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.model import MODE_STATES, RIGID_STATES
from amb_codegen.verify.loops import Loops, loop_matrices
from amb_codegen.verify.poles import bands, fmt_bands, pole_metrics

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: An assignment is unambiguous when the nearest unassigned pole is at least this many times
#: farther from the reference than the assigned one (a pole moved by less than a third of the
#: way to its nearest neighbour cannot be that neighbour's).
UNAMBIGUOUS = 3.0


def reference_poles(cfg: Config, loops: Loops) -> CArray:
    """The open-loop poles of every bending mode at each loop: shape (L, 4 m), mode-major
    (the eigenvalues of ``Phi``'s diagonal block on each mode's states)."""
    parts = []
    for k in range(len(cfg.bending)):
        s = RIGID_STATES + MODE_STATES * k
        block = loops.Phi[:, s : s + MODE_STATES, s : s + MODE_STATES]
        parts.append(np.asarray(np.linalg.eigvals(block), dtype=np.complex128))
    if not parts:
        return np.empty((loops.Phi.shape[0], 0), dtype=np.complex128)
    return np.concatenate(parts, axis=1)


def _assign(ref: CArray, z: CArray) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """One-to-one, nearest first: the pole of ``z`` (L, N) each reference of ``ref`` (L, R)
    moved to, and the loops whose assignment is ambiguous."""
    L, R = ref.shape
    D = np.abs(z[:, None, :] - ref[:, :, None])  # (L, R, N)
    taken = np.zeros(z.shape, dtype=bool)
    free = np.ones((L, R), dtype=bool)
    col = np.zeros((L, R), dtype=np.intp)
    dist = np.zeros((L, R))
    rows = np.arange(L)
    for _ in range(R):
        M = np.where(free[:, :, None] & ~taken[:, None, :], D, np.inf)
        flat = np.argmin(M.reshape(L, -1), axis=1)
        r, c = np.divmod(flat, z.shape[1])
        col[rows, r], dist[rows, r] = c, D[rows, r, c]
        free[rows, r] = False
        taken[rows, c] = True
    rest = np.where(taken[:, None, :], np.inf, D).min(axis=2)  # nearest unassigned
    ambiguous = np.any(rest < UNAMBIGUOUS * dist, axis=1)
    return col, ambiguous


def _participation(cfg: Config, A: Array, z: CArray) -> NDArray[np.intp]:
    """By modal participation: per loop of ``A`` (L, N, N), the indices into ``z`` (its
    eigenvalues) of the 4 poles of each bending mode, mode-major (L, 4 m)."""
    w, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    P = np.abs(np.swapaxes(W, 1, 2) * V)  # (L, state, pole): |W[pole, state] V[state, pole]|
    P /= np.maximum(P.sum(axis=1, keepdims=True), np.finfo(float).tiny)
    taken = np.zeros(w.shape, dtype=bool)
    out = []
    for k in range(len(cfg.bending)):
        s = RIGID_STATES + MODE_STATES * k
        share = np.where(taken, -1.0, P[:, s : s + MODE_STATES].sum(axis=1))  # (L, pole)
        top = np.argsort(-share, axis=1)[:, :MODE_STATES]
        np.put_along_axis(taken, top, True, axis=1)
        out.append(top)
    chosen = np.concatenate(out, axis=1)  # (L, 4 m): indices into w
    picked = np.take_along_axis(w, chosen, axis=1)
    # the same eigenvalues in z's order (one matrix: equal up to round-off)
    return np.asarray(np.argmin(np.abs(z[:, None, :] - picked[:, :, None]), axis=2))


def identify(cfg: Config, loops: Loops, delay: int, z: CArray) -> NDArray[np.intp]:
    """The indices into ``z`` (the eigenvalues of :func:`loop_matrices` of ``loops`` at
    ``delay``, shape (L, N)) of every bending mode's 4 closed-loop poles: (L, 4 m),
    mode-major (see the module docstring)."""
    ref = reference_poles(cfg, loops)
    if ref.shape[1] == 0:
        return np.empty((z.shape[0], 0), dtype=np.intp)
    col, ambiguous = _assign(ref, z)
    if ambiguous.any():
        rows = np.flatnonzero(ambiguous)
        A = loop_matrices(loops.take(rows), cfg.Ts, delay)
        col[rows] = _participation(cfg, A, z[rows])
    return col


@dataclass(frozen=True)
class BendingPoles:
    """The bending modes' closed-loop poles of a stack of loops.

    ``index`` (L, 4 m) into the loops' eigenvalues, mode-major; ``damping`` (L, m) the least
    damping ratio of each mode's poles; ``mask`` (L, N) the eigenvalues that are a mode's.
    """

    index: NDArray[np.intp]
    damping: Array
    mask: NDArray[np.bool_]


def bending_poles(cfg: Config, loops: Loops, delay: int, z: CArray) -> BendingPoles:
    """:func:`identify` and each mode's least damping ratio (:func:`pole_metrics`'s)."""
    idx = identify(cfg, loops, delay, z)
    L, m = z.shape[0], len(cfg.bending)
    mask = np.zeros(z.shape, dtype=bool)
    if m == 0:
        return BendingPoles(idx, np.empty((L, 0)), mask)
    np.put_along_axis(mask, idx, True, axis=1)
    _, damping, _ = pole_metrics(np.take_along_axis(z, idx, axis=1), cfg.Ts)
    return BendingPoles(idx, damping.reshape(L, m, MODE_STATES).min(axis=2), mask)


@dataclass(frozen=True)
class BendingVerdict:
    """One bending mode's closed-loop damping over the loops of one operating mode.

    ``index`` is the mode's entry in ``[[bending]]`` (from 0), ``frequency_hz`` its configured
    natural frequency; ``damping`` the least damping ratio of its poles over every loop (speed,
    gain set, delay; and corner for the tolerance box), found at ``speed_rad_s``, ``delay`` and
    ``corner``, where its pole oscillates at ``pole_hz``; ``bands`` the speeds where it is
    below ``minimum`` (``verify.bending_damping_min``).
    """

    index: int
    frequency_hz: float
    damping: float
    speed_rad_s: float
    delay: int
    pole_hz: float
    minimum: float
    bands: tuple[tuple[float, float], ...]
    corner: str = "nominal"

    @property
    def passed(self) -> bool:
        """The mode keeps ``minimum`` everywhere."""
        return not self.bands

    @property
    def name(self) -> str:
        """``"bending mode 1 (840 Hz)"``."""
        return f"bending mode {self.index + 1} ({self.frequency_hz:g} Hz)"

    @property
    def text(self) -> str:
        """The verdict in one line: the mode, its worst damping, the minimum, the speeds."""
        hz = f", {self.pole_hz:.0f} Hz" if np.isfinite(self.pole_hz) else ""
        verdict = "<" if self.damping < self.minimum else ">="
        where = f" at {fmt_bands(self.bands)}" if self.bands else ""
        return (
            f"{self.name}: closed-loop damping {self.damping:.4f} {verdict} "
            f"verify.bending_damping_min {self.minimum:g}{where} (worst at "
            f"{self.speed_rad_s:.1f} rad/s, delay {self.delay}{hz}, {self.corner})"
        )


def verdicts(
    cfg: Config,
    grid: Array,
    judged: list[tuple[Loops, int, CArray, Array]],
    corners: list[str] | None = None,
) -> tuple[tuple[BendingVerdict, ...], NDArray[np.bool_]]:
    """Every bending mode's :class:`BendingVerdict` over the ``(loops, delay, z, damping)``
    items of one operating mode on ``grid`` (``z`` the loops' eigenvalues, ``damping`` (L, m)
    :attr:`BendingPoles.damping`; ``corners``: each item's corner label), and the grid speeds
    where some mode misses ``verify.bending_damping_min``."""
    lo = cfg.verify.bending_damping_min
    bad_any = np.zeros(grid.size, dtype=bool)
    out = []
    for k, b in enumerate(cfg.bending):
        bad = np.zeros(grid.size, dtype=bool)
        best: tuple[float, int] | None = None
        for i, (lp, _, _, damping) in enumerate(judged):
            dmp = np.where(lp.finite, damping[:, k], np.inf)
            np.logical_or.at(bad, lp.rows, dmp < lo)
            if dmp.size and (best is None or float(dmp.min()) < best[0]):
                best = (float(dmp.min()), i)
        if best is None or not np.isfinite(best[0]):
            continue
        lp, delay, z, damping = judged[best[1]]
        row = int(np.argmin(np.where(lp.finite, damping[:, k], np.inf)))
        at = identify(cfg, lp.take(np.array([row])), delay, z[row : row + 1])[0]
        poles = z[row, at[MODE_STATES * k : MODE_STATES * (k + 1)]]
        _, dmp, freq = pole_metrics(poles, cfg.Ts)
        pole_hz = float(freq[int(np.argmin(dmp))] / (2.0 * np.pi))
        out.append(
            BendingVerdict(
                k,
                b.frequency_hz,
                best[0],
                float(lp.speeds[row]),
                delay,
                pole_hz,
                lo,
                bands(grid, bad),
                corners[best[1]] if corners else "nominal",
            )
        )
        bad_any |= bad
    return tuple(out), bad_any


#: The remedy of a bending mode below its damping minimum, without a bending filter.
REMEDY = (
    "a bending filter ([bending_filter] enabled = true, with its parameters: the 2014 paper's "
    "eq. 23, a low-pass times a lead-lag on each sensor signal) that puts the controller's "
    "phase at the mode into the stable area "
    "(Fig. 3); or relaxed verify.bending_damping_min if the structural damping is known higher"
)
#: The remedy with the bending filter enabled (it is in the verified loop and does not do it).
REMEDY_FILTERED = (
    "other [bending_filter] parameters for this mode (lowpass_hz, lowpass_damping and the "
    "lead-lag's numerator_* / denominator_*, per mode): the enabled filter (in the verified "
    "loop) leaves the controller's phase at the mode outside the stable area (Fig. 3) at delay "
    "0 or 1; or relaxed "
    "verify.bending_damping_min if the structural damping is known higher"
)


def remedy(cfg: Config) -> str:
    """What to change for a bending mode below its damping minimum (:data:`REMEDY` or, with
    the bending filter enabled, :data:`REMEDY_FILTERED`)."""
    return REMEDY_FILTERED if cfg.bending_filter.enabled else REMEDY
