"""Contour pictures of a nodal field on slices parallel to the vertical face y = 0.

The paper (Yu, Tung & Weng 2008, Figs. 5-6) cuts the cube into slices "from
the outer face to the central inner layer" and shows each as a contour image.
Here each slice is a lattice plane y = j*h, so the field is taken exactly at
that plane's nodes. The slices are drawn side by side (outer on the left,
centre on the right), x horizontal and z (loading axis) vertical, with one
colour scale shared by all panels and grey bars marking the platens.

Drawing coordinates are screen pixels (origin bottom-left); field values and
positions are SI (Pa, m) until scaled for display.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

if not os.environ.get("DISPLAY"):
    # headless: let VTK open an EGL window directly instead of failing over from X11 with a warning
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
import pyvista as pv  # noqa: E402
from matplotlib.colors import ListedColormap
from PIL import Image

from atomicfiles import atomic_path

from .mesh import CubeMesh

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


def slice_positions(cells: int, n_slices: int) -> np.ndarray:
    """Lattice indices j of ``n_slices`` evenly spaced planes y = j*h, outer face (j = 0) to centre."""
    centre = cells // 2
    if not 2 <= n_slices <= centre + 1:
        raise ValueError(
            f"n_slices = {n_slices} must be in [2, cells//2 + 1 = {centre + 1}] "
            f"for cells = {cells} (distinct lattice planes from y = 0 to the centre)"
        )
    return np.rint(np.linspace(0, centre, n_slices)).astype(np.int64)


def slice_titles(cube: CubeMesh, js: np.ndarray) -> list[str]:
    """Panel titles "y = ... mm", the first marked (outer), the last (centre) or (inner)."""
    titles = [f"y = {j * cube.spacing_m * 1e3:.1f} mm" for j in js]
    titles[0] += " (outer)"
    titles[-1] += " (centre)" if 2 * js[-1] == cube.cells else " (inner)"
    return titles


def slice_fields(cube: CubeMesh, nodal_values: np.ndarray, js: np.ndarray) -> np.ndarray:
    """(n_slices, n+1, n+1) field on the planes y = j*h, indexed [slice, i (x), k (z)]."""
    values = np.asarray(nodal_values, dtype=float)
    nverts = cube.mesh.p.shape[1]
    if values.shape != (nverts,):
        raise ValueError(f"nodal_values has shape {values.shape}; expected ({nverts},), one value per vertex")
    if not np.all(np.isfinite(values)):
        raise ValueError("nodal_values contains NaN or inf")
    return np.moveaxis(cube.to_lattice(values)[:, js, :], 1, 0)


def colour_limits(fields: np.ndarray) -> tuple[float, float]:
    """Range drawn by the colour scale: the fields' min/max, widened slightly if (nearly) uniform."""
    lo, hi = float(fields.min()), float(fields.max())
    if hi - lo <= UNIFORM_RTOL * max(abs(lo), abs(hi)):
        pad = max(abs(lo), abs(hi), 1.0) * 1e-3
        return lo - pad, hi + pad
    return lo, hi


def colour_map(palette: str) -> tuple[object, int | None]:
    """(cmap, number of colours) for ``palette``; the paper's has 7 bands, black lowest."""
    if palette == "paper":
        return ListedColormap(list(PAPER_COLOURS.values())[::-1], name="paper"), len(PAPER_COLOURS)
    if palette == "continuous":
        return CONTINUOUS_CMAP, None
    raise ValueError(f"palette = {palette!r} must be one of {PALETTES}")


@dataclass(frozen=True)
class Layout:
    """Pixel layout of the picture: window size and the lower-left corner of each panel square."""

    width: int
    height: int
    side: int
    corners: tuple[tuple[int, int], ...]


def layout(n_panels: int, window_size: tuple[int, int] | None) -> Layout:
    """Place ``n_panels`` equal square panels in one row of the window (px)."""
    width, height = window_size or (PANEL_WIDTH_PX * n_panels, WINDOW_HEIGHT_PX)
    column = width / n_panels
    side = int(min(column - SIDE_MARGIN_PX, height - BOTTOM_MARGIN_PX - TOP_MARGIN_PX))
    if side < MIN_PANEL_PX:
        raise ValueError(
            f"window_size = {(width, height)} px leaves {side} px per panel for {n_panels} panels; "
            f"need >= {MIN_PANEL_PX} px (widen or heighten the window)"
        )
    x0 = SIDE_MARGIN_PX * 0.6 + (column - SIDE_MARGIN_PX - side) / 2
    corners = tuple((int(round(p * column + x0)), BOTTOM_MARGIN_PX) for p in range(n_panels))
    return Layout(int(width), int(height), side, corners)


def panel_image(field: np.ndarray, corner: tuple[int, int], side: int) -> pv.ImageData:
    """Field [i (x), k (z)] as an image of ``side`` px square with its lower-left at ``corner``."""
    n1 = field.shape[0]
    step = side / (n1 - 1)
    image = pv.ImageData(dimensions=(n1, n1, 1), spacing=(step, step, 1.0), origin=(*corner, 0.0))
    image.point_data["value"] = field.ravel(order="F")
    return image


def platen_bars(corner: tuple[int, int], side: int) -> list[pv.PolyData]:
    """Grey bars just below and above a panel, standing for the bottom and top platens."""
    x, y = corner
    xs = (x - PLATEN_OVERHANG_PX, x + side + PLATEN_OVERHANG_PX)
    below = y - PLATEN_GAP_PX - PLATEN_THICK_PX
    above = y + side + PLATEN_GAP_PX
    return [pv.Box(bounds=(*xs, y0, y0 + PLATEN_THICK_PX, -1.0, 0.0)) for y0 in (below, above)]


def add_label(plotter: pv.Plotter, text: str, xy: tuple[float, float], size: int,
              align: str = "center") -> None:
    """Text with its bottom at ``xy`` (px), horizontally aligned ``align``."""
    actor = plotter.add_text(text, position=(float(xy[0]), float(xy[1])), font_size=size, color=TEXT_COLOUR)
    actor.prop.justification_horizontal = align


def add_ticks(plotter: pv.Plotter, corner: tuple[int, int], side: int, side_m: float) -> None:
    """x tick labels under a panel and z tick labels to its left (mm)."""
    x, y = corner
    for frac in (0.0, 0.5, 1.0):
        mm = f"{frac * side_m * 1e3:g}"
        add_label(plotter, mm, (x + frac * side, y - PLATEN_GAP_PX - PLATEN_THICK_PX - 16), 9)
        add_label(plotter, mm, (x - PLATEN_OVERHANG_PX - 4, y + frac * side - 5), 9, align="right")


def add_texts(plotter: pv.Plotter, lay: Layout, titles: list[str], title: str, note: str | None) -> None:
    """Overall title, optional note, panel titles and the axes caption."""
    if title:
        add_label(plotter, title, (lay.width / 2, lay.height - 28), 14)
    if note:
        add_label(plotter, note, (lay.width / 2, lay.height - 47), 10)
    for (x, y), text in zip(lay.corners, titles):
        add_label(plotter, text, (x + lay.side / 2, y + lay.side + PLATEN_GAP_PX + PLATEN_THICK_PX + 6), 11)
    caption = "x (mm) horizontal, z (mm) vertical (up); grey bars: platens"
    add_label(plotter, caption, (8, 6), 9, align="left")


def add_colour_bar(plotter: pv.Plotter, mapper, label: str, n_colours: int | None) -> None:
    """One horizontal colour bar of ``mapper``'s scale titled ``label``, centred under the panels."""
    width, height = plotter.window_size
    frac = min(0.9, max(0.4, COLOUR_BAR_MIN_WIDTH_PX / width))
    bar = plotter.add_scalar_bar(
        title=label,
        mapper=mapper,
        vertical=False,
        position_x=(1 - frac) / 2,
        position_y=COLOUR_BAR_BOTTOM_PX / height,
        width=frac,
        height=COLOUR_BAR_HEIGHT_PX / height,
        n_labels=(n_colours + 1) if n_colours else 5,
        fmt="%.3g",
        color=TEXT_COLOUR,
        title_font_size=18,
        label_font_size=16,
    )
    bar.SetTextPositionToPrecedeScalarBar()
    bar.SetVerticalTitleSeparation(4)


def draw(fields: np.ndarray, titles: list[str], side_m: float, *, label: str, palette: str,
         title: str, note: str | None, window_size: tuple[int, int] | None) -> np.ndarray:
    """Render the slice panels off screen; return the RGB picture (rows top to bottom)."""
    lay = layout(len(fields), window_size)
    cmap, n_colours = colour_map(palette)
    clim = colour_limits(fields)
    theme = pv.themes.Theme()
    theme.anti_aliasing = None  # keep the paper's colour bands exact at their edges
    plotter = pv.Plotter(off_screen=True, window_size=[lay.width, lay.height], theme=theme, lighting="none")
    try:
        plotter.set_background(BACKGROUND)
        for field, corner in zip(fields, lay.corners):
            panel = plotter.add_mesh(
                panel_image(field, corner, lay.side), scalars="value", cmap=cmap, clim=clim,
                n_colors=n_colours or 256, interpolate_before_map=True, lighting=False, show_scalar_bar=False,
            )
            for bar in platen_bars(corner, lay.side):
                plotter.add_mesh(bar, color=PLATEN_COLOUR, lighting=False)
            add_ticks(plotter, corner, lay.side, side_m)
        add_colour_bar(plotter, panel.mapper, label, n_colours)
        add_texts(plotter, lay, titles, title, note)
        centre = (lay.width / 2, lay.height / 2)
        plotter.camera_position = [(*centre, 10.0), (*centre, 0.0), (0.0, 1.0, 0.0)]  # x right, z up
        plotter.enable_parallel_projection()
        plotter.camera.parallel_scale = lay.height / 2
        plotter.renderer.ResetCameraClippingRange()
        return plotter.screenshot(return_img=True)
    finally:
        plotter.close()


def write_png(image: np.ndarray, path: Path) -> None:
    """Write an RGB(A) array as PNG to ``path``, atomically."""
    with atomic_path(path) as tmp:
        Image.fromarray(np.ascontiguousarray(image)).save(tmp, format="PNG")


def render_slices(cube: CubeMesh, nodal_values: np.ndarray, path, *, label: str, n_slices: int = 5,
                  palette: str = "continuous", title: str = "", scale: float = 1.0, note: str | None = None,
                  window_size: tuple[int, int] | None = None) -> dict:
    """Draw ``n_slices`` planes y = j*h (outer face to centre) of a nodal field side by side into one PNG.

    ``nodal_values`` (one per vertex, SI) are multiplied by ``scale`` for display (e.g. 1e-6: Pa -> MPa);
    ``label`` titles the shared colour bar and should carry the displayed unit. Returns the path, the
    slice positions (m), the colour range of the shown (scaled) values and the number of panels.
    """
    js = slice_positions(cube.cells, n_slices)
    fields = slice_fields(cube, nodal_values, js) * scale
    image = draw(fields, slice_titles(cube, js), cube.side_m, label=label, palette=palette,
                 title=title, note=note, window_size=window_size)
    path = Path(path)
    write_png(image, path)
    return {
        "path": str(path),
        "slices_y_m": [float(j * cube.spacing_m) for j in js],
        "slice_index": [int(j) for j in js],
        "clim": [float(fields.min()), float(fields.max())],
        "palette": palette,
        "label": label,
        "panels": int(n_slices),
    }
