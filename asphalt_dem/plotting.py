"""The one plotting setup: matplotlib's file backend (Agg) chosen once, the house style, figure saving.

Every package draws through :func:`pyplot` (``plt = pyplot()``) instead of calling ``matplotlib.use``
itself; matplotlib is imported only when a picture is made, so commands that draw nothing never load it.
House style (set once, on top of matplotlib's defaults): light grids, small legends and titles, colours by
phase from :mod:`asphalt_dem.phases`. Figures are written atomically by :func:`save_figure`
(:mod:`asphalt_dem.fileio`).
"""
from __future__ import annotations

from .fileio import save_figure  # noqa: F401  (re-exported: draw with pyplot(), write with save_figure)

#: rcParams every picture of the project is drawn with
STYLE = {
    "grid.alpha": 0.3,
    "legend.fontsize": 8,
    "axes.titlesize": 10,
    "figure.dpi": 100,
}

_READY = False


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend with the house style (set up on the first call)."""
    global _READY
    import matplotlib

    if not _READY:
        matplotlib.use("Agg")
        matplotlib.rcParams.update(STYLE)
        _READY = True
    import matplotlib.pyplot as plt

    return plt
