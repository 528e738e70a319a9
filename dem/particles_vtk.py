"""Particles and contacts of a DEM specimen as VTU files (ParaView), and the per-particle average stress.

Contact forces are rebuilt from the stored pair state with the kernels' sign
conventions; the particle stress is the Love-Weber average (Love 1927; Weber
1966) over each disk's own volume. Conventions, the choice of volume and what
is left out are in ``docs/dem.md``, "Outputs".
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from atomicfiles import atomic_path

from . import kernels as K


def pair_forces(spec) -> dict:
    """Forces of every pair in the list (the first ``spec.n_pairs``).

    The force on j is Fn n + Fs t, on i its opposite, both at the contact
    point x_i + l_i n with lever arm l = r - overlap / 2 (the kernels'
    conventions). Pairs that neither touch nor are bonded carry zero force.

    Parameters
    ----------
    spec : Specimen

    Returns
    -------
    dict
        i, j (indices); normal (m, 2), unit i -> j; arm_i, arm_j (m), lever
        arms; point (m, 2), contact point (m); normal_N (compression
        positive); shear_N (total shear on j along t = (-n_y, n_x),
        parallel-bond part included); force_on_j_N (m, 2); bonded (bool).
    """
    m = spec.n_pairs
    i = np.asarray(spec.pi[:m], dtype=np.int64)
    j = np.asarray(spec.pj[:m], dtype=np.int64)
    delta = spec.pos[j] - spec.pos[i]
    d = np.linalg.norm(delta, axis=1)
    safe = np.where(d > 0.0, d, 1.0)
    n = delta / safe[:, None]
    overlap = spec.radius[i] + spec.radius[j] - d
    arm_i = spec.radius[i] - 0.5 * overlap
    arm_j = spec.radius[j] - 0.5 * overlap
    fn = np.array(spec.normal[:m], dtype=float)
    fs = np.array(spec.shear[:m], dtype=float)
    bonded = spec.state[:m] == K.BONDED
    if spec.config.bond_model == "parallel":  # the beam's shear is kept beside the contact's (kernels.contact_and_bond_laws)
        fs = fs + np.where(bonded, spec.pb[:m, 1], 0.0)
    t = np.column_stack([-n[:, 1], n[:, 0]])
    force = fn[:, None] * n + fs[:, None] * t
    return {
        "i": i, "j": j, "normal": n, "arm_i": arm_i, "arm_j": arm_j, "point": spec.pos[i] + arm_i[:, None] * n,
        "normal_N": fn, "shear_N": fs, "force_on_j_N": force, "bonded": bonded,
    }


def wall_forces(spec) -> dict:
    """Forces of the particle-wall contacts of the active walls.

    Walls no longer active (the genesis side walls) hold stale values in
    ``spec.wall_normal_force`` and are skipped.

    Parameters
    ----------
    spec : Specimen

    Returns
    -------
    dict
        particle (indices); wall (kernels.BOTTOM/TOP/LEFT/RIGHT); point (k, 2),
        contact point on the wall (m); normal_N (compression positive);
        force_on_particle_N (k, 2) (N).
    """
    parts, walls, points, fns, forces = [], [], [], [], []
    for w in range(4):
        if not spec.wall_active[w]:
            continue
        fn = spec.wall_normal_force[:, w]
        fs = spec.wall_shear[:, w]
        p = np.flatnonzero((fn != 0.0) | (fs != 0.0))
        if not len(p):
            continue
        nw = K.WALL_NORMALS[w]
        tw = np.array([-nw[1], nw[0]])
        point = spec.pos[p].copy()
        point[:, 0 if w >= K.LEFT else 1] = spec.wall_pos[w]
        parts.append(p)
        walls.append(np.full(len(p), w))
        points.append(point)
        fns.append(fn[p])
        forces.append(fn[p, None] * nw + fs[p, None] * tw)
    if not parts:
        empty = np.zeros(0, dtype=np.int64)
        return {"particle": empty, "wall": empty, "point": np.zeros((0, 2)), "normal_N": np.zeros(0),
                "force_on_particle_N": np.zeros((0, 2))}
    return {"particle": np.concatenate(parts), "wall": np.concatenate(walls), "point": np.concatenate(points),
            "normal_N": np.concatenate(fns), "force_on_particle_N": np.concatenate(forces)}


def particle_volume(spec) -> np.ndarray:
    """Each particle's own volume V_i = pi r_i^2 t (m^3), voids not shared out.

    Parameters
    ----------
    spec : Specimen

    Returns
    -------
    ndarray
        Volumes (m^3).
    """
    return np.pi * spec.radius**2 * spec.config.thickness_m


def particle_stress(spec, symmetric: bool = False) -> np.ndarray:
    """Love-Weber average stress of every particle, compression negative.

    sigma_i[a, b] = (1 / V_i) sum_c (x_c - x_i)[a] f_c[b] over the particle's
    contacts with particles and active walls, f_c the force on particle i and
    V_i = pi r_i^2 t.

    Parameters
    ----------
    spec : Specimen
    symmetric : bool
        Return the symmetric part instead of the tensor as summed.

    Returns
    -------
    ndarray, shape (n, 2, 2)
        Stresses (Pa).
    """
    s = np.zeros((spec.n, 2, 2))
    p = pair_forces(spec)
    f = p["force_on_j_N"]
    # particle i: branch l_i n, force -f; particle j: branch -l_j n, force +f; both give -l n (x) f
    nf = p["normal"][:, :, None] * f[:, None, :]
    np.add.at(s, p["i"], -p["arm_i"][:, None, None] * nf)
    np.add.at(s, p["j"], -p["arm_j"][:, None, None] * nf)
    w = wall_forces(spec)
    if len(w["particle"]):
        branch = w["point"] - spec.pos[w["particle"]]
        np.add.at(s, w["particle"], branch[:, :, None] * w["force_on_particle_N"][:, None, :])
    s /= particle_volume(spec)[:, None, None]
    if symmetric:
        s = 0.5 * (s + np.transpose(s, (0, 2, 1)))
    return s


def cell_stress(spec, box: tuple[float, float, float, float], nx: int, ny: int) -> np.ndarray:
    """Continuum stress averaged over a grid of cells.

    sigma_cell = (1 / (A_cell t)) sum_i V_i sigma_i over the particles whose
    centres lie in the cell (the voids count in the cell area, so a uniformly
    loaded packing gives the applied stress).

    Parameters
    ----------
    spec : Specimen
    box : (float, float, float, float)
        x0, x1, y0, y1 (m) of the grid.
    nx, ny : int
        Cells across and up.

    Returns
    -------
    ndarray, shape (ny, nx, 2, 2)
        Symmetric stresses (Pa).
    """
    x0, x1, y0, y1 = box
    weighted = particle_stress(spec, symmetric=True) * particle_volume(spec)[:, None, None]
    ix = np.clip(((spec.pos[:, 0] - x0) / (x1 - x0) * nx).astype(int), 0, nx - 1)
    iy = np.clip(((spec.pos[:, 1] - y0) / (y1 - y0) * ny).astype(int), 0, ny - 1)
    out = np.zeros((ny, nx, 2, 2))
    np.add.at(out, (iy, ix), weighted)
    return out / ((x1 - x0) / nx * (y1 - y0) / ny * spec.config.thickness_m)


def bonds_per_particle(spec) -> np.ndarray:
    """Number of intact particle-particle bonds of each particle.

    Parameters
    ----------
    spec : Specimen

    Returns
    -------
    ndarray of int32
    """
    m = spec.n_pairs
    bonded = spec.state[:m] == K.BONDED
    return (np.bincount(spec.pi[:m][bonded], minlength=spec.n)
            + np.bincount(spec.pj[:m][bonded], minlength=spec.n)).astype(np.int32)


def _points3(pos: np.ndarray) -> np.ndarray:
    return np.column_stack([pos, np.zeros(len(pos))])


def write_particles_vtu(spec, path) -> None:
    """Write the particles as VTU: one VTK_VERTEX cell per particle at (x, y, 0) m, its state as point data.

    Fields: radius_m, velocity_m_s (n, 3), angular_velocity_rad_s, stress_Pa
    (n, 9: the full 3 x 3 Love-Weber tensor, row-major, z row and column zero),
    sigma_xx_Pa, sigma_yy_Pa, sigma_xy_Pa (symmetric part), n_bonds (intact
    particle-particle bonds) and n_contacts (touching or bonded pairs).
    In ParaView, glyph the points with spheres scaled by radius_m.

    Parameters
    ----------
    spec : Specimen
    path : Path
        The ``.vtu`` file, written atomically.
    """
    n = spec.n
    stress2 = particle_stress(spec)
    stress = np.zeros((n, 3, 3))
    stress[:, :2, :2] = stress2
    contacts = spec.contacts()
    n_contacts = (np.bincount(spec.pi[contacts], minlength=n) + np.bincount(spec.pj[contacts], minlength=n))
    data = {
        "radius_m": np.asarray(spec.radius, dtype=float),
        "velocity_m_s": _points3(np.asarray(spec.vel, dtype=float)),
        "angular_velocity_rad_s": np.asarray(spec.omega, dtype=float),
        "stress_Pa": stress.reshape(n, 9),
        "sigma_xx_Pa": stress2[:, 0, 0].copy(),
        "sigma_yy_Pa": stress2[:, 1, 1].copy(),
        "sigma_xy_Pa": 0.5 * (stress2[:, 0, 1] + stress2[:, 1, 0]),
        "n_bonds": bonds_per_particle(spec),
        "n_contacts": n_contacts.astype(np.int32),
    }
    mesh = meshio.Mesh(_points3(spec.pos), [("vertex", np.arange(n).reshape(-1, 1))], point_data=data)
    with atomic_path(Path(path)) as tmp:
        mesh.write(tmp, file_format="vtu")


def write_bonds_vtu(spec, path) -> None:
    """Write the contacts as VTU: one line cell per touching or bonded pair, between the two centres.

    Cell data: normal_force_N (compression positive), shear_force_N (on j
    along t = (-n_y, n_x)), bonded (1 intact bond, 0 frictional contact).
    Point data: radius_m.

    Parameters
    ----------
    spec : Specimen
    path : Path
        The ``.vtu`` file, written atomically.
    """
    c = spec.contacts()
    p = pair_forces(spec)
    lines = np.column_stack([p["i"][c], p["j"][c]]).astype(np.int64)
    cells = [("line", lines)] if len(c) else [("line", np.zeros((0, 2), dtype=np.int64))]
    mesh = meshio.Mesh(
        _points3(spec.pos), cells,
        point_data={"radius_m": np.asarray(spec.radius, dtype=float)},
        cell_data={
            "normal_force_N": [p["normal_N"][c]],
            "shear_force_N": [p["shear_N"][c]],
            "bonded": [p["bonded"][c].astype(np.int32)],
        },
    )
    with atomic_path(Path(path)) as tmp:
        mesh.write(tmp, file_format="vtu")
