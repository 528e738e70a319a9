"""The broken bonds of the 3-D cube in slices parallel to the face y = 0, from the outer face to the centre, in the
FEM slice pictures' layout and colour rules (:mod:`plotting.slice_layout`), so that the two sit side by side.

Each slice is a slab of the cube around a plane y = f L, f the FEM's plane fractions (its default 20 cells and 5
slices: y = 0, 0.1, 0.25, 0.4 and 0.5 of the side), cut into square cells in x (horizontal) and z (vertical, up).
A cell's colour is the share of the bonds intact when loading started, their contact point in the cell then,
that are broken at the end (%): a damage fraction like the FEM's damage variable, independent of how many bonds
a cell holds (fewer near the faces and in a half-slab at the face) and of the sphere size. What each picture
shows is in ``docs/dem3d.md``, "Pictures".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import Normalize

from plotting import pyplot
from plotting import slice_layout as sl
from plotting.png import write_png
from plotting.slice_panels import draw_panels, version

FEM_CELLS, FEM_SLICES = 20, 5
"""The FEM's default mesh cells per edge and slices (``fem.params``): the DEM's slices lie on its planes."""
CELL_DIAMETERS = 1.5
"""The cells' side (and the slabs' thickness) is about this many mean sphere diameters: a dozen bonds a cell."""
MIN_CELLS = 2
"""At least this many cells across the side."""
MIN_BONDS = 4
"""A cell holding fewer bonds at loading start shows no share (grey): one or two bonds give 0, 50 or 100 %."""
NO_BOND_COLOUR = "#d9d9d9"
"""A cell with fewer than ``MIN_BONDS`` bonds."""
TICK_DECIMALS = 4
"""The tick labels (mm) give the cube's side to 0.1 mm."""
LABEL = "bonds broken (% of the cell's bonds at loading start)"
NOTE = ("slabs {t:.2f} mm thick around each plane (the outer one: the layer under the face), cells {t:.2f} mm "
        "(about {d:g} sphere diameters); grey: fewer than {m} bonds in the cell")


def contact_points(pos: np.ndarray, radius: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """The contact points of the pairs (i, j): on the line of centres, dividing it in the ratio of the radii (i's
    share r_i / (r_i + r_j)), the point ``cracks.csv`` gives for a break.

    Parameters
    ----------
    pos : ndarray, shape (n, 3)
        Centres (m).
    radius : ndarray, shape (n,)
        Radii (m).
    i, j : ndarray of int
        The pairs' spheres.

    Returns
    -------
    ndarray, shape (k, 3)
        The points (m).
    """
    w = radius[i] / (radius[i] + radius[j])
    return pos[i] + w[:, None] * (pos[j] - pos[i])


def cells_across(side_m: float, radius: np.ndarray) -> int:
    """Cells across the side: the side over ``CELL_DIAMETERS`` mean diameters, rounded down, at least
    ``MIN_CELLS``."""
    return max(MIN_CELLS, int(side_m // (CELL_DIAMETERS * 2.0 * float(np.mean(radius)))))


def slab_low(fraction: float, side_m: float, thickness_m: float) -> float:
    """The low face of the slab of the plane ``fraction`` x ``side_m`` (m from the box's face): the slab of
    ``thickness_m`` centred on the plane, moved inside [0, side_m] where it would stick out."""
    return min(max(fraction * side_m - 0.5 * thickness_m, 0.0), side_m - thickness_m)


def slice_counts(points: np.ndarray, broken: np.ndarray, box: np.ndarray, fractions, cells: int) -> tuple:
    """Bonds and broken bonds per cell of each slab.

    Slab s holds the points with b_s <= y - y0 < b_s + t: t = L / cells thick (L the side along y, y0 the box's
    low face), centred on the plane f_s L and moved inside the box where it would stick out (b_s = f_s L - t / 2
    clipped to [0, L - t]: the outer slab is the layer [0, t) under the face); a cell [kx, kz] the points with x - x0 in [kx, kx + 1) x L_x / cells and z - z0 in
    [kz, kz + 1) x L_z / cells (the last cell closed at the box's face).

    Parameters
    ----------
    points : ndarray, shape (k, 3)
        The bonds' contact points (m).
    broken : ndarray of bool, shape (k,)
        Which of them are broken.
    box : ndarray, shape (3, 2)
        [[x0, x1], [y0, y1], [z0, z1]] (m).
    fractions : sequence of float
        The slabs' planes as fractions of the side from y0 (1).
    cells : int
        Cells across x and z (and slab thickness L_y / cells).

    Returns
    -------
    bonds, broken : ndarray of int64, shape (n_slices, cells, cells)
        Counts indexed [slice, kx, kz].
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    broken = np.asarray(broken, dtype=bool)
    side = box[:, 1] - box[:, 0]
    k = np.floor((points[:, [0, 2]] - box[[0, 2], 0]) / side[[0, 2]] * cells).astype(np.int64)
    k = np.clip(k, 0, cells - 1)
    flat = k[:, 0] * cells + k[:, 1]
    y = points[:, 1] - box[1, 0]
    thickness = side[1] / cells
    bonds = np.zeros((len(fractions), cells * cells), dtype=np.int64)
    gone = np.zeros_like(bonds)
    for s, f in enumerate(fractions):
        low = slab_low(f, side[1], thickness)
        inside = (y >= low) & (y < low + thickness)
        bonds[s] = np.bincount(flat[inside], minlength=cells * cells)
        gone[s] = np.bincount(flat[inside & broken], minlength=cells * cells)
    return bonds.reshape(-1, cells, cells), gone.reshape(-1, cells, cells)


def slice_titles(fractions, side_m: float) -> list[str]:
    """Panel titles "y = ... mm", the first marked (outer), the last (centre) or (inner), as the FEM's."""
    titles = [f"y = {f * side_m * 1e3:.1f} mm" for f in fractions]
    titles[0] += " (outer)"
    titles[-1] += " (centre)" if np.isclose(fractions[-1], 0.5) else " (inner)"
    return titles


def cell_pixels(field: np.ndarray, side: int, cmap, norm: Normalize) -> np.ndarray:
    """A cell field [kx, kz] as ``side`` x ``side`` RGBA pixels [row (z, bottom first), column (x)], each pixel
    the colour of the cell holding its centre (NaN: the map's 'bad' colour)."""
    cells = field.shape[0]
    k = ((np.arange(side) + 0.5) * cells / side).astype(np.int64)
    return cmap(norm(field[np.ix_(k, k)].T))


def render_bond_slices(points: np.ndarray, broken: np.ndarray, box: np.ndarray, path, *, cells: int,
                       fractions=None, title: str = "", palette: str = "continuous",
                       window_size: tuple[int, int] | None = None) -> dict:
    """Draw the share of broken bonds in slabs from the outer face y = y0 to the centre side by side into a PNG.

    Parameters
    ----------
    points : ndarray, shape (k, 3)
        Contact points (m) of the bonds intact when loading started, where they were then.
    broken : ndarray of bool, shape (k,)
        Which of them are broken at the end.
    box : ndarray, shape (3, 2)
        The cube (the spheres' extent when loading started), [[x0, x1], [y0, y1], [z0, z1]] (m).
    path : Path
        The PNG.
    cells : int
        Cells across the side (the slab thickness is L_y / cells).
    fractions : sequence of float, optional
        The planes as fractions of the side; default the FEM's (:func:`plotting.slice_layout.plane_fractions`
        of ``FEM_CELLS`` and ``FEM_SLICES``).
    title : str
        The picture's title.
    palette : str
        ``continuous`` or ``paper`` (:func:`plotting.slice_layout.colour_map`).
    window_size : tuple of int, optional
        Picture size (px); default as the FEM's.

    Returns
    -------
    dict
        path; slices_y_m (the planes from y0, m), fractions, slab_thickness_m, cells; bonds_per_slice and
        broken_per_slice (counts); bonds_per_cell, broken_per_cell (lists ``[slice][kx][kz]``); clim (%, the
        colour range: the min and max of the cells shown, as the FEM's range is its fields'); label, palette, renderer (matplotlib) and software (the PNG's Software).
    """
    fractions = sl.plane_fractions(FEM_CELLS, FEM_SLICES) if fractions is None else np.asarray(fractions, float)
    bonds, gone = slice_counts(points, broken, box, fractions, cells)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(bonds >= MIN_BONDS, 100.0 * gone / np.maximum(bonds, 1), np.nan)
    shown = share[np.isfinite(share)]
    lo, hi = sl.colour_limits(shown if shown.size else np.zeros(1))
    norm = Normalize(lo, hi)
    cmap, n_colours = sl.colour_map(palette)
    cmap = pyplot().get_cmap(cmap).resampled(n_colours or sl.CONTINUOUS_COLOURS).with_extremes(bad=NO_BOND_COLOUR)
    lay = sl.layout(len(fractions), window_size)
    side_x, side_y = float(box[0, 1] - box[0, 0]), float(box[1, 1] - box[1, 0])
    thickness = side_y / cells
    image = draw_panels([cell_pixels(field, lay.side, cmap, norm) for field in share], lay,
                        slice_titles(fractions, side_y), round(side_x, TICK_DECIMALS), cmap=cmap, norm=norm, n_colours=n_colours,
                        label=LABEL, title=title, note=NOTE.format(t=thickness * 1e3, d=CELL_DIAMETERS, m=MIN_BONDS))
    software = version()
    write_png(image, path, software)
    return {
        "path": str(Path(path)),
        "slices_y_m": [float(f * side_y) for f in fractions],
        "slabs_y_m": [[slab_low(f, side_y, thickness), slab_low(f, side_y, thickness) + thickness]
                      for f in fractions],
        "fractions": [float(f) for f in fractions],
        "slab_thickness_m": thickness,
        "cells": int(cells),
        "bonds_per_slice": [int(b) for b in bonds.sum(axis=(1, 2))],
        "broken_per_slice": [int(g) for g in gone.sum(axis=(1, 2))],
        "bonds_per_cell": bonds.tolist(),
        "broken_per_cell": gone.tolist(),
        "clim": [lo, hi],
        "label": LABEL,
        "palette": palette,
        "renderer": "matplotlib",
        "software": software,
    }
