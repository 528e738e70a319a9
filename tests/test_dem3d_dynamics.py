"""The 3-D step as a whole: undamped energy conservation to the integrator's order, the critical-step bound
against measured stability limits, serial and parallel runs bit for bit, and the return codes
(docs/dem3d.md)."""

import copy
import math

import numpy as np
import pytest
from dem3d_helpers import KN, R, contact_bond, lattice, law, parallel_bond

from dem.errors import Diverged
from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.laws import contact_outputs


def shaken(a, seed=7, speed=1e-3):
    """Random velocities (m/s) and spins (rad/s) of the given size on every sphere: every mode excited."""
    rng = np.random.default_rng(seed)
    a.spheres.vel[:] = rng.normal(0.0, speed, a.spheres.vel.shape)
    a.spheres.omega[:] = rng.normal(0.0, speed / R, a.spheres.omega.shape)
    return a


def energy_error(base, dt, duration):
    """Largest relative change of the total energy over ``duration`` (s), measured at whole steps: the
    potential energy of the positions x_n, the kinetic energy of the mean of the half-step velocities."""
    a = copy.deepcopy(base)
    a.dt = dt
    energies = []
    for _ in range(round(duration / dt)):
        pos, vel, omega = a.spheres.pos.copy(), a.spheres.vel.copy(), a.spheres.omega.copy()
        a.run(1)
        kinetic = a.kinetic_energy(0.5 * (vel + a.spheres.vel), 0.5 * (omega + a.spheres.omega))
        energies.append(kinetic + a.potential_energy(pos))
    energies = np.array(energies)
    return np.abs(energies - energies[0]).max() / energies[0]


@pytest.mark.parametrize("bond", ["contact", "parallel"])
def test_undamped_energy_error_falls_as_dt_squared(bond):
    chosen = contact_bond() if bond == "contact" else parallel_bond(kn=2e12, ks=8e11)
    base = shaken(lattice("fcc", (2, 2, 2), law(0.2083), chosen))
    dt0 = 0.5 * base.dt_critical
    duration = 400 * dt0
    errors = [energy_error(base, dt0 / 2**k, duration) for k in range(3)]
    order = np.polyfit(np.log([1, 0.5, 0.25]), np.log(errors), 1)[0]
    print(f"{bond} bonds: energy error {errors[0]:.2e}, {errors[1]:.2e}, {errors[2]:.2e} at dt0 "
          f"(0.5 x critical), dt0/2, dt0/4: order {order:.3f}")
    assert 1.9 < order < 2.1


STEPS = 3000
"""Steps of one stability trial (as in 2-D: an unstable mode grows by at least 1 + 2 sqrt(2 eps) a step at eps
above the limit, 1e3-fold within 3000 steps for eps >= 1e-5)."""
GROWTH = 10.0
"""A trial is unstable when the kinetic energy ends above GROWTH x its start (or the run diverges)."""


def stable(base, dt, steps=STEPS):
    a = shaken(copy.deepcopy(base))
    a.dt = dt
    start = a.kinetic_energy()
    try:
        a.run(steps)
    except Diverged:
        return False
    return bool(a.kinetic_energy() <= GROWTH * start)


def stability_limit(base):
    """The largest stable step (s): doubling from the critical step until unstable, then bisection to 0.5 %."""
    lo = base.dt_critical
    hi = 2 * lo
    while stable(base, hi):
        lo, hi = hi, 2 * hi
    while hi / lo > 1.005:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(base, mid) else (lo, mid)
    return lo


@pytest.mark.parametrize("ks_over_kn", [0.0, 0.2083, 1.0])
@pytest.mark.parametrize("damping", [0.0, 0.7])
def test_the_critical_step_is_below_the_measured_stability_limit(ks_over_kn, damping):
    """A bonded FCC block (12 contacts inside): stable at 0.99 x the bound over 20 000 steps, and its measured
    limit lies above the bound."""
    base = lattice("fcc", (3, 3, 3), law(ks_over_kn, damping=damping), contact_bond())
    critical = base.dt_critical
    assert stable(base, 0.99 * critical, steps=20_000)
    limit = stability_limit(base)
    unit = 2 * math.sqrt(float(base.spheres.mass[0]) / KN)
    print(f"ks/kn {ks_over_kn}, damping {damping}: bound {critical / unit:.4f}, measured limit "
          f"{limit / unit:.4f} x 2 sqrt(m / kn)")
    assert critical < limit


def loaded_block(cells=5, seed=3):
    """A jittered FCC block with contact bonds of mixed strength, friction, and platens closing fast: in
    300 steps bonds break in both modes and the pair list is rebuilt."""
    a = lattice("fcc", (cells,) * 3, law(0.2083, friction=0.36, damping=0.7), contact_bond(0.5, 0.5))
    rng = np.random.default_rng(seed)
    a.spheres.pos[:] += rng.uniform(-1e-3, 1e-3, a.spheres.pos.shape) * R
    z = a.spheres.pos[:, 2]
    a.set_wall(G.BOTTOM, z.min() - R, 2 * KN, 0.4 * KN, friction=0.36, vel=0.0)
    a.set_wall(G.TOP, z.max() + R, 2 * KN, 0.4 * KN, friction=0.36)
    for wall, axis, side in ((G.X_LOW, 0, -1), (G.X_HIGH, 0, 1), (G.Y_LOW, 1, -1), (G.Y_HIGH, 1, 1)):
        edge = a.spheres.pos[:, axis].max() if side > 0 else a.spheres.pos[:, axis].min()
        a.set_wall(wall, edge + side * 1.02 * R, KN, 0.0)
    a.bond_to_wall(G.BOTTOM)
    a.set_time_step()
    speed = 0.5 * R / (300 * a.dt)
    a.walls.vel[G.TOP], a.walls.vel[G.BOTTOM] = -speed, speed
    return a


def test_serial_and_parallel_runs_are_identical_bit_for_bit():
    serial, parallel = loaded_block(), loaded_block()
    serial.run(300, threads=1, record_every=50)
    rows = parallel.run(300, threads=2, record_every=50)
    assert serial.rebuilds > 0 and serial.broken.min() > 0  # the test exercises rebuilds and both break modes
    for group in ("spheres", "pairs", "walls"):
        for name, x in getattr(serial, group)._asdict().items():
            assert np.array_equal(x, getattr(getattr(parallel, group), name)), f"{group}.{name}"
    n = serial.n_pairs  # the contacts' forces and moments (beyond the list: no pair's, not compared)
    for x, y in zip(contact_outputs(serial.contacts, n), contact_outputs(parallel.contacts, n)):
        assert np.array_equal(x, y)
    assert np.array_equal(serial.contacts.broke, parallel.contacts.broke)
    assert np.array_equal(serial.cracks, parallel.cracks) and serial.n_cracks == parallel.n_cracks
    assert serial.n_pairs == parallel.n_pairs and len(rows) == 6


def test_a_removed_wall_carries_nothing_from_then_on():
    """Side walls touched by the block are removed mid-run: their contacts are cleared, and their slots and
    reactions stay zero while the block spreads against where they were."""
    a = loaded_block()
    a.run(100)
    removed = (G.X_LOW, G.Y_HIGH)
    assert all(np.count_nonzero(a.walls.normal_force[:, w]) > 0 for w in removed)  # they held the block
    for w in removed:
        a.remove_wall(w)
    a.run(100)
    for w in removed:
        assert not a.walls.normal_force[:, w].any() and not a.walls.shear[:, w].any()
        assert not a.walls.force[w].any()
    assert np.count_nonzero(a.walls.normal_force[:, G.X_HIGH]) > 0  # the walls kept still touch


def test_a_full_pair_list_is_reported_not_overrun():
    pos = np.array([[0.0, 0.0, 0.0], [1.5 * R, 0.0, 0.0], [0.0, 1.5 * R, 0.0]])
    with pytest.raises(RuntimeError, match="pair list overflow"):
        Assembly(pos, np.full(3, R), 2500.0, law(), contact_bond(), pairs_per_sphere=0)


def test_a_position_that_is_not_a_number_is_reported_as_diverged():
    a = lattice("sc", (2, 2, 2), law(), contact_bond())
    a.spheres.pos[3, 1] = np.nan
    with pytest.raises(Diverged, match="not finite"):
        a.run(5)
    b = lattice("sc", (2, 2, 2), law(), contact_bond())
    b.spheres.vel[0, 0] = 1e160 / b.dt
    with pytest.raises(Diverged):
        b.run(3)
