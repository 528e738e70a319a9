"""The figures docs/dem3d.md quotes of a finished 3-D cube's pictures, recounted from the run's VTU files.

Run by hand, on the folder of a finished 3-D run (``cubestudy dem --dim 3``; ``cubestudy reproduce`` writes it to
``DIR/dem3d``):

    python benchmarks/dem3d_pictures_table.py results/reproduce/dem3d

``summary.json`` keeps the slices' counts per slab only (the cells' counts are left out of it); the rows of cells
are recounted here as the picture counts them (``dem.spheres.pictures``): the positions at loading start are
``particles.vtu``'s centres less their ``displacement_m``, the bonds of loading start are ``contacts.vtu``'s pairs
whose ``bond_state`` is not ``NEVER_BONDED``, and their contact points then are cut into slabs and cells by
``dem.spheres.pictures_slices.slice_counts``. The slabs' totals are checked against ``summary.json`` (the script
stops if they differ). Printed, one ``BENCH {...}`` line each (``benchmarks/tables.py`` turns them into
docs/measured/benchmarks.md):

- ``dem3d_slice_rows``: per row of cells (z, bottom first) the bonds and the broken bonds of the five slabs of
  ``slices-broken-bonds.png`` and of the whole cube, their shares, and the largest share of one cell the picture
  shows in that row (cells of at least ``MIN_BONDS`` bonds);
- ``dem3d_grey_spheres``: the spheres ``clusters-3d.png`` draws grey (not in the nine largest clusters of at least
  10 spheres), how many had no bond when loading started and how many bonds then tied a grey sphere to a
  coloured one, how many lie in the lower half (their centre below the cube's mid-height, at the end) and within
  r_max of a side face (their surface, at loading start), beside the share of all spheres there.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import meshio
import numpy as np
from record import emit

from dem.spheres.pictures import cube_box
from dem.spheres.pictures_clusters import cluster_colours
from dem.spheres.pictures_slices import FEM_CELLS, FEM_SLICES, MIN_BONDS, cells_across, contact_points, slice_counts
from dem.spheres.vtu import BROKEN, NEVER_BONDED
from plotting.slice_layout import plane_fractions


def read_run(folder: Path) -> dict:
    """Centres now and at loading start (m), radii (m), cluster ids, and the pairs (i, j) with their bond state."""
    particles = meshio.read(folder / "particles.vtu")
    contacts = meshio.read(folder / "contacts.vtu")
    pos = np.asarray(particles.points, dtype=float)
    lines = np.asarray(contacts.cells_dict["line"], dtype=np.int64)
    return {"pos": pos, "pos0": pos - np.asarray(particles.point_data["displacement_m"], dtype=float),
            "radius": np.asarray(particles.point_data["radius_m"], dtype=float),
            "cluster": np.asarray(particles.point_data["cluster_id"], dtype=np.int64),
            "i": lines[:, 0], "j": lines[:, 1], "state": np.asarray(contacts.cell_data["bond_state"][0])}


def slice_rows(run: dict, summary: dict) -> list[dict]:
    """The rows of cells of the broken-bond slices (bottom first), checked against the summary's slab totals."""
    start = run["state"] != NEVER_BONDED
    i, j = run["i"][start], run["j"][start]
    points = contact_points(run["pos0"], run["radius"], i, j)
    broken = run["state"][start] == BROKEN
    box = cube_box(run["pos0"], run["radius"])
    cells = cells_across(float(box[1, 1] - box[1, 0]), run["radius"])
    bonds, gone = slice_counts(points, broken, box, plane_fractions(FEM_CELLS, FEM_SLICES), cells)
    record = summary["pictures"]["broken_bond_slices"]
    mine = (bonds.sum(axis=(1, 2)).tolist(), gone.sum(axis=(1, 2)).tolist())
    if mine != (record["bonds_per_slice"], record["broken_per_slice"]):
        raise SystemExit(f"the recount {mine} is not the summary's slabs "
                         f"({record['bonds_per_slice']}, {record['broken_per_slice']})")
    side_z = float(box[2, 1] - box[2, 0])
    kz = np.clip(np.floor((points[:, 2] - box[2, 0]) / side_z * cells).astype(np.int64), 0, cells - 1)
    cube_bonds = np.bincount(kz, minlength=cells)
    cube_gone = np.bincount(kz[broken], minlength=cells)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(bonds >= MIN_BONDS, gone / np.maximum(bonds, 1), np.nan)
    rows = []
    for k in range(cells):
        b, g = int(bonds[:, :, k].sum()), int(gone[:, :, k].sum())
        shown = share[:, :, k][np.isfinite(share[:, :, k])]
        rows.append({"row": k, "z_low_mm": 1e3 * side_z * k / cells, "z_high_mm": 1e3 * side_z * (k + 1) / cells,
                     "bonds_slabs": b, "broken_slabs": g, "broken_share_slabs": g / b if b else None,
                     "max_cell_share_slabs": float(shown.max()) if shown.size else None,
                     "bonds_cube": int(cube_bonds[k]), "broken_cube": int(cube_gone[k]),
                     "broken_share_cube": float(cube_gone[k] / cube_bonds[k]) if cube_bonds[k] else None})
    return rows


def grey_spheres(run: dict) -> dict:
    """The spheres drawn grey in the cluster picture, where they lie and their bonds at loading start."""
    radius = run["radius"]
    coloured = [e["cluster_id"] for e in cluster_colours(run["cluster"])[1] if e["cluster_id"] is not None]
    grey = ~np.isin(run["cluster"], coloured)
    start = run["state"] != NEVER_BONDED
    i, j = run["i"][start], run["j"][start]
    bonds0 = np.bincount(i, minlength=len(radius)) + np.bincount(j, minlength=len(radius))
    box = cube_box(run["pos0"], radius)
    p0 = run["pos0"]
    to_side = np.min(np.column_stack([p0[:, 0] - box[0, 0], box[0, 1] - p0[:, 0], p0[:, 1] - box[1, 0],
                                      box[1, 1] - p0[:, 1]]), axis=1) - radius
    near_side = to_side <= radius.max()
    lower = run["pos"][:, 2] < 0.5 * (box[2, 0] + box[2, 1])
    return {"spheres": len(radius), "coloured_clusters": len(coloured), "grey_spheres": int(grey.sum()),
            "grey_without_bond_at_loading_start": int((grey & (bonds0 == 0)).sum()),
            "bonds_grey_to_coloured_at_loading_start": int((grey[i] != grey[j]).sum()),
            "grey_in_lower_half": int((grey & lower).sum()), "grey_near_side_face": int((grey & near_side).sum()),
            "share_of_all_near_side_face": float(near_side.mean()), "r_max_m": float(radius.max())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path, help="the folder of a finished 3-D run (its VTU files, summary.json)")
    folder = parser.parse_args().folder
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    run = read_run(folder)
    for row in slice_rows(run, summary):
        emit("dem3d_slice_rows", **row)
    emit("dem3d_grey_spheres", **grey_spheres(run))


if __name__ == "__main__":
    main()
