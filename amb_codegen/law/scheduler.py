"""The gain scheduler's semantics, shared by verification, quantization and the templates.

``nearest``: the scheduler holds table index ``j`` while ``|Omega - Omega_j| <= (1/2 + h) dOmega``
and otherwise jumps to the nearest index; so at a speed ``Omega`` the gains in force are those
of any index within ``(1/2 + h) dOmega`` - both neighbours inside the hysteresis band around a
midpoint, the nearest one elsewhere. ``interpolate``: every gain is linear in ``Omega`` between
the two neighbouring table points.
"""

from __future__ import annotations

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
        w = self.clamp(omega)
        band = (0.5 + self.hysteresis) * self.spacing
        return [j for j in range(self.speeds.size) if abs(w - float(self.speeds[j])) <= band]

    def weights(self, omega: float) -> tuple[int, float]:
        """``interpolate``: lower index ``j`` and fraction ``t`` so gains = (1-t) g_j + t g_j+1."""
        x = (self.clamp(omega) - float(self.speeds[0])) / self.spacing
        j = min(int(np.floor(x)), self.speeds.size - 2)
        return j, float(x - j)

    def gains_at(self, table: Array, omega: float) -> list[Array]:
        """The gain sets (rows of ``table`` indexed by speed) that can be in force at ``omega``."""
        if self.method == "interpolate":
            j, t = self.weights(omega)
            return [(1.0 - t) * table[j] + t * table[j + 1]]
        return [table[j] for j in self.candidates(omega)]


def fine_grid(speeds: Array, factor: int, extra: tuple[float, ...] = ()) -> Array:
    """Verification grid: ``factor`` points per table interval, both ends, plus ``extra`` speeds."""
    n = (speeds.size - 1) * factor + 1
    grid = np.linspace(float(speeds[0]), float(speeds[-1]), n)
    inside = [e for e in extra if float(speeds[0]) <= e <= float(speeds[-1])]
    return np.unique(np.concatenate([grid, np.asarray(inside, dtype=float)]))
