"""What a slice picture looks like, whoever draws it: colours, pixel layout, labels.

The FEM's VTK drawer (``fem.slices_vtk``) and matplotlib drawer
(``fem.slices_mpl``) and the 3-D DEM's broken-bond slices
(``dem.spheres.pictures``) place their panels, platen bars, ticks, texts and
colour bar from here, so the pictures share their layout, colour rules and
titles and sit side by side. Coordinates are screen pixels with the origin at
the bottom left; a text's position is the bottom of its line. It lives in
``plotting`` (below fem and dem, which never import each other);
``fem.slice_layout`` re-exports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.colors import ListedColormap

# The paper's contour colours, from the highest stress level to the lowest.
PAPER_COLOURS = {
    "red": "#ff0000",
    "pink": "#ff66cc",
    "orange": "#ff9900",
    "yellow": "#ffff00",
    "green": "#00b300",
    "blue": "#0000ff",
    "black": "#000000",
}
CONTINUOUS_CMAP = "viridis"
CONTINUOUS_COLOURS = 256
PALETTES = ("continuous", "paper")

BACKGROUND = "white"
TEXT_COLOUR = "black"
PLATEN_COLOUR = "#8c8c8c"
PANEL_WIDTH_PX = 320
WINDOW_HEIGHT_PX = 460
MIN_PANEL_PX = 40
UNIFORM_RTOL = 1e-6

# Vertical layout (px): bands reserved below and above the panel squares.
BOTTOM_MARGIN_PX = 136  # caption, colour bar, x ticks, bottom platen
TOP_MARGIN_PX = 88  # title, note, panel titles, top platen
SIDE_MARGIN_PX = 60  # per panel: z tick labels and the gap between panels
COLOUR_BAR_BOTTOM_PX, COLOUR_BAR_HEIGHT_PX, COLOUR_BAR_MIN_WIDTH_PX = 26, 70, 560
PLATEN_GAP_PX, PLATEN_THICK_PX, PLATEN_OVERHANG_PX = 3, 7, 8

# Font sizes of the texts (pyvista's font_size; VTK draws about twice as many px), and the axes caption.
TITLE_SIZE, NOTE_SIZE, PANEL_TITLE_SIZE, TICK_SIZE, CAPTION_SIZE = 14, 10, 11, 9, 9
CAPTION = "x (mm) horizontal, z (mm) vertical (up); grey bars: platens"
COLOUR_BAR_FORMAT = "%.3g"


@dataclass(frozen=True)
class Layout:
    """Pixel layout of the picture: window size and the lower-left corner of each panel square."""

    width: int
    height: int
    side: int
    corners: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class Label:
    """A text at ``xy`` (px, the bottom of its line) of font ``size``, aligned ``align`` horizontally."""

    text: str
    xy: tuple[float, float]
    size: int
    align: str = "center"


def layout(n_panels: int, window_size: tuple[int, int] | None) -> Layout:
    """Place equal square panels in one row of the window.

    Parameters
    ----------
    n_panels : int
        Number of panels.
    window_size : tuple of int or None
        (width, height) of the picture (px); default ``PANEL_WIDTH_PX`` per panel by ``WINDOW_HEIGHT_PX``.

    Returns
    -------
    Layout
        The window, the panels' side and their lower-left corners (px).

    Raises
    ------
    ValueError
        Where a panel would be smaller than ``MIN_PANEL_PX``.
    """
    width, height = window_size or (PANEL_WIDTH_PX * n_panels, WINDOW_HEIGHT_PX)
    column = width / n_panels
    side = int(min(column - SIDE_MARGIN_PX, height - BOTTOM_MARGIN_PX - TOP_MARGIN_PX))
    if side < MIN_PANEL_PX:
        raise ValueError(
            f"window_size = {(width, height)} px leaves {side} px per panel for {n_panels} panels; "
            f"need >= {MIN_PANEL_PX} px (widen or heighten the window)"
        )
    x0 = SIDE_MARGIN_PX * 0.6 + (column - SIDE_MARGIN_PX - side) / 2
    corners = tuple((round(p * column + x0), BOTTOM_MARGIN_PX) for p in range(n_panels))
    return Layout(int(width), int(height), side, corners)


def plane_fractions(cells: int, n_slices: int) -> np.ndarray:
    """The FEM's slice planes as fractions of the side: lattice planes j / cells, j = rint(linspace(0, cells // 2,
    n_slices)), from the outer face (0) to the centre (0.5 for an even ``cells``), as ``fem.slices.slice_positions``
    picks them.

    Parameters
    ----------
    cells : int
        Elements per edge of the FEM mesh the slices follow.
    n_slices : int
        Number of planes, 2 to cells // 2 + 1.

    Returns
    -------
    ndarray of float
        The planes' distances from the outer face over the side (1).
    """
    centre = cells // 2
    if not 2 <= n_slices <= centre + 1:
        raise ValueError(f"n_slices = {n_slices} must be in [2, cells//2 + 1 = {centre + 1}] for cells = {cells}")
    return np.rint(np.linspace(0, centre, n_slices)) / cells


def colour_limits(fields: np.ndarray) -> tuple[float, float]:
    """Range drawn by the colour scale: the fields' min/max, widened slightly if (nearly) uniform.

    Parameters
    ----------
    fields : ndarray
        The displayed values (their display unit).

    Returns
    -------
    tuple of float
        (low, high), in the unit of ``fields``.
    """
    lo, hi = float(fields.min()), float(fields.max())
    if hi - lo <= UNIFORM_RTOL * max(abs(lo), abs(hi)):
        pad = max(abs(lo), abs(hi), 1.0) * 1e-3
        return lo - pad, hi + pad
    return lo, hi


def colour_map(palette: str) -> tuple[object, int | None]:
    """The colour map of a palette.

    Parameters
    ----------
    palette : str
        ``continuous`` or ``paper`` (the paper's 7 bands, black lowest).

    Returns
    -------
    cmap : str or matplotlib colormap
        The map.
    n_colours : int or None
        Its bands (None: continuous).
    """
    if palette == "paper":
        return ListedColormap(list(PAPER_COLOURS.values())[::-1], name="paper"), len(PAPER_COLOURS)
    if palette == "continuous":
        return CONTINUOUS_CMAP, None
    raise ValueError(f"palette = {palette!r} must be one of {PALETTES}")


def colour_bar_labels(n_colours: int | None) -> int:
    """Number of labels on the colour bar: one per band edge of a banded palette, else 5.

    Parameters
    ----------
    n_colours : int or None
        Bands of the palette (None: continuous).

    Returns
    -------
    int
        The number of labels.
    """
    return (n_colours + 1) if n_colours else 5


def colour_bar_box(width: int) -> tuple[float, float, float, float]:
    """The horizontal colour bar's box, with its labels and title, centred.

    Parameters
    ----------
    width : int
        Window width (px).

    Returns
    -------
    tuple of float
        (x, y, width, height) (px).
    """
    frac = min(0.9, max(0.4, COLOUR_BAR_MIN_WIDTH_PX / width))
    return (1 - frac) / 2 * width, COLOUR_BAR_BOTTOM_PX, frac * width, COLOUR_BAR_HEIGHT_PX


def platen_bars(corner: tuple[int, int], side: int) -> list[tuple[float, float, float, float]]:
    """The grey bars just below and above a panel: the bottom and top platens.

    Parameters
    ----------
    corner : tuple of int
        The panel's lower-left corner (px).
    side : int
        Its side (px).

    Returns
    -------
    list of tuple
        (x0, x1, y0, y1) of each bar (px).
    """
    x, y = corner
    below = y - PLATEN_GAP_PX - PLATEN_THICK_PX
    above = y + side + PLATEN_GAP_PX
    return [(x - PLATEN_OVERHANG_PX, x + side + PLATEN_OVERHANG_PX, y0, y0 + PLATEN_THICK_PX) for y0 in (below, above)]


def tick_labels(corner: tuple[int, int], side: int, side_m: float) -> list[Label]:
    """x tick labels (mm) under a panel and z tick labels to its left.

    Parameters
    ----------
    corner : tuple of int
        The panel's lower-left corner (px).
    side : int
        Its side (px).
    side_m : float
        The cube side (m).

    Returns
    -------
    list of Label
        The labels.
    """
    x, y = corner
    labels = []
    for frac in (0.0, 0.5, 1.0):
        mm = f"{frac * side_m * 1e3:g}"
        labels.append(Label(mm, (x + frac * side, y - PLATEN_GAP_PX - PLATEN_THICK_PX - 16), TICK_SIZE))
        labels.append(Label(mm, (x - PLATEN_OVERHANG_PX - 4, y + frac * side - 5), TICK_SIZE, "right"))
    return labels


def texts(lay: Layout, titles: list[str], title: str, note: str | None) -> list[Label]:
    """Overall title, optional note, panel titles and the axes caption.

    Parameters
    ----------
    lay : Layout
        The layout.
    titles : list of str
        One title per panel.
    title : str
        The picture's title ("" for none).
    note : str or None
        A line under it.

    Returns
    -------
    list of Label
        The labels.
    """
    labels = []
    if title:
        labels.append(Label(title, (lay.width / 2, lay.height - 28), TITLE_SIZE))
    if note:
        labels.append(Label(note, (lay.width / 2, lay.height - 47), NOTE_SIZE))
    for (x, y), text in zip(lay.corners, titles):
        labels.append(Label(text, (x + lay.side / 2, y + lay.side + PLATEN_GAP_PX + PLATEN_THICK_PX + 6),
                            PANEL_TITLE_SIZE))
    labels.append(Label(CAPTION, (8, 6), CAPTION_SIZE, "left"))
    return labels
