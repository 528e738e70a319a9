"""Stages 2b-4 of the 3-D step per sphere: the gather of the contact forces through the CSR adjacency, the
walls, and the integration with local damping.

Each sphere reads the contact arrays and writes only its own force, moment and kinematics, summing its
pairs in the adjacency's fixed order: no scatter-add, so the serial and the parallel paths give the same
bits (``docs/dem3d.md``, "The step").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .groups import (
    FASTMATH,
    FORCE_X,
    FORCE_Y,
    FORCE_Z,
    LANES,
    MOMENT_I_X,
    MOMENT_I_Y,
    MOMENT_I_Z,
    MOMENT_J_X,
    MOMENT_J_Y,
    MOMENT_J_Z,
    Contacts,
    Neighbours,
    Pairs,
    Spheres,
    Walls,
    block_slot,
)
from .neighbours import moved_in_range
from .walls import wall_range


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def gather_range(first, last, spheres, neighbours, contacts):
    """Force (N) and moment (N m) of spheres ``first`` to ``last - 1``: the sum over their pairs, in
    ascending pair order, of the force on j (or its opposite on i) and the moment about their centre.

    The pair list is sorted by (i, j), so a sphere's pairs as j (through the adjacency) all come before its
    pairs as i (a contiguous range of the list): two loops without a branch, in ascending order.

    Parameters
    ----------
    first, last : int
        The range of spheres.
    spheres : Spheres
        Writes force and moment.
    neighbours : Neighbours
        Reads pair_start and the adjacency (adj_start, adj_pair).
    contacts : Contacts
        Reads forces.
    """
    force = spheres.force
    moment = spheres.moment
    start = neighbours.adj_start
    entry = neighbours.adj_pair
    pair_start = neighbours.pair_start
    out = contacts.forces
    for sphere in range(first, last):
        s = np.uint64(sphere)  # unsigned indices: no negative-index wraparound on each access
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        for e in range(start[sphere], start[sphere + 1]):  # s is j: the force on j
            c = np.uint64(entry[e])
            block, lane = block_slot(c)
            f0 += out[block, lane + np.uint64(FORCE_X * LANES)]
            f1 += out[block, lane + np.uint64(FORCE_Y * LANES)]
            f2 += out[block, lane + np.uint64(FORCE_Z * LANES)]
            m0 += out[block, lane + np.uint64(MOMENT_J_X * LANES)]
            m1 += out[block, lane + np.uint64(MOMENT_J_Y * LANES)]
            m2 += out[block, lane + np.uint64(MOMENT_J_Z * LANES)]
        for c in range(np.uint64(pair_start[sphere]), np.uint64(pair_start[sphere + 1])):  # s is i: its opposite
            block, lane = block_slot(c)
            f0 -= out[block, lane + np.uint64(FORCE_X * LANES)]
            f1 -= out[block, lane + np.uint64(FORCE_Y * LANES)]
            f2 -= out[block, lane + np.uint64(FORCE_Z * LANES)]
            m0 += out[block, lane + np.uint64(MOMENT_I_X * LANES)]
            m1 += out[block, lane + np.uint64(MOMENT_I_Y * LANES)]
            m2 += out[block, lane + np.uint64(MOMENT_I_Z * LANES)]
        force[s, 0] = f0
        force[s, 1] = f1
        force[s, 2] = f2
        moment[s, 0] = m0
        moment[s, 1] = m1
        moment[s, 2] = m2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def damped(f, v, alpha):
    """PFC local damping of one component: f - alpha |f| sign(v).

    Without a branch on the sign of v (a velocity component's sign is a coin toss to the branch predictor):
    f - copysign(alpha |f|, v) is f - alpha |f| or f + alpha |f| exactly, and v = 0 selects f.
    """
    g = f - math.copysign(alpha * abs(f), v)
    return g if v != 0.0 else f


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def integrate_range(first, last, dt, spheres, alpha):
    """Central differences (velocity Verlet) for spheres ``first`` to ``last - 1``, with PFC local damping
    per component of force and moment; spherical inertia, so the spin needs no gyroscopic term.

    A fixed sphere keeps its prescribed velocity and spin and moves with them.

    Parameters
    ----------
    first, last : int
        The range of spheres.
    dt : float
        Time step (s).
    spheres : Spheres
        Updates pos (m), vel (m/s) and omega (rad/s) from force and moment.
    alpha : float
        Local damping coefficient (1).
    """
    pos = spheres.pos
    vel = spheres.vel
    omega = spheres.omega
    for sphere in range(first, last):
        i = np.uint64(sphere)  # unsigned indices: no negative-index wraparound on each access
        if not spheres.fixed[i]:
            step_v = dt / spheres.mass[i]
            step_w = dt / spheres.inertia[i]
            for k in range(3):
                vel[i, k] += damped(spheres.force[i, k], vel[i, k], alpha) * step_v
                omega[i, k] += damped(spheres.moment[i, k], omega[i, k], alpha) * step_w
        for k in range(3):
            pos[i, k] += vel[i, k] * dt


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def sphere_range(first, last, dt, spheres, neighbours, contacts, walls, alpha):
    """Spheres ``first`` to ``last - 1`` through the per-sphere stages in order: gather, walls, integration; then
    the next step's skin test on them (:func:`dem.spheres.neighbours.moved_in_range`, on the positions the next
    step starts from), whose result it returns."""
    gather_range(first, last, spheres, neighbours, contacts)
    wall_range(first, last, dt, spheres, walls, neighbours)
    integrate_range(first, last, dt, spheres, alpha)
    return moved_in_range(first, last, spheres, neighbours)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, parallel=True)
def sphere_stages_parallel(dt, spheres, neighbours, contacts, walls, alpha, chunks):
    """:func:`sphere_range` over all spheres, split into ``chunks`` ranges computed on numba's threads; returns
    whether a sphere moved beyond the skin (the ranges' flags, ``Neighbours.moved``).

    A parallel loop takes arrays and numbers, not groups: the groups are taken apart before it and put
    together again (no copy) inside it.
    """
    n = spheres.pos.shape[0]
    s0, s1, s2, s3, s4, s5, s6, s7, s8 = spheres
    (skin, ref_pos, cell_head, cell_next, cand_i, cand_j, merged, pair_start, adj_start, adj_pair, wall_spheres,
     wall_count, wall_ref, moved) = neighbours
    m0, m1, m2, m3, m4, m5, m6, m7, m8 = merged
    c0, c1, c2 = contacts
    w0, w1, w2, w3, w4, w5, w6, w7, w8, w9 = walls
    for k in prange(chunks):
        moved[k] = sphere_range(k * n // chunks, (k + 1) * n // chunks, dt,
                                Spheres(s0, s1, s2, s3, s4, s5, s6, s7, s8),
                                Neighbours(skin, ref_pos, cell_head, cell_next, cand_i, cand_j,
                                           Pairs(m0, m1, m2, m3, m4, m5, m6, m7, m8), pair_start, adj_start, adj_pair,
                                           wall_spheres, wall_count, wall_ref, moved),
                                Contacts(c0, c1, c2), Walls(w0, w1, w2, w3, w4, w5, w6, w7, w8, w9), alpha)
    any_moved = False
    for k in range(chunks):
        any_moved = any_moved or moved[k] != 0
    return any_moved
