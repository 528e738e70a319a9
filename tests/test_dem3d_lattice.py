"""Regular lattices of equal bonded spheres against their closed-form moduli (docs/dem3d.md, "Lattices"):
simple cubic between frictionless platens (E = kn / 2R, nu = 0, a uniform stress) and face-centred cubic
under its affine uniaxial-stress state (E = sqrt(2) kn (kn + 3 ks) / (R (3 kn + ks)),
nu = (kn - ks) / (3 kn + ks))."""

import math

import numpy as np
import pytest
from dem3d_helpers import KN, R, contact_bond, lattice, law
from tolerances import ROUND_OFF

from dem.spheres import groups as G
from dem.spheres.laws import contact_outputs

LATTICE_TOL = 5e-3
"""The issue's 0.5 % on E and nu."""
RELAXED = 1e-9
"""Unbalanced-force ratio the platen test relaxes to."""


def test_simple_cubic_between_frictionless_platens_gives_kn_over_2r_and_a_uniform_stress():
    a = lattice("sc", (5, 5, 6), law(ks_over_kn=0.2083, damping=0.7), contact_bond())
    z = a.spheres.pos[:, 2]
    top, bottom = z == z.max(), z == z.min()
    a.set_wall(G.BOTTOM, 0.0, 2 * KN, 0.0)
    a.set_wall(G.TOP, z.max() + R, 2 * KN, 0.0)
    a.set_time_step()
    span0 = z.max() - z.min()
    a.walls.pos[G.TOP] -= 1e-4 * span0
    a.walls.pos[G.BOTTOM] += 1e-4 * span0
    for _ in range(200):
        a.run(500)
        if a.unbalanced_ratio() < RELAXED:
            break
    assert a.unbalanced_ratio() < RELAXED
    pos = a.spheres.pos
    strain = 1 - (pos[top, 2].mean() - pos[bottom, 2].mean()) / span0
    stress = 0.5 * (a.walls.force[G.TOP, 2] - a.walls.force[G.BOTTOM, 2]) / (5 * 5 * (2 * R) ** 2)
    print(f"simple cubic: E / (kn / 2R) = {stress / strain / (KN / (2 * R)):.8f}")
    assert stress / strain == pytest.approx(KN / (2 * R), rel=LATTICE_TOL)
    # frictionless platens: every column carries the same force, and nothing moves sideways (nu = 0)
    platen = a.walls.normal_force[top, G.TOP]
    assert np.ptp(platen) <= 1e3 * RELAXED * platen.mean()
    drift = np.abs(pos[:, :2] - a.neighbours.ref_pos[:, :2]).max()
    assert drift <= ROUND_OFF * R


def love_weber_stress(a, inner):
    """The mean stress (Pa, tension positive) of the spheres ``inner``: sum over their contacts of
    (x_c - x_p) (x) f_c on p, over their cell volume 4 sqrt(2) R^3 each (FCC)."""
    p, c, s = a.pairs, a.contacts, a.spheres
    k = slice(0, a.n_pairs)
    i, j = p.i[k], p.j[k]
    d = s.pos[j] - s.pos[i]
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    lever = s.radius[i] - 0.5 * (s.radius[i] + s.radius[j] - dist)  # equal radii: the same for both
    force = contact_outputs(c, a.n_pairs)[0]
    moment = -lever[:, None, None] * n[:, :, None] * force[:, None, :]  # -l n (x) F, for i and for j
    weight = inner[i].astype(float) + inner[j]
    return (weight[:, None, None] * moment).sum(axis=0) / (inner.sum() * 4 * math.sqrt(2) * R**3)


@pytest.mark.parametrize("ks_over_kn", [0.0, 0.2083, 1.0])
def test_fcc_affine_state_matches_the_closed_form(ks_over_kn):
    """Impose the affine uniaxial-stress state (eps_xx = eps_yy = -nu eps_zz) of the closed form; the interior
    is in equilibrium and its Love-Weber stress is (0, 0, E eps_zz) within 0.5 %."""
    ks = ks_over_kn * KN
    E = math.sqrt(2) * KN * (KN + 3 * ks) / (R * (3 * KN + ks))
    nu = (KN - ks) / (3 * KN + ks)
    a = lattice("fcc", (5, 5, 5), law(ks_over_kn), contact_bond())
    eps = -1e-4
    displacement = a.spheres.pos * np.array([-nu * eps, -nu * eps, eps])
    # the shear spring is incremental: apply the affine displacement as one step's relative motion
    a.spheres.pos[:] += displacement
    a.spheres.vel[:] = displacement / a.dt
    a.spheres.fixed[:] = True
    a.run(1)
    x = a.spheres.pos - a.spheres.pos.mean(axis=0)
    inner = (np.abs(x) < 0.3 * np.ptp(a.spheres.pos, axis=0)).all(axis=1)
    contact = np.abs(a.pairs.normal[: a.n_pairs]).max()
    # the overlaps are differences of coordinates: each of the 12 contacts is off by kn x a few ulps of |x|
    rounding = 12 * KN * 16 * np.finfo(float).eps * np.abs(a.spheres.pos).max()
    assert inner.sum() >= 20
    assert np.abs(a.spheres.force[inner]).max() <= rounding
    assert np.abs(a.spheres.moment[inner]).max() <= rounding * R
    sigma = love_weber_stress(a, inner)
    print(f"fcc ks/kn {ks_over_kn}: sigma_zz / (E eps) - 1 = {sigma[2, 2] / (E * eps) - 1:.2e}, "
          f"lateral / axial {max(abs(sigma[0, 0]), abs(sigma[1, 1])) / abs(sigma[2, 2]):.2e}")
    assert sigma[2, 2] == pytest.approx(E * eps, rel=LATTICE_TOL)
    assert max(abs(sigma[0, 0]), abs(sigma[1, 1])) <= LATTICE_TOL * abs(sigma[2, 2])
    off_diagonal = sigma - np.diag(np.diag(sigma))
    assert np.abs(off_diagonal).max() <= rounding / contact * abs(sigma[2, 2])
