"""The failure mechanism of the 3-D cube, measured: the bonded clusters after the test, their sizes and shapes,
the cones fitted to those standing on a platen, and how much of the lateral skin has come off.

A cluster is a connected component of the graph of intact bonds (a sphere with none is a cluster of one).
The measures and their definitions are in ``docs/dem3d.md``, "Clusters"; the paper's picture they are set
against is ``dem.regions.PAPER_DESCRIPTION``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from atomicfiles import write_csv

from . import groups as G

MIN_SPHERES = 10
"""Clusters of fewer spheres are debris: not listed in ``clusters.csv`` and not holding the skin."""
TOUCH_TOL = 1e-9
"""A sphere touches a platen when its gap to the plane is at most this fraction of its radius (the
``Assembly.bond_to_wall`` test)."""
SLICE_RADII = 2.0
"""The cone fit's slices are this many largest radii thick (about one layer of spheres)."""
CLUSTER_COLUMNS = (
    "cluster_id", "n_spheres", "volume_m3", "volume_share", "height_m", "base_width_m", "height_over_base",
    "touches_bottom", "touches_top", "half_angle_bottom_deg", "half_angle_top_deg", "centroid_x_m",
    "centroid_y_m", "centroid_z_m",
)
"""Columns of ``clusters.csv``: id (0 the largest), spheres, solid volume (m^3, the sum of the sphere volumes)
and its share of all spheres' (1), height along z and base width (the mean of the x and y extents), both of
the sphere surfaces (m), their ratio (1), touching the bottom / top platen (1 or 0), the cone half-angles
fitted from each platen it touches (deg, empty where it touches none), the volume centroid (m)."""
FIT_METHOD = (
    "half-angle of the cone fitted from a platen the cluster touches: the cluster's spheres (those in the half "
    "of the platen gap nearer that platen where it touches both) are cut into slices parallel to the platen, "
    f"{SLICE_RADII:g} largest radii thick; in each the centre farthest from the vertical axis through the "
    "volume centroid of those spheres gives a point (height of its centre above the platen, its distance from "
    "the axis); a least-squares line rho = rho_0 - h tan(alpha) through these points gives alpha = "
    "atan(-slope) (deg: 0 a prism, positive narrowing away from the platen as a cone, negative widening)"
)
SKIN_DEFINITION = (
    "the skin: the spheres whose surface lay within r_max of a side face of the spheres' box when loading "
    f"started and that were then in a cluster of at least {MIN_SPHERES} spheres (spheres without bonds left "
    f"out); detached: no longer in a cluster of at least {MIN_SPHERES} spheres that touches a platen"
)


def ranked_clusters(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """The cluster of every sphere: connected components of the bonds (i, j), ranked by size.

    Parameters
    ----------
    n : int
        Number of spheres.
    i, j : ndarray of int
        The intact bonds' spheres.

    Returns
    -------
    ndarray of int64, shape (n,)
        Cluster id per sphere: 0 the largest, ties ordered by their smallest sphere index.
    """
    graph = coo_matrix((np.ones(len(i)), (np.asarray(i), np.asarray(j))), shape=(n, n)).tocsr()
    count, labels = connected_components(graph, directed=False)
    size = np.bincount(labels, minlength=count)
    first = np.full(count, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n))
    rank = np.empty(count, dtype=np.int64)
    rank[np.lexsort((first, -size))] = np.arange(count)
    return rank[labels]


def touching(pos: np.ndarray, radius: np.ndarray, bottom_z: float, top_z: float) -> tuple:
    """Which spheres touch the bottom and the top platen (gap at most ``TOUCH_TOL`` x radius): two bool arrays."""
    z = pos[:, 2]
    return (z - radius - bottom_z <= TOUCH_TOL * radius), (top_z - z - radius <= TOUCH_TOL * radius)


def cone_half_angle(pos: np.ndarray, radius: np.ndarray, height: np.ndarray) -> float | None:
    """The half-angle (deg) of the cone fitted to spheres at ``height`` above their platen (``FIT_METHOD``).

    Parameters
    ----------
    pos : ndarray, shape (k, 3)
        Centres (m).
    radius : ndarray, shape (k,)
        Radii (m).
    height : ndarray, shape (k,)
        Heights of the centres above the platen (m).

    Returns
    -------
    float or None
        None where the spheres fill fewer than two slices.
    """
    volume = radius**3
    axis = (pos[:, :2] * volume[:, None]).sum(axis=0) / volume.sum()
    rho = np.linalg.norm(pos[:, :2] - axis, axis=1)
    layer = np.floor(height / (SLICE_RADII * radius.max())).astype(np.int64)
    hs, rs = [], []
    for k in np.unique(layer):
        members = np.flatnonzero(layer == k)
        far = members[np.argmax(rho[members])]
        hs.append(height[far])
        rs.append(rho[far])
    if len(hs) < 2:
        return None
    slope = np.polyfit(hs, rs, 1)[0]
    return math.degrees(math.atan(-slope))


def cluster_shapes(pos: np.ndarray, radius: np.ndarray, labels: np.ndarray, bottom_z: float, top_z: float,
                   ids) -> list:
    """Size and shape of the clusters ``ids``.

    Parameters
    ----------
    pos : ndarray, shape (n, 3)
        Centres (m).
    radius : ndarray, shape (n,)
        Radii (m).
    labels : ndarray, shape (n,)
        Cluster ids from :func:`ranked_clusters`.
    bottom_z, top_z : float
        The platens' planes (m).
    ids : iterable of int
        The clusters to measure.

    Returns
    -------
    list of dict
        One dict per cluster of ``ids``, in its order, keyed by ``CLUSTER_COLUMNS`` (SI; half-angles None where it touches no platen).
    """
    volume = 4.0 / 3.0 * math.pi * radius**3
    total = float(volume.sum())
    at_bottom, at_top = touching(pos, radius, bottom_z, top_z)
    middle = 0.5 * (bottom_z + top_z)
    rows = []
    for c in ids:
        m = np.flatnonzero(labels == c)
        p, r, v = pos[m], radius[m], volume[m]
        low, high = (p - r[:, None]).min(axis=0), (p + r[:, None]).max(axis=0)
        width = 0.5 * float((high[0] - low[0]) + (high[1] - low[1]))
        bottom, top = bool(at_bottom[m].any()), bool(at_top[m].any())
        angles = {}
        for name, touches, h in (("bottom", bottom, p[:, 2] - bottom_z), ("top", top, top_z - p[:, 2])):
            near = np.ones(len(m), dtype=bool) if not (bottom and top) else (
                p[:, 2] <= middle if name == "bottom" else p[:, 2] > middle)
            angles[name] = cone_half_angle(p[near], r[near], h[near]) if touches and near.any() else None
        centroid = (p * v[:, None]).sum(axis=0) / v.sum()
        rows.append({
            "cluster_id": int(c), "n_spheres": len(m), "volume_m3": float(v.sum()),
            "volume_share": float(v.sum()) / total, "height_m": float(high[2] - low[2]), "base_width_m": width,
            "height_over_base": float(high[2] - low[2]) / width, "touches_bottom": bottom, "touches_top": top,
            "half_angle_bottom_deg": angles["bottom"], "half_angle_top_deg": angles["top"],
            "centroid_x_m": float(centroid[0]), "centroid_y_m": float(centroid[1]),
            "centroid_z_m": float(centroid[2]),
        })
    return rows


def skin(pos0: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """The lateral skin (bool per sphere): the surface within r_max of a side face of the spheres' box at
    ``pos0`` (m)."""
    reach = float(radius.max())
    low = (pos0[:, :2] - radius[:, None]).min(axis=0)
    high = (pos0[:, :2] + radius[:, None]).max(axis=0)
    near = (pos0[:, :2] - radius[:, None] <= low + reach) | (pos0[:, :2] + radius[:, None] >= high - reach)
    return near.any(axis=1)


def skin_detached(pos0: np.ndarray, radius: np.ndarray, labels0: np.ndarray, labels: np.ndarray,
                  shapes: list) -> dict:
    """How much of the lateral skin has come off (``SKIN_DEFINITION``).

    Parameters
    ----------
    pos0 : ndarray, shape (n, 3)
        Centres when loading started (m).
    radius : ndarray, shape (n,)
        Radii (m).
    labels0 : ndarray, shape (n,)
        Cluster ids when loading started.
    labels : ndarray, shape (n,)
        Cluster ids now.
    shapes : list of dict
        :func:`cluster_shapes` of (at least) the clusters of ``MIN_SPHERES`` or more now.

    Returns
    -------
    dict
        n_skin, n_detached, share_detached (1, by count), volume_share_detached (1, by solid volume).
    """
    held = [s["cluster_id"] for s in shapes
            if s["n_spheres"] >= MIN_SPHERES and (s["touches_bottom"] or s["touches_top"])]
    outer = skin(pos0, radius) & (np.bincount(labels0)[labels0] >= MIN_SPHERES)
    detached = outer & ~np.isin(labels, held)
    volume = radius**3
    return {"n_skin": int(outer.sum()), "n_detached": int(detached.sum()),
            "share_detached": float(detached.sum() / max(outer.sum(), 1)),
            "volume_share_detached": float(volume[detached].sum() / max(volume[outer].sum(), 1e-300)),
            "definition": SKIN_DEFINITION}


def intact_bonds(a) -> tuple:
    """The spheres (i, j) of the intact bonds of the assembly ``a``."""
    c = slice(0, a.n_pairs)
    bonded = a.pairs.state[c] == G.BONDED
    return a.pairs.i[c][bonded], a.pairs.j[c][bonded]


def measure_clusters(a, pos0: np.ndarray, bonded0: np.ndarray) -> tuple:
    """The clusters of the assembly ``a`` now, with the skin measured against the start of loading.

    Parameters
    ----------
    a : Assembly
        Its bottom and top platens give the planes.
    pos0 : ndarray, shape (n, 3)
        Centres when loading started (m).
    bonded0 : ndarray of int64
        Keys (``compression.pair_keys``) of the bonds intact when loading started.

    Returns
    -------
    labels : ndarray of int64
        Cluster id per sphere (0 the largest).
    summary : dict
        The ``clusters`` entry of ``summary.json``: counts, the two largest clusters, the skin, the definitions.
    shapes : list of dict
        Every cluster of at least ``MIN_SPHERES`` spheres, and the two largest in any case (``clusters.csv``
        lists the first ``summary["n_clusters_listed"]``).
    """
    s, w = a.spheres, a.walls
    labels = ranked_clusters(a.n, *intact_bonds(a))
    labels0 = ranked_clusters(a.n, bonded0 // a.n, bonded0 % a.n)
    size = np.bincount(labels)
    listed = int((size >= MIN_SPHERES).sum())  # ranked by size: the first ``listed`` clusters
    shapes = cluster_shapes(s.pos, s.radius, labels, float(w.pos[G.BOTTOM]), float(w.pos[G.TOP]),
                            range(max(listed, min(2, len(size)))))
    summary = {
        "n_clusters": len(size),
        "n_clusters_listed": listed,
        "min_spheres_listed": MIN_SPHERES,
        "n_single_spheres": int((size == 1).sum()),
        "n_clusters_at_loading_start": int(labels0.max()) + 1,
        "largest": shapes[:2],
        "skin": skin_detached(pos0, s.radius, labels0, labels, shapes),
        "cone_fit": FIT_METHOD,
        "touch": f"a cluster touches a platen when one of its spheres is within {TOUCH_TOL:g} x its radius of it",
    }
    return labels, summary, shapes


def write_clusters_csv(path, shapes: list) -> None:
    """``clusters.csv``: one row per cluster of ``shapes`` (``CLUSTER_COLUMNS``; an empty field for None)."""
    write_csv(path, CLUSTER_COLUMNS,
              [["" if row[k] is None else (int(row[k]) if isinstance(row[k], bool) else row[k])
                for k in CLUSTER_COLUMNS] for row in shapes])
