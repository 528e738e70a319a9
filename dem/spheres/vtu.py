"""The 3-D cube after the test as VTU files for ParaView: ``particles.vtu`` (the spheres) and ``contacts.vtu``
(the pairs, with their bond state and forces), each written atomically through meshio.

The fields are listed in ``docs/dem3d.md``, "Particles and contacts"; sign conventions as in
``dem.spheres.groups`` (normal forces positive in compression, shear forces and moments on sphere j).
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from atomicfiles import atomic_path

from . import groups as G
from .compression import pair_keys
from .laws import pair_vectors

NEVER_BONDED, INTACT, BROKEN = 0, 1, 2
"""``bond_state`` of contacts.vtu: no bond when loading started, a bond intact now, a bond broken in the
test."""


def bonds_per_sphere(a) -> np.ndarray:
    """Number of intact sphere-sphere bonds of each sphere of the assembly ``a`` (int32)."""
    c = slice(0, a.n_pairs)
    bonded = a.pairs.state[c] == G.BONDED
    return (np.bincount(a.pairs.i[c][bonded], minlength=a.n)
            + np.bincount(a.pairs.j[c][bonded], minlength=a.n)).astype(np.int32)


def contact_table(a, bonded0: np.ndarray) -> dict:
    """Every pair of the list, and the bonds of loading start that have left it, with their state and forces.

    Parameters
    ----------
    a : Assembly
        The pairs' stored forces and moments are those of its last step.
    bonded0 : ndarray of int64
        Keys (``compression.pair_keys``) of the bonds intact when loading started.

    Returns
    -------
    dict
        i, j (int64); bond_state (``NEVER_BONDED``, ``INTACT``, ``BROKEN``); normal_force_N (compression
        positive); shear_force_N (magnitude of the shear force on j, the parallel bond's included); with parallel
        bonds, pb_twist_N_m and pb_bending_N_m (magnitudes of the bond's moments, zero where it has none).
        A bond broken and gone from the list (its spheres apart beyond the skin) carries nothing.
    """
    p, m = a.pairs, a.n_pairs
    shear = pair_vectors(p, m)[1]
    keys = pair_keys(p.i[:m], p.j[:m], a.n)
    gone = np.setdiff1d(bonded0, keys)  # sorted, like the list: broken bonds whose spheres have separated
    extra = len(gone)
    state = np.where(p.state[:m] == G.BONDED, INTACT, np.where(np.isin(keys, bonded0), BROKEN, NEVER_BONDED))
    table = {
        "i": np.concatenate([p.i[:m], gone // a.n]).astype(np.int64),
        "j": np.concatenate([p.j[:m], gone % a.n]).astype(np.int64),
        "bond_state": np.concatenate([state, np.full(extra, BROKEN)]).astype(np.int32),
        "normal_force_N": np.concatenate([p.normal[:m], np.zeros(extra)]),
        "shear_force_N": np.concatenate([np.linalg.norm(shear + p.pb_shear[:m], axis=1), np.zeros(extra)]),
    }
    if a.bond.model == G.PARALLEL_BOND:
        table["pb_twist_N_m"] = np.concatenate([np.abs(p.pb_twist[:m]), np.zeros(extra)])
        table["pb_bending_N_m"] = np.concatenate([np.linalg.norm(p.pb_bend[:m], axis=1), np.zeros(extra)])
    return table


def write_mesh(mesh: meshio.Mesh, path: Path) -> None:
    """Write ``mesh`` as VTU atomically."""
    with atomic_path(Path(path)) as tmp:
        mesh.write(tmp, file_format="vtu")


def write_particles_vtu(a, pos0: np.ndarray, clusters: np.ndarray, path: Path) -> None:
    """``particles.vtu``: one vertex cell per sphere at its centre (m), its state as point data.

    Fields: radius_m, velocity_m_s (n, 3), spin_rad_s (n, 3), displacement_m (n, 3: since loading started),
    n_bonds (intact sphere-sphere bonds), cluster_id (``clusters.ranked_clusters``: 0 the largest). In
    ParaView, glyph the points with spheres scaled by radius_m.

    Parameters
    ----------
    a : Assembly
    pos0 : ndarray, shape (n, 3)
        Centres when loading started (m).
    clusters : ndarray, shape (n,)
        Cluster id per sphere.
    path : Path
    """
    s = a.spheres
    data = {"radius_m": s.radius.copy(), "velocity_m_s": s.vel.copy(), "spin_rad_s": s.omega.copy(),
            "displacement_m": s.pos - pos0, "n_bonds": bonds_per_sphere(a),
            "cluster_id": np.asarray(clusters, dtype=np.int64)}
    write_mesh(meshio.Mesh(s.pos.copy(), [("vertex", np.arange(a.n).reshape(-1, 1))], point_data=data), path)


def write_contacts_vtu(a, bonded0: np.ndarray, path: Path) -> None:
    """``contacts.vtu``: one line cell per pair of :func:`contact_table`, between the two centres (m).

    Cell data: the table's bond_state, normal_force_N, shear_force_N and, with parallel bonds, pb_twist_N_m and
    pb_bending_N_m. Point data: radius_m.

    Parameters
    ----------
    a : Assembly
    bonded0 : ndarray of int64
        Keys of the bonds intact when loading started.
    path : Path
    """
    t = contact_table(a, bonded0)
    lines = np.column_stack([t.pop("i"), t.pop("j")])
    mesh = meshio.Mesh(a.spheres.pos.copy(), [("line", lines)], point_data={"radius_m": a.spheres.radius.copy()},
                       cell_data={name: [values] for name, values in t.items()})
    write_mesh(mesh, path)
