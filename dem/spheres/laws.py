"""Stage 2 of the 3-D step: the contact and bond laws, per pair into the ``Contacts`` arrays.

Each pair reads the spheres and writes only its own slots, so the pairs can be computed in any order and on
any number of threads with the same result; a bond that breaks is flagged in ``Contacts.broke`` and logged
afterwards, in pair order, by :func:`log_cracks` (``docs/dem3d.md``, "Contact and bond laws"). Contact bonds
are computed in blocks of ``LANES`` pairs whose arithmetic the compiler spreads over SIMD lanes
(:func:`contact_range`); :func:`pair_laws` computes one pair at a time, for parallel bonds and the rare pairs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .groups import (
    BONDED,
    CRACK_MODE,
    CRACK_NX,
    CRACK_NY,
    CRACK_NZ,
    CRACK_STEP,
    CRACK_X,
    CRACK_Y,
    CRACK_Z,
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
    N_LANE_ROWS,
    N_OUTPUTS,
    N_VECTORS,
    NORMAL_X,
    NORMAL_Y,
    NORMAL_Z,
    PARALLEL_BOND,
    SHEAR,
    SHEAR_X,
    SHEAR_Y,
    SHEAR_Z,
    TENSILE,
    UNBONDED,
    Bond,
    Contacts,
    Law,
    Pairs,
    Spheres,
    block_slot,
    put_blocked,
    unblocked,
)

SMALL_ANGLE = 1e-2
"""Angle (rad) below which :func:`cos_sin` uses its series."""


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def rotate_with_frame(v, c, old0, old1, old2, n0, n1, n2, twist):
    """Rotate the tangential vector ``v[c]`` with its contact frame, in place (:func:`frame_rotation`).

    Parameters
    ----------
    v : ndarray, shape (cap, 3)
        The vectors (N or N m); row ``c`` is rotated.
    c : int
        The row.
    old0, old1, old2 : float
        The normal of the last step (unit).
    n0, n1, n2 : float
        The normal of this step (unit).
    twist : float
        The rotation about the new normal (rad), right-handed.
    """
    ct, st = cos_sin(twist)
    v[c, 0], v[c, 1], v[c, 2] = frame_rotation(v[c, 0], v[c, 1], v[c, 2], old0, old1, old2, n0, n1, n2, ct, st)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def frame_rotation(x, y, z, old0, old1, old2, n0, n1, n2, cos_twist, sin_twist):
    """The tangential vector (x, y, z) turned with its contact frame.

    First by the rotation that takes the old unit normal onto the new one about their common perpendicular
    (Rodrigues: v cos phi + k x v + (k . v) k / (1 + cos phi), k = old x new), then about the new normal by
    the twist whose cosine and sine are given; the normal component left by round-off is removed. Both
    rotations are exact, so the magnitude is kept.
    """
    k0 = old1 * n2 - old2 * n1
    k1 = old2 * n0 - old0 * n2
    k2 = old0 * n1 - old1 * n0
    cos_phi = old0 * n0 + old1 * n1 + old2 * n2
    kv = (k0 * x + k1 * y + k2 * z) / (1.0 + cos_phi)
    rx = cos_phi * x + (k1 * z - k2 * y) + kv * k0
    ry = cos_phi * y + (k2 * x - k0 * z) + kv * k1
    rz = cos_phi * z + (k0 * y - k1 * x) + kv * k2
    vn = rx * n0 + ry * n1 + rz * n2
    rx -= vn * n0
    ry -= vn * n1
    rz -= vn * n2
    return (cos_twist * rx + sin_twist * (n1 * rz - n2 * ry),
            cos_twist * ry + sin_twist * (n2 * rx - n0 * rz),
            cos_twist * rz + sin_twist * (n0 * ry - n1 * rx))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def cos_sin(angle):
    """cos and sin of ``angle`` (rad): :func:`cos_sin_series` below ``SMALL_ANGLE``, faster than the library's."""
    if abs(angle) >= SMALL_ANGLE:
        return math.cos(angle), math.sin(angle)
    return cos_sin_series(angle)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def cos_sin_series(angle):
    """cos and sin of ``angle`` (rad) by their Taylor series to the 7th order, whose first term left out is below
    2.5e-21 of the result for |angle| < ``SMALL_ANGLE`` (a step's twist is about 1e-5 rad)."""
    a2 = angle * angle
    return (1.0 - a2 * (0.5 - a2 * (1.0 / 24.0 - a2 * (1.0 / 720.0))),
            angle * (1.0 - a2 * (1.0 / 6.0 - a2 * (1.0 / 120.0 - a2 * (1.0 / 5040.0)))))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def tangential_velocity(dv0, dv1, dv2, w0, w1, w2, n0, n1, n2):
    """The normal and tangential parts of the velocity of j's contact point relative to i's (m/s):
    dv - w x n, where dv = v_j - v_i and w = l_i w_i + l_j w_j; returns vn, vt0, vt1, vt2."""
    vr0 = dv0 - (w1 * n2 - w2 * n1)
    vr1 = dv1 - (w2 * n0 - w0 * n2)
    vr2 = dv2 - (w0 * n1 - w1 * n0)
    vn = vr0 * n0 + vr1 * n1 + vr2 * n2
    return vn, vr0 - vn * n0, vr1 - vn * n1, vr2 - vn * n2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def coulomb(f0, f1, f2, limit):
    """The shear force (N) capped at ``limit`` (N) in magnitude, its direction kept."""
    size2 = f0 * f0 + f1 * f1 + f2 * f2
    if size2 > limit * limit:
        scale = limit / math.sqrt(size2)
        return f0 * scale, f1 * scale, f2 * scale
    return f0, f1, f2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def clear_contact(c, pairs, contacts):
    """Pair ``c`` carries nothing (unbonded and apart): its shear, frame and contact outputs are zeroed."""
    pairs.normal[c] = 0.0
    block, lane = block_slot(c)
    for row in range(N_VECTORS):
        pairs.vectors[block, lane + np.uint64(row * LANES)] = 0.0
    put_outputs(contacts, c, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def put_outputs(contacts, c, f0, f1, f2, mi0, mi1, mi2, mj0, mj1, mj2):
    """Pair ``c``'s force on j (N) and moments about the centres of i and j (N m) into ``Contacts.forces``."""
    out = contacts.forces
    block, lane = block_slot(c)
    out[block, lane + np.uint64(FORCE_X * LANES)] = f0
    out[block, lane + np.uint64(FORCE_Y * LANES)] = f1
    out[block, lane + np.uint64(FORCE_Z * LANES)] = f2
    out[block, lane + np.uint64(MOMENT_I_X * LANES)] = mi0
    out[block, lane + np.uint64(MOMENT_I_Y * LANES)] = mi1
    out[block, lane + np.uint64(MOMENT_I_Z * LANES)] = mi2
    out[block, lane + np.uint64(MOMENT_J_X * LANES)] = mj0
    out[block, lane + np.uint64(MOMENT_J_Y * LANES)] = mj1
    out[block, lane + np.uint64(MOMENT_J_Z * LANES)] = mj2


def contact_outputs(contacts, n_pairs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first ``n_pairs`` pairs' outputs as (n_pairs, 3) arrays: force on j (N), moments about the centres of
    i and j (N m) (copies of ``Contacts.forces``' blocks)."""
    out = unblocked(contacts.forces, N_OUTPUTS, n_pairs)
    return out[:, FORCE_X:FORCE_Z + 1], out[:, MOMENT_I_X:MOMENT_I_Z + 1], out[:, MOMENT_J_X:MOMENT_J_Z + 1]


def pair_vectors(pairs, n_pairs: int) -> tuple[np.ndarray, np.ndarray]:
    """The first ``n_pairs`` pairs' unit normal (1) and shear force on j (N) as (n_pairs, 3) arrays (copies of
    ``Pairs.vectors``' blocks)."""
    vectors = unblocked(pairs.vectors, N_VECTORS, n_pairs)
    return vectors[:, NORMAL_X:NORMAL_Z + 1], vectors[:, SHEAR_X:SHEAR_Z + 1]


def set_pair_vectors(pairs, normal_dir: np.ndarray, shear: np.ndarray) -> None:
    """Set the first len(normal_dir) pairs' unit normal (1) and shear force on j (N), each (n, 3), in
    ``Pairs.vectors``."""
    put_blocked(pairs.vectors, N_VECTORS, np.concatenate([normal_dir, shear], axis=1))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def clear_parallel_bond(c, pairs):
    """The parallel bond of pair ``c`` is gone: its forces and moments are zeroed."""
    pairs.pb_normal[c] = 0.0
    pairs.pb_twist[c] = 0.0
    for k in range(3):
        pairs.pb_shear[c, k] = 0.0
        pairs.pb_bend[c, k] = 0.0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def pair_laws(first, last, dt, spheres, pairs, contacts, law, bond):
    """The laws of pairs ``first`` to ``last - 1``, one at a time: linear contact, Coulomb friction, contact or
    parallel bond.

    Per pair: the stored shear vectors are rotated with the contact frame (:func:`rotate_with_frame`, the
    twist being the mean spin's normal component times dt), incremented by -k v_t dt from the relative
    velocity at the contact point, and the bond is checked against its strengths (a contact bond: tensile
    normal force above ``normal_strength`` or |shear| above ``shear_strength``; a parallel bond:
    -F_n / A + |M_b| R / I >= ``pb_tensile`` or |F_s| / A + |M_t| R / J >= ``pb_shear``). An unbonded
    contact slides at |F_s| = mu F_n and carries nothing once apart.

    Parameters
    ----------
    first, last : int
        The range of pairs.
    dt : float
        Time step (s).
    spheres : Spheres
        Reads pos, vel, omega and radius.
    pairs : Pairs
        Updates state, vectors, normal and the parallel-bond fields.
    contacts : Contacts
        Writes forces (N, N m) and broke.
    law : Law
        kn, ks (N/m) and friction.
    bond : Bond
        Bond model, strengths and parallel-bond stiffnesses.
    """
    pos = spheres.pos
    vel = spheres.vel
    omega = spheres.omega
    radius = spheres.radius
    state = pairs.state
    vec = pairs.vectors
    pbs = pairs.pb_shear
    pbb = pairs.pb_bend
    kn = law.kn
    ks = law.ks
    mu = law.friction
    parallel_bond = bond.model == PARALLEL_BOND
    for pair in range(first, last):
        c = np.uint64(pair)  # unsigned indices: numba adds no negative-index wraparound to each access
        contacts.broke[c] = 0
        i = np.uint64(pairs.i[c])
        j = np.uint64(pairs.j[c])
        d0 = pos[j, 0] - pos[i, 0]
        d1 = pos[j, 1] - pos[i, 1]
        d2 = pos[j, 2] - pos[i, 2]
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        overlap = radius[i] + radius[j] - dist
        bonded = state[c] == BONDED
        if not bonded and overlap <= 0.0:
            clear_contact(c, pairs, contacts)
            continue
        inv = 1.0 / dist
        n0 = d0 * inv
        n1 = d1 * inv
        n2 = d2 * inv
        li = radius[i] - 0.5 * overlap
        lj = radius[j] - 0.5 * overlap
        # 1. the stored vectors follow the frame: the normal's rotation, then the twist about it
        block, lane = block_slot(c)
        o0 = vec[block, lane + np.uint64(NORMAL_X * LANES)]
        o1 = vec[block, lane + np.uint64(NORMAL_Y * LANES)]
        o2 = vec[block, lane + np.uint64(NORMAL_Z * LANES)]
        s0 = vec[block, lane + np.uint64(SHEAR_X * LANES)]
        s1 = vec[block, lane + np.uint64(SHEAR_Y * LANES)]
        s2 = vec[block, lane + np.uint64(SHEAR_Z * LANES)]
        if o0 != 0.0 or o1 != 0.0 or o2 != 0.0:
            twist = 0.5 * dt * ((omega[i, 0] + omega[j, 0]) * n0 + (omega[i, 1] + omega[j, 1]) * n1
                                + (omega[i, 2] + omega[j, 2]) * n2)
            ct, st = cos_sin(twist)
            s0, s1, s2 = frame_rotation(s0, s1, s2, o0, o1, o2, n0, n1, n2, ct, st)
            if bonded and parallel_bond:
                rotate_with_frame(pbs, c, o0, o1, o2, n0, n1, n2, twist)
                rotate_with_frame(pbb, c, o0, o1, o2, n0, n1, n2, twist)
        vec[block, lane + np.uint64(NORMAL_X * LANES)] = n0
        vec[block, lane + np.uint64(NORMAL_Y * LANES)] = n1
        vec[block, lane + np.uint64(NORMAL_Z * LANES)] = n2
        # 2. relative velocity of j's contact point over i's: v_j - v_i - (l_i w_i + l_j w_j) x n
        w0 = li * omega[i, 0] + lj * omega[j, 0]
        w1 = li * omega[i, 1] + lj * omega[j, 1]
        w2 = li * omega[i, 2] + lj * omega[j, 2]
        vn, vt0, vt1, vt2 = tangential_velocity(vel[j, 0] - vel[i, 0], vel[j, 1] - vel[i, 1], vel[j, 2] - vel[i, 2],
                                                w0, w1, w2, n0, n1, n2)
        fs0 = s0 - ks * vt0 * dt
        fs1 = s1 - ks * vt1 * dt
        fs2 = s2 - ks * vt2 * dt
        fn = kn * overlap
        # 3. the bond
        mb0 = 0.0
        mb1 = 0.0
        mb2 = 0.0
        pn = 0.0
        ps0 = 0.0
        ps1 = 0.0
        ps2 = 0.0
        mode = 0
        if bonded and parallel_bond:  # a cement cylinder in parallel with the linear contact
            rb = bond.pb_radius_multiplier * min(radius[i], radius[j])
            area = math.pi * rb * rb
            inertia = 0.25 * math.pi * rb ** 4
            polar = 2.0 * inertia
            wr0 = omega[j, 0] - omega[i, 0]
            wr1 = omega[j, 1] - omega[i, 1]
            wr2 = omega[j, 2] - omega[i, 2]
            wn = wr0 * n0 + wr1 * n1 + wr2 * n2
            pairs.pb_normal[c] -= bond.pb_kn * area * vn * dt
            pairs.pb_twist[c] -= bond.pb_ks * polar * wn * dt
            kt = bond.pb_ks * area * dt
            kb = bond.pb_kn * inertia * dt
            pbs[c, 0] -= kt * vt0
            pbs[c, 1] -= kt * vt1
            pbs[c, 2] -= kt * vt2
            pbb[c, 0] -= kb * (wr0 - wn * n0)
            pbb[c, 1] -= kb * (wr1 - wn * n1)
            pbb[c, 2] -= kb * (wr2 - wn * n2)
            bend = math.sqrt(pbb[c, 0] ** 2 + pbb[c, 1] ** 2 + pbb[c, 2] ** 2)
            sheared = math.sqrt(pbs[c, 0] ** 2 + pbs[c, 1] ** 2 + pbs[c, 2] ** 2)
            sigma = -pairs.pb_normal[c] / area + bend * rb / inertia
            tau = sheared / area + abs(pairs.pb_twist[c]) * rb / polar
            if sigma >= bond.pb_tensile:
                mode = TENSILE
            elif tau >= bond.pb_shear:
                mode = SHEAR
            if mode != 0:
                clear_parallel_bond(c, pairs)
            else:
                pn = pairs.pb_normal[c]
                ps0, ps1, ps2 = pbs[c, 0], pbs[c, 1], pbs[c, 2]
                tw = pairs.pb_twist[c]
                mb0 = pbb[c, 0] + tw * n0
                mb1 = pbb[c, 1] + tw * n1
                mb2 = pbb[c, 2] + tw * n2
            bonded = False  # the linear contact part follows the unbonded rules throughout
        elif bonded:  # a contact bond: tension and shear up to the strengths, no slip
            if -fn > bond.normal_strength:
                mode = TENSILE
            elif fs0 * fs0 + fs1 * fs1 + fs2 * fs2 > bond.shear_strength * bond.shear_strength:
                mode = SHEAR
            if mode != 0:
                bonded = False
        if mode != 0:
            state[c] = UNBONDED
            contacts.broke[c] = mode
        if not bonded:
            if overlap <= 0.0:
                fn = 0.0
                fs0 = 0.0
                fs1 = 0.0
                fs2 = 0.0
            else:
                fs0, fs1, fs2 = coulomb(fs0, fs1, fs2, mu * fn)
        vec[block, lane + np.uint64(SHEAR_X * LANES)] = fs0
        vec[block, lane + np.uint64(SHEAR_Y * LANES)] = fs1
        vec[block, lane + np.uint64(SHEAR_Z * LANES)] = fs2
        # 4. the totals on j, and the moments about both centres: -l n x F_s, and the bond's couple
        fn += pn
        fs0 += ps0
        fs1 += ps1
        fs2 += ps2
        pairs.normal[c] = fn
        x0 = n1 * fs2 - n2 * fs1
        x1 = n2 * fs0 - n0 * fs2
        x2 = n0 * fs1 - n1 * fs0
        put_outputs(contacts, c, fn * n0 + fs0, fn * n1 + fs1, fn * n2 + fs2, -li * x0 - mb0, -li * x1 - mb1,
                    -li * x2 - mb2, -lj * x0 + mb0, -lj * x1 + mb1, -lj * x2 + mb2)


# rows of a block of lanes (Contacts.lanes[k], LANES values a row): the spheres' data gathered, then a flag
(LANE_D0, LANE_D1, LANE_D2, LANE_DV0, LANE_DV1, LANE_DV2, LANE_WI0, LANE_WI1, LANE_WI2, LANE_WJ0, LANE_WJ1,
 LANE_WJ2, LANE_RI, LANE_RJ, LANE_RARE) = range(0, N_LANE_ROWS * LANES, LANES)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def contact_range(first, last, dt, spheres, pairs, contacts, law, bond, lanes):
    """The laws of pairs ``first`` to ``last - 1`` (``first`` a multiple of ``LANES``), as :func:`pair_laws`.

    Contact bonds go by blocks of ``LANES`` pairs: the spheres' data of a block are gathered into the rows of
    ``lanes`` (:func:`gather_block`), its laws computed lane by lane without branches, which the compiler turns
    into SIMD instructions of several lanes each (:func:`block_laws`, reading and writing the block of
    ``Pairs.vectors`` and writing that of ``Contacts.forces`` in place); a pair whose bond breaks or whose
    frame twists by ``SMALL_ANGLE`` or more keeps its state of before the step and is computed again by
    :func:`pair_laws` (:func:`rare_pairs`). Parallel bonds are computed by :func:`pair_laws` throughout.

    Parameters
    ----------
    first, last : int
        The range of pairs.
    dt : float
        Time step (s).
    spheres, pairs, contacts, law, bond
        As for :func:`pair_laws`.
    lanes : ndarray, shape (N_LANE_ROWS * LANES,)
        Scratch for one block.
    """
    if bond.model == PARALLEL_BOND:
        pair_laws(first, last, dt, spheres, pairs, contacts, law, bond)
        return
    for start in range(first, last, LANES):
        count = min(LANES, last - start)
        gather_block(start, count, spheres, pairs, lanes)
        block = start // LANES
        contacts.broke[start:start + count] = 0
        if block_laws(dt, law, bond, lanes, pairs.vectors[block], pairs.state[start:start + LANES],
                      pairs.normal[start:start + LANES], contacts.forces[block]):
            rare_pairs(start, count, dt, spheres, pairs, contacts, law, bond, lanes)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def gather_block(first, count, spheres, pairs, lanes):
    """The spheres' data of pairs ``first`` to ``first + count - 1`` into the rows LANE_D0 to LANE_RJ of
    ``lanes``; the lanes beyond ``count`` as of two spheres of no size 1 m apart (so that they hold no stale
    data: a lane beyond the list writes slots no pair reads, the same whatever was computed before)."""
    pos = spheres.pos
    vel = spheres.vel
    omega = spheres.omega
    radius = spheres.radius
    for lane in range(count):
        c = np.uint64(first + lane)
        i = np.uint64(pairs.i[c])
        j = np.uint64(pairs.j[c])
        lanes[LANE_D0 + lane] = pos[j, 0] - pos[i, 0]
        lanes[LANE_D1 + lane] = pos[j, 1] - pos[i, 1]
        lanes[LANE_D2 + lane] = pos[j, 2] - pos[i, 2]
        lanes[LANE_DV0 + lane] = vel[j, 0] - vel[i, 0]
        lanes[LANE_DV1 + lane] = vel[j, 1] - vel[i, 1]
        lanes[LANE_DV2 + lane] = vel[j, 2] - vel[i, 2]
        lanes[LANE_WI0 + lane] = omega[i, 0]
        lanes[LANE_WI1 + lane] = omega[i, 1]
        lanes[LANE_WI2 + lane] = omega[i, 2]
        lanes[LANE_WJ0 + lane] = omega[j, 0]
        lanes[LANE_WJ1 + lane] = omega[j, 1]
        lanes[LANE_WJ2 + lane] = omega[j, 2]
        lanes[LANE_RI + lane] = radius[i]
        lanes[LANE_RJ + lane] = radius[j]
    for lane in range(count, LANES):
        for row in range(LANE_D0, LANE_RARE, LANES):
            lanes[row + lane] = 0.0
        lanes[LANE_D0 + lane] = 1.0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def block_laws(dt, law, bond, lanes, vectors, state, normal, out):
    """:func:`pair_laws` for contact bonds on every lane of a block, with selects in place of branches.

    All ``LANES`` lanes are computed (those beyond the pairs gathered write slots no pair reads), so that the
    count and the rows are fixed and the compiler can see that no two rows overlap. Reads and writes the
    block's row of ``Pairs.vectors`` (the new normal and shear in place of the old; zero for a pair that
    carries nothing) and its ``LANES`` entries of ``Pairs.normal``, reads those of ``Pairs.state``, and writes
    into ``out``, the block's row of ``Contacts.forces``, the force on j and the moments. A pair
    :func:`pair_laws` must compute instead (a bond that breaks, a twist of ``SMALL_ANGLE`` or more) gets
    LANE_RARE = 1 and keeps its vectors and normal force of before the step; returns the number of these.
    """
    kn = law.kn
    ks = law.ks
    mu = law.friction
    tensile = bond.normal_strength
    shear2 = bond.shear_strength * bond.shear_strength
    n_rare = 0
    for lane in range(LANES):
        d0 = lanes[LANE_D0 + lane]
        d1 = lanes[LANE_D1 + lane]
        d2 = lanes[LANE_D2 + lane]
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        ri = lanes[LANE_RI + lane]
        rj = lanes[LANE_RJ + lane]
        overlap = ri + rj - dist
        bonded = state[lane] == BONDED
        active = bonded or overlap > 0.0
        inv = 1.0 / dist
        n0 = d0 * inv
        n1 = d1 * inv
        n2 = d2 * inv
        li = ri - 0.5 * overlap
        lj = rj - 0.5 * overlap
        wi0 = lanes[LANE_WI0 + lane]
        wi1 = lanes[LANE_WI1 + lane]
        wi2 = lanes[LANE_WI2 + lane]
        wj0 = lanes[LANE_WJ0 + lane]
        wj1 = lanes[LANE_WJ1 + lane]
        wj2 = lanes[LANE_WJ2 + lane]
        # 1. the shear follows the frame (rotate_with_frame, the twist by its series)
        o0 = vectors[NORMAL_X * LANES + lane]
        o1 = vectors[NORMAL_Y * LANES + lane]
        o2 = vectors[NORMAL_Z * LANES + lane]
        s0 = vectors[SHEAR_X * LANES + lane]
        s1 = vectors[SHEAR_Y * LANES + lane]
        s2 = vectors[SHEAR_Z * LANES + lane]
        old_fn = normal[lane]
        twist = 0.5 * dt * ((wi0 + wj0) * n0 + (wi1 + wj1) * n1 + (wi2 + wj2) * n2)
        ct, st = cos_sin_series(twist)
        x, y, z = frame_rotation(s0, s1, s2, o0, o1, o2, n0, n1, n2, ct, st)
        if o0 == 0.0 and o1 == 0.0 and o2 == 0.0:  # no frame to turn from
            x, y, z = s0, s1, s2
        # 2. relative velocity of j's contact point over i's, the shear increment, the normal force
        _, vt0, vt1, vt2 = tangential_velocity(lanes[LANE_DV0 + lane], lanes[LANE_DV1 + lane],
                                                lanes[LANE_DV2 + lane], li * wi0 + lj * wj0, li * wi1 + lj * wj1,
                                                li * wi2 + lj * wj2, n0, n1, n2)
        fs0 = x - ks * vt0 * dt
        fs1 = y - ks * vt1 * dt
        fs2 = z - ks * vt2 * dt
        fn = kn * overlap
        # 3. a contact bond holds below its strengths (else the pair is rare); a contact slides at mu F_n
        breaks = bonded and (-fn > tensile or fs0 * fs0 + fs1 * fs1 + fs2 * fs2 > shear2)
        if not bonded:
            fs0, fs1, fs2 = coulomb(fs0, fs1, fs2, mu * fn)
        if not active:
            n0 = 0.0
            n1 = 0.0
            n2 = 0.0
            fn = 0.0
            fs0 = 0.0
            fs1 = 0.0
            fs2 = 0.0
        rare = breaks or abs(twist) >= SMALL_ANGLE
        lanes[LANE_RARE + lane] = 1.0 if rare else 0.0
        n_rare += 1 if rare else 0
        vectors[NORMAL_X * LANES + lane] = o0 if rare else n0
        vectors[NORMAL_Y * LANES + lane] = o1 if rare else n1
        vectors[NORMAL_Z * LANES + lane] = o2 if rare else n2
        vectors[SHEAR_X * LANES + lane] = s0 if rare else fs0
        vectors[SHEAR_Y * LANES + lane] = s1 if rare else fs1
        vectors[SHEAR_Z * LANES + lane] = s2 if rare else fs2
        normal[lane] = old_fn if rare else fn
        # 4. the force on j and the moments about both centres: -l n x F_s
        out[FORCE_X * LANES + lane] = fn * n0 + fs0
        out[FORCE_Y * LANES + lane] = fn * n1 + fs1
        out[FORCE_Z * LANES + lane] = fn * n2 + fs2
        x0 = n1 * fs2 - n2 * fs1
        x1 = n2 * fs0 - n0 * fs2
        x2 = n0 * fs1 - n1 * fs0
        out[MOMENT_I_X * LANES + lane] = -li * x0
        out[MOMENT_I_Y * LANES + lane] = -li * x1
        out[MOMENT_I_Z * LANES + lane] = -li * x2
        out[MOMENT_J_X * LANES + lane] = -lj * x0
        out[MOMENT_J_Y * LANES + lane] = -lj * x1
        out[MOMENT_J_Z * LANES + lane] = -lj * x2
    return n_rare


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def rare_pairs(first, count, dt, spheres, pairs, contacts, law, bond, lanes):
    """After :func:`block_laws`: the pairs among ``first`` to ``first + count - 1`` flagged LANE_RARE computed again
    by :func:`pair_laws` from their state of before the step."""
    for lane in range(count):
        if lanes[LANE_RARE + lane] != 0.0:
            pair_laws(first + lane, first + lane + 1, dt, spheres, pairs, contacts, law, bond)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, parallel=True)
def contact_laws_parallel(n_pairs, dt, spheres, pairs, contacts, law, bond, chunks):
    """:func:`contact_range` over all pairs, split into ``chunks`` ranges of whole blocks computed on numba's
    threads, each with its own scratch ``Contacts.lanes[k]``.

    A parallel loop takes arrays and numbers, not groups: the groups are taken apart before it and put
    together again (no copy) inside it.
    """
    s0, s1, s2, s3, s4, s5, s6, s7, s8 = spheres
    p0, p1, p2, p3, p4, p5, p6, p7, p8 = pairs
    c0, c1, c2 = contacts
    l0, l1, l2, l3 = law
    b0, b1, b2, b3, b4, b5, b6, b7 = bond
    n_blocks = (n_pairs + LANES - 1) // LANES
    for k in prange(chunks):
        contact_range(k * n_blocks // chunks * LANES, min((k + 1) * n_blocks // chunks * LANES, n_pairs), dt,
                      Spheres(s0, s1, s2, s3, s4, s5, s6, s7, s8), Pairs(p0, p1, p2, p3, p4, p5, p6, p7, p8),
                      Contacts(c0, c1, c2), Law(l0, l1, l2, l3), Bond(b0, b1, b2, b3, b4, b5, b6, b7), c2[k])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def log_cracks(step, n_pairs, spheres, pairs, contacts, recorders, n_cracks):
    """Log this step's bond breaks in pair order: step, contact point, mode, unit normal; count them by mode.

    The point divides the line of centres in the ratio of the radii (i's share r_i / (r_i + r_j)). Breaks
    beyond the log's capacity are counted but not logged.

    Parameters
    ----------
    step : int
        Number of this step.
    n_pairs : int
        Pairs in the list.
    spheres : Spheres
        Reads pos and radius (m).
    pairs : Pairs
        Reads i, j and the normals (vectors).
    contacts : Contacts
        Reads broke.
    recorders : Recorders
        Appends to cracks; adds to broken.
    n_cracks : int
        Breaks logged before this step.

    Returns
    -------
    int
        Breaks after this step.
    """
    broke = contacts.broke
    n_words = n_pairs // 8
    words = broke[: 8 * n_words].view(np.uint64)  # eight flags a word: a step without breaks reads an eighth
    for w in range(n_words):
        if words[w] != 0:
            for c in range(8 * w, 8 * w + 8):
                if broke[c] != 0:
                    n_cracks = log_crack(step, c, broke[c], spheres, pairs, recorders, n_cracks)
    for c in range(8 * n_words, n_pairs):
        if broke[c] != 0:
            n_cracks = log_crack(step, c, broke[c], spheres, pairs, recorders, n_cracks)
    return n_cracks


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def log_crack(step, c, mode, spheres, pairs, recorders, n_cracks):
    """Count the break of pair ``c`` in ``mode`` and log it as row ``n_cracks`` (where the log has room); returns
    n_cracks + 1."""
    recorders.broken[mode - 1] += 1
    cracks = recorders.cracks
    if n_cracks < cracks.shape[0]:
        pos = spheres.pos
        radius = spheres.radius
        i = pairs.i[c]
        j = pairs.j[c]
        w = radius[i] / (radius[i] + radius[j])
        cracks[n_cracks, CRACK_STEP] = step
        cracks[n_cracks, CRACK_X] = pos[i, 0] + w * (pos[j, 0] - pos[i, 0])
        cracks[n_cracks, CRACK_Y] = pos[i, 1] + w * (pos[j, 1] - pos[i, 1])
        cracks[n_cracks, CRACK_Z] = pos[i, 2] + w * (pos[j, 2] - pos[i, 2])
        cracks[n_cracks, CRACK_MODE] = mode
        block, lane = block_slot(c)
        cracks[n_cracks, CRACK_NX] = pairs.vectors[block, lane + np.uint64(NORMAL_X * LANES)]
        cracks[n_cracks, CRACK_NY] = pairs.vectors[block, lane + np.uint64(NORMAL_Y * LANES)]
        cracks[n_cracks, CRACK_NZ] = pairs.vectors[block, lane + np.uint64(NORMAL_Z * LANES)]
    return n_cracks + 1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def unbalanced_ratio(force, n_pairs, normal):
    """PFC's equilibrium measure: mean sphere unbalanced force over mean contact force.

    Parameters
    ----------
    force : ndarray, shape (n, 3)
        Sphere forces of the last step (N).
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
        total += np.sqrt(force[i, 0] ** 2 + force[i, 1] ** 2 + force[i, 2] ** 2)
    contact = 0.0
    count = 0
    for c in range(n_pairs):
        if normal[c] != 0.0:
            contact += abs(normal[c])
            count += 1
    if count == 0 or contact == 0.0:
        return 1.0 if total > 0.0 else 0.0
    return (total / force.shape[0]) / (contact / count)
