"""Stage 1 of the 3-D step: the Verlet pair list from a cell list, rebuilt by a displacement criterion, and
its CSR adjacency.

Nothing is allocated: every array is one of ``Neighbours``' or ``Pairs``', sized by the caller; a list that
does not fit is reported by ``OVERFLOW``, a position that is not finite or beyond ``POSITION_LIMIT`` by
``DIVERGED``, never written out of bounds.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .groups import BONDED, DIVERGED, LANES, N_VECTORS, OVERFLOW, POSITION_LIMIT, UNBONDED, block_slot


@njit(cache=True, error_model="numpy")
def positions_usable(pos):
    """Whether every coordinate is finite and within ``POSITION_LIMIT``.

    Parameters
    ----------
    pos : ndarray, shape (n, 3)
        Centres (m).

    Returns
    -------
    bool
    """
    for i in range(pos.shape[0]):
        for k in range(3):
            if not abs(pos[i, k]) <= POSITION_LIMIT:
                return False
    return True


@njit(cache=True, error_model="numpy")
def cell_of(offset, size, count):
    """The cell (0 to count - 1) of a coordinate ``offset`` (m) above the grid's origin, cells ``size`` (m)
    wide."""
    return min(max(int(offset / size), 0), count - 1)


@njit(cache=True, error_model="numpy")
def build_candidates(spheres, neighbours):
    """Candidate pairs i < j with centre distance < ri + rj + skin, sorted by (i, j).

    Cell list with cell size 2 r_max + skin over the spheres' bounding box, coarsened if that needs more
    cells than ``cell_head`` holds.

    Parameters
    ----------
    spheres : Spheres
        Reads pos (m) and radius (m).
    neighbours : Neighbours
        Uses skin (m) and the cell grid; writes the candidates to cand_i, cand_j.

    Returns
    -------
    int
        Number of candidates, OVERFLOW if they do not fit in cand_i, or DIVERGED.
    """
    pos = spheres.pos
    radius = spheres.radius
    skin = neighbours.skin
    cell_head = neighbours.cell_head
    cell_next = neighbours.cell_next
    out_i = neighbours.cand_i
    out_j = neighbours.cand_j
    n = pos.shape[0]
    if not positions_usable(pos):
        return DIVERGED
    rmax = 0.0
    lo0, lo1, lo2 = pos[0, 0], pos[0, 1], pos[0, 2]
    hi0, hi1, hi2 = lo0, lo1, lo2
    for i in range(n):
        rmax = max(rmax, radius[i])
        lo0 = min(lo0, pos[i, 0])
        lo1 = min(lo1, pos[i, 1])
        lo2 = min(lo2, pos[i, 2])
        hi0 = max(hi0, pos[i, 0])
        hi1 = max(hi1, pos[i, 1])
        hi2 = max(hi2, pos[i, 2])
    size = 2.0 * rmax + skin
    # cell counts in floating point until they fit, so that no extent overflows an integer
    f0 = np.floor((hi0 - lo0) / size) + 1.0
    f1 = np.floor((hi1 - lo1) / size) + 1.0
    f2 = np.floor((hi2 - lo2) / size) + 1.0
    while f0 * f1 * f2 > cell_head.shape[0]:  # scattered debris: coarser cells rather than a bigger grid
        size *= 1.5
        f0 = np.floor((hi0 - lo0) / size) + 1.0
        f1 = np.floor((hi1 - lo1) / size) + 1.0
        f2 = np.floor((hi2 - lo2) / size) + 1.0
    n0, n1, n2 = int(f0), int(f1), int(f2)
    for c in range(n0 * n1 * n2):
        cell_head[c] = -1
    for i in range(n - 1, -1, -1):  # inserted in reverse: each cell's chain runs in ascending order
        c = (cell_of(pos[i, 2] - lo2, size, n2) * n1 + cell_of(pos[i, 1] - lo1, size, n1)) * n0 \
            + cell_of(pos[i, 0] - lo0, size, n0)
        cell_next[i] = cell_head[c]
        cell_head[c] = i
    count = 0
    capacity = out_i.shape[0]
    for i in range(n):
        c0 = cell_of(pos[i, 0] - lo0, size, n0)
        c1 = cell_of(pos[i, 1] - lo1, size, n1)
        c2 = cell_of(pos[i, 2] - lo2, size, n2)
        start = count
        for a2 in range(max(c2 - 1, 0), min(c2 + 2, n2)):
            for a1 in range(max(c1 - 1, 0), min(c1 + 2, n1)):
                for a0 in range(max(c0 - 1, 0), min(c0 + 2, n0)):
                    j = cell_head[(a2 * n1 + a1) * n0 + a0]
                    while j != -1:
                        if j > i:
                            d0 = pos[j, 0] - pos[i, 0]
                            d1 = pos[j, 1] - pos[i, 1]
                            d2 = pos[j, 2] - pos[i, 2]
                            reach = radius[i] + radius[j] + skin
                            if d0 * d0 + d1 * d1 + d2 * d2 < reach * reach:
                                if count >= capacity:
                                    return OVERFLOW
                                out_i[count] = i
                                out_j[count] = j
                                count += 1
                        j = cell_next[j]
        for a in range(start + 1, count):  # insertion sort of this sphere's partners: canonical (i, j) order
            v = out_j[a]
            b = a - 1
            while b >= start and out_j[b] > v:
                out_j[b + 1] = out_j[b]
                b -= 1
            out_j[b + 1] = v
    return count


@njit(cache=True, error_model="numpy")
def copy_pair(src, dst, source, target):
    """Copy pair ``src`` of ``source`` to slot ``dst`` of ``target`` (both Pairs; ``normal``, rewritten by
    every step, is not carried)."""
    target.i[dst] = source.i[src]
    target.j[dst] = source.j[src]
    target.state[dst] = source.state[src]
    target.pb_normal[dst] = source.pb_normal[src]
    target.pb_twist[dst] = source.pb_twist[src]
    from_block, from_lane = block_slot(src)
    to_block, to_lane = block_slot(dst)
    for row in range(0, N_VECTORS * LANES, LANES):
        target.vectors[to_block, to_lane + np.uint64(row)] = source.vectors[from_block, from_lane + np.uint64(row)]
    for k in range(3):
        target.pb_shear[dst, k] = source.pb_shear[src, k]
        target.pb_bend[dst, k] = source.pb_bend[src, k]


@njit(cache=True, error_model="numpy")
def clear_pair(dst, target):
    """Slot ``dst`` of ``target`` (Pairs) becomes a new unbonded pair: no frame, no forces."""
    target.state[dst] = UNBONDED
    target.pb_normal[dst] = 0.0
    target.pb_twist[dst] = 0.0
    block, lane = block_slot(dst)
    for row in range(0, N_VECTORS * LANES, LANES):
        target.vectors[block, lane + np.uint64(row)] = 0.0
    for k in range(3):
        target.pb_shear[dst, k] = 0.0
        target.pb_bend[dst, k] = 0.0


@njit(cache=True, error_model="numpy")
def merge_pairs(pairs, n_old, neighbours, n_new):
    """Merge the candidates with the pair list, keeping the old pairs' state.

    Old bonded pairs are always kept, even if they left the candidate range; a new pair starts unbonded
    with zero forces.

    Parameters
    ----------
    pairs : Pairs
        The list (its first ``n_old`` entries), rewritten in place.
    n_old : int
        Pairs in the list before the merge.
    neighbours : Neighbours
        Reads the first ``n_new`` candidates; ``merged`` is the scratch list.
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
    a = 0
    b = 0
    count = 0
    capacity = merged.i.shape[0]
    npart = 1 << 31
    while a < n_old or b < n_new:
        key_old = pi[a] * npart + pj[a] if a < n_old else -1
        key_new = ci[b] * npart + cj[b] if b < n_new else -1
        if count >= capacity:
            return OVERFLOW
        if b < n_new and (a >= n_old or key_new < key_old):
            merged.i[count] = ci[b]
            merged.j[count] = cj[b]
            clear_pair(count, merged)
            b += 1
            count += 1
        elif a < n_old and (b >= n_new or key_old < key_new):
            if pairs.state[a] == BONDED:  # a bonded pair outside the candidate range stays
                copy_pair(a, count, pairs, merged)
                count += 1
            a += 1
        else:  # the same pair: its state carried over
            copy_pair(a, count, pairs, merged)
            a += 1
            b += 1
            count += 1
    if count > pi.shape[0]:
        return OVERFLOW
    for c in range(count):
        copy_pair(c, c, merged, pairs)
    return count


@njit(cache=True, error_model="numpy")
def build_adjacency(n_spheres, pairs, n_pairs, neighbours):
    """The CSR adjacency of the pair list (sorted by (i, j)): for each sphere the first of its pairs as i, and
    its pairs as j in ascending order.

    Parameters
    ----------
    n_spheres : int
        Number of spheres.
    pairs : Pairs
        Reads i, j of the first ``n_pairs``.
    n_pairs : int
        Pairs in the list.
    neighbours : Neighbours
        Writes pair_start (n + 1), adj_start (n + 1) and adj_pair (n_pairs entries).
    """
    first = neighbours.pair_start
    start = neighbours.adj_start
    entry = neighbours.adj_pair
    for k in range(n_spheres + 1):
        first[k] = 0
        start[k] = 0
    for c in range(n_pairs):
        first[pairs.i[c] + 1] += 1
        start[pairs.j[c] + 1] += 1
    for k in range(n_spheres):
        first[k + 1] += first[k]
        start[k + 1] += start[k]
    for c in range(n_pairs):  # start[k] serves as sphere k's cursor, then is shifted back
        j = pairs.j[c]
        entry[start[j]] = c
        start[j] += 1
    for k in range(n_spheres, 0, -1):
        start[k] = start[k - 1]
    start[0] = 0


@njit(cache=True, error_model="numpy")
def moved_beyond_skin(spheres, neighbours):
    """The test: has a sphere moved more than skin / 2 since the last build (or is a position not a number)?

    Parameters
    ----------
    spheres : Spheres
        Reads pos (m).
    neighbours : Neighbours
        Reads skin and ref_pos (m).

    Returns
    -------
    bool
    """
    return moved_in_range(0, spheres.pos.shape[0], spheres, neighbours)


@njit(cache=True, error_model="numpy")
def moved_in_range(first, last, spheres, neighbours):
    """:func:`moved_beyond_skin` for spheres ``first`` to ``last - 1`` only."""
    pos = spheres.pos
    ref = neighbours.ref_pos
    half_skin2 = 0.25 * neighbours.skin * neighbours.skin
    for i in range(first, last):
        d0 = pos[i, 0] - ref[i, 0]
        d1 = pos[i, 1] - ref[i, 1]
        d2 = pos[i, 2] - ref[i, 2]
        if not d0 * d0 + d1 * d1 + d2 * d2 <= half_skin2:  # NaN too: the rebuild reports it
            return True
    return False


@njit(cache=True, error_model="numpy")
def rebuild_neighbours(spheres, pairs, n_pairs, neighbours):
    """The rebuild: new candidates merged into the pair list, the adjacency rebuilt, ref_pos reset.

    Parameters
    ----------
    spheres : Spheres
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
        The new pair count, OVERFLOW or DIVERGED.
    """
    m = build_candidates(spheres, neighbours)
    if m < 0:
        return m
    n_pairs = merge_pairs(pairs, n_pairs, neighbours, m)
    if n_pairs < 0:
        return n_pairs
    pos = spheres.pos
    build_adjacency(pos.shape[0], pairs, n_pairs, neighbours)
    ref = neighbours.ref_pos
    for i in range(pos.shape[0]):
        for k in range(3):
            ref[i, k] = pos[i, k]
    return n_pairs
