"""Slice panels drawn with matplotlib in the layout of :mod:`plotting.slice_layout`, from coloured pixels.

The caller colours each square panel pixel for pixel (its own sampling of its own field); this places the panels,
the platen bars, the ticks, the titles and the horizontal colour bar where the FEM's slice pictures put them
(``fem.slices_vtk``, ``fem.slices_mpl``), at 72 dots per inch so that one point is one pixel as VTK's font sizes
are. The 3-D DEM's broken-bond slices (``dem.spheres.pictures_slices``) are drawn through it.
"""

from __future__ import annotations

import matplotlib as mpl
import numpy as np
from matplotlib.colors import Colormap, Normalize
from matplotlib.patches import Rectangle

from . import pyplot
from . import slice_layout as sl

DPI = 72
FONT_SCALE = 1.6
"""Matplotlib's font size (pt = px at 72 dpi) per pyvista font_size (as in ``fem.slices_mpl``)."""


def colour_bar(fig, cmap: Colormap, norm: Normalize, label: str, n_colours: int | None) -> None:
    """The horizontal colour bar in the colour-bar box: the bar on top, its labels, then its title.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    cmap : matplotlib colormap
        The map.
    norm : Normalize
        The colour range.
    label : str
        The bar's title, with its unit.
    n_colours : int or None
        Bands of the palette (None: continuous).
    """
    width, height = fig.canvas.get_width_height()
    x, y, w, h = sl.colour_bar_box(width)
    bar_px = 0.33 * h
    cax = fig.add_axes((x / width, (y + h - bar_px) / height, w / width, bar_px / height))
    bar = fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), cax=cax, orientation="horizontal")
    ticks = np.linspace(norm.vmin, norm.vmax, sl.colour_bar_labels(n_colours))
    bar.set_ticks(ticks, labels=[sl.COLOUR_BAR_FORMAT % t for t in ticks])
    bar.ax.tick_params(labelsize=FONT_SCALE * sl.TICK_SIZE, length=3, pad=2)
    bar.outline.set_visible(False)
    bar.set_label(label, size=FONT_SCALE * sl.TICK_SIZE, labelpad=1)


def draw_panels(panels: list[np.ndarray], lay: sl.Layout, titles: list[str], side_m: float, *, cmap: Colormap,
                norm: Normalize, n_colours: int | None, label: str, title: str, note: str | None) -> np.ndarray:
    """Draw coloured square panels side by side with the slice pictures' platens, ticks, texts and colour bar.

    Parameters
    ----------
    panels : list of ndarray (side, side, 3 or 4)
        Each panel's pixels, RGB(A) in [0, 1], row 0 at the bottom (z up), columns along x; ``side`` is
        ``lay.side``.
    lay : Layout
        :func:`plotting.slice_layout.layout` of the panels.
    titles : list of str
        One title per panel.
    side_m : float
        Cube side (m), for the tick labels (mm).
    cmap, norm, n_colours
        The colour map, range and bands the panels were coloured with (for the colour bar).
    label : str
        The colour bar's title, with its unit.
    title, note : str
        The picture's title ("" for none) and a line under it (None for none).

    Returns
    -------
    ndarray (rows, columns, 3)
        The RGB picture (uint8), rows top to bottom.
    """
    plt = pyplot()
    fig = plt.figure(figsize=(lay.width / DPI, lay.height / DPI), dpi=DPI, facecolor=sl.BACKGROUND)
    try:
        for rgb, corner in zip(panels, lay.corners):
            fig.figimage(rgb, xo=corner[0], yo=corner[1], origin="lower")
        overlay = fig.add_axes((0, 0, 1, 1), xlim=(0, lay.width), ylim=(0, lay.height))
        overlay.set_axis_off()
        for corner in lay.corners:
            for x0, x1, y0, y1 in sl.platen_bars(corner, lay.side):
                overlay.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color=sl.PLATEN_COLOUR, lw=0,
                                            antialiased=False))
        for text in [*(t for c in lay.corners for t in sl.tick_labels(c, lay.side, side_m)),
                     *sl.texts(lay, titles, title, note)]:
            overlay.text(*text.xy, text.text, size=FONT_SCALE * text.size, ha=text.align, va="baseline",
                         color=sl.TEXT_COLOUR)
        colour_bar(fig, cmap, norm, label, n_colours)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    finally:
        plt.close(fig)


def version() -> str:
    """What drew the picture, for the PNG's Software field: ``matplotlib`` and its version."""
    return f"matplotlib {mpl.__version__}"
