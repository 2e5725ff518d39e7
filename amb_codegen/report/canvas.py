"""Shared matplotlib plumbing of the report's figures: Agg canvas, PNG bytes, axes helpers.

matplotlib is imported when the first figure is made (:func:`figure`), not when the package
is: the command line imports the report, and only ``amb-codegen report`` draws.
"""

from __future__ import annotations

import io
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Resolution of every PNG [dots per inch].
DPI = 100
#: Colour of the speed bands the verification refuses (and of the unreachable speeds).
REFUSED = "#d62728"
#: r/min per rad/s.
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


def figure(**kwargs: Any) -> Figure:
    """A new matplotlib :class:`~matplotlib.figure.Figure` (``figsize``, ``layout``, ...)."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def png(fig: Figure) -> bytes:
    """The figure as PNG bytes, drawn by Agg (no timestamp or software tag: reproducible)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def _to_rpm(w: ArrayLike) -> NDArray[np.float64]:
    return np.multiply(np.asarray(w, dtype=np.float64), RPM_PER_RAD_S, dtype=np.float64)


def _to_rad_s(n: ArrayLike) -> NDArray[np.float64]:
    return np.divide(np.asarray(n, dtype=np.float64), RPM_PER_RAD_S, dtype=np.float64)


def rpm_axis(ax: Axes) -> None:
    """A secondary x axis in r/min above a speed axis in rad/s."""
    top = ax.secondary_xaxis("top", functions=(_to_rpm, _to_rad_s))
    top.set_xlabel("speed [r/min]")


def figure_legend(fig: Figure, axes: list[Axes], ncol: int = 4) -> None:
    """One legend below the figure with every distinct label of ``axes``."""
    seen: dict[str, Artist] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    if seen:
        fig.legend(
            list(seen.values()), list(seen), loc="outside lower center", ncol=ncol, fontsize=8
        )
