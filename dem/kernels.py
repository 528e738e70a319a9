"""numba kernels of the 2-D bonded-particle model (Cundall & Strack 1979; Potyondy & Cundall 2004).

One call of :func:`run_steps` advances the specimen ``nsteps`` explicit steps.
Each step is the ordered pipeline

    neighbour list (rebuilt by a displacement criterion) -> particle-particle
    contact and bond laws -> particle-wall laws -> integration with local
    damping -> platen motion -> recorder

over flat arrays, serial and in a fixed order, so a run is bit-reproducible.
Nothing is allocated inside the step loop: every buffer is passed in.

Sign conventions: the unit normal n points from particle i to particle j; the
normal force Fn is positive in compression; the shear force Fs is the force
on j along t = (-n_y, n_x), kept as a scalar in the rotating contact frame
(the 2-D form of PFC's incremental shear update with frame rotation).
Forces and stiffnesses are per metre of thickness times the thickness, i.e.
plain N and N/m for the 1 m thick specimen.
"""

from __future__ import annotations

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


@njit(cache=True, error_model="numpy", fastmath=True)
def build_pairs(pos, radius, skin, cell_head, cell_next, out_i, out_j):
    """Candidate pairs i < j with centre distance < ri + rj + skin, sorted by (i, j); returns the count.

    Cell list with cell size 2 r_max + skin over the particles' bounding box,
    coarsened if that needs more cells than ``cell_head`` holds; returns -2
    if the pairs overflow ``out_i``.
    """
    n = pos.shape[0]
    rmax = 0.0
    xmin, ymin, xmax, ymax = pos[0, 0], pos[0, 1], pos[0, 0], pos[0, 1]
    for i in range(n):
        rmax = max(rmax, radius[i])
        xmin = min(xmin, pos[i, 0])
        xmax = max(xmax, pos[i, 0])
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    size = 2.0 * rmax + skin
    nx = int((xmax - xmin) / size) + 1
    ny = int((ymax - ymin) / size) + 1
    while nx * ny > cell_head.shape[0]:  # scattered debris: coarser cells rather than a bigger grid
        size *= 1.5
        nx = int((xmax - xmin) / size) + 1
        ny = int((ymax - ymin) / size) + 1
    for c in range(nx * ny):
        cell_head[c] = -1
    # insert in reverse so that each cell's chain runs in ascending particle order
    for i in range(n - 1, -1, -1):
        cx = int((pos[i, 0] - xmin) / size)
        cy = int((pos[i, 1] - ymin) / size)
        c = cy * nx + cx
        cell_next[i] = cell_head[c]
        cell_head[c] = i
    count = 0
    capacity = out_i.shape[0]
    for i in range(n):
        cx = int((pos[i, 0] - xmin) / size)
        cy = int((pos[i, 1] - ymin) / size)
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
                                return -2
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
def merge_pairs(n_old, pi, pj, state, shear, pb, n_new, ci, cj, ti, tj, tstate, tshear, tpb):
    """Merge the new candidates (ci, cj) with the old list, keeping old per-pair state.

    Old bonded pairs are always kept, even if they left the candidate range.
    The result is written to the t* buffers and copied back into the pair
    arrays; returns the new pair count (or -2 on overflow).
    """
    a = 0
    b = 0
    count = 0
    capacity = ti.shape[0]
    npart = 1 << 31
    while a < n_old or b < n_new:
        key_old = pi[a] * npart + pj[a] if a < n_old else -1
        key_new = ci[b] * npart + cj[b] if b < n_new else -1
        if count >= capacity:
            return -2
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
                _copy_pair(a, count, pi, pj, state, shear, pb, ti, tj, tstate, tshear, tpb)
                count += 1
            a += 1
        else:  # same pair: carry its state over
            _copy_pair(a, count, pi, pj, state, shear, pb, ti, tj, tstate, tshear, tpb)
            a += 1
            b += 1
            count += 1
    for c in range(count):
        _copy_pair(c, c, ti, tj, tstate, tshear, tpb, pi, pj, state, shear, pb)
    return count


@njit(cache=True, error_model="numpy", fastmath=True)
def _copy_pair(src, dst, pi, pj, state, shear, pb, qi, qj, qstate, qshear, qpb):
    """Copy pair ``src`` of the first set of arrays to slot ``dst`` of the second."""
    qi[dst] = pi[src]
    qj[dst] = pj[src]
    qstate[dst] = state[src]
    qshear[dst] = shear[src]
    for k in range(3):
        qpb[dst, k] = pb[src, k]


@njit(cache=True, error_model="numpy", fastmath=True)
def pair_forces(step, dt, pos, vel, omega, radius, mass, force, moment, n_pairs, pi, pj, state, shear, normal, pb,
                kn, ks, mu, beta, bond_model, bond_n, bond_s, pb_rmul, pb_kn, pb_ks, pb_ten, pb_shr, thickness,
                cracks, n_cracks, strength):
    """Contact and bond laws on every pair; accumulates force and moment; returns the new crack count.

    A bond's strengths are the configured ones times min(strength[i], strength[j]) (1 without scatter)."""
    for c in range(n_pairs):
        i = pi[c]
        j = pj[c]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        d = np.sqrt(dx * dx + dy * dy)
        overlap = radius[i] + radius[j] - d
        bonded = state[c] == BONDED
        if not bonded and overlap <= 0.0:
            shear[c] = 0.0
            normal[c] = 0.0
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
        if bonded and bond_model == 1:  # parallel bond: beam in parallel with the linear contact
            rb = pb_rmul * min(radius[i], radius[j])
            area = 2.0 * rb * thickness
            inertia = 2.0 / 3.0 * rb * rb * rb * thickness
            pb[c, 0] -= pb_kn * area * vn * dt
            pb[c, 1] -= pb_ks * area * vt * dt
            pb[c, 2] -= pb_kn * inertia * (omega[j] - omega[i]) * dt
            sigma = -pb[c, 0] / area + abs(pb[c, 2]) * rb / inertia
            tau = abs(pb[c, 1]) / area
            mode = 0
            scale = min(strength[i], strength[j])
            if sigma >= pb_ten * scale:
                mode = TENSILE
            elif tau >= pb_shr * scale:
                mode = SHEAR
            if mode != 0:
                state[c] = UNBONDED
                bonded = False
                n_cracks = _record_crack(cracks, n_cracks, step, pos, radius, i, j, nx, ny, mode)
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
                mode = 0
                scale = min(strength[i], strength[j])
                if -fn > bond_n * scale:
                    mode = TENSILE
                elif abs(fs) > bond_s * scale:
                    mode = SHEAR
                if mode != 0:
                    state[c] = UNBONDED
                    bonded = False
                    n_cracks = _record_crack(cracks, n_cracks, step, pos, radius, i, j, nx, ny, mode)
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
        fx = fn_total * nx + fs_total * tx
        fy = fn_total * ny + fs_total * ty
        force[j, 0] += fx
        force[j, 1] += fy
        force[i, 0] -= fx
        force[i, 1] -= fy
        moment[i] += -ri * fs_total - m_pb
        moment[j] += -rj * fs_total + m_pb
    return n_cracks


@njit(cache=True, error_model="numpy", fastmath=True)
def _record_crack(cracks, n_cracks, step, pos, radius, i, j, nx, ny, mode):
    """Append a bond break (step, x, y, mode, angle of the normal in rad) to ``cracks``."""
    if n_cracks < cracks.shape[0]:
        w = radius[i] / (radius[i] + radius[j])
        cracks[n_cracks, 0] = step
        cracks[n_cracks, 1] = pos[i, 0] + w * (pos[j, 0] - pos[i, 0])
        cracks[n_cracks, 2] = pos[i, 1] + w * (pos[j, 1] - pos[i, 1])
        cracks[n_cracks, 3] = mode
        cracks[n_cracks, 4] = np.arctan2(ny, nx)
    return n_cracks + 1


@njit(cache=True, error_model="numpy", fastmath=True)
def wall_forces(dt, pos, vel, omega, radius, force, moment, wall_pos, wall_vel, wall_active, wall_shear,
                wall_bonded, wall_normal_force, kn, ks, mu_platen, wall_force):
    """Particle-wall contacts: linear springs, Coulomb friction ``mu_platen`` on the platens (frictionless
    side walls), stick and tension for particles bonded to a platen; accumulates the wall reactions."""
    n = pos.shape[0]
    for w in range(4):
        wall_force[w, 0] = 0.0
        wall_force[w, 1] = 0.0
    for i in range(n):
        for w in range(4):
            if not wall_active[w]:
                wall_normal_force[i, w] = 0.0
                wall_shear[i, w] = 0.0
                continue
            nx = WALL_NORMALS[w, 0]
            ny = WALL_NORMALS[w, 1]
            if w == BOTTOM:
                gap = pos[i, 1] - wall_pos[w]
            elif w == TOP:
                gap = wall_pos[w] - pos[i, 1]
            elif w == LEFT:
                gap = pos[i, 0] - wall_pos[w]
            else:
                gap = wall_pos[w] - pos[i, 0]
            overlap = radius[i] - gap
            bonded = wall_bonded[i, w] != 0
            if not bonded and overlap <= 0.0:
                wall_shear[i, w] = 0.0
                wall_normal_force[i, w] = 0.0
                continue
            tx = -ny
            ty = nx
            r = radius[i] - overlap
            wvx = wall_vel[w] if w >= LEFT else 0.0  # wall_vel: rate of wall_pos along its axis
            wvy = wall_vel[w] if w <= TOP else 0.0
            vrx = vel[i, 0] - omega[i] * r * tx - wvx
            vry = vel[i, 1] - omega[i] * r * ty - wvy
            vt = vrx * tx + vry * ty
            fn = kn * overlap
            fs = wall_shear[i, w] - ks * vt * dt
            if not bonded:
                if w <= TOP:
                    limit = mu_platen * fn
                else:
                    limit = 0.0  # side walls of the genesis box are frictionless
                if abs(fs) > limit:
                    fs = limit if fs > 0.0 else -limit
            wall_shear[i, w] = fs
            wall_normal_force[i, w] = fn
            fx = fn * nx + fs * tx
            fy = fn * ny + fs * ty
            force[i, 0] += fx
            force[i, 1] += fy
            moment[i] += -r * fs
            wall_force[w, 0] -= fx
            wall_force[w, 1] -= fy


@njit(cache=True, error_model="numpy", fastmath=True)
def integrate(dt, pos, vel, omega, force, moment, mass, inertia, alpha, fixed):
    """Central-difference update with PFC local damping F - alpha |F| sign(v), per component."""
    n = pos.shape[0]
    for i in range(n):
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


@njit(cache=True, error_model="numpy", fastmath=True)
def middle_width(pos, radius, y_low, y_high):
    """Lateral extent (m) of the particles whose centres lie in the band y_low <= y <= y_high."""
    lo = 1e300
    hi = -1e300
    for i in range(pos.shape[0]):
        if y_low <= pos[i, 1] <= y_high:
            lo = min(lo, pos[i, 0] - radius[i])
            hi = max(hi, pos[i, 0] + radius[i])
    return hi - lo


@njit(cache=True, error_model="numpy", fastmath=True)
def run_steps(nsteps, step0, rebuild_first, dt, pos, vel, omega, radius, mass, inertia, fixed, force, moment,
              n_pairs, pi, pj, state, shear, normal, pb, ref_pos, skin, cell_head, cell_next,
              ci, cj, ti, tj, tstate, tshear, tpb,
              wall_pos, wall_vel, wall_active, wall_shear, wall_bonded, wall_normal_force, wall_force,
              kn, ks, mu, alpha, beta, wall_kn, wall_ks, mu_platen,
              bond_model, bond_n, bond_s, pb_rmul, pb_kn, pb_ks, pb_ten, pb_shr, thickness,
              cracks, n_cracks, record_every, records, broken, band, strength):
    """Advance ``nsteps`` steps; returns (n_pairs, n_cracks, n_records, rebuilds) or negative on overflow."""
    n = pos.shape[0]
    n_records = 0
    rebuilds = 0
    half_skin2 = 0.25 * skin * skin
    for s in range(nsteps):
        step = step0 + s
        # 1. neighbour list, rebuilt when a particle moved more than skin / 2 since the last build
        moved = False
        for i in range(n):
            ddx = pos[i, 0] - ref_pos[i, 0]
            ddy = pos[i, 1] - ref_pos[i, 1]
            if ddx * ddx + ddy * ddy > half_skin2:
                moved = True
                break
        if moved or (rebuild_first and s == 0):
            m = build_pairs(pos, radius, skin, cell_head, cell_next, ci, cj)
            if m < 0:
                return m, n_cracks, n_records, rebuilds
            n_pairs = merge_pairs(n_pairs, pi, pj, state, shear, pb, m, ci, cj, ti, tj, tstate, tshear, tpb)
            if n_pairs < 0:
                return n_pairs, n_cracks, n_records, rebuilds
            for i in range(n):
                ref_pos[i, 0] = pos[i, 0]
                ref_pos[i, 1] = pos[i, 1]
            rebuilds += 1
        # 2. contact and bond laws
        for i in range(n):
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            moment[i] = 0.0
        before = n_cracks
        n_cracks = pair_forces(step, dt, pos, vel, omega, radius, mass, force, moment, n_pairs, pi, pj, state, shear,
                               normal, pb, kn, ks, mu, beta, bond_model, bond_n, bond_s, pb_rmul, pb_kn, pb_ks,
                               pb_ten, pb_shr, thickness, cracks, n_cracks, strength)
        for k in range(before, min(n_cracks, cracks.shape[0])):
            broken[int(cracks[k, 3]) - 1] += 1
        # 3. walls and platens
        wall_forces(dt, pos, vel, omega, radius, force, moment, wall_pos, wall_vel, wall_active, wall_shear,
                    wall_bonded, wall_normal_force, wall_kn, wall_ks, mu_platen, wall_force)
        # 4. integration with local damping
        integrate(dt, pos, vel, omega, force, moment, mass, inertia, alpha, fixed)
        # 5. platen control: constant speed
        for w in range(4):
            wall_pos[w] += wall_vel[w] * dt
        # 6. recorder
        if (step + 1) % record_every == 0 and n_records < records.shape[0]:
            r = records[n_records]
            r[REC_STEP] = step + 1
            r[REC_TIME] = (step + 1) * dt
            r[REC_BOTTOM] = wall_pos[BOTTOM]
            r[REC_TOP] = wall_pos[TOP]
            r[REC_FBOTTOM] = wall_force[BOTTOM, 1]
            r[REC_FTOP] = wall_force[TOP, 1]
            r[REC_WIDTH] = middle_width(pos, radius, band[0], band[1])
            r[REC_TENSILE] = broken[0]
            r[REC_SHEAR] = broken[1]
            n_records += 1
    return n_pairs, n_cracks, n_records, rebuilds


@njit(cache=True, error_model="numpy", fastmath=True)
def unbalanced_ratio(force, n_pairs, normal):
    """Mean particle unbalanced force over mean contact force (1); PFC's equilibrium measure."""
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
