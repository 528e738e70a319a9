"""The wall servo of the 3-D genesis (``dem.spheres.genesis.servo``, steps 4 and 7) against closed forms: the contact
stiffness it divides by, the wave crossing that sizes its window, and the state it settles a simple cubic block in
(the columns of springs in series give the walls' positions at the target stress exactly)."""

import numpy as np
import pytest
from dem3d_helpers import DENSITY, KN, R, contact_bond, law

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.genesis import PAIRS, SERVO_TOL, crossing_steps, servo, wall_box, wall_stiffness, wall_stress
from dem.spheres.lattices import simple_cubic
from dem.spheres.params import CubeConfig

N = 8  # spheres along each edge of the block
WALL_KN = 2 * KN


def block(n: int = N, wall_kn: float = WALL_KN) -> Assembly:
    """A simple cubic block of n^3 equal frictionless unbonded spheres, just touching, in the box of six walls at
    its faces (stiffness wall_kn), with local damping 0.7."""
    a = Assembly(simple_cubic(n, n, n, R), np.full(n**3, R), DENSITY, law(damping=0.7), contact_bond())
    for wall, position in zip(range(G.N_WALLS), (0.0, 2 * R * n) * 3):
        a.set_wall(wall, position, wall_kn, 0.2083 * wall_kn)
    a.set_time_step(safety=0.7)
    return a


def config_of(a: Assembly) -> CubeConfig:
    """The configuration the servo reads (the side of the box, the threads)."""
    return CubeConfig(cube_side_m=2 * R * N, r_min_m=R, radius_ratio=1.0, kn_N_m=KN, wall_kn_N_m=WALL_KN)


def test_the_stiffness_is_the_walls_contacts_over_the_area():
    a = block()
    a.walls.pos[G.TOP] -= 1e-3 * R  # the top layer pressed in
    a.run(1)
    side, height = 2 * R * N, 2 * R * N - 1e-3 * R
    # z: N^2 spheres touch the top wall, none the bottom one: the mean of the two walls is N^2 / 2
    assert wall_stiffness(a, 2) == pytest.approx(0.5 * N**2 * WALL_KN / side**2, rel=1e-12)
    # x: none touching (the block only touches them), counted as one; the cross-section is y by z
    assert wall_stiffness(a, 0) == pytest.approx(WALL_KN / (side * height), rel=1e-12)


def test_the_wave_crossing_is_the_front_arrival_along_a_chain():
    # a chain of 41 equal touching spheres, undamped, the first one kicked: the front reaches the last one
    # after about (40 spacings) / (2R sqrt(kn / m)) (the long-wave speed of a mass-spring chain), the peak of
    # its velocity a little later (the Airy tail of the discrete chain: (n + 0.4 (2n)^(1/3)) / sqrt(kn / m))
    n = 41
    pos = np.zeros((n, 3))
    pos[:, 0] = 2 * R * np.arange(n)
    a = Assembly(pos, np.full(n, R), DENSITY, law(damping=0.0), contact_bond())
    a.set_time_step(safety=0.5)
    a.spheres.vel[0, 0] = 1e-3
    expected = crossing_steps(a, 2 * R * (n - 1))
    peak_speed, peak_step = 0.0, 0
    for step in range(1, 2 * expected):
        a.run(1)
        if a.spheres.vel[-1, 0] > peak_speed:
            peak_speed, peak_step = a.spheres.vel[-1, 0], step
    omega = np.sqrt(KN / a.spheres.mass[0])
    assert expected == np.ceil((n - 1) / omega / a.dt)
    airy = (n - 1 + 0.4 * (2 * (n - 1)) ** (1 / 3)) / omega / a.dt
    assert peak_step == pytest.approx(airy, rel=0.05), (peak_step, airy, expected)


@pytest.mark.parametrize("target", [1e5, 1e6])
def test_the_servo_settles_a_block_at_the_springs_in_series(target):
    a = block()
    steps, settled = servo(a, config_of(a), target, axes=(0, 1, 2))
    assert settled
    assert steps >= 5 * crossing_steps(a, 2 * R * N)  # the settle window, at least
    assert np.all(a.walls.vel == 0.0)
    for axis in range(3):
        stress = wall_stress(a, axis)
        assert abs(stress - target) <= SERVO_TOL * target
        # each column: 2 wall contacts and N - 1 sphere contacts in series carrying the column's share of the force
        low, high = PAIRS[axis]
        span = a.walls.pos[high] - a.walls.pos[low]
        area = np.prod(np.delete(np.diff(wall_box(a), axis=1)[:, 0], axis))
        force = stress * area / N**2
        shortening = force * (2 / WALL_KN + (N - 1) / KN)
        assert 2 * R * N - span == pytest.approx(shortening, rel=0.01)  # measured 0.1 %


def test_a_servo_that_cannot_reach_its_target_reports_it():
    a = block()
    for wall in (G.X_LOW, G.X_HIGH):  # nothing holds the block along x: it spreads, the stress stays 0
        a.remove_wall(wall)
    steps, settled = servo(a, config_of(a), 1e5, axes=(0,))
    assert not settled
    assert steps >= 150 * crossing_steps(a, 2 * R * N)


def test_cell_order_numbers_layer_by_layer_then_row_by_row_then_along_x():
    """The order's keys (z layer, y row, x) never decrease, and it is a permutation."""
    from dem.spheres.packing import cell_order

    pos = np.random.default_rng(3).uniform(0.0, 0.05, (3000, 3))
    cell = 0.004
    order = cell_order(pos, cell)
    assert np.array_equal(np.sort(order), np.arange(len(pos)))
    dl, dr, dx = (np.diff(np.floor(pos[order, 2] / cell)), np.diff(np.floor(pos[order, 1] / cell)),
                  np.diff(pos[order, 0]))
    assert np.all((dl > 0) | ((dl == 0) & ((dr > 0) | ((dr == 0) & (dx > 0)))))


def test_the_fill_is_numbered_in_cell_order_with_its_radii_kept():
    """``new_assembly`` has the fill's spheres (each centre with its radius), numbered by z layer, then y row,
    of the largest final diameter, then x."""
    from dem.spheres.genesis import FILL_FRACTION, new_assembly
    from dem.spheres.packing import PLACEMENT_TRIES, random_fill, sample_radii

    config = CubeConfig(size="quick")
    a, final = new_assembly(config)
    rng = np.random.default_rng(config.seed)  # the draws new_assembly makes, in its order
    radii = sample_radii(config.cube_side_m, config.porosity, config.r_min, config.radius_ratio, rng)
    pos = random_fill(FILL_FRACTION * radii, config.cube_side_m, int(rng.integers(2**31 - 1)), PLACEMENT_TRIES)
    spheres = np.column_stack([a.spheres.pos, final])
    np.testing.assert_array_equal(np.unique(spheres, axis=0), np.unique(np.column_stack([pos, radii]), axis=0))
    np.testing.assert_array_equal(a.spheres.radius, FILL_FRACTION * final)
    cell = 2.0 * radii.max()
    layer, row = np.floor(a.spheres.pos[:, 2] / cell), np.floor(a.spheres.pos[:, 1] / cell)
    dl, dr, dx = np.diff(layer), np.diff(row), np.diff(a.spheres.pos[:, 0])
    assert np.all((dl > 0) | ((dl == 0) & ((dr > 0) | ((dr == 0) & (dx > 0)))))
    assert not np.array_equal(a.spheres.pos, pos)  # the fill's own order is another
