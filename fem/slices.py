"""Contour pictures of a nodal field on slices parallel to the vertical face y = 0 (Yu, Tung & Weng 2008, Figs. 5-6).

Lattice planes from the outer face to the centre side by side with one colour scale; VTK draws them where it can
render off screen, matplotlib (:mod:`fem.slices_mpl`) elsewhere, the same layout (:mod:`fem.slice_layout`; docs/fem.md,
"Outputs").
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
    """Lattice indices j of evenly spaced planes y = j h, outer face (j = 0) to centre.

    Parameters
    ----------
    cells : int
        Elements per edge.
    n_slices : int
        Number of planes, 2 to cells // 2 + 1.

    Returns
    -------
    ndarray of int
        The indices.
    """
    centre = cells // 2
    if not 2 <= n_slices <= centre + 1:
        raise ValueError(
            f"n_slices = {n_slices} must be in [2, cells//2 + 1 = {centre + 1}] "
            f"for cells = {cells} (distinct lattice planes from y = 0 to the centre)"
        )
    return np.rint(np.linspace(0, centre, n_slices)).astype(np.int64)


def slice_titles(cube: CubeMesh, js: np.ndarray) -> list[str]:
    """Panel titles "y = ... mm", the first marked (outer), the last (centre) or (inner).

    Parameters
    ----------
    cube : CubeMesh
        The mesh.
    js : ndarray of int
        Lattice indices of the slices.

    Returns
    -------
    list of str
        The titles.
    """
    titles = [f"y = {j * cube.spacing_m * 1e3:.1f} mm" for j in js]
    titles[0] += " (outer)"
    titles[-1] += " (centre)" if 2 * js[-1] == cube.cells else " (inner)"
    return titles


def slice_fields(cube: CubeMesh, nodal_values: np.ndarray, js: np.ndarray) -> np.ndarray:
    """A nodal field on the planes y = j h.

    Parameters
    ----------
    cube : CubeMesh
        The mesh.
    nodal_values : ndarray (nvertices,)
        One finite value per vertex, in any unit.
    js : ndarray of int
        Lattice indices of the slices.

    Returns
    -------
    ndarray (n_slices, n+1, n+1)
        The field indexed [slice, i (x), k (z)].
    """
    values = np.asarray(nodal_values, dtype=float)
    nverts = cube.mesh.p.shape[1]
    if values.shape != (nverts,):
        raise ValueError(f"nodal_values has shape {values.shape}; expected ({nverts},), one value per vertex")
    if not np.all(np.isfinite(values)):
        raise ValueError("nodal_values contains NaN or inf")
    return np.moveaxis(cube.to_lattice(values)[:, js, :], 1, 0)


def choose_renderer(renderer: str) -> str:
    """The renderer to use: ``auto`` takes VTK where it renders off screen here (asked once, safely).

    Parameters
    ----------
    renderer : str
        ``auto``, ``vtk`` or ``matplotlib``.

    Returns
    -------
    str
        ``vtk`` or ``matplotlib``.

    Raises
    ------
    RuntimeError
        For ``vtk`` where VTK cannot render off screen.
    """
    if renderer not in RENDERERS:
        raise ValueError(f"renderer = {renderer!r} must be one of {RENDERERS}")
    if renderer == "auto":
        return "vtk" if vtk_offscreen().available else "matplotlib"
    if renderer == "vtk" and not vtk_offscreen().available:
        raise RuntimeError(f"renderer = 'vtk' but VTK cannot render off screen here: {vtk_offscreen().reason}")
    return renderer


def write_png(image: np.ndarray, path: Path, software: str) -> None:
    """Write an RGB(A) array as PNG, atomically, with ``software`` in its Software field.

    Parameters
    ----------
    image : ndarray (rows, columns, 3 or 4)
        The picture.
    path : Path
        The PNG file.
    software : str
        What drew it.
    """
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", software)
    with atomic_path(path) as tmp:
        Image.fromarray(np.ascontiguousarray(image)).save(tmp, format="PNG", pnginfo=info)


def render_slices(cube: CubeMesh, nodal_values: np.ndarray, path, *, label: str, n_slices: int = 5,
                  palette: str = "continuous", title: str = "", scale: float = 1.0, note: str | None = None,
                  window_size: tuple[int, int] | None = None, renderer: str = "auto") -> dict:
    """Draw planes y = j h (outer face to centre) of a nodal field side by side into one PNG.

    Parameters
    ----------
    cube : CubeMesh
        The mesh.
    nodal_values : ndarray (nvertices,)
        The field, one value per vertex (SI).
    path : Path
        The PNG file.
    label : str
        Title of the shared colour bar, with the displayed unit.
    n_slices : int
        Number of planes.
    palette : str
        ``continuous`` or ``paper``.
    title, note : str
        The picture's title and a line under it.
    scale : float
        Display factor on the values (e.g. 1e-6: Pa -> MPa).
    window_size : tuple of int, optional
        Picture size (px).
    renderer : str
        ``auto`` (VTK where it can render off screen, else matplotlib), ``vtk`` or ``matplotlib``.

    Returns
    -------
    dict
        The path, the slice positions (m) and indices, the colour range of the shown (scaled) values, the palette,
        the label, the number of panels and the renderer used.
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
