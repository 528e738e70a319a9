"""The slice pictures' layout, colours and labels: :mod:`plotting.slice_layout`, shared with the 3-D DEM's slices.

Kept under this name for the FEM's drawers (``fem.slices_vtk``, ``fem.slices_mpl``) and their callers; the
definitions are those of :mod:`plotting.slice_layout`.
"""

from __future__ import annotations

from plotting.slice_layout import (
    BACKGROUND,
    BOTTOM_MARGIN_PX,
    CAPTION,
    CAPTION_SIZE,
    COLOUR_BAR_BOTTOM_PX,
    COLOUR_BAR_FORMAT,
    COLOUR_BAR_HEIGHT_PX,
    COLOUR_BAR_MIN_WIDTH_PX,
    CONTINUOUS_CMAP,
    CONTINUOUS_COLOURS,
    MIN_PANEL_PX,
    NOTE_SIZE,
    PALETTES,
    PANEL_TITLE_SIZE,
    PANEL_WIDTH_PX,
    PAPER_COLOURS,
    PLATEN_COLOUR,
    PLATEN_GAP_PX,
    PLATEN_OVERHANG_PX,
    PLATEN_THICK_PX,
    SIDE_MARGIN_PX,
    TEXT_COLOUR,
    TICK_SIZE,
    TITLE_SIZE,
    TOP_MARGIN_PX,
    UNIFORM_RTOL,
    WINDOW_HEIGHT_PX,
    Label,
    Layout,
    colour_bar_box,
    colour_bar_labels,
    colour_limits,
    colour_map,
    layout,
    plane_fractions,
    platen_bars,
    texts,
    tick_labels,
)

__all__ = [
    "BACKGROUND", "BOTTOM_MARGIN_PX", "CAPTION", "CAPTION_SIZE", "COLOUR_BAR_BOTTOM_PX", "COLOUR_BAR_FORMAT",
    "COLOUR_BAR_HEIGHT_PX", "COLOUR_BAR_MIN_WIDTH_PX", "CONTINUOUS_CMAP", "CONTINUOUS_COLOURS", "MIN_PANEL_PX",
    "NOTE_SIZE", "PALETTES", "PANEL_TITLE_SIZE", "PANEL_WIDTH_PX", "PAPER_COLOURS", "PLATEN_COLOUR", "PLATEN_GAP_PX",
    "PLATEN_OVERHANG_PX", "PLATEN_THICK_PX", "SIDE_MARGIN_PX", "TEXT_COLOUR", "TICK_SIZE", "TITLE_SIZE",
    "TOP_MARGIN_PX", "UNIFORM_RTOL", "WINDOW_HEIGHT_PX", "Label", "Layout", "colour_bar_box", "colour_bar_labels",
    "colour_limits", "colour_map", "layout", "plane_fractions", "platen_bars", "texts", "tick_labels",
]
