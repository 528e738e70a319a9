"""Benchmark: throughput of the 3-D kernels (dem.spheres) on a bonded block of about 8000 spheres, 1 and 2 threads.

Run by hand:  python benchmarks/dem3d_kernels.py

The block: a face-centred cubic lattice of 13 x 13 x 12 cells (8112 spheres of radius 1.3 mm, about the size
of the issue's 5 cm cube of 8000 spheres), centres jittered by 0.2 % of the radius and radii by 0.2 % (so
the contacts are not all alike), every touching pair contact-bonded at 40 N in tension and in shear,
kn = 1e7 N/m, ks = 0.2083 kn, friction 20 deg, density 2500 kg/m3, local damping 0.7, frictional platens
(20 deg) closing at 0.02 m/s each, four frictionless side walls. The time step is 0.5 x the critical bound.
It is a kernel benchmark on a lattice-like block (12 contacts per sphere inside, twice a random packing's
6-7); the cube's own benchmark, on a genesis specimen, is a later step. Prints one ``BENCH {...}`` JSON line.
"""

from __future__ import annotations

import copy
import math
import time

import numba
import numpy as np
from record import emit

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.lattices import face_centred_cubic

STEPS = 2000
RADIUS = 1.3e-3  # m
KN = 1e7  # N/m


def block() -> Assembly:
    rng = np.random.default_rng(1)
    pos = face_centred_cubic(13, 13, 12, RADIUS)
    pos += rng.uniform(-2e-3, 2e-3, pos.shape) * RADIUS
    radius = RADIUS * (1 + rng.uniform(0.0, 2e-3, len(pos)))
    friction = math.tan(math.radians(20.0))
    a = Assembly(pos, radius, 2500.0, G.Law(kn=KN, ks=0.2083 * KN, friction=friction, local_damping=0.7),
                 G.Bond(model=G.CONTACT_BOND, normal_strength=40.0, shear_strength=40.0, pb_radius_multiplier=1.0,
                        pb_kn=0.0, pb_ks=0.0, pb_tensile=0.0, pb_shear=0.0))
    a.bond_touching(gap_tol=5e-3)
    lo, hi = (pos - radius[:, None]).min(axis=0), (pos + radius[:, None]).max(axis=0)
    a.set_wall(G.BOTTOM, lo[2], KN, 0.2083 * KN, friction, vel=0.02)
    a.set_wall(G.TOP, hi[2], KN, 0.2083 * KN, friction, vel=-0.02)
    for wall, value in ((G.X_LOW, lo[0]), (G.X_HIGH, hi[0]), (G.Y_LOW, lo[1]), (G.Y_HIGH, hi[1])):
        a.set_wall(wall, value, KN, 0.0)
    a.set_time_step()
    return a


def throughput(threads: int, base: Assembly) -> tuple[float, Assembly]:
    a = copy.deepcopy(base)
    a.run(10, threads=threads)  # compiled (or loaded from the cache) and warm
    start = time.perf_counter()
    a.run(STEPS, threads=threads)
    return a.n * STEPS / (time.perf_counter() - start), a


def main() -> dict:
    base = block()
    base.run(1)
    one, a1 = throughput(1, base)
    two, a2 = throughput(2, base)
    k = slice(0, a1.n_pairs)
    contacts = int((a1.pairs.normal[k] != 0.0).sum())
    return emit("dem3d_kernels", n_particles=a1.n, n_bonds=int((base.pairs.state == G.BONDED).sum()),
                pairs_in_list=a1.n_pairs, contacts_at_end=contacts, steps=STEPS, dt_s=a1.dt,
                bonds_broken=int(a1.broken.sum()), rebuilds=a1.rebuilds,
                particle_steps_per_s_1_thread=one, particle_steps_per_s_2_threads=two, speedup=two / one,
                bit_identical=bool(np.array_equal(a1.spheres.pos, a2.spheres.pos)),
                numba_threads=numba.config.NUMBA_NUM_THREADS)


if __name__ == "__main__":
    main()
