"""The slice picture drawn by matplotlib, where VTK cannot render off screen.

Same layout, colour rules and titles as the VTK drawer (both read
``fem.slice_layout``). Each panel is the nodal field interpolated
bilinearly to the centre of every pixel and only then mapped to colours, as
VTK's interpolation before the map does, and placed pixel for pixel
(``figimage``), so the paper palette's bands keep exact edges. The figure is
drawn at 72 dots per inch: one point is one pixel, as VTK's font sizes are.
"""

from __future__ import annotations

import matplotlib as mpl
import numpy as np
from matplotlib.colors import Normalize
from matplotlib.patches import Rectangle
from scipy.ndimage import map_coordinates

from plotting import pyplot
from plotting.slice_panels import FONT_SCALE, colour_bar

from . import slice_layout as sl

DPI = 72


def pixel_values(field: np.ndarray, side: int) -> np.ndarray:
    """A field on the nodes of a square, bilinearly interpolated at the centres of ``side`` x ``side`` pixels.

    Parameters
    ----------
    field : ndarray (n+1, n+1)
        Values [i (x), k (z)].
    side : int
        Pixels per side.

    Returns
    -------
    ndarray (side, side)
        Values [row (z, bottom first), column (x)], in the unit of ``field``.
    """
    n1 = field.shape[0]
    centres = (np.arange(side) + 0.5) * (n1 - 1) / side
    k, i = np.meshgrid(centres, centres, indexing="ij")
    return map_coordinates(field, [i, k], order=1, mode="nearest")


def draw(fields: np.ndarray, titles: list[str], side_m: float, *, label: str, palette: str,
         title: str, note: str | None, window_size: tuple[int, int] | None) -> np.ndarray:
    """Draw the slice panels with matplotlib.

    Parameters
    ----------
    fields : ndarray (n_slices, n+1, n+1)
        Displayed values per slice.
    titles : list of str
        Panel titles.
    side_m : float
        Cube side (m), for the ticks.
    label, palette, title, note, window_size
        As for :func:`fem.slices.render_slices`.

    Returns
    -------
    ndarray (rows, columns, 3)
        The RGB picture, rows top to bottom.
    """
    plt = pyplot()
    lay = sl.layout(len(fields), window_size)
    cmap, n_colours = sl.colour_map(palette)
    cmap = plt.get_cmap(cmap).resampled(n_colours or sl.CONTINUOUS_COLOURS)
    norm = Normalize(*sl.colour_limits(fields))
    fig = plt.figure(figsize=(lay.width / DPI, lay.height / DPI), dpi=DPI, facecolor=sl.BACKGROUND)
    try:
        for field, corner in zip(fields, lay.corners):
            rgb = cmap(norm(pixel_values(field, lay.side)))
            fig.figimage(rgb, xo=corner[0], yo=corner[1], origin="lower")
        overlay = fig.add_axes((0, 0, 1, 1), xlim=(0, lay.width), ylim=(0, lay.height))
        overlay.set_axis_off()
        for corner in lay.corners:
            for x0, x1, y0, y1 in sl.platen_bars(corner, lay.side):
                overlay.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color=sl.PLATEN_COLOUR, lw=0,
                                            antialiased=False))
        for text in [*(t for c in lay.corners for t in sl.tick_labels(c, lay.side, side_m)),
                     *sl.texts(lay, titles, title, note)]:
            overlay.text(*text.xy, text.text, size=FONT_SCALE * text.size, ha=text.align, va="baseline", color=sl.TEXT_COLOUR)
        colour_bar(fig, cmap, norm, label, n_colours)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    finally:
        plt.close(fig)


def version() -> str:
    """What drew the picture, for the PNG's Software field.

    Returns
    -------
    str
        ``matplotlib`` and its version.
    """
    return f"matplotlib {mpl.__version__}"
