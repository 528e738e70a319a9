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
"""

from __future__ import annotations

import numpy as np

REGIONS = ("cones", "skins", "core")
PAPER_DESCRIPTION = (
    "Yu, Tung & Weng (2008), Fig. 10b and section 5: two triangular regions adjacent to the contact surfaces "
    "remain pretty much undamaged (intact cones), the vertical surfaces peel off in wedges (damaged lateral "
    "skins), and the central area still carries most of the vertical pressure after failure (intact core)."
)
AREA_FRACTION = {"cones": 0.5, "skins": 0.375, "core": 0.125}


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
