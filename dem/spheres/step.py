"""The explicit 3-D step: :func:`run_steps` advances the groups of ``dem.spheres.groups`` in the ordered
pipeline neighbours -> contact and bond laws -> walls and platens -> integration -> platen control ->
recorders, serial or on numba's threads with the same bits."""

from __future__ import annotations

from numba import njit

from .groups import (
    BOTTOM,
    REC_BOTTOM,
    REC_FBOTTOM,
    REC_FTOP,
    REC_SHEAR,
    REC_STEP,
    REC_TENSILE,
    REC_TIME,
    REC_TOP,
    TOP,
    Progress,
)
from .laws import contact_laws_parallel, contact_range, log_cracks
from .motion import sphere_range, sphere_stages_parallel
from .neighbours import moved_beyond_skin, rebuild_neighbours
from .walls import build_wall_lists, move_walls, wall_reactions, walls_moved_beyond_skin


@njit(cache=True, error_model="numpy")
def record(step, dt, walls, recorders, row):
    """Stage 6: recorder row ``row`` of the REC_* columns after step ``step``: step + 1, time (s), platen
    positions (m), the platens' z reactions (N), tensile and shear breaks so far."""
    r = recorders.rows[row]
    r[REC_STEP] = step + 1
    r[REC_TIME] = (step + 1) * dt
    r[REC_BOTTOM] = walls.pos[BOTTOM]
    r[REC_TOP] = walls.pos[TOP]
    r[REC_FBOTTOM] = walls.force[BOTTOM, 2]
    r[REC_FTOP] = walls.force[TOP, 2]
    r[REC_TENSILE] = recorders.broken[0]
    r[REC_SHEAR] = recorders.broken[1]


@njit(cache=True, error_model="numpy")
def run_steps(stepping, spheres, pairs, n_pairs, neighbours, contacts, walls, law, bond, recorders, n_cracks,
              chunks):
    """Advance ``stepping.n_steps`` explicit steps in a fixed order (bit-reproducible, serial or parallel).

    Nothing is allocated: every array is one of the groups', updated in place. Per step: (1) the pair list
    rebuilt if a sphere moved more than skin / 2, and with it the walls' lists, which are also rebuilt at the
    first step and when a wall moved more than skin / 2; (2) the laws of every pair into ``contacts``, then the
    breaks logged in pair order; (3-4) per sphere: the gather through the adjacency, the walls, the
    integration, and the next step's skin test on the new positions (so that on threads it is split between
    them; before the first step it is made here); the walls' reactions; (5) the walls moved; (6) a recorder row
    every ``recorders.every`` steps.

    Parameters
    ----------
    stepping : Stepping
        dt (s), first step number, number of steps, rebuild first, parallel.
    spheres : Spheres
    pairs : Pairs
    n_pairs : int
        Pairs in the list before the steps.
    neighbours : Neighbours
    contacts : Contacts
    walls : Walls
    law : Law
    bond : Bond
    recorders : Recorders
    n_cracks : int
        Breaks logged before the steps.
    chunks : int
        Ranges of the parallel path (``groups.CHUNKS``); the result does not depend on it.

    Returns
    -------
    Progress
        n_pairs, n_cracks, n_records, rebuilds; on a pair-list overflow or a diverged position it returns at
        once with n_pairs = OVERFLOW or DIVERGED.
    """
    dt = stepping.dt
    alpha = law.local_damping
    n = spheres.pos.shape[0]
    every = recorders.every
    max_records = recorders.rows.shape[0]
    n_records = 0
    rebuilds = 0
    moved = moved_beyond_skin(spheres, neighbours)  # then made by the per-sphere stages, after the integration
    for s in range(stepping.n_steps):
        step = stepping.first_step + s
        # 1. neighbours
        if (stepping.rebuild_first and s == 0) or moved:
            n_pairs = rebuild_neighbours(spheres, pairs, n_pairs, neighbours)
            if n_pairs < 0:
                return Progress(n_pairs, n_cracks, n_records, rebuilds)
            rebuilds += 1
            build_wall_lists(spheres, walls, neighbours)
        elif s == 0 or walls_moved_beyond_skin(walls, neighbours):  # s == 0: walls set between the calls
            build_wall_lists(spheres, walls, neighbours)
        # 2. contact and bond laws
        if stepping.parallel:
            contact_laws_parallel(n_pairs, dt, spheres, pairs, contacts, law, bond, chunks)
        else:
            contact_range(0, n_pairs, dt, spheres, pairs, contacts, law, bond, contacts.lanes[0])
        n_cracks = log_cracks(step, n_pairs, spheres, pairs, contacts, recorders, n_cracks)
        # 3. walls and platens, 4. integration (per sphere, after its gather)
        if stepping.parallel:
            moved = sphere_stages_parallel(dt, spheres, neighbours, contacts, walls, alpha, chunks)
        else:
            moved = sphere_range(0, n, dt, spheres, neighbours, contacts, walls, alpha)
        wall_reactions(walls, neighbours)
        # 5. platen control
        move_walls(dt, walls)
        # 6. recorders
        if (step + 1) % every == 0 and n_records < max_records:
            record(step, dt, walls, recorders, n_records)
            n_records += 1
    return Progress(n_pairs, n_cracks, n_records, rebuilds)
