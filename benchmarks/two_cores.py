"""Benchmark: what the machine's second core gives work split in two halves that share nothing, the ceiling of
the parallel paths.

Run by hand:  python benchmarks/two_cores.py [--rounds N]

Three kinds of work, each timed whole on one thread and split in two halves on two threads (numba's threads, on
the layer the DEM uses), in rounds that alternate the two; each half has its own copy of the data, so that the
threads read and write no common memory and what is left between them is the machine's (caches, memory, the
host). The second core's gain is ``one thread / two threads`` (2.0: the cores share nothing):

- ``registers``: chains of multiply-adds in registers, no memory traffic;
- ``laws_2d``: the 2-D pair laws (:func:`dem.kernels.pair_range`) over the pairs of the 4000-disk benchmark
  specimen of ``benchmarks/dem_throughput.py`` after 300 loading steps;
- ``laws_3d``: the 3-D contact laws (:func:`dem.spheres.laws.contact_range`) over the pairs of
  ``benchmarks/dem3d_kernels.py``'s bonded block of 8112 spheres.

The DEM's parallel paths split each step between the threads the same way, and share data as well; the gain on
halves that share nothing is the most they can get from the second core. Prints one ``BENCH {...}`` JSON line:
per kind the median and best round of each timing (us), and the median of the rounds' gains and the gain of the
best rounds.
"""

from __future__ import annotations

import argparse
import copy
import os
import time

import numba
import numpy as np
from dem3d_kernels import block
from numba import njit, prange
from record import emit

from dem import kernels as K
from dem.compression import start_loading
from dem.genesis import make_specimen
from dem.params import DemConfig
from dem.spheres.groups import LANES
from dem.spheres.laws import contact_range

ROUNDS = 10
REPEATS = 200
"""Calls of each kind of work per timing."""
CHAIN = 40000
"""Multiply-adds of a ``registers`` call (half on each thread when split)."""


@njit(cache=True, error_model="numpy")
def chain(n, x):
    """``n`` dependent multiply-adds in registers (the compiler cannot shorten the chain)."""
    for _ in range(n):
        x = x * 0.9999999 + 1e-9
    return x


@njit(cache=True, error_model="numpy", parallel=True)
def chains_halves(n, x, out):
    """Two chains of ``n`` / 2, one per thread."""
    for k in prange(2):
        out[k] = chain(n // 2, x[k])


@njit(cache=True, error_model="numpy")
def registers_whole(repeats, n, x, out):
    for _ in range(repeats):
        out[0] = chain(n, x[0])


@njit(cache=True, error_model="numpy")
def registers_halves(repeats, n, x, out):
    for _ in range(repeats):
        chains_halves(n, x, out)


@njit(cache=True, error_model="numpy")
def laws_2d_whole(repeats, n_pairs, dt, particles, pairs, law, bond, gather):
    for _ in range(repeats):
        K.pair_range(0, n_pairs, dt, particles, pairs, law, bond, gather)


@njit(cache=True, error_model="numpy", parallel=True)
def laws_2d_split(n_pairs, dt, particles_a, pairs_a, gather_a, particles_b, pairs_b, gather_b, law, bond):
    """The laws of the first half of the pairs on copy a on one thread, of the second half on copy b on the
    other."""
    for k in prange(2):
        if k == 0:
            K.pair_range(0, n_pairs // 2, dt, particles_a, pairs_a, law, bond, gather_a)
        else:
            K.pair_range(n_pairs // 2, n_pairs, dt, particles_b, pairs_b, law, bond, gather_b)


@njit(cache=True, error_model="numpy")
def laws_2d_halves(repeats, n_pairs, dt, particles_a, pairs_a, gather_a, particles_b, pairs_b, gather_b, law, bond):
    for _ in range(repeats):
        laws_2d_split(n_pairs, dt, particles_a, pairs_a, gather_a, particles_b, pairs_b, gather_b, law, bond)


@njit(cache=True, error_model="numpy")
def laws_3d_whole(repeats, n_pairs, dt, spheres, pairs, contacts, law, bond):
    for _ in range(repeats):
        contact_range(0, n_pairs, dt, spheres, pairs, contacts, law, bond, contacts.lanes[0])


@njit(cache=True, error_model="numpy", parallel=True)
def laws_3d_split(n_pairs, dt, spheres_a, pairs_a, contacts_a, spheres_b, pairs_b, contacts_b, law, bond):
    """The 3-D laws of the first half of the pairs (whole blocks) on copy a on one thread, of the rest on copy b
    on the other."""
    middle = n_pairs // 2 // LANES * LANES
    for k in prange(2):
        if k == 0:
            contact_range(0, middle, dt, spheres_a, pairs_a, contacts_a, law, bond, contacts_a.lanes[0])
        else:
            contact_range(middle, n_pairs, dt, spheres_b, pairs_b, contacts_b, law, bond, contacts_b.lanes[0])


@njit(cache=True, error_model="numpy")
def laws_3d_halves(repeats, n_pairs, dt, spheres_a, pairs_a, contacts_a, spheres_b, pairs_b, contacts_b, law, bond):
    for _ in range(repeats):
        laws_3d_split(n_pairs, dt, spheres_a, pairs_a, contacts_a, spheres_b, pairs_b, contacts_b, law, bond)


def specimen():
    """The 2-D throughput specimen after 300 loading steps, with its velocities and spins zeroed (repeating the
    laws then leaves the disks where they are)."""
    config = DemConfig(r_min_m=0.306e-3, radius_ratio=0.508 / 0.306, kn_N_m=1e9, ks_N_m=2.083e8,
                       density_kg_m3=2500.0, bond_normal_N=1e4, bond_shear_N=1e4, friction_deg=20.0,
                       local_damping=0.7, platen_speed_m_s=0.02)
    spec, _ = make_specimen(config)
    start_loading(spec)
    spec.run(300, 300)
    spec.vel[:] = 0.0
    spec.omega[:] = 0.0
    return spec


def microseconds(call) -> float:
    """Wall time of one of the ``REPEATS`` calls ``call`` makes (us)."""
    start = time.perf_counter()
    call()
    return (time.perf_counter() - start) / REPEATS * 1e6


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=ROUNDS, help=f"rounds of the timings (default {ROUNDS})")
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f"--rounds {args.rounds}: allowed 1 or more")
    if numba.config.NUMBA_NUM_THREADS < 2:
        parser.error(f"numba has {numba.config.NUMBA_NUM_THREADS} thread on this machine: the benchmark needs 2")
    spec = specimen()
    a, b = spec, copy.deepcopy(spec)
    ga, gb = K.make_gather(a.n, len(a.pi)), K.make_gather(b.n, len(b.pi))
    law, bond, n_pairs, dt = a._contact_law(), a._bond_law(), int(a.n_pairs), float(a.dt)
    pa, qa, pb, qb = a._particles(), a._pairs(), b._particles(), b._pairs()
    x, out = np.array([1.0, 1.0]), np.zeros(2)
    c = block()
    c.run(1)
    c.spheres.vel[:] = 0.0
    c.spheres.omega[:] = 0.0
    d = copy.deepcopy(c)
    n3 = int(c.n_pairs)
    work = {
        "registers": (lambda: registers_whole(REPEATS, CHAIN, x, out),
                      lambda: registers_halves(REPEATS, CHAIN, x, out)),
        "laws_2d": (lambda: laws_2d_whole(REPEATS, n_pairs, dt, pa, qa, law, bond, ga),
                    lambda: laws_2d_halves(REPEATS, n_pairs, dt, pa, qa, ga, pb, qb, gb, law, bond)),
        "laws_3d": (lambda: laws_3d_whole(REPEATS, n3, c.dt, c.spheres, c.pairs, c.contacts, c.law, c.bond),
                    lambda: laws_3d_halves(REPEATS, n3, c.dt, c.spheres, c.pairs, c.contacts, d.spheres, d.pairs,
                                           d.contacts, c.law, c.bond)),
    }
    numba.set_num_threads(2)
    for whole, halves in work.values():  # compile (or load) and warm
        whole()
        halves()
    times = {name: {"one": [], "two": []} for name in work}
    for r in range(args.rounds):
        for name, (whole, halves) in work.items():
            for kind, call in (("one", whole), ("two", halves))[:: 1 if r % 2 == 0 else -1]:
                times[name][kind].append(microseconds(call))
    figures = {}
    for name, t in times.items():
        one, two = np.array(t["one"]), np.array(t["two"])
        figures.update({f"{name}_1_thread_us_median": float(np.median(one)),
                        f"{name}_1_thread_us_best": float(one.min()),
                        f"{name}_2_threads_us_median": float(np.median(two)),
                        f"{name}_2_threads_us_best": float(two.min()),
                        f"{name}_second_core_gain_median": float(np.median(one / two)),
                        f"{name}_second_core_gain_of_bests": float(one.min() / two.min())})
    return emit("two_cores", n_particles=a.n, pairs=n_pairs, n_spheres=c.n, pairs_3d=n3, rounds=args.rounds,
                repeats=REPEATS, **figures,
                numba_threads=numba.config.NUMBA_NUM_THREADS, threading_layer=numba.threading_layer(),
                load_average_1_min=os.getloadavg()[0])


if __name__ == "__main__":
    main()
