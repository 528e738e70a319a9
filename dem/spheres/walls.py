"""Stage 3 of the 3-D step: the six rigid axis-aligned planes (platens and side walls), per sphere.

A sphere's wall contacts touch only its own slots of ``Walls``, so spheres can be computed on any number of
threads with the same result; the walls' reactions are summed afterwards in sphere order
(:func:`wall_reactions`). Platen conditions: ``bonded`` (a sphere flagged in ``Walls.bonded`` sticks to the
wall: no slip, tension carried), ``frictional`` (Coulomb, the wall's ``friction``), ``frictionless``
(friction 0). The wall's tangent plane does not turn, so its shear force is not rotated. An inactive wall is
passed over: ``Assembly.remove_wall`` cleared its slots.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .groups import FASTMATH, N_WALLS, WALL_AXIS, WALL_SIGN
from .laws import coulomb


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def wall_range(first, last, dt, spheres, walls):
    """Wall contacts of spheres ``first`` to ``last - 1``: adds their forces (N) and moments (N m) to the
    spheres'.

    Linear springs (the wall's kn, ks) with the overlap r - gap, the shear force incremented by -ks v_t dt
    from the velocity of the sphere's contact point relative to the wall; unbonded contacts slide at
    |F_s| = friction F_n and carry nothing once apart.

    Parameters
    ----------
    first, last : int
        The range of spheres.
    dt : float
        Time step (s).
    spheres : Spheres
        Reads the kinematics and radius; adds to force and moment.
    walls : Walls
        Updates shear and normal_force of these spheres.
    """
    pos = spheres.pos
    vel = spheres.vel
    omega = spheres.omega
    radius = spheres.radius
    force = spheres.force
    moment = spheres.moment
    shear = walls.shear
    for sphere in range(first, last):
        i = np.uint64(sphere)  # unsigned indices: no negative-index wraparound on each access
        for w in range(N_WALLS):
            if not walls.active[w]:
                continue
            a = WALL_AXIS[w]
            sign = WALL_SIGN[w]
            overlap = radius[i] - sign * (pos[i, a] - walls.pos[w])
            bonded = walls.bonded[i, w] != 0
            if not bonded and overlap <= 0.0:
                if walls.normal_force[i, w] != 0.0 or shear[i, w, 0] != 0.0 or shear[i, w, 1] != 0.0 \
                        or shear[i, w, 2] != 0.0:
                    walls.normal_force[i, w] = 0.0
                    shear[i, w, 0] = 0.0
                    shear[i, w, 1] = 0.0
                    shear[i, w, 2] = 0.0
                continue
            lever = radius[i] - overlap
            # the contact point's velocity v + w x (-l n) relative to the wall, its tangential part
            vt0 = vel[i, 0]
            vt1 = vel[i, 1]
            vt2 = vel[i, 2]
            if a == 0:  # n = sign e_x; w x (-l n) = -l sign (0, w_z, -w_y)
                vt1 -= lever * sign * omega[i, 2]
                vt2 += lever * sign * omega[i, 1]
                vt0 = 0.0
            elif a == 1:  # n = sign e_y; w x (-l n) = -l sign (-w_z, 0, w_x)
                vt0 += lever * sign * omega[i, 2]
                vt2 -= lever * sign * omega[i, 0]
                vt1 = 0.0
            else:  # n = sign e_z; w x (-l n) = -l sign (w_y, -w_x, 0)
                vt0 -= lever * sign * omega[i, 1]
                vt1 += lever * sign * omega[i, 0]
                vt2 = 0.0
            k = walls.ks[w] * dt
            fs0 = shear[i, w, 0] - k * vt0
            fs1 = shear[i, w, 1] - k * vt1
            fs2 = shear[i, w, 2] - k * vt2
            fn = walls.kn[w] * overlap
            if not bonded:
                fs0, fs1, fs2 = coulomb(fs0, fs1, fs2, walls.friction[w] * fn)
            shear[i, w, 0] = fs0
            shear[i, w, 1] = fs1
            shear[i, w, 2] = fs2
            walls.normal_force[i, w] = fn
            force[i, 0] += fs0
            force[i, 1] += fs1
            force[i, 2] += fs2
            force[i, a] += sign * fn
            # moment (-l n) x F_s
            if a == 0:
                moment[i, 1] += lever * sign * fs2
                moment[i, 2] -= lever * sign * fs1
            elif a == 1:
                moment[i, 0] -= lever * sign * fs2
                moment[i, 2] += lever * sign * fs0
            else:
                moment[i, 0] += lever * sign * fs1
                moment[i, 1] -= lever * sign * fs0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def wall_reactions(n_spheres, walls):
    """The force (N) on each wall: minus the sum, in sphere order, of its contacts' forces on the spheres.

    One pass over the spheres with the six walls' sums side by side (each wall's sum still runs in sphere
    order), reading the (n, 6) and (n, 6, 3) arrays in their memory order; only the active walls' slots are
    read, and a slot whose forces are all zero adds nothing and is passed over (adding zeros leaves these
    sums' bits alone).

    Parameters
    ----------
    n_spheres : int
        Number of spheres.
    walls : Walls
        Reads normal_force and shear; writes force (6, 3).
    """
    acc = walls.force
    for w in range(N_WALLS):
        acc[w, 0] = 0.0
        acc[w, 1] = 0.0
        acc[w, 2] = 0.0
    nf = walls.normal_force
    shear = walls.shear
    for i in range(n_spheres):
        for w in range(N_WALLS):
            if walls.active[w] and (nf[i, w] != 0.0 or shear[i, w, 0] != 0.0 or shear[i, w, 1] != 0.0
                                    or shear[i, w, 2] != 0.0):
                acc[w, 0] += shear[i, w, 0]
                acc[w, 1] += shear[i, w, 1]
                acc[w, 2] += shear[i, w, 2]
                acc[w, WALL_AXIS[w]] += WALL_SIGN[w] * nf[i, w]
    for w in range(N_WALLS):
        acc[w, 0] = -acc[w, 0]
        acc[w, 1] = -acc[w, 1]
        acc[w, 2] = -acc[w, 2]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def move_walls(dt, walls):
    """Stage 5, platen control: every wall moves at its constant speed ``walls.vel`` (m/s) for ``dt`` (s)."""
    for w in range(N_WALLS):
        walls.pos[w] += walls.vel[w] * dt
