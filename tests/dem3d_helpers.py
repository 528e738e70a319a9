"""Hand-built 3-D specimens for the physics tests: two spheres and regular lattices (``dem.spheres``)."""

import numpy as np

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.lattices import face_centred_cubic, simple_cubic

R = 1e-3  # m
KN = 1e7  # N/m
DENSITY = 2500.0  # kg/m^3
STRONG = 1e30  # a bond strength (N or Pa) that is never reached


def law(ks_over_kn=0.2083, friction=0.0, damping=0.0) -> G.Law:
    return G.Law(kn=KN, ks=ks_over_kn * KN, friction=friction, local_damping=damping)


def contact_bond(normal=STRONG, shear=STRONG) -> G.Bond:
    return G.Bond(model=G.CONTACT_BOND, normal_strength=normal, shear_strength=shear, pb_radius_multiplier=1.0,
                  pb_kn=0.0, pb_ks=0.0, pb_tensile=STRONG, pb_shear=STRONG)


def parallel_bond(kn=1e12, ks=4e11, multiplier=0.8, tensile=STRONG, shear=STRONG) -> G.Bond:
    return G.Bond(model=G.PARALLEL_BOND, normal_strength=STRONG, shear_strength=STRONG,
                  pb_radius_multiplier=multiplier, pb_kn=kn, pb_ks=ks, pb_tensile=tensile, pb_shear=shear)


DIRECTION = np.array([1.0, 2.0, 2.0]) / 3.0
"""The line of centres of the two-sphere tests: along no axis, so that every component is exercised."""
TANGENT = np.array([2.0, 1.0, -2.0]) / 3.0
"""A unit vector perpendicular to DIRECTION."""
BINORMAL = np.cross(DIRECTION, TANGENT)


def two_spheres(contact: G.Law, bond: G.Bond, gap: float = 0.0, bonded: bool = False) -> Assembly:
    """Sphere 0 at the origin, sphere 1 at 2R + gap along DIRECTION (gap < 0: overlap), both held still
    (fixed: their velocities are prescribed, zero until a test sets them)."""
    a = Assembly(np.array([np.zeros(3), (2 * R + gap) * DIRECTION]), np.full(2, R), DENSITY, contact, bond)
    a.set_time_step()
    a.spheres.fixed[:] = True
    if bonded:
        a.pairs.state[0] = G.BONDED
    a.run(1)  # the contact frame of the first step
    return a


def one_step(a: Assembly, vel1=(0.0, 0.0, 0.0), omega1=(0.0, 0.0, 0.0), omega0=(0.0, 0.0, 0.0)) -> Assembly:
    """One step with sphere 1 moving at vel1 and spinning at omega1 (sphere 0 at omega0); both held again
    afterwards."""
    a.spheres.vel[1] = vel1
    a.spheres.omega[1] = omega1
    a.spheres.omega[0] = omega0
    a.run(1)
    a.spheres.vel[:] = 0.0
    a.spheres.omega[:] = 0.0
    return a


def lattice(kind: str, counts, contact: G.Law, bond: G.Bond) -> Assembly:
    """Equal spheres of radius R in a 'sc' (counts: spheres per axis) or 'fcc' (cubic cells per axis) lattice,
    every touching pair bonded, no walls."""
    pos = simple_cubic(*counts, R) if kind == "sc" else face_centred_cubic(*counts, R)
    a = Assembly(pos, np.full(len(pos), R), DENSITY, contact, bond)
    a.bond_touching()
    a.set_time_step()
    return a
