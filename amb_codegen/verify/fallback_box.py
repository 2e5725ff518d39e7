"""Speed validity at the tolerance corners: chosen gain sets closed with every corner's plants.

The sets in force while ``speed_ok`` is 0 (the held sets, then the fallback set:
:mod:`amb_codegen.verify.fallback`, :mod:`amb_codegen.verify.hold`) must hold the same box the
schedules are verified on (:mod:`amb_codegen.verify.tolerance`): the nominal point and every
corner of the ``[tolerance]`` box, on the same fine grid, at the firmware's delay
``verify.delay_periods``, the same margins (the nominal point also at delay 0, by the nominal
checks). The corners' plants are those the tolerance verification made
(:attr:`amb_codegen.verify.tolerance.CornerVerification.screen`); only the gains are new
(:func:`amb_codegen.verify.corners.plants_at`), so the corners' loops share one controller and
the nominal point's eigenvalues are kept by digest.

The fallback set is also put through the schedules' noise check
(:func:`amb_codegen.verify.noise.saturation_refusals`) at the nominal point over the range.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.verify import noise
from amb_codegen.verify.corners import Screen, bending_margin, judge, plants_at

__all__ = ["BoxVerdict", "box_verdict", "set_noise"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BoxVerdict:
    """Gain sets closed at every point of the tolerance box, one loop per (set, speed) pair.

    Attributes
    ----------
    labels : tuple of str
        The box's points (:attr:`amb_codegen.verify.corners.Corner.label`), nominal first.
    speeds : ndarray, shape (L,)
        Each loop's speed [rad/s].
    decay, score : ndarray, shape (K, L)
        Per point of the box and loop: the slowest decay rate [1/s] and the normalized margin
        (:func:`amb_codegen.verify.corners.margin`, >= 1 meets both margins, and every bending
        mode its :func:`~amb_codegen.verify.corners.bending_margin`) at the delay
        ``verify.delay_periods``.
    """

    labels: tuple[str, ...]
    speeds: Array = field(compare=False)
    decay: Array = field(compare=False)
    score: Array = field(compare=False)

    @property
    def bad(self) -> NDArray[np.bool_]:
        """Per loop: misses the margins at some point of the box."""
        return np.asarray((self.score < 1.0).any(axis=0))

    @property
    def passed(self) -> bool:
        """Every loop meets the margins at every point of the box."""
        return not bool(self.bad.any())

    @property
    def n_loops(self) -> int:
        """Loops closed (every point of the box)."""
        return int(self.score.size)

    def worst(self) -> tuple[str, float, float, float]:
        """The point of the smallest margin: its label, speed [rad/s], margin and decay [1/s]."""
        c, k = np.unravel_index(int(np.argmin(self.score)), self.score.shape)
        return (
            self.labels[int(c)],
            float(self.speeds[int(k)]),
            float(self.score[c, k]),
            float(self.decay[c, k]),
        )

    def slowest(self) -> tuple[str, float, float]:
        """The slowest decay: its point's label, speed [rad/s] and decay rate [1/s]."""
        c, k = np.unravel_index(int(np.argmin(self.decay)), self.decay.shape)
        return self.labels[int(c)], float(self.speeds[int(k)]), float(self.decay[c, k])


def box_verdict(
    cfg: Config, scr: Screen, at: NDArray[np.intp], gains: dict[str, Array]
) -> BoxVerdict:
    """Close the per-loop ``gains`` with the plants of every point of ``scr``'s box at the grid
    speeds ``at`` (indices into its grid) and judge them (:func:`corners.judge`)."""
    loops = plants_at(scr, at, gains)
    items = [(lp, d) for lp in loops for d in scr.delays]
    J = judge(items, cfg, [True] * len(scr.delays))  # box[0]: the nominal point's loops
    nd = len(scr.delays)
    decay = np.stack([np.min(J.decay[i : i + nd], axis=0) for i in range(0, len(items), nd)])
    # the bending modes' damping on the margins' scale (verify.bending_damping_min)
    bend = [bending_margin(b, cfg.verify) for b in J.bending]
    both = [np.minimum(s, b) for s, b in zip(J.score, bend, strict=True)]
    score = np.stack([np.min(both[i : i + nd], axis=0) for i in range(0, len(items), nd)])
    return BoxVerdict(tuple(c.label for c in scr.box), loops[0].speeds, decay, score)


def set_noise(
    cfg: Config, scr: Screen, at: NDArray[np.intp], gains: dict[str, Array]
) -> noise.ModeNoise:
    """The noise of the per-loop ``gains`` on the nominal plants at the grid speeds ``at``
    (``noise.sensor_rms`` and ``noise.current_rms``, delay ``verify.delay_periods``), as the
    schedules' noise check takes it."""
    nominal = plants_at(scr, at, gains)[0]
    return noise.loops_noise(
        nominal, cfg.Ts, cfg.verify.delay_periods, cfg.noise.sensor_rms, cfg.noise.current_rms
    )
