"""The parallel path of the 2-D step (:func:`run_steps`), on numba's threads and bit-identical to the serial
:func:`dem.kernels.run_steps`.

Both paths compute the pairs into their own slots of the ``Gather`` arrays (:func:`dem.kernels.pair_range`):
the serial one over all pairs, then adding each pair's force to both of its particles in pair order (a
scatter-add, which threads cannot share without races); here the pairs are computed in ranges on the threads
and each particle then sums its pairs through a CSR adjacency in ascending pair order, which is the order the
serial scatter-add reaches it in, so every sum has the same terms in the same order and the same bits; the walls and
the integration follow per particle, the wall reactions per wall in particle order, the breaks in pair order
(``docs/dem.md``, "Threads").
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from . import kernels as K

CHUNKS_PER_THREAD = 4
"""Ranges per thread the parallel path splits the pairs and the particles into (each computed whole by one
thread; the result does not depend on the split). Fewer, longer ranges keep a thread's disks together: on the
4011-disk benchmark numbered by height (``benchmarks/dem_throughput.py``) two threads gave 2.80e7-2.86e7
particle-steps/s with 64 ranges in all and 2.78e7-3.05e7 in four of five runs with 4 per thread (docs/dem.md,
Throughput)."""


def chunks(threads: int) -> int:
    """The ranges of the parallel loops on ``threads`` threads."""
    return CHUNKS_PER_THREAD * threads


MOVED = 4
"""Column of ``ChunkScratch.per_chunk``: 1 where a particle of the range moved more than skin / 2 since the
last neighbour build (columns 0-3: the range's particles touching each wall, BOTTOM to RIGHT)."""
ROW = 8
"""Entries of a row of ``ChunkScratch.per_chunk``: 8 int64, one 64-byte cache line, so that no two threads
write the same line."""

ChunkScratch = namedtuple("ChunkScratch", ["per_chunk", "wall_touch"])
"""What each range of the per-particle stage hands to the serial part of the step, so that it need not pass
over every particle again: per_chunk (chunks, ROW) int64, per range its particles touching each wall (columns
0-3) and whether one moved beyond the skin (MOVED); wall_touch (4, n) int64, per wall the touching particles of
range k, ascending, from the range's first particle's slot on: wall_touch[w, first:first + per_chunk[k, w]]."""


def make_chunk_scratch(n: int, n_chunks: int) -> ChunkScratch:
    """Empty ``ChunkScratch`` arrays for ``n`` particles in ``n_chunks`` ranges."""
    return ChunkScratch(per_chunk=np.zeros((n_chunks, ROW), np.int64), wall_touch=np.zeros((4, n), np.int64))


@njit(cache=True, error_model="numpy")
def build_adjacency(n, pairs, n_pairs, gather):
    """The CSR adjacency of the first ``n_pairs`` pairs (sorted by (i, j)): for each of the ``n`` particles the
    first of its pairs as i (``pair_start``), and its pairs as j, ascending (``adj_start``, ``adj_pair``)."""
    first = gather.pair_start
    start = gather.adj_start
    entry = gather.adj_pair
    pi = pairs.i
    pj = pairs.j
    for k in range(n + 1):
        first[k] = 0
        start[k] = 0
    for c in range(n_pairs):
        first[pi[c] + 1] += 1
        start[pj[c] + 1] += 1
    for k in range(n):
        first[k + 1] += first[k]
        start[k + 1] += start[k]
    for c in range(n_pairs):  # start[k] serves as particle k's cursor, then is shifted back
        j = pj[c]
        entry[start[j]] = c
        start[j] += 1
    for k in range(n, 0, -1):
        start[k] = start[k - 1]
    start[0] = 0


@njit(cache=True, error_model="numpy", fastmath=True, parallel=True)
def pair_laws_parallel(dt, particles, pairs, law, bond, gather, chunks):
    """:func:`dem.kernels.pair_range` over all pairs in ``chunks`` ranges on numba's threads: range k holds the pairs
    whose i lies in the particles of :func:`particle_stages_parallel`'s range k (``gather.pair_start``), so that the
    thread that gathers a particle's pairs as i has just computed them. The groups are taken apart before the
    parallel loop, which takes arrays and numbers, and put together again inside it."""
    p0, p1, p2, p3, p4, p5, p6, p7, p8, p9 = particles
    q0, q1, q2, q3, q4, q5 = pairs
    l0, l1, l2, l3, l4, l5, l6, l7 = law
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = bond
    g0, g1, g2, g3, g4, g5, g6, g7 = gather
    n = p0.shape[0]
    pair_start = g2
    for k in prange(chunks):
        K.pair_range(pair_start[k * n // chunks], pair_start[(k + 1) * n // chunks], dt,
                   K.Particles(p0, p1, p2, p3, p4, p5, p6, p7, p8, p9), K.Pairs(q0, q1, q2, q3, q4, q5),
                   K.ContactLaw(l0, l1, l2, l3, l4, l5, l6, l7), K.BondLaw(b0, b1, b2, b3, b4, b5, b6, b7, b8),
                   K.Gather(g0, g1, g2, g3, g4, g5, g6, g7))


@njit(cache=True, error_model="numpy", fastmath=False)
def particle_range(k, first, last, dt, particles, gather, walls, law, alpha, ref_pos, skin, near, per_chunk,
                   wall_touch):
    """Range ``k``, particles ``first`` to ``last - 1``: the gather of their pairs' forces, their contacts with
    the active walls that list them (``near``; :func:`dem.kernels.wall_law`), the integration
    (:func:`dem.kernels.integrate_range`), and for the serial part of the step the range's row of
    ``per_chunk`` and its slots of ``wall_touch`` (:class:`ChunkScratch`: the particles touching each wall,
    whether one moved beyond the skin from ``ref_pos`` (m) by ``skin`` / 2 (m)).

    The gather adds in ascending pair order, as the serial scatter-add does: a particle's pairs as j through
    the adjacency (their i is lower, so they come first), then its pairs as i, the contiguous range
    ``pair_start[p]:pair_start[p + 1]`` of the (i, j)-sorted list. This function is compiled with
    ``fastmath=False`` given, so that its sums stay IEEE additions in that order: with fastmath, LLVM may
    vectorise the contiguous loop into partial sums (other bits; numba's callees inherit the caller's fastmath
    unless they set it). The laws it calls set their own. The arrays are taken out of their groups once, before
    the loop (see :func:`dem.kernels.pair_range`; a call per particle that passes arrays costs more than the
    gather itself)."""
    pos = particles.pos
    vel = particles.vel
    omega = particles.omega
    radius = particles.radius
    force = particles.force
    moment = particles.moment
    start = gather.adj_start
    entry = gather.adj_pair
    pair_start = gather.pair_start
    cf = gather.force
    moment_i = gather.moment_i
    moment_j = gather.moment_j
    wall_pos = walls.pos
    wall_vel = walls.vel
    active = walls.active
    shear = walls.shear
    bonded = walls.bonded
    normal_force = walls.normal_force
    for w in range(4):
        per_chunk[k, w] = 0
    for particle in range(first, last):
        p = np.uint64(particle)  # unsigned indices: numba adds no negative-index wraparound to each access
        f0 = 0.0
        f1 = 0.0
        m0 = 0.0
        for e in range(start[p], start[p + np.uint64(1)]):  # p is j
            c = np.uint64(entry[e])
            f0 += cf[c, 0]
            f1 += cf[c, 1]
            m0 += moment_j[c]
        for c in range(np.uint64(pair_start[p]), np.uint64(pair_start[p + np.uint64(1)])):  # p is i: minus its force
            f0 -= cf[c, 0]
            f1 -= cf[c, 1]
            m0 += moment_i[c]
        for w in range(4):
            if not active[w] or near[p, w] == 0:  # cleared: when the wall was removed, or the list built
                continue
            touching, fn, fs, fx, fy, m = K.wall_law(w, pos[p, 0], pos[p, 1], radius[p], vel[p, 0], vel[p, 1],
                                                     omega[p], wall_pos[w], wall_vel[w], shear[p, w],
                                                     bonded[p, w] != 0, law, dt)
            shear[p, w] = fs
            normal_force[p, w] = fn
            if fn != 0.0 or fs != 0.0:  # the contacts the wall's reaction sums (wall_reactions)
                wall_touch[w, first + per_chunk[k, w]] = p
                per_chunk[k, w] += 1
            if touching:
                f0 += fx
                f1 += fy
                m0 += m
        force[p, 0] = f0
        force[p, 1] = f1
        moment[p] = m0
    K.integrate_range(first, last, dt, particles, alpha)
    per_chunk[k, MOVED] = 1 if K.moved_in_range(first, last, pos, ref_pos, skin) else 0


@njit(cache=True, error_model="numpy", fastmath=True, parallel=True)
def particle_stages_parallel(dt, particles, gather, walls, law, alpha, ref_pos, skin, near, scratch, chunks):
    """:func:`particle_range` over all particles in ``chunks`` ranges on numba's threads, each wall's contacts
    of its listed particles (``near``, ``Neighbours.wall_near``); returns whether a particle moved beyond the skin
    (``ref_pos`` m, ``skin`` m), from the ranges' rows of ``scratch``."""
    n = particles.pos.shape[0]
    p0, p1, p2, p3, p4, p5, p6, p7, p8, p9 = particles
    g0, g1, g2, g3, g4, g5, g6, g7 = gather
    w0, w1, w2, w3, w4, w5, w6 = walls
    l0, l1, l2, l3, l4, l5, l6, l7 = law
    per_chunk, wall_touch = scratch
    for k in prange(chunks):
        particle_range(k, k * n // chunks, (k + 1) * n // chunks, dt,
                       K.Particles(p0, p1, p2, p3, p4, p5, p6, p7, p8, p9), K.Gather(g0, g1, g2, g3, g4, g5, g6, g7),
                       K.Walls(w0, w1, w2, w3, w4, w5, w6), K.ContactLaw(l0, l1, l2, l3, l4, l5, l6, l7), alpha,
                       ref_pos, skin, near, per_chunk, wall_touch)
    moved = False
    for k in range(chunks):
        moved = moved or per_chunk[k, MOVED] != 0
    return moved


@njit(cache=True, error_model="numpy", fastmath=True)
def wall_reactions(n, walls, scratch, chunks):
    """The force on each wall (N): minus its contacts' forces on the particles, summed in particle order (the
    serial stage 3's order) from the stored normal and shear forces, over the contacts the ranges listed
    (``scratch.wall_touch``: range by range, each ascending; a particle not listed adds nothing)."""
    wall_force = walls.force
    normal_force = walls.normal_force
    shear = walls.shear
    per_chunk, wall_touch = scratch
    for w in range(4):
        wall_force[w, 0] = 0.0
        wall_force[w, 1] = 0.0
        if not walls.active[w]:
            continue
        nx = K.WALL_NORMALS[w, 0]
        ny = K.WALL_NORMALS[w, 1]
        for k in range(chunks):
            first = k * n // chunks
            for e in range(first, first + per_chunk[k, w]):
                i = wall_touch[w, e]
                fn = normal_force[i, w]
                fs = shear[i, w]
                wall_force[w, 0] -= fn * nx + fs * -ny
                wall_force[w, 1] -= fn * ny + fs * nx


@njit(cache=True, error_model="numpy", fastmath=True)
def run_steps(stepping, particles, pairs, n_pairs, neighbours, walls, contact_law, bond_law, recorders, n_cracks,
              gather, scratch, chunks):
    """:func:`dem.kernels.run_steps` on numba's threads, with the same bits.

    Per step: (1) the pair list rebuilt as in the serial path (the skin test of the serial path's step start
    made by the ranges of the step before, after their integration, and by
    :func:`dem.kernels.moved_beyond_skin` before the first step), then its adjacency; (2) the laws of every pair
    into ``gather`` (:func:`pair_laws_parallel`), the breaks logged in pair order; (3-4) per particle the
    gather, the walls and the integration (:func:`particle_stages_parallel`), the wall reactions over the
    contacts the ranges listed; (5) the walls moved; (6) a recorder row every ``recorders.every`` steps.
    Nothing is allocated.

    Parameters
    ----------
    stepping, particles, pairs, n_pairs, neighbours, walls, contact_law, bond_law, recorders, n_cracks
        As :func:`dem.kernels.run_steps`.
    gather : Gather
        The per-pair arrays and the adjacency (rebuilt here; no state is carried between calls).
    scratch : ChunkScratch
        Per range, what the per-particle stage hands on (:func:`make_chunk_scratch` with at least ``chunks``
        rows; written here, no state is carried between calls).
    chunks : int
        Ranges of the parallel loops (:func:`chunks`); the result does not depend on it.

    Returns
    -------
    Progress
        As :func:`dem.kernels.run_steps`.
    """
    dt = stepping.dt
    alpha = contact_law.local_damping
    every = recorders.every
    max_records = recorders.rows.shape[0]
    n = particles.pos.shape[0]
    n_records = 0
    rebuilds = 0
    build_adjacency(n, pairs, n_pairs, gather)
    moved = K.moved_beyond_skin(particles, neighbours)
    for s in range(stepping.n_steps):
        step = stepping.first_step + s
        # 1. neighbours
        if (stepping.rebuild_first and s == 0) or moved:
            n_pairs = K.rebuild_neighbours(particles, pairs, n_pairs, neighbours)
            if n_pairs < 0:
                return K.Progress(n_pairs, n_cracks, n_records, rebuilds)
            rebuilds += 1
            build_adjacency(n, pairs, n_pairs, gather)
            K.build_wall_lists(particles, walls, neighbours)
        elif s == 0 or K.walls_moved_beyond_skin(walls, neighbours):  # s == 0: walls and radii set between calls
            K.build_wall_lists(particles, walls, neighbours)
        # 2. contact and bond laws
        pair_laws_parallel(dt, particles, pairs, contact_law, bond_law, gather, chunks)
        n_cracks = K.log_breaks(step, n_pairs, particles, pairs, gather, recorders, n_cracks)
        # 3. walls and platens, 4. integration (per particle, after its gather)
        moved = particle_stages_parallel(dt, particles, gather, walls, contact_law, alpha, neighbours.ref_pos,
                                         neighbours.skin, neighbours.wall_near, scratch, chunks)
        wall_reactions(n, walls, scratch, chunks)
        # 5. platen control
        K.move_walls(dt, walls)
        # 6. recorders
        if (step + 1) % every == 0 and n_records < max_records:
            K.record(step, dt, particles, walls, recorders, n_records)
            n_records += 1
    return K.Progress(n_pairs, n_cracks, n_records, rebuilds)
