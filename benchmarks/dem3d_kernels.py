"""Benchmark: throughput of the 3-D kernels (dem.spheres) on a bonded block of about 8000 spheres, 1 and 2 threads.

Run by hand:  python benchmarks/dem3d_kernels.py

The block: a face-centred cubic lattice of 13 x 13 x 12 cells (8112 spheres of radius 1.3 mm, about the size
of the issue's 5 cm cube of 8000 spheres), centres jittered by 0.2 % of the radius and radii by 0.2 % (so
the contacts are not all alike), every touching pair contact-bonded at 40 N in tension and in shear,
kn = 1e7 N/m, ks = 0.2083 kn, friction 20 deg, density 2500 kg/m3, local damping 0.7, frictional platens
(20 deg) closing at 0.02 m/s each, four frictionless side walls. The time step is 0.5 x the critical bound.
It is a kernel benchmark on a lattice-like block (12 contacts per sphere inside, twice a random packing's
6-7); the cube's own benchmark, on a genesis specimen, is a later step. Prints one ``BENCH {...}`` JSON line.

Beside the throughputs, the CPU time of each stage of one serial step (``*_us_per_step``, the thread's CPU
time, which other jobs on the core inflate less than the wall clock), measured on a frozen copy of the block
(velocities and spins zeroed, so that repeating a stage leaves the state as it was), and the wall time of
one launch of an empty parallel loop on 2 threads (``parallel_launch_us``; each step has two).
"""

from __future__ import annotations

import copy
import math
import time

import numba
import numpy as np
from numba import njit, prange
from record import emit

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.lattices import face_centred_cubic
from dem.spheres.laws import contact_range, log_cracks
from dem.spheres.motion import gather_range, integrate_range
from dem.spheres.neighbours import moved_beyond_skin
from dem.spheres.walls import wall_range, wall_reactions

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


@njit
def repeat_stage(stage, k, a):
    """Run ``stage`` (0 laws, 1 log, 2 gather, 3 walls, 4 integration with dt = 0, 5 reactions, 6 skin test)
    ``k`` times on the groups ``a`` = (n_pairs, dt, spheres, pairs, neighbours, contacts, walls, law, bond,
    recorders)."""
    n_pairs, dt, sp, pr, nb, ct, w, law, bond, rec = a
    n = sp.pos.shape[0]
    moved = 0
    for _ in range(k):
        if stage == 0:
            contact_range(0, n_pairs, dt, sp, pr, ct, law, bond, ct.lanes[0])
        elif stage == 1:
            log_cracks(0, n_pairs, sp, pr, ct, rec, 0)
        elif stage == 2:
            gather_range(0, n, sp, nb, ct)
        elif stage == 3:
            wall_range(0, n, dt, sp, w, nb)
        elif stage == 4:
            integrate_range(0, n, 0.0, sp, law.local_damping)
        elif stage == 5:
            wall_reactions(w, nb)
        else:
            moved += moved_beyond_skin(sp, nb)
    return moved


@njit(parallel=True)
def empty_launch(x):
    for k in prange(x.shape[0]):
        x[k] += 1.0


def stage_times(base: Assembly) -> dict:
    """CPU microseconds per serial step of each stage, on a frozen copy of ``base``; the launch time."""
    a = copy.deepcopy(base)
    a.spheres.vel[:] = 0.0
    a.spheres.omega[:] = 0.0
    rec = G.Recorders(every=1, rows=np.zeros((1, G.N_REC)), cracks=np.zeros_like(a.cracks),
                      broken=np.zeros(2, np.int64))
    groups = (a.n_pairs, a.dt, a.spheres, a.pairs, a.neighbours, a.contacts, a.walls, a.law, a.bond, rec)
    names = ("contact_laws", "log_cracks", "gather", "walls", "integration", "wall_reactions", "skin_test")
    out = {}
    for stage, name in enumerate(names):
        repeat_stage(stage, 1, groups)
        best = math.inf
        for _ in range(3):
            start = time.thread_time()
            repeat_stage(stage, 50, groups)
            best = min(best, time.thread_time() - start)
        out[f"{name}_us_per_step"] = best / 50 * 1e6
    numba.set_num_threads(2)
    x = np.zeros(64)
    empty_launch(x)
    start = time.perf_counter()
    for _ in range(2000):
        empty_launch(x)
    out["parallel_launch_us"] = (time.perf_counter() - start) / 2000 * 1e6
    return out


def main() -> dict:
    base = block()
    base.run(1)
    one, a1 = throughput(1, base)
    two, a2 = throughput(2, base)
    stages = stage_times(base)
    k = slice(0, a1.n_pairs)
    contacts = int((a1.pairs.normal[k] != 0.0).sum())
    return emit("dem3d_kernels", n_particles=a1.n, n_bonds=int((base.pairs.state == G.BONDED).sum()),
                pairs_in_list=a1.n_pairs, contacts_at_end=contacts, steps=STEPS, dt_s=a1.dt,
                bonds_broken=int(a1.broken.sum()), rebuilds=a1.rebuilds,
                particle_steps_per_s_1_thread=one, particle_steps_per_s_2_threads=two, speedup=two / one,
                bit_identical=bool(np.array_equal(a1.spheres.pos, a2.spheres.pos)),
                numba_threads=numba.config.NUMBA_NUM_THREADS, threading_layer=numba.threading_layer(), **stages)


if __name__ == "__main__":
    main()
