"""Numbers for the JSON documents: JSON has no inf or NaN, they are written as ``null``."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


def number(x: float) -> float | None:
    """``x`` as a float, or ``None`` (JSON ``null``) when it is infinite or NaN."""
    v = float(x)
    return v if math.isfinite(v) else None


def array(a: NDArray[np.float64]) -> object:
    """``a`` as nested lists of :func:`number` (``null`` for every non-finite entry)."""
    if a.ndim == 1:
        return [number(x) for x in a]
    return [array(x) for x in a]
