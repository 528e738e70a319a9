"""Regular lattices of equal bonded disks against their closed-form moduli (DESIGN.md; paper Figs. 8-9)."""

import math

import numpy as np
import pytest
from dem_helpers import R, config, lattice

from dem import kernels as K

KN = 1e9


def measured_modulus(kind, ks, columns=16, rows=16):
    """Squeeze the lattice by a small platen step, relax, and take E = stress / strain.

    Stress: mean platen force / (width x thickness), width = 2 R x disks per row
    (the paper's A = 2 R Nb). Strain: change of the distance between the mean
    heights of the top and bottom rows (the platen springs are left out).
    """
    cfg = config(kn_N_m=KN, ks_N_m=ks, wall_kn_N_m=2 * KN, wall_ks_N_m=0.0, local_damping=0.7,
                 bond_normal_N=1e12, bond_shear_N=1e12, friction_deg=0.0)
    s = lattice(kind, columns, rows, cfg)
    s.platen_friction = 0.0
    y = s.pos[:, 1]
    top, bottom = np.isclose(y, y.max()), np.isclose(y, y.min())
    span0 = y[top].mean() - y[bottom].mean()
    step = 1e-4 * span0
    s.wall_pos[K.TOP] -= step
    s.wall_pos[K.BOTTOM] += step
    for _ in range(400):
        s.run(500, 500)
        if s.unbalanced_ratio() < 1e-7:
            break
    assert s.unbalanced_ratio() < 1e-7
    strain = 1 - (s.pos[top, 1].mean() - s.pos[bottom, 1].mean()) / span0
    force = 0.5 * (s.wall_force[K.TOP, 1] - s.wall_force[K.BOTTOM, 1])
    stress = force / (2 * R * columns * cfg.thickness_m)
    return stress / strain


def cut_stress(s, axis, at, lo, hi):
    """Stress (Pa) across the line x_axis = at, from the pair forces whose midpoints lie in [lo, hi) along it."""
    c = s.contacts()
    i, j = s.pi[c], s.pj[c]
    a, b = s.pos[i], s.pos[j]
    crosses = (np.minimum(a[:, axis], b[:, axis]) < at) & (np.maximum(a[:, axis], b[:, axis]) > at)
    mid = 0.5 * (a + b)[:, 1 - axis]
    keep = crosses & (mid >= lo) & (mid < hi)
    d = b[keep] - a[keep]
    n = d / np.linalg.norm(d, axis=1)[:, None]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    f_on_j = s.normal[c][keep, None] * n + s.shear[c][keep, None] * t
    sign = np.where(b[keep, axis] > a[keep, axis], 1.0, -1.0)  # force on the far side, pulled or pushed
    return -(sign * f_on_j[:, axis]).sum() / ((hi - lo) * s.config.thickness_m)


@pytest.mark.parametrize("ks", [0.0, 0.25 * KN, KN])
def test_hexagonal_lattice_affine_state_matches_the_closed_form(ks):
    """Impose the affine uniaxial-stress state (eps_xx = -nu eps_yy) of the closed form; the interior is in
    equilibrium and the stress across horizontal and vertical cuts is (E eps_yy, 0)."""
    E = 2 * math.sqrt(3) * KN * (KN + ks) / (3 * KN + ks)  # 2 kn / sqrt(3) for ks = 0: the paper's truss
    nu = (KN - ks) / (3 * KN + ks)
    cfg = config(kn_N_m=KN, ks_N_m=ks, bond_normal_N=1e12, bond_shear_N=1e12)
    s = lattice("hex", 24, 24, cfg)
    s.wall_active[:] = False
    eps_yy = -1e-4
    # the shear spring is incremental: apply the affine displacement as one step's relative motion
    displacement = s.pos * np.array([-nu * eps_yy, eps_yy])
    s.pos += displacement
    s.vel[:] = displacement / s.dt
    s.fixed[:] = True
    s.run(1, 1, rebuild_first=False)
    x, y = s.pos[:, 0], s.pos[:, 1]
    inner = (np.abs(x - x.mean()) < 0.3 * np.ptp(x)) & (np.abs(y - y.mean()) < 0.3 * np.ptp(y))
    assert np.abs(s.force[inner]).max() < 1e-9 * np.abs(s.normal).max()
    period = 2 * R * (1 - nu * eps_yy)
    lo, hi = x.mean() - 4 * period, x.mean() + 4 * period
    rows = np.unique(np.round(y, 9))
    between = 0.5 * (rows[len(rows) // 2] + rows[len(rows) // 2 + 1])  # a horizontal line between two rows
    sigma_yy = cut_stress(s, 1, between, lo, hi)
    assert sigma_yy == pytest.approx(E * eps_yy / cfg.thickness_m, rel=1e-3)  # O(strain) geometric terms
    row = math.sqrt(3) * R * (1 + eps_yy)
    ylo = y.min() + 8 * row
    sigma_xx = cut_stress(s, 0, x.mean() + 0.5 * R, ylo, ylo + 8 * row)
    assert abs(sigma_xx) < 1e-3 * abs(sigma_yy)


def test_square_lattice_between_platens_gives_kn():
    """Columns in series, ks = 0: no lateral coupling, so even the finite specimen is exact."""
    assert measured_modulus("square", 0.0) == pytest.approx(KN, rel=0.01)


def test_finite_hexagonal_lattice_between_platens_approaches_the_closed_form_from_below():
    """Free lateral edges of a finite lattice are softer (edge disks miss neighbours); the gap shrinks with width."""
    closed = 2 * KN / math.sqrt(3)
    narrow, wide = measured_modulus("hex", 0.0, columns=12), measured_modulus("hex", 0.0, columns=24)
    assert narrow < wide < closed
    assert (closed - wide) < 0.6 * (closed - narrow)
    assert wide == pytest.approx(closed, rel=0.05)
