"""numba kernels of the 2-D bonded-particle model (Cundall & Strack 1979; Potyondy & Cundall 2004).

:func:`run_steps` advances a specimen, held in the groups defined here
(``Particles``, ``Pairs``, ``Neighbours``, ``Walls``, ``ContactLaw``,
``BondLaw``, ``Recorders``, ``Gather``), by explicit steps: neighbours -> contact and
bond laws -> walls and platens -> integration -> platen control ->
recorders. Sign conventions and the step are set out in ``docs/dem.md``.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

# pair states
UNBONDED, BONDED = 0, 1
# crack modes
TENSILE, SHEAR = 1, 2
# walls: bottom, top, left, right; inward normals
BOTTOM, TOP, LEFT, RIGHT = 0, 1, 2, 3
WALL_NORMALS = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]])
# record columns
REC_STEP, REC_TIME, REC_BOTTOM, REC_TOP, REC_FBOTTOM, REC_FTOP, REC_WIDTH, REC_TENSILE, REC_SHEAR = range(9)
N_REC = 9

# ---------------------------------------------------------------------- the groups the step reads and writes
# Plain namedtuples of arrays and numbers (numba compiles them); fields are named, so a swapped pair of
# arrays is a typing error, not a silent one. Arrays are shared with the caller and updated in place.

Stepping = namedtuple("Stepping", ["dt", "first_step", "n_steps", "rebuild_first"])
"""dt (s); number of the first step; steps to take; rebuild the neighbour list before the first one (bool)."""

Particles = namedtuple("Particles", ["pos", "vel", "omega", "radius", "mass", "inertia", "fixed", "force",
                                     "moment", "strength"])
"""Per disk: pos (n, 2) m, vel (n, 2) m/s, omega (n,) rad/s, radius m, mass kg, inertia kg m^2, fixed (bool:
held still), force (n, 2) N and moment N m (accumulated each step), strength (bond-strength multiplier, 1)."""

Pairs = namedtuple("Pairs", ["i", "j", "state", "shear", "normal", "pb"])
"""Per pair of the list, i < j (capacity-sized; the first n_pairs are used): state UNBONDED / BONDED (int8),
shear N (shear force on j along t, kept across steps), normal N (normal force of the last step, compression
positive), pb (capacity, 3) parallel-bond normal force N, shear force N, moment N m."""

Neighbours = namedtuple("Neighbours", ["skin", "ref_pos", "cell_head", "cell_next", "cand_i", "cand_j",
                                       "merged", "wall_near", "wall_ref"])
"""The Verlet list's bookkeeping: skin m; ref_pos (n, 2) m, the positions at the last build; the cell grid
(cell_head, cell_next); the candidate pairs (cand_i, cand_j); merged, a ``Pairs`` of scratch the merge
writes before copying back (its ``normal`` is not used: the laws rewrite it every step); the walls' lists
(:func:`build_wall_lists`): wall_near (n, 4) int8, 1 where the particle may touch the wall before the next
build, and wall_ref (4,) m, the walls' positions at that build."""

Walls = namedtuple("Walls", ["pos", "vel", "active", "shear", "bonded", "normal_force", "force"])
"""Bottom, top, left, right: pos (4,) m (y, y, x, x), vel (4,) m/s (rate of pos), active (bool); per particle
and wall (n, 4): shear N, bonded (int8: stuck to a platen), normal_force N; force (4, 2) N, the reaction on
each wall."""

ContactLaw = namedtuple("ContactLaw", ["kn", "ks", "friction", "local_damping", "viscous_damping", "wall_kn",
                                       "wall_ks", "platen_friction"])
"""kn, ks N/m (per-metre values times the thickness); friction (Coulomb coefficient, 1); local_damping
(PFC alpha, 1); viscous_damping (critical-damping ratio of the dashpots, 1); wall_kn, wall_ks N/m;
platen_friction (Coulomb coefficient on the platens, 1; side walls are frictionless)."""

BondLaw = namedtuple("BondLaw", ["model", "normal_strength", "shear_strength", "pb_radius_multiplier", "pb_kn",
                                 "pb_ks", "pb_tensile", "pb_shear", "thickness"])
"""model 0 contact bond, 1 parallel bond; contact bond: normal_strength, shear_strength N; parallel bond:
pb_radius_multiplier (1), pb_kn, pb_ks Pa/m, pb_tensile, pb_shear Pa; thickness m."""

Recorders = namedtuple("Recorders", ["every", "band", "rows", "cracks", "broken"])
"""every: steps between rows; band (2,) m, the y range of the lateral-width measure; rows (k, N_REC), the
REC_* columns; cracks (capacity, 5): step, x m, y m, mode, normal angle rad per bond break; broken (2,)
int64, tensile and shear breaks so far."""

Gather = namedtuple("Gather", ["adj_start", "adj_pair", "pair_start", "force", "moment_i", "moment_j",
                               "normal_dir", "broke"])
"""What stage 2 writes per pair (:func:`pair_range`) and the sums read: force (cap, 2) N, the force on j;
moment_i, moment_j (cap,) N m; normal_dir (cap, 2), the unit normal; broke (cap,) int8, 0 or the mode of a bond
that broke in this step. The parallel path's per-particle gather also reads the CSR adjacency of the pair list
(sorted by (i, j)): particle k's pairs as j are adj_pair[adj_start[k]:adj_start[k + 1]], ascending, and its
pairs as i the contiguous range pair_start[k]:pair_start[k + 1] of the list (adj_start, pair_start (n + 1,),
adj_pair (cap,))."""


def make_gather(n: int, capacity: int) -> Gather:
    """Empty ``Gather`` arrays for ``n`` particles and a pair list of ``capacity`` entries."""
    return Gather(adj_start=np.zeros(n + 1, np.int64), adj_pair=np.zeros(capacity, np.int64),
                  pair_start=np.zeros(n + 1, np.int64), force=np.zeros((capacity, 2)), moment_i=np.zeros(capacity),
                  moment_j=np.zeros(capacity), normal_dir=np.zeros((capacity, 2)), broke=np.zeros(capacity, np.int8))


Progress = namedtuple("Progress", ["n_pairs", "n_cracks", "n_records", "rebuilds"])
"""What :func:`run_steps` returns: pair and crack counts after the steps, rows written, list rebuilds
(n_pairs negative: the pair list overflowed)."""

OVERFLOW = -2
DIVERGED = -3
POSITION_LIMIT = 1e150
"""Largest coordinate (m) the neighbour search takes: beyond it (or NaN) the state has diverged."""


# ---------------------------------------------------------------------- 1. neighbours
@njit(cache=True, error_model="numpy", fastmath=True)
def build_pairs(particles, neighbours):
    """Candidate pairs i < j with centre distance < ri + rj + skin, sorted by (i, j).

    Cell list with cell size 2 r_max + skin over the particles' bounding box,
    coarsened if that needs more cells than ``cell_head`` holds.

    Parameters
    ----------
    particles : Particles
        Reads pos (m) and radius (m).
    neighbours : Neighbours
        Uses skin (m) and the cell grid; writes the candidates to cand_i, cand_j.

    Returns
    -------
    int
        Number of candidates, OVERFLOW if they do not fit in cand_i, or DIVERGED if a position is not
        finite or beyond ``POSITION_LIMIT``.
    """
    pos = particles.pos
    radius = particles.radius
    skin = neighbours.skin
    cell_head = neighbours.cell_head
    cell_next = neighbours.cell_next
    out_i = neighbours.cand_i
    out_j = neighbours.cand_j
    n = pos.shape[0]
    if not positions_usable(pos):
        return DIVERGED
    rmax = 0.0
    xmin, ymin, xmax, ymax = pos[0, 0], pos[0, 1], pos[0, 0], pos[0, 1]
    for i in range(n):
        rmax = max(rmax, radius[i])
        xmin = min(xmin, pos[i, 0])
        xmax = max(xmax, pos[i, 0])
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    size = 2.0 * rmax + skin
    # cell counts in floating point until they fit, so that no extent overflows an integer
    fx = np.floor((xmax - xmin) / size) + 1.0
    fy = np.floor((ymax - ymin) / size) + 1.0
    while fx * fy > cell_head.shape[0]:  # scattered debris: coarser cells rather than a bigger grid
        size *= 1.5
        fx = np.floor((xmax - xmin) / size) + 1.0
        fy = np.floor((ymax - ymin) / size) + 1.0
    nx = int(fx)
    ny = int(fy)
    for c in range(nx * ny):
        cell_head[c] = -1
    # insert in reverse so that each cell's chain runs in ascending particle order
    for i in range(n - 1, -1, -1):
        cx = _cell(pos[i, 0] - xmin, size, nx)
        cy = _cell(pos[i, 1] - ymin, size, ny)
        c = cy * nx + cx
        cell_next[i] = cell_head[c]
        cell_head[c] = i
    count = 0
    capacity = out_i.shape[0]
    for i in range(n):
        cx = _cell(pos[i, 0] - xmin, size, nx)
        cy = _cell(pos[i, 1] - ymin, size, ny)
        start = count
        for dy in range(-1, 2):
            yy = cy + dy
            if yy < 0 or yy >= ny:
                continue
            for dx in range(-1, 2):
                xx = cx + dx
                if xx < 0 or xx >= nx:
                    continue
                j = cell_head[yy * nx + xx]
                while j != -1:
                    if j > i:
                        ddx = pos[j, 0] - pos[i, 0]
                        ddy = pos[j, 1] - pos[i, 1]
                        reach = radius[i] + radius[j] + skin
                        if ddx * ddx + ddy * ddy < reach * reach:
                            if count >= capacity:
                                return OVERFLOW
                            out_i[count] = i
                            out_j[count] = j
                            count += 1
                    j = cell_next[j]
        # insertion sort of this particle's partners: canonical (i, j) order
        for a in range(start + 1, count):
            v = out_j[a]
            b = a - 1
            while b >= start and out_j[b] > v:
                out_j[b + 1] = out_j[b]
                b -= 1
            out_j[b + 1] = v
    return count


@njit(cache=True, error_model="numpy", fastmath=True)
def _cell(offset, size, count):
    """The cell (0 to count - 1) of a coordinate ``offset`` (m) above the grid's origin, cells ``size`` (m) wide."""
    return min(max(int(offset / size), 0), count - 1)


@njit(cache=True, error_model="numpy")
def positions_usable(pos):
    """Whether every coordinate is finite and within ``POSITION_LIMIT`` (compiled without fastmath, so that a
    NaN is seen).

    Parameters
    ----------
    pos : ndarray, shape (n, 2)
        Centres (m).

    Returns
    -------
    bool
    """
    for i in range(pos.shape[0]):
        for k in range(2):
            if not abs(pos[i, k]) <= POSITION_LIMIT:
                return False
    return True


@njit(cache=True, error_model="numpy", fastmath=True)
def merge_pairs(pairs, n_old, neighbours, n_new):
    """Merge the candidates with the pair list, keeping the old pairs' state.

    Old bonded pairs are always kept, even if they left the candidate range;
    a new pair starts unbonded with zero forces.

    Parameters
    ----------
    pairs : Pairs
        The list (its first ``n_old`` entries), rewritten in place.
    n_old : int
        Pairs in the list before the merge.
    neighbours : Neighbours
        Reads the first ``n_new`` candidates (cand_i, cand_j); ``merged`` is the scratch list.
    n_new : int
        Number of candidates.

    Returns
    -------
    int
        The new pair count, or OVERFLOW if it exceeds the capacity.
    """
    ci = neighbours.cand_i
    cj = neighbours.cand_j
    merged = neighbours.merged
    pi = pairs.i
    pj = pairs.j
    state = pairs.state
    ti = merged.i
    tj = merged.j
    tstate = merged.state
    tshear = merged.shear
    tpb = merged.pb
    a = 0
    b = 0
    count = 0
    capacity = ti.shape[0]
    npart = 1 << 31
    while a < n_old or b < n_new:
        key_old = pi[a] * npart + pj[a] if a < n_old else -1
        key_new = ci[b] * npart + cj[b] if b < n_new else -1
        if count >= capacity:
            return OVERFLOW
        if b < n_new and (a >= n_old or key_new < key_old):
            ti[count] = ci[b]
            tj[count] = cj[b]
            tstate[count] = UNBONDED
            tshear[count] = 0.0
            for k in range(3):
                tpb[count, k] = 0.0
            b += 1
            count += 1
        elif a < n_old and (b >= n_new or key_old < key_new):
            if state[a] == BONDED:  # a bonded pair outside the candidate range stays
                _copy_pair(a, count, pairs, merged)
                count += 1
            a += 1
        else:  # same pair: carry its state over
            _copy_pair(a, count, pairs, merged)
            a += 1
            b += 1
            count += 1
    for c in range(count):
        _copy_pair(c, c, merged, pairs)
    return count


@njit(cache=True, error_model="numpy", fastmath=True)
def _copy_pair(src, dst, source, target):
    """Copy pair ``src`` of ``source`` to slot ``dst`` of ``target`` (both Pairs; ``normal`` is not carried)."""
    target.i[dst] = source.i[src]
    target.j[dst] = source.j[src]
    target.state[dst] = source.state[src]
    target.shear[dst] = source.shear[src]
    for k in range(3):
        target.pb[dst, k] = source.pb[src, k]


@njit(cache=True, error_model="numpy", fastmath=True)
def moved_beyond_skin(particles, neighbours):
    """Stage 1, the test: has a particle moved more than skin / 2 since the last build?

    Parameters
    ----------
    particles : Particles
        Reads pos (m).
    neighbours : Neighbours
        Reads skin and ref_pos (m).

    Returns
    -------
    bool
    """
    pos = particles.pos
    return moved_in_range(0, pos.shape[0], pos, neighbours.ref_pos, neighbours.skin)


@njit(cache=True, error_model="numpy", fastmath=True)
def moved_in_range(first, last, pos, ref_pos, skin):
    """:func:`moved_beyond_skin` for particles ``first`` to ``last - 1`` only (pos, ref_pos (n, 2) m, skin m)."""
    half_skin2 = 0.25 * skin * skin
    for i in range(first, last):
        ddx = pos[i, 0] - ref_pos[i, 0]
        ddy = pos[i, 1] - ref_pos[i, 1]
        if ddx * ddx + ddy * ddy > half_skin2:
            return True
    return False


@njit(cache=True, error_model="numpy", fastmath=True)
def rebuild_neighbours(particles, pairs, n_pairs, neighbours):
    """Stage 1, the rebuild: new candidates merged into the pair list, ref_pos reset.

    Parameters
    ----------
    particles : Particles
        Reads pos and radius (m).
    pairs : Pairs
        The list, merged in place.
    n_pairs : int
        Pairs in the list.
    neighbours : Neighbours
        The Verlet bookkeeping; ref_pos (m) becomes the current positions.

    Returns
    -------
    int
        The new pair count, OVERFLOW if the candidates or the list overflowed, or DIVERGED (``build_pairs``).
    """
    m = build_pairs(particles, neighbours)
    if m < 0:
        return m
    n_pairs = merge_pairs(pairs, n_pairs, neighbours, m)
    if n_pairs < 0:
        return n_pairs
    pos = particles.pos
    ref_pos = neighbours.ref_pos
    for i in range(pos.shape[0]):
        ref_pos[i, 0] = pos[i, 0]
        ref_pos[i, 1] = pos[i, 1]
    return n_pairs


WALL_REACH = 1.5
"""A wall's list holds the particles whose gap to it is below WALL_REACH skins (or that are bonded to it). It is
rebuilt with the pair list (until then a particle moves by up to a skin from where it was at the walls' build:
skin / 2 on either side of the pair list's reference) and when a wall has moved by skin / 2, so no particle off
the list can reach its wall before the next build (as the 3-D walls', ``dem.spheres.walls``)."""


@njit(cache=True, error_model="numpy", fastmath=True)
def build_wall_lists(particles, walls, neighbours):
    """Stage 1 for the walls: which particles each active wall may touch before the next build
    (``neighbours.wall_near``), the walls' positions kept (``wall_ref``, m).

    A particle is listed when its gap to the wall is below ``WALL_REACH`` skins or it is bonded to the wall. The
    slots of an unlisted particle are cleared (it is apart from the wall and unbonded, so the wall law would
    give it zero), so that the stages that pass over unlisted particles leave every slot as the wall law
    would (``docs/dem.md``, "The step")."""
    pos = particles.pos
    radius = particles.radius
    near = neighbours.wall_near
    reach = WALL_REACH * neighbours.skin
    wall_pos = walls.pos
    for w in range(4):
        neighbours.wall_ref[w] = wall_pos[w]
        for i in range(pos.shape[0]):
            if not walls.active[w]:
                near[i, w] = 0
                continue
            if w == BOTTOM:  # wall_law's gap, written out as there (a shared helper moves its fastmath bits)
                gap = pos[i, 1] - wall_pos[w]
            elif w == TOP:
                gap = wall_pos[w] - pos[i, 1]
            elif w == LEFT:
                gap = pos[i, 0] - wall_pos[w]
            else:
                gap = wall_pos[w] - pos[i, 0]
            if gap - radius[i] < reach or walls.bonded[i, w] != 0:
                near[i, w] = 1
            else:
                near[i, w] = 0
                walls.shear[i, w] = 0.0
                walls.normal_force[i, w] = 0.0


@njit(cache=True, error_model="numpy", fastmath=False)
def walls_moved_beyond_skin(walls, neighbours):
    """Stage 1 for the walls, the test: has an active wall moved more than skin / 2 since its list was built (or
    is its position not a number: compiled without fastmath, which would let the compiler assume none is)?"""
    half_skin = 0.5 * neighbours.skin
    for w in range(4):
        if walls.active[w] and not abs(walls.pos[w] - neighbours.wall_ref[w]) <= half_skin:
            return True
    return False


# ---------------------------------------------------------------------- 2. contact and bond laws
@njit(cache=True, error_model="numpy", fastmath=True)
def pair_range(first, last, dt, particles, pairs, law, bond, gather):
    """Stage 2 for pairs ``first`` to ``last - 1``: their contact and bond laws, each pair's force into its own
    ``gather`` slots (so that ranges can run on any thread), its state, shear, normal and pb updated.

    A bond's strengths are the configured ones times min(strength[i], strength[j]) (1 without scatter). The
    serial path runs one range over all pairs, the parallel path (``dem.kernels_parallel``) many: the same
    code, the same bits. The arrays are taken out of their groups once, before the loop: reading them out of
    a group, or passing them to a function, per pair made the step 9 x slower (measured, ``docs/dem.md``,
    "Threads"; numba's reference counting per array and call is the likely cost).

    Parameters
    ----------
    first, last : int
        The range of pairs.
    dt : float
        Time step (s).
    particles : Particles
        Reads the kinematics, radius, mass and strength.
    pairs : Pairs
        Updates state, shear, normal and pb.
    law : ContactLaw
        Stiffnesses (N/m), friction and damping.
    bond : BondLaw
        Bond model, strengths and parallel-bond stiffnesses.
    gather : Gather
        Writes per pair: force (N, on j; i takes its opposite), moment_i and moment_j (N m), normal_dir (the
        unit normal from i to j) and broke (0, or TENSILE / SHEAR for a bond that broke in this step). A pair
        apart carries nothing: zeros.
    """
    pos = particles.pos
    vel = particles.vel
    omega = particles.omega
    radius = particles.radius
    mass = particles.mass
    strength = particles.strength
    pi = pairs.i
    pj = pairs.j
    state = pairs.state
    shear = pairs.shear
    normal = pairs.normal
    pb = pairs.pb
    out_force = gather.force
    out_mi = gather.moment_i
    out_mj = gather.moment_j
    out_normal = gather.normal_dir
    broke = gather.broke
    kn = law.kn
    ks = law.ks
    mu = law.friction
    beta = law.viscous_damping
    parallel_bond = bond.model == 1
    for pair in range(first, last):
        c = np.uint64(pair)  # unsigned indices: numba adds no negative-index wraparound to each access
        i = np.uint64(pi[c])
        j = np.uint64(pj[c])
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        d = np.sqrt(dx * dx + dy * dy)
        overlap = radius[i] + radius[j] - d
        bonded = state[c] == BONDED
        if not bonded and overlap <= 0.0:
            shear[c] = 0.0
            normal[c] = 0.0
            out_force[c, 0] = 0.0
            out_force[c, 1] = 0.0
            out_mi[c] = 0.0
            out_mj[c] = 0.0
            out_normal[c, 0] = 0.0
            out_normal[c, 1] = 0.0
            broke[c] = 0
            continue
        nx = dx / d
        ny = dy / d
        tx = -ny
        ty = nx
        ri = radius[i] - 0.5 * overlap
        rj = radius[j] - 0.5 * overlap
        vrx = vel[j, 0] - omega[j] * rj * tx - vel[i, 0] - omega[i] * ri * tx
        vry = vel[j, 1] - omega[j] * rj * ty - vel[i, 1] - omega[i] * ri * ty
        vn = vrx * nx + vry * ny
        vt = vrx * tx + vry * ty
        fs = shear[c] - ks * vt * dt
        fn = kn * overlap
        m_pb = 0.0
        mode = 0
        if bonded and parallel_bond:  # parallel bond: beam in parallel with the linear contact
            rb = bond.pb_radius_multiplier * min(radius[i], radius[j])
            area = 2.0 * rb * bond.thickness
            inertia = 2.0 / 3.0 * rb * rb * rb * bond.thickness
            pb[c, 0] -= bond.pb_kn * area * vn * dt
            pb[c, 1] -= bond.pb_ks * area * vt * dt
            pb[c, 2] -= bond.pb_kn * inertia * (omega[j] - omega[i]) * dt
            sigma = -pb[c, 0] / area + abs(pb[c, 2]) * rb / inertia
            tau = abs(pb[c, 1]) / area
            scale = min(strength[i], strength[j])
            if sigma >= bond.pb_tensile * scale:
                mode = TENSILE
            elif tau >= bond.pb_shear * scale:
                mode = SHEAR
            if mode != 0:
                state[c] = UNBONDED
                bonded = False
                pb[c, 0] = 0.0
                pb[c, 1] = 0.0
                pb[c, 2] = 0.0
            # the linear contact part follows the unbonded rules
            if overlap <= 0.0:
                fn = 0.0
                fs = 0.0
            elif abs(fs) > mu * fn:
                fs = mu * fn if fs > 0.0 else -mu * fn
            if state[c] == BONDED:
                fn_total = fn + pb[c, 0]
                fs_total = fs + pb[c, 1]
                m_pb = pb[c, 2]
            else:
                fn_total = fn
                fs_total = fs
        else:
            if bonded:  # contact bond: tension and shear up to the strengths, no slip
                scale = min(strength[i], strength[j])
                if -fn > bond.normal_strength * scale:
                    mode = TENSILE
                elif abs(fs) > bond.shear_strength * scale:
                    mode = SHEAR
                if mode != 0:
                    state[c] = UNBONDED
                    bonded = False
            if not bonded:
                if overlap <= 0.0:
                    fn = 0.0
                    fs = 0.0
                elif abs(fs) > mu * fn:
                    fs = mu * fn if fs > 0.0 else -mu * fn
            fn_total = fn
            fs_total = fs
        shear[c] = fs
        if beta > 0.0:  # viscous dashpots (critical-damping ratio beta)
            meff = mass[i] * mass[j] / (mass[i] + mass[j])
            fn_total -= 2.0 * beta * np.sqrt(meff * kn) * vn
            fs_total -= 2.0 * beta * np.sqrt(meff * ks) * vt
            if state[c] != BONDED and fn_total < 0.0:
                fn_total = 0.0
        normal[c] = fn_total
        out_force[c, 0] = fn_total * nx + fs_total * tx
        out_force[c, 1] = fn_total * ny + fs_total * ty
        out_mi[c] = -ri * fs_total - m_pb
        out_mj[c] = -rj * fs_total + m_pb
        out_normal[c, 0] = nx
        out_normal[c, 1] = ny
        broke[c] = mode


@njit(cache=True, error_model="numpy", fastmath=True)
def log_breaks(step, n_pairs, particles, pairs, gather, recorders, n_cracks):
    """This step's bond breaks (``gather.broke``) logged in pair order in ``recorders.cracks`` and counted by
    mode in ``recorders.broken``; returns the breaks logged after this step."""
    pos = particles.pos
    radius = particles.radius
    pi = pairs.i
    pj = pairs.j
    broke = gather.broke
    normal_dir = gather.normal_dir
    if not any_broke(broke, n_pairs):
        return n_cracks
    before = n_cracks
    for c in range(n_pairs):
        mode = broke[c]
        if mode != 0:
            n_cracks = record_crack(recorders.cracks, n_cracks, step, pos, radius, pi[c], pj[c], normal_dir[c, 0],
                                    normal_dir[c, 1], mode)
    count_breaks(recorders, before, n_cracks)
    return n_cracks


@njit(cache=True, error_model="numpy", fastmath=True)
def any_broke(broke, n_pairs):
    """Whether a bond broke in this step (a nonzero ``broke`` among the first ``n_pairs``): one OR over the
    flags, which the compiler vectorises, so that the steps without a break skip the log's loop (3.7 us of the
    4000-disk benchmark's step, against about 0.5 us for the log with this test)."""
    found = 0
    for c in range(n_pairs):
        found |= broke[c]
    return found != 0


@njit(cache=True, error_model="numpy", fastmath=True)
def add_pair_forces(n_pairs, particles, pairs, gather):
    """Stage 2's sum (serial path): the particles' force and moment, cleared, then each pair's force added to
    j and taken from i in pair order (the order the parallel path's per-particle gather also sums in)."""
    force = particles.force
    moment = particles.moment
    pi = pairs.i
    pj = pairs.j
    pair_force = gather.force
    moment_i = gather.moment_i
    moment_j = gather.moment_j
    for i in range(force.shape[0]):
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        moment[i] = 0.0
    for c in range(n_pairs):
        i = np.uint64(pi[c])  # unsigned indices: no negative-index wraparound on each access
        j = np.uint64(pj[c])
        force[j, 0] += pair_force[c, 0]
        force[j, 1] += pair_force[c, 1]
        force[i, 0] -= pair_force[c, 0]
        force[i, 1] -= pair_force[c, 1]
        moment[i] += moment_i[c]
        moment[j] += moment_j[c]


@njit(cache=True, error_model="numpy", fastmath=True)
def count_breaks(recorders, before, n_cracks):
    """Add the breaks logged from row ``before`` to row ``n_cracks`` (those within the log) to ``broken``."""
    cracks = recorders.cracks
    for k in range(before, min(n_cracks, cracks.shape[0])):
        recorders.broken[int(cracks[k, 3]) - 1] += 1


@njit(cache=True, error_model="numpy", fastmath=True)
def record_crack(cracks, n_cracks, step, pos, radius, i, j, nx, ny, mode):
    """Append a bond break (step, x, y, mode, angle of the normal in rad) to ``cracks``."""
    if n_cracks < cracks.shape[0]:
        w = radius[i] / (radius[i] + radius[j])
        cracks[n_cracks, 0] = step
        cracks[n_cracks, 1] = pos[i, 0] + w * (pos[j, 0] - pos[i, 0])
        cracks[n_cracks, 2] = pos[i, 1] + w * (pos[j, 1] - pos[i, 1])
        cracks[n_cracks, 3] = mode
        cracks[n_cracks, 4] = np.arctan2(ny, nx)
    return n_cracks + 1


# ---------------------------------------------------------------------- 3. walls and platens
@njit(cache=True, error_model="numpy", fastmath=True)
def wall_law(w, x, y, radius, vx, vy, omega, wall_pos, wall_speed, shear, bonded, law, dt):
    """The contact of one particle with wall ``w``, from numbers only: the per-particle loops of the serial and
    the parallel path call it without the reference counts that arrays passed per call cost numba.

    Linear springs (wall_kn, wall_ks), Coulomb friction ``platen_friction`` on the platens, frictionless side
    walls, stick and tension for a particle bonded to a platen.

    Parameters
    ----------
    w : int
        BOTTOM, TOP, LEFT or RIGHT.
    x, y, radius : float
        The particle's centre and radius (m).
    vx, vy, omega : float
        Its velocity (m/s) and spin (rad/s).
    wall_pos, wall_speed : float
        The wall's position (its y or x, m) and speed along its axis (m/s).
    shear : float
        The contact's shear force of the last step (N).
    bonded : bool
        Stuck to the platen.
    law : ContactLaw
        wall_kn, wall_ks (N/m) and platen_friction.
    dt : float
        Time step (s).

    Returns
    -------
    touching : bool
        False for an unbonded particle apart from the wall (the rest is zero).
    fn, fs : float
        The contact's normal and shear force (N).
    fx, fy : float
        The force on the particle (N); the wall takes its opposite.
    m : float
        The moment on the particle (N m).
    """
    if w == BOTTOM:
        gap = y - wall_pos
    elif w == TOP:
        gap = wall_pos - y
    elif w == LEFT:
        gap = x - wall_pos
    else:
        gap = wall_pos - x
    overlap = radius - gap
    if not bonded and overlap <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    nx = WALL_NORMALS[w, 0]
    ny = WALL_NORMALS[w, 1]
    tx = -ny
    ty = nx
    r = radius - overlap
    wvx = wall_speed if w >= LEFT else 0.0
    wvy = wall_speed if w <= TOP else 0.0
    vrx = vx - omega * r * tx - wvx
    vry = vy - omega * r * ty - wvy
    vt = vrx * tx + vry * ty
    fn = law.wall_kn * overlap
    fs = shear - law.wall_ks * vt * dt
    if not bonded:
        if w <= TOP:
            limit = law.platen_friction * fn
        else:
            limit = 0.0  # side walls of the genesis box are frictionless
        if abs(fs) > limit:
            fs = limit if fs > 0.0 else -limit
    return True, fn, fs, fn * nx + fs * tx, fn * ny + fs * ty, -r * fs


@njit(cache=True, error_model="numpy", fastmath=True)
def wall_forces(dt, particles, walls, law, near):
    """Stage 3 (serial path): particle-wall contacts (:func:`wall_law`) of the walls' listed particles
    (``near``, ``Neighbours.wall_near``; the others' slots are zero); accumulates the particles' force and moment
    and the wall reactions.

    Parameters
    ----------
    dt : float
        Time step (s).
    particles : Particles
        Reads the kinematics and radius; adds to force (N) and moment (N m).
    walls : Walls
        Updates shear and normal_force (N) per particle and active wall; writes force (N), the reactions.
    law : ContactLaw
        wall_kn, wall_ks (N/m) and platen_friction.
    near : ndarray of int8, shape (n, 4)
        The walls' lists (:func:`build_wall_lists`).
    """
    pos = particles.pos
    vel = particles.vel
    omega = particles.omega
    radius = particles.radius
    force = particles.force
    moment = particles.moment
    wall_pos = walls.pos
    wall_vel = walls.vel
    active = walls.active
    shear = walls.shear
    bonded = walls.bonded
    normal_force = walls.normal_force
    wall_force = walls.force
    for w in range(4):
        wall_force[w, 0] = 0.0
        wall_force[w, 1] = 0.0
    for i in range(pos.shape[0]):
        for w in range(4):
            if not active[w] or near[i, w] == 0:  # cleared: when the wall was removed, or the list built
                continue
            touching, fn, fs, fx, fy, m = wall_law(w, pos[i, 0], pos[i, 1], radius[i], vel[i, 0], vel[i, 1],
                                                   omega[i], wall_pos[w], wall_vel[w], shear[i, w],
                                                   bonded[i, w] != 0, law, dt)
            shear[i, w] = fs
            normal_force[i, w] = fn
            if not touching:
                continue
            force[i, 0] += fx
            force[i, 1] += fy
            moment[i] += m
            wall_force[w, 0] -= fx
            wall_force[w, 1] -= fy


# ---------------------------------------------------------------------- 4. integration
@njit(cache=True, error_model="numpy", fastmath=True)
def integrate_range(first, last, dt, particles, alpha):
    """Stage 4 for particles ``first`` to ``last - 1``: central differences with PFC local damping
    F - alpha |F| sign(v), per component.

    Parameters
    ----------
    first, last : int
        The range of particles.
    dt : float
        Time step (s).
    particles : Particles
        Updates pos (m), vel (m/s) and omega (rad/s) from force and moment; fixed particles are held still.
    alpha : float
        Local damping coefficient (1).
    """
    pos = particles.pos
    vel = particles.vel
    omega = particles.omega
    force = particles.force
    moment = particles.moment
    mass = particles.mass
    inertia = particles.inertia
    fixed = particles.fixed
    for i in range(first, last):
        if fixed[i]:
            vel[i, 0] = 0.0
            vel[i, 1] = 0.0
            omega[i] = 0.0
            continue
        for k in range(2):
            f = force[i, k]
            v = vel[i, k]
            if v > 0.0:
                f -= alpha * abs(f)
            elif v < 0.0:
                f += alpha * abs(f)
            vel[i, k] = v + f / mass[i] * dt
            pos[i, k] += vel[i, k] * dt
        m = moment[i]
        if omega[i] > 0.0:
            m -= alpha * abs(m)
        elif omega[i] < 0.0:
            m += alpha * abs(m)
        omega[i] += m / inertia[i] * dt


# ---------------------------------------------------------------------- 5. platen control
@njit(cache=True, error_model="numpy", fastmath=True)
def move_walls(dt, walls):
    """Stage 5: every wall moves at its constant speed ``walls.vel`` (m/s) for one step of ``dt`` (s)."""
    wall_pos = walls.pos
    wall_vel = walls.vel
    for w in range(4):
        wall_pos[w] += wall_vel[w] * dt


# ---------------------------------------------------------------------- 6. recorders
@njit(cache=True, error_model="numpy", fastmath=True)
def middle_width(pos, radius, y_low, y_high):
    """Lateral extent of the particles whose centres lie in a band.

    Parameters
    ----------
    pos : ndarray, shape (n, 2)
        Centres (m).
    radius : ndarray, shape (n,)
        Radii (m).
    y_low, y_high : float
        The band y_low <= y <= y_high (m).

    Returns
    -------
    float
        Width (m) from the leftmost to the rightmost disk edge in the band.
    """
    lo = 1e300
    hi = -1e300
    for i in range(pos.shape[0]):
        if y_low <= pos[i, 1] <= y_high:
            lo = min(lo, pos[i, 0] - radius[i])
            hi = max(hi, pos[i, 0] + radius[i])
    return hi - lo


@njit(cache=True, error_model="numpy", fastmath=True)
def record(step, dt, particles, walls, recorders, row):
    """Stage 6: one recorder row of the REC_* columns (``run_steps`` calls it every ``recorders.every`` steps).

    Parameters
    ----------
    step : int
        Number of the step just taken (the row records step + 1).
    dt : float
        Time step (s).
    particles, walls : Particles, Walls
        Read: positions, radii, platen positions (m) and reactions (N).
    recorders : Recorders
        Writes ``rows[row]``; reads ``broken`` and ``band``.
    row : int
        The row to write.
    """
    wall_pos = walls.pos
    wall_force = walls.force
    broken = recorders.broken
    band = recorders.band
    r = recorders.rows[row]
    r[REC_STEP] = step + 1
    r[REC_TIME] = (step + 1) * dt
    r[REC_BOTTOM] = wall_pos[BOTTOM]
    r[REC_TOP] = wall_pos[TOP]
    r[REC_FBOTTOM] = wall_force[BOTTOM, 1]
    r[REC_FTOP] = wall_force[TOP, 1]
    r[REC_WIDTH] = middle_width(particles.pos, particles.radius, band[0], band[1])
    r[REC_TENSILE] = broken[0]
    r[REC_SHEAR] = broken[1]


# ---------------------------------------------------------------------- the step
@njit(cache=True, error_model="numpy", fastmath=True)
def run_steps(stepping, particles, pairs, n_pairs, neighbours, walls, contact_law, bond_law, recorders, n_cracks,
              gather):
    """Advance ``stepping.n_steps`` explicit steps, serial and in a fixed order (bit-reproducible).

    Nothing is allocated: every array is one of the groups', updated in place.

    Parameters
    ----------
    stepping : Stepping
        dt (s), first step number, number of steps, whether to rebuild the neighbour list first.
    particles : Particles
    pairs : Pairs
    n_pairs : int
        Pairs in the list before the steps.
    neighbours : Neighbours
    walls : Walls
    contact_law : ContactLaw
    bond_law : BondLaw
    recorders : Recorders
    n_cracks : int
        Breaks logged before the steps.
    gather : Gather
        The per-pair scratch of stage 2 (its adjacency is not used here).

    Returns
    -------
    Progress
        n_pairs, n_cracks, n_records, rebuilds after the steps; on a pair-list overflow or a diverged
        position it returns at once with n_pairs = OVERFLOW or DIVERGED.
    """
    dt = stepping.dt
    alpha = contact_law.local_damping
    every = recorders.every
    max_records = recorders.rows.shape[0]
    n_records = 0
    rebuilds = 0
    for s in range(stepping.n_steps):
        step = stepping.first_step + s
        # 1. neighbours
        if (stepping.rebuild_first and s == 0) or moved_beyond_skin(particles, neighbours):
            n_pairs = rebuild_neighbours(particles, pairs, n_pairs, neighbours)
            if n_pairs < 0:
                return Progress(n_pairs, n_cracks, n_records, rebuilds)
            rebuilds += 1
            build_wall_lists(particles, walls, neighbours)
        elif s == 0 or walls_moved_beyond_skin(walls, neighbours):  # s == 0: walls and radii set between calls
            build_wall_lists(particles, walls, neighbours)
        # 2. contact and bond laws
        pair_range(0, n_pairs, dt, particles, pairs, contact_law, bond_law, gather)
        n_cracks = log_breaks(step, n_pairs, particles, pairs, gather, recorders, n_cracks)
        add_pair_forces(n_pairs, particles, pairs, gather)
        # 3. walls and platens
        wall_forces(dt, particles, walls, contact_law, neighbours.wall_near)
        # 4. integration
        integrate_range(0, particles.pos.shape[0], dt, particles, alpha)
        # 5. platen control
        move_walls(dt, walls)
        # 6. recorders
        if (step + 1) % every == 0 and n_records < max_records:
            record(step, dt, particles, walls, recorders, n_records)
            n_records += 1
    return Progress(n_pairs, n_cracks, n_records, rebuilds)


@njit(cache=True, error_model="numpy", fastmath=True)
def unbalanced_ratio(force, n_pairs, normal):
    """PFC's equilibrium measure: mean particle unbalanced force over mean contact force.

    Parameters
    ----------
    force : ndarray, shape (n, 2)
        Particle forces of the last step (N).
    n_pairs : int
        Pairs in the list.
    normal : ndarray
        Normal forces of the pairs (N); zeros are not contacts.

    Returns
    -------
    float
        The ratio (1); 0 with no force at all, 1 with forces but no contact.
    """
    total = 0.0
    for i in range(force.shape[0]):
        total += np.sqrt(force[i, 0] ** 2 + force[i, 1] ** 2)
    contact = 0.0
    count = 0
    for c in range(n_pairs):
        if normal[c] != 0.0:
            contact += abs(normal[c])
            count += 1
    if count == 0 or contact == 0.0:
        return 1.0 if total > 0.0 else 0.0
    return (total / force.shape[0]) / (contact / count)
