"""Contour pictures of a nodal field on slices parallel to the vertical face y = 0.

The paper (Yu, Tung & Weng 2008, Figs. 5-6) cuts the cube into slices "from
the outer face to the central inner layer" and shows each as a contour image.
Here each slice is a lattice plane y = j*h, so the field is taken exactly at
that plane's nodes. The slices are drawn side by side (outer on the left,
centre on the right), x horizontal and z (loading axis) vertical, with one
colour scale shared by all panels and grey bars marking the platens
(``fem.slice_layout``).

VTK draws the picture where it can render off screen; elsewhere matplotlib
draws the same picture (``fem.slices_mpl``), so a machine without the GL
libraries still gets every slice. The renderer is named in the returned
record and in the PNG's Software field.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, PngImagePlugin

from atomicfiles import atomic_path
from plotting.offscreen import vtk_offscreen

from .mesh import CubeMesh

RENDERERS = ("auto", "vtk", "matplotlib")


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


def choose_renderer(renderer: str) -> str:
    """``vtk`` or ``matplotlib``: ``auto`` takes VTK where it renders off screen here (asked once, safely)."""
    if renderer not in RENDERERS:
        raise ValueError(f"renderer = {renderer!r} must be one of {RENDERERS}")
    if renderer == "auto":
        return "vtk" if vtk_offscreen().available else "matplotlib"
    if renderer == "vtk" and not vtk_offscreen().available:
        raise RuntimeError(f"renderer = 'vtk' but VTK cannot render off screen here: {vtk_offscreen().reason}")
    return renderer


def write_png(image: np.ndarray, path: Path, software: str) -> None:
    """Write an RGB(A) array as PNG to ``path``, atomically, with ``software`` in its Software field."""
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", software)
    with atomic_path(path) as tmp:
        Image.fromarray(np.ascontiguousarray(image)).save(tmp, format="PNG", pnginfo=info)


def render_slices(cube: CubeMesh, nodal_values: np.ndarray, path, *, label: str, n_slices: int = 5,
                  palette: str = "continuous", title: str = "", scale: float = 1.0, note: str | None = None,
                  window_size: tuple[int, int] | None = None, renderer: str = "auto") -> dict:
    """Draw ``n_slices`` planes y = j*h (outer face to centre) of a nodal field side by side into one PNG.

    ``nodal_values`` (one per vertex, SI) are multiplied by ``scale`` for display (e.g. 1e-6: Pa -> MPa);
    ``label`` titles the shared colour bar and should carry the displayed unit. ``renderer``: ``auto``
    (VTK where it can render off screen, else matplotlib), ``vtk`` or ``matplotlib``. Returns the path, the
    slice positions (m), the colour range of the shown (scaled) values, the number of panels and the
    renderer used.
    """
    js = slice_positions(cube.cells, n_slices)
    fields = slice_fields(cube, nodal_values, js) * scale
    used = choose_renderer(renderer)
    if used == "vtk":
        from . import slices_vtk as drawer
    else:
        from . import slices_mpl as drawer
    image = drawer.draw(fields, slice_titles(cube, js), cube.side_m, label=label, palette=palette,
                        title=title, note=note, window_size=window_size)
    path = Path(path)
    write_png(image, path, drawer.version())
    return {
        "path": str(path),
        "slices_y_m": [float(j * cube.spacing_m) for j in js],
        "slice_index": [int(j) for j in js],
        "clim": [float(fields.min()), float(fields.max())],
        "palette": palette,
        "label": label,
        "panels": int(n_slices),
        "renderer": used,
    }
