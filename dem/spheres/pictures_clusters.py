"""The 3-D cube after the test, rendered off screen with its spheres coloured by bonded cluster (the intact
fragments, :mod:`dem.spheres.clusters`): pyvista where VTK renders off screen here, else a matplotlib 3-D
scatter; the PNG's Software field and the record name the renderer.

Two views side by side: the whole cube from a corner above the faces x = x1 and y = y0, and its half y > y_mid
seen from -y (x to the right, z up, as the slice pictures), the cut through the middle showing the inside. What the picture shows is in ``docs/dem3d.md``,
"Pictures".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps

from plotting import pyplot
from plotting.offscreen import vtk_offscreen
from plotting.png import write_png

from .clusters import MIN_SPHERES

PALETTE = tuple(c for k, c in enumerate(colormaps["tab10"].colors) if k != 7)
"""The colours of the largest clusters of at least ``clusters.MIN_SPHERES`` spheres, in rank: tab10 without its
grey, which read as the debris' grey."""
N_COLOURED = len(PALETTE)
DEBRIS_COLOUR = (0.6, 0.6, 0.6)
"""Spheres of smaller clusters (debris, loose spheres) and of clusters beyond the first ``N_COLOURED``."""
PLATEN_COLOUR = "#8c8c8c"
WINDOW_PX = (1700, 760)
PANEL_WEIGHTS = (1.0, 1.0, 0.45)
"""Widths of the VTK picture's panels: the two views, then the legend's own panel (on the cut view it hid
spheres)."""
VIEWS = ("whole cube", "half y > y_mid, seen from -y: the cut at the centre")
RENDERERS = ("auto", "vtk", "matplotlib")
SPHERE_RESOLUTION = 12
LEGEND_LINE_PX = 24
MPL_CUBE_WIDTH = 0.38
"""The share of a matplotlib 3-D panel's width the cube takes (measured on the picture), for the marker sizes."""
MPL_EDGE = (0.0, 0.0, 0.0, 0.45)
"""The outline of a marker, so that touching spheres of one colour stay apart."""
ZOOM = 0.92
"""The VTK camera's zoom after fitting the scene (below 1: a margin around it)."""


def cluster_colours(labels: np.ndarray) -> tuple[np.ndarray, list[dict]]:
    """A colour per sphere from its cluster and the legend.

    Parameters
    ----------
    labels : ndarray of int, shape (n,)
        Cluster id per sphere, ranked by size (0 the largest; :func:`dem.spheres.clusters.ranked_clusters`).

    Returns
    -------
    rgb : ndarray, shape (n, 3)
        Colours in [0, 1]: ``PALETTE[c]`` for a cluster c < ``N_COLOURED`` of at least ``MIN_SPHERES`` spheres,
        else ``DEBRIS_COLOUR``.
    legend : list of dict
        cluster_id (None for the debris), n_spheres and rgb of each colour drawn.
    """
    labels = np.asarray(labels, dtype=np.int64)
    size = np.bincount(labels)
    coloured = [c for c in range(min(N_COLOURED, len(size))) if size[c] >= MIN_SPHERES]
    rgb = np.tile(np.asarray(DEBRIS_COLOUR), (len(labels), 1))
    legend = []
    for c in coloured:
        rgb[labels == c] = PALETTE[c]
        legend.append({"cluster_id": c, "n_spheres": int(size[c]), "rgb": [float(v) for v in PALETTE[c]]})
    rest = int(len(labels) - size[coloured].sum())
    if rest:
        legend.append({"cluster_id": None, "n_spheres": rest, "rgb": list(DEBRIS_COLOUR)})
    return rgb, legend


def legend_text(entry: dict) -> str:
    """A legend line: 'cluster 0: 1872 spheres', or 'smaller clusters: 125 spheres' for the grey ones (clusters of
    fewer than ``MIN_SPHERES`` spheres and those beyond the ``N_COLOURED`` largest)."""
    if entry["cluster_id"] is None:
        return f"smaller clusters: {entry['n_spheres']} sphere" + ("s" if entry["n_spheres"] != 1 else "")
    return f"cluster {entry['cluster_id']}: {entry['n_spheres']} spheres"


def cut(pos: np.ndarray, box: np.ndarray) -> np.ndarray:
    """The spheres of the cut view: centres at y above the middle of the box (bool per sphere)."""
    return pos[:, 1] > 0.5 * (box[1, 0] + box[1, 1])


def platen_boxes(box: np.ndarray, platens_m: tuple[float, float]) -> list[tuple]:
    """The platens as thin slabs (x0, x1, y0, y1, z0, z1), m: the box's x-y extent with a margin, a 20th of the
    height thick, outside the gap."""
    margin = 0.05 * (box[0, 1] - box[0, 0])
    thick = 0.05 * (box[2, 1] - box[2, 0])
    x0, x1, y0, y1 = box[0, 0] - margin, box[0, 1] + margin, box[1, 0] - margin, box[1, 1] + margin
    return [(x0, x1, y0, y1, platens_m[0] - thick, platens_m[0]), (x0, x1, y0, y1, platens_m[1], platens_m[1] + thick)]


def draw_vtk(pos, radius, rgb, box, platens_m, title: str, legend: list[dict]) -> tuple[np.ndarray, str]:
    """Render both views with pyvista off screen (sphere glyphs scaled by radius); returns the RGB picture and
    the Software line."""
    from plotting.offscreen import configure_vtk

    configure_vtk()
    import pyvista as pv

    plotter = pv.Plotter(off_screen=True, shape=(1, 3), col_weights=list(PANEL_WEIGHTS), window_size=list(WINDOW_PX),
                         border=False)
    try:
        plotter.set_background("white")
        centre = box.mean(axis=1)
        extent = float((box[:, 1] - box[:, 0]).max())
        for view, name in enumerate(VIEWS):
            plotter.subplot(0, view)
            keep = np.ones(len(pos), bool) if view == 0 else cut(pos, box)
            cloud = pv.PolyData(pos[keep])
            cloud.point_data["radius"] = radius[keep]
            cloud.point_data["rgb"] = (255 * rgb[keep]).round().astype(np.uint8)
            glyphs = cloud.glyph(scale="radius", orient=False, factor=1.0,
                                 geom=pv.Sphere(radius=1.0, theta_resolution=SPHERE_RESOLUTION,
                                                phi_resolution=SPHERE_RESOLUTION))
            plotter.add_mesh(glyphs, scalars="rgb", rgb=True, smooth_shading=True)
            for b in platen_boxes(box, platens_m):
                plotter.add_mesh(pv.Box(bounds=b), color=PLATEN_COLOUR, opacity=0.5)
            plotter.add_text(name, position="upper_edge", font_size=11, color="black")
            direction = np.array([1.6, -2.2, 1.5]) if view == 0 else np.array([0.0, -3.0, 0.25])
            plotter.camera_position = [tuple(centre + extent * direction), tuple(centre), (0.0, 0.0, 1.0)]
            plotter.reset_camera()
            plotter.camera.zoom(ZOOM)
            if view == 0:
                plotter.add_text(title, position="lower_left", font_size=10, color="black")
            plotter.add_axes(color="black", line_width=2)
        plotter.subplot(0, 2)
        top = WINDOW_PX[1] - 80
        for k, entry in enumerate(legend):
            plotter.add_text(legend_text(entry), position=(8, top - LEGEND_LINE_PX * k), font_size=10,
                             color=entry["rgb"])
        image = plotter.screenshot(return_img=True)
        software = (f"VTK {pv.vtk_version_info.major}.{pv.vtk_version_info.minor} "
                    f"(pyvista {pv.__version__}, off screen)")
        return image, software
    finally:
        plotter.close()


def draw_mpl(pos, radius, rgb, box, platens_m, title: str, legend: list[dict]) -> tuple[np.ndarray, str]:
    """Both views as matplotlib 3-D scatters (marker area from the radius, no depth shading, so the colours are
    the clusters'); returns the RGB picture and the Software line."""
    import matplotlib as mpl
    from matplotlib.lines import Line2D

    plt = pyplot()
    dpi = 100
    fig = plt.figure(figsize=(WINDOW_PX[0] / dpi, WINDOW_PX[1] / dpi), dpi=dpi, facecolor="white")
    try:
        mm = 1e3
        span = float((box[:, 1] - box[:, 0]).max()) * mm
        for view, name in enumerate(VIEWS):
            ax = fig.add_subplot(1, 2, view + 1, projection="3d")
            keep = np.ones(len(pos), bool) if view == 0 else cut(pos, box)
            # marker size: the sphere's diameter as a share of the span drawn, in points of the cube's width on
            # the page (about MPL_CUBE_WIDTH of a panel's width)
            size_pt = 2 * radius[keep] * mm / span * 0.5 * WINDOW_PX[0] / dpi * 72 * MPL_CUBE_WIDTH
            p = pos[keep] * mm
            ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=rgb[keep], s=size_pt**2, depthshade=False,
                       edgecolors=MPL_EDGE, linewidths=0.4, alpha=1.0)
            for x0, x1, y0, y1, z0, z1 in platen_boxes(box, platens_m):
                xx, yy = np.meshgrid([x0 * mm, x1 * mm], [y0 * mm, y1 * mm])
                for z in (z0, z1):
                    ax.plot_surface(xx, yy, np.full_like(xx, z * mm), color=PLATEN_COLOUR, alpha=0.35, linewidth=0)
            lo = box[:, 0] * mm - 0.05 * span
            ax.set_xlim(lo[0], lo[0] + 1.1 * span)
            ax.set_ylim(lo[1], lo[1] + 1.1 * span)
            ax.set_zlim(lo[2], lo[2] + 1.1 * span)
            ax.set_box_aspect((1, 1, 1))
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.set_zlabel("z (mm)")
            ax.set_title(name, fontsize=11)
            if view == 0:
                ax.view_init(elev=28, azim=-54)
            else:
                ax.view_init(elev=5, azim=-90)
                ax.set_yticks([])
                ax.set_ylabel("")
        handles = [Line2D([], [], ls="", marker="o", ms=9, color=e["rgb"], label=legend_text(e)) for e in legend]
        fig.legend(handles=handles, loc="lower right", fontsize=9, frameon=False)
        fig.suptitle(title, fontsize=11)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy(), f"matplotlib {mpl.__version__}"
    finally:
        plt.close(fig)


def choose_renderer(renderer: str) -> str:
    """``vtk`` or ``matplotlib``: ``auto`` takes VTK where it renders off screen here (asked once, safely)."""
    if renderer not in RENDERERS:
        raise ValueError(f"renderer = {renderer!r} must be one of {RENDERERS}")
    if renderer == "auto":
        return "vtk" if vtk_offscreen().available else "matplotlib"
    if renderer == "vtk" and not vtk_offscreen().available:
        raise RuntimeError(f"renderer = 'vtk' but VTK cannot render off screen here: {vtk_offscreen().reason}")
    return renderer


def render_clusters(pos: np.ndarray, radius: np.ndarray, labels: np.ndarray, box: np.ndarray,
                    platens_m: tuple[float, float], path, *, title: str = "", renderer: str = "auto") -> dict:
    """Render the spheres coloured by cluster, the whole cube and its cut half, into a PNG.

    Parameters
    ----------
    pos : ndarray, shape (n, 3)
        Centres (m), after the test.
    radius : ndarray, shape (n,)
        Radii (m).
    labels : ndarray of int, shape (n,)
        Cluster id per sphere (0 the largest).
    box : ndarray, shape (3, 2)
        The cube when loading started (m), for the views and the cut.
    platens_m : tuple of float
        The bottom and top platens' planes (m).
    path : Path
        The PNG.
    title : str
        The picture's title.
    renderer : str
        ``auto`` (VTK where it renders off screen, else matplotlib), ``vtk`` or ``matplotlib``.

    Returns
    -------
    dict
        path, renderer, software (the PNG's Software), views, and the legend (cluster_id, n_spheres, rgb).
    """
    rgb, legend = cluster_colours(labels)
    used = choose_renderer(renderer)
    draw = draw_vtk if used == "vtk" else draw_mpl
    image, software = draw(np.asarray(pos, float), np.asarray(radius, float), rgb, box, platens_m, title, legend)
    write_png(image, path, software)
    return {"path": str(Path(path)), "renderer": used, "software": software, "views": list(VIEWS),
            "legend": legend}

