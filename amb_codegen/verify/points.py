"""Where the static-load and unbalance checks measure the rotor: both sensors and both bearings.

The rotor is rigid (2020 paper, eq. 4): its axis is displaced by ``x_s + p beta`` at the axial
position ``p``, a straight line through the two sensor readings. Every displacement is
therefore read from the loop's sensor outputs (``Cy`` of
:func:`amb_codegen.law.statespace.closed_loop_io`), whatever the plant's other states.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config

Array = NDArray[np.float64]

#: The measuring points, in the order of every array of this package's load checks.
POINTS: tuple[str, ...] = ("sensor A", "sensor B", "bearing A", "bearing B")


def axial_positions(cfg: Config) -> Array:
    """Axial position [m] of each of :data:`POINTS`."""
    return np.array(
        [cfg.sensor_a, cfg.sensor_b, cfg.bearing_a.position, cfg.bearing_b.position], dtype=float
    )


def point_map(cfg: Config) -> Array:
    """``T`` (shape (4, 2)): displacement at :data:`POINTS` = ``T @ [at sensor A, at sensor B]``.

    Linear interpolation (or extrapolation) along the rigid axis, in one plane.
    """
    c, d = cfg.sensor_a, cfg.sensor_b
    w = (axial_positions(cfg) - c) / (d - c)
    return np.stack([1.0 - w, w], axis=1)


def plane_outputs(cfg: Config, Cy: Array) -> tuple[Array, Array]:
    """Output rows of the x and y displacement at every point (each (4, size)).

    ``Cy`` is the loop's sensor matrix, rows ``x_seA, x_seB, y_seA, y_seB``.
    """
    T = point_map(cfg)
    return T @ Cy[[0, 1]], T @ Cy[[2, 3]]
