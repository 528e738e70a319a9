"""Stage 3 of the 3-D step: the six rigid axis-aligned planes (platens and side walls), per sphere.

A sphere's wall contacts touch only its own slots of ``Walls``, so spheres can be computed on any number of
threads with the same result; the walls' reactions are summed afterwards in sphere order
(:func:`wall_reactions`). Each wall visits only the spheres of its list (:func:`build_wall_lists`, a Verlet
list per wall: the spheres within reach of it, and those bonded to it); a sphere off the list has no contact
with the wall and its slots are zero, so the lists change no bit of the result, only the work. Platen
conditions: ``bonded`` (a sphere flagged in ``Walls.bonded`` sticks to the wall: no slip, tension carried),
``frictional`` (Coulomb, the wall's ``friction``), ``frictionless`` (friction 0). The wall's tangent plane
does not turn, so its shear force is not rotated. An inactive wall is passed over: ``Assembly.remove_wall``
cleared its slots.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .groups import FASTMATH, N_WALLS, WALL_AXIS, WALL_SIGN
from .laws import coulomb

WALL_REACH = 1.5
"""A wall's list holds the spheres whose gap to it is below WALL_REACH skins (or that are bonded to it). The list
is rebuilt with the pair list (until then a sphere moves by up to a skin from where it was at the walls' build:
skin / 2 on either side of the pair list's reference) and when a wall has moved by skin / 2, so no sphere off
the list can reach its wall before the next build."""


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def build_wall_lists(spheres, walls, neighbours):
    """Each active wall's list of the spheres that may touch it before the next build, ascending.

    A sphere is listed when its gap to the wall is below ``WALL_REACH`` skins or it is bonded to the wall; an
    unlisted sphere whose slots still hold a force (it cannot have touched the wall in the last step, but the
    slots are cleared all the same) is cleared, so that every unlisted slot is zero.

    Parameters
    ----------
    spheres : Spheres
        Reads pos and radius (m).
    walls : Walls
        Reads pos, active, bonded; clears the slots of unlisted spheres.
    neighbours : Neighbours
        Reads skin (m); writes wall_spheres, wall_count and wall_ref (m).
    """
    pos = spheres.pos
    radius = spheres.radius
    reach = WALL_REACH * neighbours.skin
    for w in range(N_WALLS):
        count = 0
        neighbours.wall_ref[w] = walls.pos[w]
        if walls.active[w]:
            a = WALL_AXIS[w]
            sign = WALL_SIGN[w]
            for i in range(pos.shape[0]):
                gap = sign * (pos[i, a] - walls.pos[w]) - radius[i]
                if gap < reach or walls.bonded[i, w] != 0:
                    neighbours.wall_spheres[w, count] = i
                    count += 1
                elif walls.normal_force[i, w] != 0.0:
                    walls.normal_force[i, w] = 0.0
                    walls.shear[i, w, 0] = 0.0
                    walls.shear[i, w, 1] = 0.0
                    walls.shear[i, w, 2] = 0.0
        neighbours.wall_count[w] = count


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def walls_moved_beyond_skin(walls, neighbours):
    """The test: has an active wall moved more than skin / 2 since its list was built (or is its position not a
    number)?"""
    half_skin = 0.5 * neighbours.skin
    for w in range(N_WALLS):
        if walls.active[w] and not abs(walls.pos[w] - neighbours.wall_ref[w]) <= half_skin:
            return True
    return False


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def wall_range(first, last, dt, spheres, walls, neighbours):
    """Wall contacts of spheres ``first`` to ``last - 1`` on the walls' lists: adds their forces (N) and moments
    (N m) to the spheres', wall by wall (so each sphere's sum runs in wall order).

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
    neighbours : Neighbours
        Reads the walls' lists (wall_spheres, wall_count).
    """
    pos = spheres.pos
    vel = spheres.vel
    omega = spheres.omega
    radius = spheres.radius
    force = spheres.force
    moment = spheres.moment
    shear = walls.shear
    for w in range(N_WALLS):
        if not walls.active[w]:
            continue
        a = WALL_AXIS[w]
        sign = WALL_SIGN[w]
        listed = neighbours.wall_spheres[w, : neighbours.wall_count[w]]
        for e in range(np.searchsorted(listed, first), np.searchsorted(listed, last)):
            i = np.uint64(listed[e])  # unsigned indices: no negative-index wraparound on each access
            overlap = radius[i] - sign * (pos[i, a] - walls.pos[w])
            bonded = walls.bonded[i, w] != 0
            if not bonded and overlap <= 0.0:
                if walls.normal_force[i, w] != 0.0:  # touched last step; unbonded, F_n = 0 gives F_s = 0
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
def wall_reactions(walls, neighbours):
    """The force (N) on each wall: minus the sum, in sphere order, of its contacts' forces on the spheres.

    Each active wall sums the spheres of its list (the others' slots are zero); a slot whose forces are all
    zero adds nothing and is passed over (adding zeros leaves these sums' bits alone): an unbonded contact
    without normal force has no shear either (|F_s| <= friction F_n).

    Parameters
    ----------
    walls : Walls
        Reads normal_force, shear and bonded; writes force (6, 3).
    neighbours : Neighbours
        Reads the walls' lists (wall_spheres, wall_count).
    """
    acc = walls.force
    nf = walls.normal_force
    shear = walls.shear
    for w in range(N_WALLS):
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        if walls.active[w]:
            for e in range(neighbours.wall_count[w]):
                i = np.uint64(neighbours.wall_spheres[w, e])
                if nf[i, w] != 0.0 or walls.bonded[i, w] != 0 and (
                        shear[i, w, 0] != 0.0 or shear[i, w, 1] != 0.0 or shear[i, w, 2] != 0.0):
                    f0 += shear[i, w, 0]
                    f1 += shear[i, w, 1]
                    f2 += shear[i, w, 2]
                    if WALL_AXIS[w] == 0:
                        f0 += WALL_SIGN[w] * nf[i, w]
                    elif WALL_AXIS[w] == 1:
                        f1 += WALL_SIGN[w] * nf[i, w]
                    else:
                        f2 += WALL_SIGN[w] * nf[i, w]
        acc[w, 0] = -f0
        acc[w, 1] = -f1
        acc[w, 2] = -f2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def move_walls(dt, walls):
    """Stage 5, platen control: every wall moves at its constant speed ``walls.vel`` (m/s) for ``dt`` (s)."""
    for w in range(N_WALLS):
        walls.pos[w] += walls.vel[w] * dt
