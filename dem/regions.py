"""Where damage sits: the specimen's platen cones, lateral skins and core, defined once.

In coordinates normalised by the specimen box (xi = (x - x0) / W, eta =
(y - y0) / H, both in [0, 1]) the two diagonals cut the square into four
triangles. The top and bottom ones, with a platen as base and the centre as
apex, are the **platen cones** (the intact "triangular regions adjacent to the
contact surfaces" of the paper's Fig. 10b). The two lateral triangles are
split at |xi - 1/2| = 1/4: the outer parts are the **lateral skins** (where
the paper's wedges peel off), the inner part is the **core** (the "central
area [that] still carries most of the vertical pressure"). Area fractions:
cones 1/2, skins 3/8, core 1/8.

The cube's regions (3-D, z axial) are the same cut with the lateral distance
taken as d = max(|xi - 1/2|, |eta - 1/2|) and zeta = (z - z0) / H: the points
nearer a platen than a side face, |zeta - 1/2| > d, are the two square
**platen pyramids** ("cones", platen as base, apex at the centre); of the
four lateral pyramids, the points with d > 1/4 are the **skins**, the rest the
**core**. Volume fractions: cones 1/3, skins 7/12, core 1/12 (the core is
the integral of 16 d^2 over d in [0, 1/4]). On the mid-plane eta = 1/2 they
are the regions of the square, with x across and z along the load.
"""

from __future__ import annotations

import math

import numpy as np

REGIONS = ("cones", "skins", "core")
PAPER_DESCRIPTION = (
    "Yu, Tung & Weng (2008), Fig. 10b and section 5: two triangular regions adjacent to the contact surfaces "
    "remain pretty much undamaged (intact cones), the vertical surfaces peel off in wedges (damaged lateral "
    "skins), and the central area still carries most of the vertical pressure after failure (intact core)."
)
AREA_FRACTION = {"cones": 0.5, "skins": 0.375, "core": 0.125}
VOLUME_FRACTION = {"cones": 1 / 3, "skins": 7 / 12, "core": 1 / 12}
"""Shares of the cube's volume of its regions (:func:`classify_cube`)."""


def classify(xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Region of each point.

    Parameters
    ----------
    xi, eta : ndarray
        Coordinates normalised by the specimen box (1), in [0, 1].

    Returns
    -------
    ndarray of str
        "cones", "skins" or "core" per point.
    """
    dx = np.abs(np.asarray(xi) - 0.5)
    dy = np.abs(np.asarray(eta) - 0.5)
    return np.where(dy > dx, "cones", np.where(dx > 0.25, "skins", "core"))


def damage_distribution(x_m: np.ndarray, y_m: np.ndarray, box: tuple) -> dict:
    """How the cracks are shared among the regions.

    A relative density of 1 means damage as uniform as the region's size;
    above 1, concentrated there.

    Parameters
    ----------
    x_m, y_m : ndarray
        Crack positions (m).
    box : tuple
        x0, x1, y0, y1 (m); each entry may be an array, one value per point
        (the box when that point cracked).

    Returns
    -------
    dict
        total, mean_box_area_m2, the definition and the paper's description, and
        per region: count, share (1), density_per_m2 (1/m^2 of face),
        relative_density (share / area share).
    """
    x0, x1, y0, y1 = (np.asarray(b, dtype=float) for b in box)
    region = classify((np.asarray(x_m) - x0) / (x1 - x0), (np.asarray(y_m) - y0) / (y1 - y0))
    total = len(region)
    spans = (x1 - x0) * (y1 - y0)
    area = float(spans.mean()) if spans.size else 0.0
    out = {"total": total, "mean_box_area_m2": area,
           "definition": __doc__.split("\n\n")[1].replace("\n", " "), "paper": PAPER_DESCRIPTION}
    for name in REGIONS:
        count = int((region == name).sum())
        share = count / total if total else 0.0
        out[name] = {
            "count": count,
            "share": share,
            "density_per_m2": count / (AREA_FRACTION[name] * area) if area else 0.0,
            "relative_density": share / AREA_FRACTION[name],
        }
    return out


def classify_cube(xi: np.ndarray, eta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Region of each point of the cube (z axial).

    Parameters
    ----------
    xi, eta, zeta : ndarray
        Coordinates normalised by the cube's box (1), in [0, 1]; zeta along the load.

    Returns
    -------
    ndarray of str
        "cones", "skins" or "core" per point.
    """
    d = np.maximum(np.abs(np.asarray(xi) - 0.5), np.abs(np.asarray(eta) - 0.5))
    dz = np.abs(np.asarray(zeta) - 0.5)
    return np.where(dz > d, "cones", np.where(d > 0.25, "skins", "core"))


def cube_damage_distribution(cracks_m: np.ndarray, crack_box: tuple, bonds_m: np.ndarray, bond_box: tuple,
                             broken: np.ndarray) -> dict:
    """How the cracks, and the broken bonds, of the 3-D cube are shared among its regions.

    Two readings of the same breaks. The cracks are placed where they broke, in the box at their step; the
    share of the volume is what uniform damage would give (relative density 1). The bonds are placed where they
    were when loading started, in the box of that moment, and each region's broken share is of its own bonds;
    over the whole cube's share it is free of the packing's uneven bond density (fewer bonds at free faces).

    Parameters
    ----------
    cracks_m : ndarray, shape (k, 3)
        Crack positions (m).
    crack_box : tuple
        x0, x1, y0, y1, z0, z1 (m); each entry may be an array, one value per crack (the box at its step).
    bonds_m : ndarray, shape (b, 3)
        Contact points of the bonds intact when loading started, at that moment (m).
    bond_box : tuple
        x0, x1, y0, y1, z0, z1 (m) when loading started.
    broken : ndarray of bool, shape (b,)
        Whether each of those bonds has broken since.

    Returns
    -------
    dict
        total, mean_box_volume_m3, bonds_at_loading_start, broken_share (1), the definition and the paper's
        description; per region: count, share (1), density_per_m3, relative_density (share / volume share) and
        its binomial standard error (cracks counted as independent; they come in events, so a lower bound),
        bonds_at_loading_start, bonds_broken, broken_share (1) and relative_broken_share (over the cube's).
    """
    crack_region = classify_cube(*normalised(cracks_m, crack_box))
    bond_region = classify_cube(*normalised(bonds_m, bond_box))
    broken = np.asarray(broken, dtype=bool)
    spans = [np.asarray(crack_box[2 * k + 1], dtype=float) - np.asarray(crack_box[2 * k], dtype=float)
             for k in range(3)]
    volumes = spans[0] * spans[1] * spans[2]
    volume = float(np.mean(volumes)) if np.size(volumes) else 0.0
    total, bonds = len(crack_region), len(bond_region)
    overall = float(broken.mean()) if bonds else 0.0
    out = {"total": total, "mean_box_volume_m3": volume, "bonds_at_loading_start": bonds, "broken_share": overall,
           "definition": __doc__.split("\n\n")[2].replace("\n", " "), "paper": PAPER_DESCRIPTION}
    for name in REGIONS:
        count = int((crack_region == name).sum())
        share = count / total if total else 0.0
        mine = bond_region == name
        own = float(broken[mine].mean()) if mine.any() else 0.0
        out[name] = {
            "count": count,
            "share": share,
            "density_per_m3": count / (VOLUME_FRACTION[name] * volume) if volume else 0.0,
            "relative_density": share / VOLUME_FRACTION[name],
            "relative_density_se": math.sqrt(share * (1 - share) / total) / VOLUME_FRACTION[name] if total else 0.0,
            "bonds_at_loading_start": int(mine.sum()),
            "bonds_broken": int(broken[mine].sum()),
            "broken_share": own,
            "relative_broken_share": own / overall if overall else 0.0,
        }
    return out


def normalised(points_m: np.ndarray, box: tuple) -> tuple:
    """xi, eta, zeta (1) of points (m, shape (k, 3)) in the box x0, x1, y0, y1, z0, z1 (m, scalars or one per point)."""
    p = np.asarray(points_m, dtype=float).reshape(-1, 3)
    return tuple((p[:, k] - np.asarray(box[2 * k], dtype=float))
                 / (np.asarray(box[2 * k + 1], dtype=float) - np.asarray(box[2 * k], dtype=float)) for k in range(3))
