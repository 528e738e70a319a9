"""Hand-built DEM specimens for the physics tests: two disks and regular lattices."""

import math

import numpy as np

from dem import kernels as K
from dem.params import DemConfig
from dem.specimen import Specimen

R = 0.5e-3  # m


def config(**kw) -> DemConfig:
    base = dict(local_damping=0.0, kn_N_m=1e9, ks_N_m=2e8, bond_normal_N=1e4, bond_shear_N=2e4, friction_deg=30.0)
    base.update(kw)
    return DemConfig(**base)


def two_disks(cfg: DemConfig, gap: float = 0.0, bonded: bool = False, fixed: bool = True) -> Specimen:
    """Disk 0 at the origin, disk 1 at distance 2R + gap along x (gap < 0: overlap)."""
    s = Specimen(pos=np.array([[0.0, 0.0], [2 * R + gap, 0.0]]), radius=np.array([R, R]), config=cfg)
    s.set_time_step(None)
    s.friction = cfg.friction
    s.fixed[:] = True
    s.run(1, 1)  # builds the pair list without moving anything
    s.fixed[:] = fixed
    if bonded:
        s.state[0] = K.BONDED
    return s


def lattice(kind: str, columns: int, rows: int, cfg: DemConfig) -> Specimen:
    """Equal bonded disks of radius R touching their neighbours: 'hex' (rows offset by R, sqrt(3) R apart)
    or 'square', standing on the bottom platen with the top platen resting on the top row."""
    if kind == "hex":
        pts = [(R + 2 * R * c + (R if r % 2 else 0.0), R + math.sqrt(3) * R * r)
               for r in range(rows) for c in range(columns - (r % 2))]
    else:
        pts = [(R + 2 * R * c, R + 2 * R * r) for r in range(rows) for c in range(columns)]
    pos = np.array(pts)
    s = Specimen(pos=pos, radius=np.full(len(pos), R), config=cfg)
    s.set_time_step(None)
    s.friction = cfg.friction
    s.wall_pos[:] = (0.0, pos[:, 1].max() + R, 0.0, 0.0)
    s.wall_active[:] = (True, True, False, False)
    s.run(1, 1)
    i, j = s.pi[: s.n_pairs], s.pj[: s.n_pairs]
    touching = np.linalg.norm(pos[j] - pos[i], axis=1) < 2 * R * (1 + 1e-9)
    s.state[: s.n_pairs] = np.where(touching, K.BONDED, K.UNBONDED)
    return s


def kinetic_energy(s: Specimen) -> float:
    return float(0.5 * (s.mass * (s.vel**2).sum(axis=1)).sum() + 0.5 * (s.inertia * s.omega**2).sum())
