"""The 3-D cube's pictures after the test: the broken bonds in slices from the outer face to the centre
(:mod:`dem.spheres.pictures_slices`, the FEM slices' layout), the spheres coloured by bonded cluster in 3-D
(:mod:`dem.spheres.pictures_clusters`, pyvista or matplotlib) and the force chains of the mid slice
(:mod:`dem.spheres.pictures_forces`). Described in ``docs/dem3d.md``, "Pictures".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from plotting.offscreen import INSTALL_COMMAND, vtk_offscreen

from . import groups as G
from .compression import Loading
from .pictures_clusters import render_clusters
from .pictures_forces import render_force_chains
from .pictures_slices import cells_across, contact_points, render_bond_slices
from .vtu import BROKEN, NEVER_BONDED, contact_table

FILES = {"broken_bond_slices": "slices-broken-bonds.png", "clusters_3d": "clusters-3d.png",
         "force_chains_mid": "force-chains-mid.png"}
"""The pictures and their files in the output folder."""


def cube_box(pos0: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """The cube the pictures draw: the spheres' extent when loading started, [[x0, x1], [y0, y1], [z0, z1]] (m)."""
    return np.column_stack([(pos0 - radius[:, None]).min(axis=0), (pos0 + radius[:, None]).max(axis=0)])


def rendering_record(pictures: dict) -> dict:
    """What the summary says of the renderers: VTK off screen here or why not, which renderer drew each picture,
    and the command that brings VTK's libraries where it cannot render."""
    support = vtk_offscreen()
    return {"vtk_offscreen": support.available, "vtk_unavailable_reason": support.reason or None,
            "drawn_by": {key: p["renderer"] for key, p in pictures.items()},
            "install_for_vtk": None if support.available else INSTALL_COMMAND}


def write_pictures(a, loading: Loading, labels: np.ndarray, out: Path, title: str, renderer: str = "auto") -> dict:
    """Draw the three pictures of the cube after the test into ``out``.

    Parameters
    ----------
    a : Assembly
        The cube at the end of the test.
    loading : Loading
        Its positions and bonds when loading started (the slices count the bonds where they were then).
    labels : ndarray of int
        Cluster id per sphere now (:func:`dem.spheres.clusters.measure_clusters`).
    out : Path
        The output folder.
    title : str
        The specimen in a few words, heading each picture.
    renderer : str
        For the 3-D picture: ``auto``, ``vtk`` or ``matplotlib``.

    Returns
    -------
    dict
        One record per picture (``FILES``; each with its file name under ``file`` and its renderer) and
        ``rendering`` (:func:`rendering_record`).
    """
    out = Path(out)
    s, w = a.spheres, a.walls
    box = cube_box(loading.pos0_m, s.radius)
    platens = (float(w.pos[G.BOTTOM]), float(w.pos[G.TOP]))
    table = contact_table(a, loading.bonded0)
    i, j, state = table["i"], table["j"], table["bond_state"]
    start = state != NEVER_BONDED  # exactly the bonds of loading start
    cells = cells_across(float(box[1, 1] - box[1, 0]), s.radius)
    pictures = {
        "broken_bond_slices": render_bond_slices(
            contact_points(loading.pos0_m, s.radius, i[start], j[start]), state[start] == BROKEN, box,
            out / FILES["broken_bond_slices"], cells=cells,
            title=f"{title}: share of the bonds broken, end of test"),
        "clusters_3d": render_clusters(s.pos, s.radius, labels, box, platens, out / FILES["clusters_3d"],
                                       title=f"{title}: bonded clusters (intact fragments), end of test",
                                       renderer=renderer),
        "force_chains_mid": render_force_chains(
            s.pos, s.radius, i, j, table["normal_force_N"], contact_points(s.pos, s.radius, i, j), box, platens,
            float(box[1, 1] - box[1, 0]) / cells, out / FILES["force_chains_mid"],
            title=f"{title}: normal contact forces in the mid slice, end of test"),
    }
    for key in ("bonds_per_cell", "broken_per_cell"):  # the cells' counts stay out of summary.json (hundreds)
        pictures["broken_bond_slices"].pop(key)
    for key, record in pictures.items():
        record["file"] = FILES[key]
    pictures["rendering"] = rendering_record(pictures)
    return pictures
