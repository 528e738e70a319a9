"""The 3-D Love-Weber stress (dem/spheres/stress.py) against exact answers: a simple cubic block between
frictionless platens carries the platen force over the area in every sphere, the volume average equals the
boundary average (Christoffersen et al. 1981; Bagi 1996), the identity volume = boundary - unbalanced holds to
round-off off equilibrium, and the cell averages keep the total."""

import numpy as np
import pytest
from dem3d_helpers import KN, R, contact_bond, lattice, law

from dem.spheres import groups as G
from dem.spheres.laws import contact_outputs
from dem.spheres.stress import (
    box_stress,
    cell_average,
    net_forces,
    share_volumes,
    specimen_box,
    sphere_moments,
    sphere_stress,
)

RELAXED = 1e-10
"""Unbalanced-force ratio the platen test relaxes to."""
COUNTS = (4, 5, 6)
"""Spheres of the simple cubic block along x, y, z."""


@pytest.fixture(scope="module")
def loaded_block():
    """A bonded simple cubic block squeezed by 1e-4 of its height between frictionless platens, at rest."""
    a = lattice("sc", COUNTS, law(ks_over_kn=0.2083, damping=0.7), contact_bond())
    z = a.spheres.pos[:, 2]
    a.set_wall(G.BOTTOM, 0.0, 2 * KN, 0.0)
    a.set_wall(G.TOP, z.max() + R, 2 * KN, 0.0)
    a.set_time_step()
    squeeze = 1e-4 * (z.max() - z.min())
    a.walls.pos[G.TOP] -= squeeze
    a.walls.pos[G.BOTTOM] += squeeze
    for _ in range(400):
        a.run(500)
        if a.unbalanced_ratio() < RELAXED:
            break
    assert a.unbalanced_ratio() < RELAXED
    return a


def test_every_sphere_of_a_simple_cubic_block_carries_the_platen_stress(loaded_block):
    a = loaded_block
    box = specimen_box(a)
    assert box[:, 0] == pytest.approx([0, 0, a.walls.pos[G.BOTTOM]])
    area = float(np.prod(box[:2, 1] - box[:2, 0]))
    assert area == pytest.approx(COUNTS[0] * COUNTS[1] * (2 * R) ** 2, rel=1e-12)
    force = 0.5 * (a.walls.force[G.TOP, 2] - a.walls.force[G.BOTTOM, 2])  # compression positive
    assert force > 0
    sigma = sphere_stress(a, share_volumes(a.spheres.radius, box))
    # the wall overlap at 2 kn equals half a sphere-sphere overlap: every lever is the same, every share too,
    # so each sphere's sigma_zz is exactly -F / A (to the relaxation's residual)
    print(f"sigma_zz / (-F/A) - 1: {np.abs(sigma[:, 2, 2] / (-force / area) - 1).max():.2e}")
    assert sigma[:, 2, 2] == pytest.approx(-force / area, rel=1e-8)
    others = sigma.copy()
    others[:, 2, 2] = 0.0
    assert np.abs(others).max() <= 1e-8 * force / area


def test_volume_average_equals_the_boundary_average_at_rest(loaded_block):
    a = loaded_block
    box = specimen_box(a)
    mean = box_stress(a, box)
    force = 0.5 * (a.walls.force[G.TOP, 2] - a.walls.force[G.BOTTOM, 2])
    area = float(np.prod(box[:2, 1] - box[:2, 0]))
    assert mean.boundary[2, 2] == pytest.approx(-force / area, rel=1e-12)  # (z_bot - z_top) F / (A H)
    assert mean.volume[2, 2] == pytest.approx(mean.boundary[2, 2], rel=1e-8)
    assert np.abs(mean.unbalanced).max() <= 1e-8 * force / area
    cells = cell_average(sphere_stress(a, share_volumes(a.spheres.radius, box)),
                         share_volumes(a.spheres.radius, box), a.spheres.pos, box, (2, 2, 3))
    assert cells.mean[..., 2, 2] == pytest.approx(np.full((2, 2, 3), -force / area), rel=1e-8)
    assert cells.count.sum() == a.n


def test_volume_minus_boundary_is_the_unbalanced_term_off_equilibrium():
    """A shaken bonded lattice with a bonded and a frictional platen: far from rest, yet the identity holds."""
    a = lattice("fcc", (2, 2, 2), law(ks_over_kn=0.5, friction=0.3), contact_bond())
    z = a.spheres.pos[:, 2]
    a.set_wall(G.BOTTOM, -1e-7, 2 * KN, 0.4 * KN, friction=0.3)
    a.set_wall(G.TOP, z.max() + R + 1e-7, 2 * KN, 0.4 * KN, friction=0.3)
    a.bond_to_wall(G.BOTTOM)
    a.set_time_step()
    rng = np.random.default_rng(3)
    a.spheres.vel[:] = rng.normal(0, 1e-3, (a.n, 3))
    a.spheres.omega[:] = rng.normal(0, 1.0, (a.n, 3))
    a.walls.vel[G.TOP] = -0.05
    a.run(40)
    box = specimen_box(a)
    mean = box_stress(a, box)
    assert np.abs(net_forces(a)).max() > 1e-3 * np.abs(contact_outputs(a.contacts, a.n_pairs)[0]).max()  # not at rest
    scale = np.abs(mean.volume).max()
    assert np.abs(mean.unbalanced).max() > 1e-3 * scale
    np.testing.assert_allclose(mean.volume, mean.boundary - mean.unbalanced, rtol=0, atol=1e-12 * scale)
    # and the net forces are those the kernels gathered (with the walls), before damping
    np.testing.assert_allclose(net_forces(a), a.spheres.force, rtol=0, atol=1e-9 * np.abs(a.spheres.force).max())


def test_cell_average_keeps_the_total_and_weights_by_volume():
    rng = np.random.default_rng(7)
    n = 500
    pos = rng.uniform(-0.1, 1.1, (n, 3))  # some centres beyond the box: counted in the nearest cell
    box = np.array([[0.0, 1.0], [0.0, 1.0], [0.0, 1.0]])
    values = rng.normal(0, 1, (n, 3, 3))
    volume = rng.uniform(0.5, 2.0, n)
    cells = (3, 4, 5)
    avg = cell_average(values, volume, pos, box, cells)
    assert avg.mean.shape == (3, 4, 5, 3, 3)
    total = (avg.mean * avg.weight_m3[..., None, None]).sum(axis=(0, 1, 2))
    np.testing.assert_allclose(total, (volume[:, None, None] * values).sum(axis=0), rtol=1e-12, atol=1e-12)
    assert avg.weight_m3.sum() == pytest.approx(volume.sum(), rel=1e-14)
    assert avg.count.sum() == n
    # one cell by hand: its weighted mean and the standard error of that mean
    idx = np.clip(np.floor(pos * np.array(cells)).astype(int), 0, np.array(cells) - 1)
    inside = (idx == [1, 2, 3]).all(axis=1)
    w, v = volume[inside], values[inside, 0, 1]
    m = (w * v).sum() / w.sum()
    assert avg.mean[1, 2, 3, 0, 1] == pytest.approx(m, rel=1e-12)
    assert avg.std_error[1, 2, 3, 0, 1] == pytest.approx(np.sqrt(((w * (v - m)) ** 2).sum()) / w.sum(), rel=1e-12)


def test_share_volumes_fill_the_box_and_scale_with_the_spheres():
    box = np.array([[0.0, 0.02], [0.0, 0.03], [0.01, 0.05]])
    r = np.array([1e-3, 2e-3, 1.5e-3])
    v = share_volumes(r, box)
    assert v.sum() == pytest.approx(0.02 * 0.03 * 0.04, rel=1e-14)
    assert v / v[0] == pytest.approx((r / r[0]) ** 3, rel=1e-14)


def test_a_pair_gives_minus_the_centre_distance_times_its_force():
    """Two bonded spheres pulled apart along no axis: the two spheres' moments sum to -(x_j - x_i) (x) f_j."""
    a = lattice("sc", (2, 1, 1), law(), contact_bond())
    a.spheres.fixed[:] = True
    a.spheres.vel[1] = (2e-3, 1e-3, -1e-3)
    a.run(3)
    k = sphere_moments(a)
    d = a.spheres.pos[1] - a.spheres.pos[0]
    f = contact_outputs(a.contacts, a.n_pairs)[0][0]
    assert np.abs(f).min() > 0
    np.testing.assert_allclose(k.sum(axis=0), -np.outer(d, f), rtol=1e-12, atol=1e-12 * np.abs(np.outer(d, f)).max())
