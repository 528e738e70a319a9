"""The packing of the 3-D genesis: radii for a box, non-overlapping random centres, and the solid volume.

Seeded numpy draws and one numba kernel (random sequential addition on a cell grid); used by
``dem.spheres.genesis`` (``docs/dem3d.md``, "Genesis").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PLACEMENT_TRIES = 10_000
"""Random positions tried per sphere before the fill gives up."""


def sample_radii(side: float, porosity: float, r_min: float, ratio: float, rng: np.random.Generator) -> np.ndarray:
    """Radii uniform in [r_min, ratio r_min] whose spheres fill (1 - porosity) of a cube of side ``side``.

    As many draws as fit below the solid volume, then scaled up (by less than one sphere's share, so no radius
    falls below ``r_min``) to fill it exactly.

    Parameters
    ----------
    side : float
        Box side (m).
    porosity : float
        Target porosity (1).
    r_min : float
        Smallest radius (m).
    ratio : float
        r_max / r_min (1).
    rng : numpy.random.Generator
        The packing's generator.

    Returns
    -------
    ndarray
        Radii (m), in draw order.
    """
    target = (1.0 - porosity) * side**3
    one = 4.0 / 3.0 * math.pi * r_min**3 * (1 + ratio) * (1 + ratio**2) / 4
    radii = rng.uniform(r_min, ratio * r_min, size=int(1.5 * target / one) + 10)
    n = int(np.searchsorted(np.cumsum(4.0 / 3.0 * math.pi * radii**3), target))
    radii = radii[:n]
    return radii * (target / (4.0 / 3.0 * math.pi * float((radii**3).sum()))) ** (1.0 / 3.0)


@njit(cache=True, error_model="numpy")
def random_fill(radius, side, seed, tries):
    """Centres (m) of spheres of ``radius`` placed one by one at uniform random points of the cube [0, side]^3,
    inside it and overlapping none placed before (random sequential addition, a cell grid for the test).

    Parameters
    ----------
    radius : ndarray
        The radii to place (m), in order.
    side : float
        Box side (m).
    seed : int
        Seed of numba's generator.
    tries : int
        Random points tried per sphere.

    Returns
    -------
    ndarray, shape (n, 3)
        Centres (m); NaN from the first sphere that found no room.
    """
    np.random.seed(seed)
    n = radius.shape[0]
    pos = np.full((n, 3), np.nan)
    rmax = radius.max()
    size = 2.0 * rmax
    m = max(int(side / size), 1)
    size = side / m
    per_cell = 32
    cells = np.full((m, m, m, per_cell), -1, np.int64)
    count = np.zeros((m, m, m), np.int64)
    for i in range(n):
        r = radius[i]
        for _ in range(tries):
            x = r + (side - 2 * r) * np.random.random()
            y = r + (side - 2 * r) * np.random.random()
            z = r + (side - 2 * r) * np.random.random()
            cx = min(int(x / size), m - 1)
            cy = min(int(y / size), m - 1)
            cz = min(int(z / size), m - 1)
            if count[cx, cy, cz] >= per_cell:
                continue
            free = True
            for ax in range(max(cx - 1, 0), min(cx + 2, m)):
                for ay in range(max(cy - 1, 0), min(cy + 2, m)):
                    for az in range(max(cz - 1, 0), min(cz + 2, m)):
                        for k in range(count[ax, ay, az]):
                            j = cells[ax, ay, az, k]
                            d = (x - pos[j, 0]) ** 2 + (y - pos[j, 1]) ** 2 + (z - pos[j, 2]) ** 2
                            if d < (r + radius[j]) ** 2:
                                free = False
                                break
                        if not free:
                            break
                    if not free:
                        break
                if not free:
                    break
            if free:
                pos[i, 0], pos[i, 1], pos[i, 2] = x, y, z
                cells[cx, cy, cz, count[cx, cy, cz]] = i
                count[cx, cy, cz] += 1
                break
        if np.isnan(pos[i, 0]):
            return pos
    return pos


def cell_order(pos: np.ndarray, cell: float) -> np.ndarray:
    """The permutation that numbers spheres along the rows of a cell grid: by layer of height ``cell`` (z), then
    by row of depth ``cell`` (y) within a layer, then by x within a row.

    Spheres that touch then lie at most about two layers apart in the numbering, so a pair's data are near
    each other in memory (``docs/dem3d.md``, "Throughput": the loading of the default cube 1.10 x, its genesis
    1.2 x, against the fill's random numbering).

    Parameters
    ----------
    pos : ndarray, shape (n, 3)
        Centres (m).
    cell : float
        Layer and row size (m), > 0.

    Returns
    -------
    ndarray, shape (n,)
        Indices into ``pos``, in the new order.
    """
    return np.lexsort((pos[:, 0], np.floor(pos[:, 1] / cell), np.floor(pos[:, 2] / cell)))


def lens_volume(r1: np.ndarray, r2: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Volume (m^3) common to two overlapping spheres of radii r1, r2 at centre distance d (0 apart):
    pi (r1 + r2 - d)^2 (d^2 + 2 d (r1 + r2) - 3 (r1 - r2)^2) / (12 d).
    """
    h = np.maximum(r1 + r2 - d, 0.0)
    return math.pi * h**2 * (d**2 + 2 * d * (r1 + r2) - 3 * (r1 - r2) ** 2) / (12 * d)


def cap_volume(r: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Volume (m^3) of the caps of height ``h`` (m; clipped to [0, 2 r]) cut off spheres of radius r."""
    h = np.clip(h, 0.0, 2 * r)
    return math.pi * h**2 * (3 * r - h) / 3


def porosity_in_box(pos: np.ndarray, radius: np.ndarray, pairs_i: np.ndarray, pairs_j: np.ndarray,
                    box: np.ndarray) -> float:
    """Porosity of the box: 1 - (sphere volumes - pair overlaps - parts beyond the box's faces) / box volume.

    Parameters
    ----------
    pos, radius : ndarray
        Centres and radii (m).
    pairs_i, pairs_j : ndarray
        The pairs that may overlap (the pair list).
    box : ndarray, shape (3, 2)
        Low and high face of the box along x, y, z (m).

    Returns
    -------
    float
        The porosity (1).
    """
    d = np.linalg.norm(pos[pairs_j] - pos[pairs_i], axis=1)
    solid = 4.0 / 3.0 * math.pi * float((radius**3).sum()) - float(lens_volume(radius[pairs_i], radius[pairs_j], d).sum())
    for a in range(3):
        solid -= float(cap_volume(radius, radius - (pos[:, a] - box[a, 0])).sum())
        solid -= float(cap_volume(radius, radius - (box[a, 1] - pos[:, a])).sum())
    return 1.0 - solid / float(np.prod(box[:, 1] - box[:, 0]))
