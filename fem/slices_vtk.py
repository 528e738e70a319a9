"""The slice picture drawn by VTK (pyvista, off screen).

Each panel is an image of the nodal values, interpolated before the colour
map so that the paper palette's bands keep exact edges. Needs VTK's
off-screen rendering (EGL or OSMesa); ask ``plotting.offscreen.vtk_offscreen``
first, as ``fem.slices.render_slices`` does.
"""

from __future__ import annotations

import numpy as np

from plotting.offscreen import configure_vtk

from . import slice_layout as sl

configure_vtk()
import pyvista as pv  # noqa: E402  (after configure_vtk: the window type is read at import)


def panel_image(field: np.ndarray, corner: tuple[int, int], side: int) -> pv.ImageData:
    """A field as an image of ``side`` px square with its lower-left at ``corner``.

    Parameters
    ----------
    field : ndarray (n+1, n+1)
        Values [i (x), k (z)].
    corner : tuple of int
        Lower-left corner (px).
    side : int
        Side (px).

    Returns
    -------
    pyvista.ImageData
        The image, values in ``value``.
    """
    n1 = field.shape[0]
    step = side / (n1 - 1)
    image = pv.ImageData(dimensions=(n1, n1, 1), spacing=(step, step, 1.0), origin=(*corner, 0.0))
    image.point_data["value"] = field.ravel(order="F")
    return image


def add_label(plotter: pv.Plotter, label: sl.Label) -> None:
    """Add a text of :mod:`fem.slice_layout` to the plotter.

    Parameters
    ----------
    plotter : pyvista.Plotter
        The plotter.
    label : Label
        The text, its position (px), size and alignment.
    """
    actor = plotter.add_text(label.text, position=(float(label.xy[0]), float(label.xy[1])), font_size=label.size,
                             color=sl.TEXT_COLOUR)
    actor.prop.justification_horizontal = label.align


def add_colour_bar(plotter: pv.Plotter, mapper, label: str, n_colours: int | None) -> None:
    """One horizontal colour bar of ``mapper``'s scale titled ``label``, centred under the panels.

    Parameters
    ----------
    plotter : pyvista.Plotter
        The plotter.
    mapper
        The panels' mapper.
    label : str
        The bar's title.
    n_colours : int or None
        Bands of the palette.
    """
    width, height = plotter.window_size
    x, y, w, h = sl.colour_bar_box(width)
    bar = plotter.add_scalar_bar(
        title=label, mapper=mapper, vertical=False, position_x=x / width, position_y=y / height, width=w / width,
        height=h / height, n_labels=sl.colour_bar_labels(n_colours), fmt=sl.COLOUR_BAR_FORMAT,
        color=sl.TEXT_COLOUR, title_font_size=18, label_font_size=16,
    )
    bar.SetTextPositionToPrecedeScalarBar()
    bar.SetVerticalTitleSeparation(4)


def draw(fields: np.ndarray, titles: list[str], side_m: float, *, label: str, palette: str,
         title: str, note: str | None, window_size: tuple[int, int] | None) -> np.ndarray:
    """Render the slice panels off screen.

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
    lay = sl.layout(len(fields), window_size)
    cmap, n_colours = sl.colour_map(palette)
    clim = sl.colour_limits(fields)
    theme = pv.themes.Theme()
    theme.anti_aliasing = None  # keep the paper's colour bands exact at their edges
    plotter = pv.Plotter(off_screen=True, window_size=[lay.width, lay.height], theme=theme, lighting="none")
    try:
        plotter.set_background(sl.BACKGROUND)
        for field, corner in zip(fields, lay.corners):
            panel = plotter.add_mesh(
                panel_image(field, corner, lay.side), scalars="value", cmap=cmap, clim=clim,
                n_colors=n_colours or sl.CONTINUOUS_COLOURS, interpolate_before_map=True, lighting=False,
                show_scalar_bar=False,
            )
            for x0, x1, y0, y1 in sl.platen_bars(corner, lay.side):
                plotter.add_mesh(pv.Box(bounds=(x0, x1, y0, y1, -1.0, 0.0)), color=sl.PLATEN_COLOUR, lighting=False)
            for tick in sl.tick_labels(corner, lay.side, side_m):
                add_label(plotter, tick)
        add_colour_bar(plotter, panel.mapper, label, n_colours)
        for text in sl.texts(lay, titles, title, note):
            add_label(plotter, text)
        centre = (lay.width / 2, lay.height / 2)
        plotter.camera_position = [(*centre, 10.0), (*centre, 0.0), (0.0, 1.0, 0.0)]  # x right, z up
        plotter.enable_parallel_projection()
        plotter.camera.parallel_scale = lay.height / 2
        plotter.renderer.ResetCameraClippingRange()
        return plotter.screenshot(return_img=True)
    finally:
        plotter.close()


def version() -> str:
    """What drew the picture, for the PNG's Software field.

    Returns
    -------
    str
        VTK's and pyvista's versions.
    """
    return f"VTK {pv.vtk_version_info.major}.{pv.vtk_version_info.minor} (pyvista {pv.__version__}, off screen)"
