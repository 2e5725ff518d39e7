"""The gain scheduler's semantics, shared by verification, quantization and the templates.

``nearest``: the scheduler holds table index ``j`` while ``|Omega - Omega_j| <= (1/2 + h) dOmega``
and otherwise jumps to the nearest index; so at a speed ``Omega`` the gains in force are those
of any index within ``(1/2 + h) dOmega`` - both neighbours inside the hysteresis band around a
midpoint, the nearest one elsewhere. ``interpolate``: every gain is linear in ``Omega`` between
the two neighbouring table points.

Timing (both methods): every ``update_divider`` periods the scheduler samples the speed (and at
once in a period that switches the mode or brings a valid speed again); ``nearest`` tests the
hysteresis band in that period and finds the nearest index in the next (:func:`split`). A set
that is a row of its mode's table (``nearest``, a mode without affine entries) is put in force
then, a pointer; every other set (:func:`computed`) is computed into a shadow over the following
periods, :func:`chunk_entries` entries of each kind per period, no period doing more, and
swapped in whole in the last of them, :func:`fill_periods` periods after the sample. A set in
force is therefore computed from a speed at most :func:`lag_periods` periods old; the
verification closes every set with the plants within the drift the speed can make meanwhile
(:func:`amb_codegen.verify.fallback.drift_rad_s`).

The gains that can be in force at a speed are those of :meth:`Scheduler.gain_sets` (verified on
the fine grid, and within the drift by the hold check) and the mode's *fallback set*: a row of
its table verified over the whole speed range (:mod:`amb_codegen.verify.fallback`, a build
without one is refused). The fallback set is in force while the speed is unknown and, as the
*interim* set, from a mode switch or a valid speed again until the first computed set of the
mode is swapped in (at most :func:`fill_periods` periods): a computed set is not ready in the
period that needs it, the fallback set needs no computing.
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


def split(method: str, divider: int) -> bool:
    """Whether the ``nearest`` index of a sample is found in the period after it (the sample's
    period tests the hysteresis band alone): ``nearest`` with ``divider >= 3``, which leaves
    at least one period for a computed set's fill before the next sample."""
    return method == "nearest" and divider >= 3


def spread_periods(divider: int, method: str) -> int:
    """Periods a computed set's fill is spread over: those after its sample up to the next
    one, ``divider - 1``, less the period that finds the index (:func:`split`); with
    ``divider = 1`` the sample's own period, the whole set."""
    return max(1, divider - 1 - (1 if split(method, divider) else 0))


def chunk_entries(entries: int, divider: int, method: str) -> int:
    """Entries of one kind (tabulated or affine) of a computed set per period of its fill,
    ``ceil(n / spread_periods)`` (0 for none), so that the set is complete within
    :func:`spread_periods`."""
    return -(-entries // spread_periods(divider, method))


def fill_periods(n_table: int, n_affine: int, divider: int, method: str) -> int:
    """Periods of a computed set's fill, the last of which swaps it in: each kind of entry
    takes ``ceil(n / chunk)`` periods (:func:`chunk_entries`); at least 1, at most
    :func:`spread_periods`. They follow the period that starts the fill (the sample, or with
    :func:`split` the period after it), but with ``divider = 1``, where the one period is the
    sample's own."""
    return max(
        1,
        *(-(-n // chunk_entries(n, divider, method)) for n in (n_table, n_affine) if n > 0),
    )


def lag_periods(method: str, divider: int) -> int:
    """Most periods between the speed sample a scheduled set was computed from and a period it
    is in force in, for either method (``method`` kept for the callers' sake).

    A set sampled in period ``s`` is in force until the next sample's set takes over: at
    ``s + divider`` for a table row (``s + divider + 1`` with :func:`split`), at
    ``s + divider + fill_periods`` for a computed set, whose fill ends at most ``divider - 1``
    periods after its sample (:func:`fill_periods`; with :func:`split` one period less is
    spread over, after the period that finds the index): an age of ``2 (divider - 1)``
    periods at most. The bound holds for every mode and both methods, since either may
    compute a set (``nearest``: the sets with affine entries).
    """
    del method
    return 2 * (divider - 1)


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


def fallback_computed(n_table: int, n_affine: int) -> bool:
    """Whether a mode's fallback set is computed (once, by ``amb_sched_init``, into the
    scheduler's state) instead of being a row of the mode's table: when it has affine
    entries."""
    return n_affine > 0


def fallback_offsets(sizes: Sequence[tuple[int, int]]) -> tuple[tuple[int, ...], int]:
    """Where each mode's computed fallback set starts in the scheduler's fallback area and the
    area's int32 entries (at least 1); ``sizes`` holds ``(n_table, n_affine)`` per mode (by
    code). A mode whose fallback set is a table row gets the area's current end (unused)."""
    at: list[int] = []
    end = 0
    for t, a in sizes:
        at.append(end)
        if fallback_computed(t, a):
            end += t + a
    return tuple(at), max(1, end)


def fine_grid(speeds: Array, factor: int, extra: tuple[float, ...] = ()) -> Array:
    """Verification grid: ``factor`` points per table interval, both ends, plus ``extra`` speeds."""
    n = (speeds.size - 1) * factor + 1
    grid = np.linspace(float(speeds[0]), float(speeds[-1]), n)
    inside = [e for e in extra if float(speeds[0]) <= e <= float(speeds[-1])]
    return np.unique(np.concatenate([grid, np.asarray(inside, dtype=float)]))
