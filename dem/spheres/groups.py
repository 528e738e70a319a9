"""The groups of arrays the 3-D kernels read and write, and their constants.

Plain namedtuples of flat arrays and numbers (numba compiles them); fields are
named, so a swapped pair of arrays is a typing error, not a silent one. The
arrays are shared with the caller and updated in place. Sign conventions
(``docs/dem3d.md``): the unit normal n points from sphere i to sphere j (i < j);
normal forces are positive in compression; shear forces and moments are those
on sphere j.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

# pair states
UNBONDED, BONDED = 0, 1
# bond models
CONTACT_BOND, PARALLEL_BOND = 0, 1
# crack modes
TENSILE, SHEAR = 1, 2
# walls: bottom and top platens (z), the side walls at low and high x and y
BOTTOM, TOP, X_LOW, X_HIGH, Y_LOW, Y_HIGH = range(6)
N_WALLS = 6
WALL_AXIS = np.array([2, 2, 0, 0, 1, 1])
"""The coordinate (0 x, 1 y, 2 z) each wall's position is measured along."""
WALL_SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
"""The inward normal of each wall is WALL_SIGN x the unit vector of its axis."""
# recorder columns
REC_STEP, REC_TIME, REC_BOTTOM, REC_TOP, REC_FBOTTOM, REC_FTOP, REC_TENSILE, REC_SHEAR = range(8)
N_REC = 8
# crack log columns
CRACK_STEP, CRACK_X, CRACK_Y, CRACK_Z, CRACK_MODE, CRACK_NX, CRACK_NY, CRACK_NZ = range(8)
N_CRACK = 8
# return codes of the neighbour search and the step (in place of a pair count)
OVERFLOW = -2
DIVERGED = -3
POSITION_LIMIT = 1e150
"""Largest coordinate (m) the neighbour search takes: beyond it (or NaN) the state has diverged."""
CHUNKS = 64
"""Ranges the parallel path splits the contacts and the spheres into (each range is computed whole by one
thread; the result does not depend on the split)."""
FASTMATH = {"contract"}
"""LLVM fast-math flags of the 3-D kernels: contraction only (a * b + c as one fused multiply-add, rounded once).
Without reassociation every sum keeps its order, so the serial and the parallel builds give the same bits; without
'nnan' and 'ninf' a diverged state is still seen."""

LANES = 64
"""Pairs the contact laws take as one block: each is a lane of the rows of ``Pairs.vectors``,
``Contacts.forces`` and ``Contacts.lanes``; the pair list's capacity is a multiple of it."""
NORMAL_X, NORMAL_Y, NORMAL_Z, SHEAR_X, SHEAR_Y, SHEAR_Z = range(6)
N_VECTORS = 6
"""Rows of a block of ``Pairs.vectors``."""
FORCE_X, FORCE_Y, FORCE_Z, MOMENT_I_X, MOMENT_I_Y, MOMENT_I_Z, MOMENT_J_X, MOMENT_J_Y, MOMENT_J_Z = range(9)
N_OUTPUTS = 9
"""Rows of a block of ``Contacts.forces``."""
N_LANE_ROWS = 15
"""Rows of a block of lanes (``dem.spheres.laws``, the LANE_* rows)."""

Stepping = namedtuple("Stepping", ["dt", "first_step", "n_steps", "rebuild_first", "parallel"])
"""dt (s); number of the first step; steps to take; rebuild the neighbour list before the first one (bool);
parallel (bool): the numba prange path, bit-identical to the serial one."""

Spheres = namedtuple("Spheres", ["pos", "vel", "omega", "radius", "mass", "inertia", "fixed", "force",
                                 "moment"])
"""Per sphere: pos (n, 3) m, vel (n, 3) m/s, omega (n, 3) rad/s, radius m, mass kg, inertia kg m^2
(2/5 m r^2), fixed (bool: velocity and spin prescribed, not changed by forces), force (n, 3) N and
moment (n, 3) N m (gathered each step)."""

Pairs = namedtuple("Pairs", ["i", "j", "state", "vectors", "normal", "pb_normal", "pb_shear", "pb_twist",
                             "pb_bend"])
"""Per pair of the list, i < j (capacity-sized, a multiple of LANES; the first n_pairs are used): state
UNBONDED / BONDED (int8); vectors (cap / LANES, 6 LANES), in blocks of LANES pairs, a row of LANES values
per component (pair c's are vectors[c // LANES, row * LANES + c % LANES]; ``dem.spheres.laws.pair_vectors``
gives them as (n, 3) arrays): the rows NORMAL_X .. NORMAL_Z, the unit normal of the last step (zero before
the first), the frame the stored vectors are rotated from, and SHEAR_X .. SHEAR_Z, the linear contact's
shear force on j (N); normal N, the total normal force of the last step (compression positive); the
parallel bond's normal force pb_normal N (compression positive), shear force pb_shear (cap, 3) N, twisting
moment pb_twist N m (on j, about n) and bending moment pb_bend (cap, 3) N m (on j)."""

Contacts = namedtuple("Contacts", ["forces", "broke", "lanes"])
"""What the contact laws write per pair each step, for the gather: forces (cap / LANES, 9 LANES), in blocks as
``Pairs.vectors``: pair c's total force on j (N; the force on i is its opposite) and its moments about the
centres of i and j (N m) are forces[c // LANES, row * LANES + c % LANES] for the rows FORCE_X .. MOMENT_J_Z
(``dem.spheres.laws.contact_outputs`` gives them as (n, 3) arrays); broke (int8: 0, or the mode of a bond that
broke this step); lanes (CHUNKS, N_LANE_ROWS LANES), the scratch of the
contact-bond laws, one block of lanes per range (``dem.spheres.laws``)."""

Neighbours = namedtuple("Neighbours", ["skin", "ref_pos", "cell_head", "cell_next", "cand_i", "cand_j",
                                       "merged", "pair_start", "adj_start", "adj_pair", "wall_spheres",
                                       "wall_count", "wall_ref", "moved"])
"""The Verlet list's bookkeeping: skin m; ref_pos (n, 3) m, the positions at the last build; the cell grid
(cell_head, cell_next); the candidate pairs (cand_i, cand_j); merged, a ``Pairs`` of scratch the merge
writes before copying back; the CSR adjacency of the pair list, which is sorted by (i, j): the pairs where
sphere k is i are pair_start[k] to pair_start[k + 1] - 1 (pair_start (n + 1,)), those where it is j are
adj_pair[adj_start[k]:adj_start[k + 1]] in ascending order (adj_start (n + 1,), adj_pair (cap,)); the walls'
lists: wall w's spheres that may touch it before the next build are wall_spheres[w, :wall_count[w]], ascending
(wall_spheres (6, n), wall_count (6,)), built with the walls at wall_ref (6,) m (``dem.spheres.walls``); moved
(CHUNKS,) int8, per range of the per-sphere stages, 1 where a sphere moved more than skin / 2 since the last build
(written by the range after its integration, read by the next step's skin test)."""

Walls = namedtuple("Walls", ["pos", "vel", "active", "kn", "ks", "friction", "shear", "bonded",
                             "normal_force", "force"])
"""The six rigid planes BOTTOM, TOP, X_LOW, X_HIGH, Y_LOW, Y_HIGH: pos (6,) m along WALL_AXIS, vel (6,) m/s
(rate of pos), active (bool), kn, ks (6,) N/m, friction (6,) Coulomb coefficient (0: frictionless); per
sphere and wall: shear (n, 6, 3) N, the shear force on the sphere, bonded (n, 6) int8 (stuck: no slip,
tension carried), normal_force (n, 6) N; force (6, 3) N, the reaction on each wall."""

Law = namedtuple("Law", ["kn", "ks", "friction", "local_damping"])
"""The linear contact: kn, ks N/m per contact; friction, the Coulomb coefficient between spheres (1);
local_damping, PFC's alpha (1)."""

Bond = namedtuple("Bond", ["model", "normal_strength", "shear_strength", "pb_radius_multiplier", "pb_kn",
                           "pb_ks", "pb_tensile", "pb_shear"])
"""model CONTACT_BOND or PARALLEL_BOND; contact bond: normal_strength, shear_strength N; parallel bond:
pb_radius_multiplier (1; the cement's radius over the smaller sphere's), pb_kn, pb_ks Pa/m, pb_tensile,
pb_shear Pa."""

Recorders = namedtuple("Recorders", ["every", "rows", "cracks", "broken"])
"""every: steps between rows; rows (k, N_REC), the REC_* columns; cracks (capacity, N_CRACK), the CRACK_*
columns of each bond break (step, contact point m, mode, unit normal); broken (2,) int64, tensile and shear
breaks so far."""

Progress = namedtuple("Progress", ["n_pairs", "n_cracks", "n_records", "rebuilds"])
"""What :func:`dem.spheres.step.run_steps` returns: pair and crack counts after the steps, rows written,
list rebuilds (n_pairs OVERFLOW or DIVERGED: stopped there)."""


@njit(cache=True, error_model="numpy")
def block_slot(c):
    """Block and lane of pair ``c`` in ``Pairs.vectors`` and ``Contacts.forces``, unsigned (numba then adds no
    negative-index wraparound to each access)."""
    u = np.uint64(c)
    return u // np.uint64(LANES), u % np.uint64(LANES)


def unblocked(blocked: np.ndarray, n_rows: int, n: int) -> np.ndarray:
    """The first ``n`` pairs' values of an array in blocks of ``LANES`` (``Pairs.vectors``, ``Contacts.forces``)
    as an (n, n_rows) array, pair by pair (a copy)."""
    return blocked.reshape(-1, n_rows, LANES).transpose(0, 2, 1).reshape(-1, n_rows)[:n].copy()


def put_blocked(blocked: np.ndarray, n_rows: int, values: np.ndarray) -> None:
    """Write ``values`` (n, n_rows), pair by pair, into the first n pairs of an array in blocks of ``LANES``."""
    values = np.asarray(values, dtype=float)
    n = len(values)
    lanes = blocked.reshape(-1, n_rows, LANES).transpose(0, 2, 1)  # a view: (blocks, LANES, n_rows)
    whole = n // LANES
    lanes[:whole] = values[: whole * LANES].reshape(whole, LANES, n_rows)
    if n > whole * LANES:
        lanes[whole, : n - whole * LANES] = values[whole * LANES:]
