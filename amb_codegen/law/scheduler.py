"""The gain scheduler's semantics, shared by verification, quantization and the templates.

``nearest``: the scheduler holds table index ``j`` while ``|Omega - Omega_j| <= (1/2 + h) dOmega``
and otherwise jumps to the nearest index; so at a speed ``Omega`` the gains in force are those
of any index within ``(1/2 + h) dOmega`` - both neighbours inside the hysteresis band around a
midpoint, the nearest one elsewhere. ``interpolate``: every gain is linear in ``Omega`` between
the two neighbouring table points.

Timing (both methods): every ``update_divider`` periods the scheduler samples the speed.
``nearest`` puts the selected set in force in that period; ``interpolate`` computes the new set
into a shadow, :func:`chunk_entries` entries per period, and swaps it in whole when complete,
at most ``update_divider - 1`` periods later (:func:`fill_periods`). A set in force is therefore
computed from a speed at most :func:`lag_periods` periods old; the verification closes every
set with the plants within the drift the speed can make meanwhile
(:func:`amb_codegen.verify.fallback.drift_rad_s`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Scheduler:
    """Table grid and selection rule.

    Attributes
    ----------
    speeds : ndarray
        Ascending, evenly spaced table speeds from 0 to the top speed [rad/s].
    method : str
        ``"nearest"`` or ``"interpolate"``.
    hysteresis : float
        Half-width of the hold band beyond each midpoint, as a fraction of the spacing.
    """

    speeds: Array
    method: str
    hysteresis: float

    @property
    def spacing(self) -> float:
        """Grid spacing dOmega [rad/s]."""
        return float(self.speeds[1] - self.speeds[0])

    def clamp(self, omega: float) -> float:
        """Speed clamped to the table range."""
        return float(min(max(omega, float(self.speeds[0])), float(self.speeds[-1])))

    def clamp_all(self, omegas: Array) -> Array:
        """:meth:`clamp` of every speed of ``omegas``."""
        w = np.asarray(omegas, dtype=np.float64).reshape(-1)
        return np.minimum(np.maximum(w, float(self.speeds[0])), float(self.speeds[-1]))

    def nearest(self, omega: float) -> int:
        """Index of the nearest table point (ties to the lower index)."""
        x = (self.clamp(omega) - float(self.speeds[0])) / self.spacing
        j = int(np.floor(x))
        return min(j + 1, self.speeds.size - 1) if x - j > 0.5 else j

    def hold(self, index: int, omega: float) -> int:
        """Index in force after an update at ``omega`` when ``index`` was held."""
        w = self.clamp(omega)
        if abs(w - float(self.speeds[index])) <= (0.5 + self.hysteresis) * self.spacing:
            return index
        return self.nearest(w)

    def candidates(self, omega: float) -> list[int]:
        """Every index the ``nearest`` rule can hold at ``omega`` (one or two)."""
        _, index = self.candidate_sets(np.array([omega], dtype=np.float64))
        return [int(j) for j in index]

    def candidate_sets(self, omegas: Array) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """:meth:`candidates` of every speed of ``omegas`` at once, in O(1) per speed.

        An index ``j`` can hold at ``Omega`` when ``|Omega - Omega_j| <= (1/2 + h) dOmega``,
        so with ``x = (Omega - Omega_0) / dOmega`` only ``floor(x) - k + 1 ... floor(x) + k``
        can, ``k = floor(1/2 + h) + 1`` (``floor(x)`` and ``floor(x) + 1`` for ``h < 1/2``);
        one more on each side absorbs the round-off of ``x``. Each of these is held to the
        band test itself, on the table speeds, so the sets are exactly those of the rule.

        Parameters
        ----------
        omegas : ndarray, shape (S,)
            Speeds [rad/s].

        Returns
        -------
        rows, index : ndarray of int, shape (L,)
            Position in ``omegas`` and table index of every candidate, ordered by position
            and, within one speed, by ascending index.
        """
        w = self.clamp_all(omegas)
        n = self.speeds.size
        half = 0.5 + self.hysteresis
        k = int(np.floor(half)) + 1
        x = (w - float(self.speeds[0])) / self.spacing
        j = np.floor(x).astype(np.intp)[:, None] + np.arange(-k, k + 2, dtype=np.intp)[None]
        inside = (j >= 0) & (j < n)
        near = np.abs(w[:, None] - self.speeds[np.clip(j, 0, n - 1)]) <= half * self.spacing
        rows, col = np.nonzero(inside & near)
        return rows.astype(np.intp), j[rows, col]

    def weights(self, omega: float) -> tuple[int, float]:
        """``interpolate``: lower index ``j`` and fraction ``t`` so gains = (1-t) g_j + t g_j+1."""
        x = (self.clamp(omega) - float(self.speeds[0])) / self.spacing
        j = min(int(np.floor(x)), self.speeds.size - 2)
        return j, float(x - j)

    def weights_all(self, omegas: Array) -> tuple[NDArray[np.intp], Array]:
        """:meth:`weights` of every speed of ``omegas``: arrays ``j`` and ``t``."""
        x = (self.clamp_all(omegas) - float(self.speeds[0])) / self.spacing
        j = np.minimum(np.floor(x).astype(np.intp), self.speeds.size - 2)
        return j, x - j

    def gains_at(self, table: Array, omega: float) -> list[Array]:
        """The gain sets (rows of ``table`` indexed by speed) that can be in force at ``omega``."""
        _, sets = self.gain_sets(table, np.array([omega], dtype=np.float64))
        return list(sets)

    def gain_sets(self, table: Array, omegas: Array) -> tuple[NDArray[np.intp], Array]:
        """:meth:`gains_at` of every speed of ``omegas`` at once.

        Parameters
        ----------
        table : ndarray, shape (N, ...)
            Gains indexed by table speed.
        omegas : ndarray, shape (S,)
            Speeds [rad/s].

        Returns
        -------
        rows : ndarray of int, shape (L,)
            Position in ``omegas`` of every gain set (ascending; a speed's sets in the order
            of :meth:`gains_at`).
        sets : ndarray, shape (L, ...)
            The gain sets.
        """
        if self.method == "interpolate":
            j, t = self.weights_all(omegas)
            tt = t.reshape((-1,) + (1,) * (table.ndim - 1))
            rows = np.arange(j.size, dtype=np.intp)
            return rows, (1.0 - tt) * table[j] + tt * table[j + 1]
        rows, index = self.candidate_sets(omegas)
        return rows, table[index]


def chunk_entries(entries: int, divider: int) -> int:
    """``interpolate``: entries of one kind (tabulated or affine) of the new gain set computed
    per period, ``ceil(n / divider)`` (0 for none), so that the set is complete within
    ``divider`` periods."""
    return -(-entries // divider)


def fill_periods(n_table: int, n_affine: int, divider: int) -> int:
    """``interpolate``: periods from an update to the one that swaps its set in (that one
    included), at least 1 and at most ``divider``: each kind of entry takes
    ``ceil(n / chunk)`` periods (:func:`chunk_entries`)."""
    return max(1, *(-(-n // chunk_entries(n, divider)) for n in (n_table, n_affine) if n > 0))


def lag_periods(method: str, divider: int) -> int:
    """Most periods between the speed sample a scheduled set was computed from and a period it
    is in force in.

    ``nearest``: ``divider - 1`` (the next update replaces the set in its own period).
    ``interpolate``: ``2 (divider - 1)``: the next update's set is complete up to
    ``divider - 1`` periods after that update (:func:`fill_periods`).
    """
    return (divider - 1) * (2 if method == "interpolate" else 1)


def computed(method: str, n_table: int, n_affine: int) -> bool:
    """Whether the scheduler computes a mode's gain set into a shadow buffer (and swaps it in)
    instead of pointing at a row of the mode's table: ``interpolate`` always (but for the
    fallback set, a table row), ``nearest`` when the set has affine entries (or none at all:
    the shadow, never read)."""
    return method == "interpolate" or n_affine > 0 or n_table == 0


def shadow_entries(method: str, sizes: Sequence[tuple[int, int]]) -> int:
    """int32 entries of each of the scheduler's two buffers: the largest gain set it computes
    (at least 1); ``sizes`` holds ``(n_table, n_affine)`` per mode."""
    return max([1, *(t + a for t, a in sizes if computed(method, t, a))])


def fine_grid(speeds: Array, factor: int, extra: tuple[float, ...] = ()) -> Array:
    """Verification grid: ``factor`` points per table interval, both ends, plus ``extra`` speeds."""
    n = (speeds.size - 1) * factor + 1
    grid = np.linspace(float(speeds[0]), float(speeds[-1]), n)
    inside = [e for e in extra if float(speeds[0]) <= e <= float(speeds[-1])]
    return np.unique(np.concatenate([grid, np.asarray(inside, dtype=float)]))
