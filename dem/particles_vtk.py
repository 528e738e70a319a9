"""Particle states of a DEM specimen as VTU files (ParaView) and the per-particle average stress.

Contact forces are rebuilt from the stored pair state with the kernels' sign
conventions (``dem.kernels``): the unit normal n points from particle i to
particle j, the normal force Fn (``spec.normal``) is positive in compression,
and the shear force Fs is the force on j along t = (-n_y, n_x). The force on
j is therefore ``Fn n + Fs t`` and the force on i its opposite. Both act at
the contact point ``x_i + l_i n = x_j - l_j n`` with the kernels' lever arms
``l = r - overlap / 2`` (so l_i + l_j is the centre distance and the two
particles share the point exactly).

The per-particle stress is the Love-Weber average over the particle,

    sigma_i = (1 / V_i) sum_c (x_c - x_i) (x) f_c,      sigma_ab = (1 / V_i) sum_c b_a f_b,

with f_c the force that contact c exerts *on* particle i (particle-particle
contacts and wall/platen contacts alike) and b = x_c - x_i the branch vector.
With forces acting on the particle this is tension positive, compression
negative, which is the continuum convention of the project (DESIGN.md).
(Written with the force the particle exerts on its neighbour, the same tensor
carries a leading minus sign.)

Choice of volume: V_i = pi r_i^2 t, the particle's own volume (t the
thickness). The void space is *not* shared out (no 1 / (1 - porosity)
factor), so a particle's value is the mean stress inside the solid disk;
the stress over a region of solid plus voids is sum_i V_i sigma_i / V_region.

Left out, and said here: pure couples (parallel-bond moments) are not
forces at a point and do not enter; the shear part of the optional viscous
dashpots (``viscous_damping`` > 0) is not stored by the kernels and is
missing (their normal part is in ``spec.normal``). The tensor is returned
as summed (not symmetrised); its antisymmetric part is the net moment of the
contact forces over 2 V_i, zero for a particle in rotational equilibrium
without bond moments.
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from atomicfiles import atomic_path

from . import kernels as K


def pair_forces(spec) -> dict:
    """Forces of every pair in the list (``spec.n_pairs``), SI.

    Returns i, j (indices), normal (m, 2) unit i -> j, arm_i / arm_j (m) lever
    arms, point (m, 2) contact point, normal_N (compression positive),
    shear_N (total shear on j along t, parallel-bond part included) and
    force_on_j_N (m, 2). Pairs that neither touch nor are bonded carry zero force.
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
    if spec.config.bond_model == "parallel":  # the beam's shear is kept beside the contact's (kernels.pair_forces)
        fs = fs + np.where(bonded, spec.pb[:m, 1], 0.0)
    t = np.column_stack([-n[:, 1], n[:, 0]])
    force = fn[:, None] * n + fs[:, None] * t
    return {
        "i": i, "j": j, "normal": n, "arm_i": arm_i, "arm_j": arm_j, "point": spec.pos[i] + arm_i[:, None] * n,
        "normal_N": fn, "shear_N": fs, "force_on_j_N": force, "bonded": bonded,
    }


def wall_forces(spec) -> dict:
    """Forces of the particle-wall contacts of the active walls, SI.

    Returns particle (indices), wall (kernels.BOTTOM/TOP/LEFT/RIGHT), point
    (k, 2) contact point on the wall, normal_N (compression positive) and
    force_on_particle_N (k, 2). Values of walls that are no longer active
    (the genesis side walls) are stale in ``spec.wall_normal_force`` and are skipped.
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
    """V_i = pi r_i^2 t (m^3): each particle's own volume, voids not shared out."""
    return np.pi * spec.radius**2 * spec.config.thickness_m


def particle_stress(spec, symmetric: bool = False) -> np.ndarray:
    """Love-Weber average stress of every particle, (n, 2, 2) in Pa, compression negative.

    sigma_i[a, b] = (1 / V_i) sum_c (x_c - x_i)[a] f_c[b] over the particle's
    contacts with particles and active walls, f_c the force on particle i and
    V_i = pi r_i^2 t (see the module notes). ``symmetric=True`` returns the
    symmetric part.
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
    """(ny, nx, 2, 2) continuum stress (Pa) averaged over a grid of cells of ``box`` = (x0, x1, y0, y1) in m.

    sigma_cell = (1 / (A_cell t)) sum_i V_i sigma_i over the particles whose
    centres lie in the cell (Love-Weber; the voids count in the cell area, so
    a uniformly loaded packing gives the applied stress).
    """
    x0, x1, y0, y1 = box
    weighted = particle_stress(spec, symmetric=True) * particle_volume(spec)[:, None, None]
    ix = np.clip(((spec.pos[:, 0] - x0) / (x1 - x0) * nx).astype(int), 0, nx - 1)
    iy = np.clip(((spec.pos[:, 1] - y0) / (y1 - y0) * ny).astype(int), 0, ny - 1)
    out = np.zeros((ny, nx, 2, 2))
    np.add.at(out, (iy, ix), weighted)
    return out / ((x1 - x0) / nx * (y1 - y0) / ny * spec.config.thickness_m)


def bonds_per_particle(spec) -> np.ndarray:
    """Number of intact particle-particle bonds of each particle."""
    m = spec.n_pairs
    bonded = spec.state[:m] == K.BONDED
    return (np.bincount(spec.pi[:m][bonded], minlength=spec.n)
            + np.bincount(spec.pj[:m][bonded], minlength=spec.n)).astype(np.int32)


def _points3(pos: np.ndarray) -> np.ndarray:
    return np.column_stack([pos, np.zeros(len(pos))])


def write_particles_vtu(spec, path) -> None:
    """One VTK_VERTEX cell per particle at (x, y, 0) m with its state as point data (SI).

    Fields: radius_m, velocity_m_s (n, 3), angular_velocity_rad_s, stress_Pa
    (n, 9: the full 3 x 3 Love-Weber tensor, row-major, z row and column zero),
    sigma_xx_Pa, sigma_yy_Pa, sigma_xy_Pa (symmetric part), n_bonds (intact
    particle-particle bonds) and n_contacts (touching or bonded pairs).
    In ParaView, glyph the points with spheres scaled by radius_m.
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
    """One line cell per contact (touching or bonded pair) between the two particle centres (SI).

    Cell data: normal_force_N (compression positive), shear_force_N (on j
    along t = (-n_y, n_x)), bonded (1 intact bond, 0 frictional contact).
    Point data: radius_m.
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
