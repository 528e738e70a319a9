"""The contact-bond laws in blocks of lanes (dem/spheres/laws.py, ``contact_range``: gathered, computed without
branches so that the compiler spreads them over SIMD lanes, written back) against the same laws one pair at a
time (``pair_laws``), bit for bit, on a state that takes every path: bonded and unbonded contacts, sliding,
pairs apart, new pairs, bonds breaking in both modes, a twist above ``SMALL_ANGLE``, a last block not full."""

import copy

import numpy as np
from dem3d_helpers import R, contact_bond, lattice, law

from dem.spheres import groups as G
from dem.spheres.laws import SMALL_ANGLE, contact_outputs, contact_range, pair_laws, pair_vectors


def shaken_block():
    """A jittered bonded FCC block, friction 0.36, bonds of 0.5 N, shaken hard: velocities of 0.05 m/s and
    spins of 50 rad/s, and one pair spinning about its normal fast enough to twist by 2 SMALL_ANGLE a step."""
    a = lattice("fcc", (3, 3, 3), law(0.2083, friction=0.36), contact_bond(0.5, 0.5))
    rng = np.random.default_rng(11)
    a.spheres.pos[:] += rng.uniform(-2e-3, 2e-3, a.spheres.pos.shape) * R
    a.spheres.vel[:] = rng.normal(0.0, 0.05, (a.n, 3))
    a.spheres.omega[:] = rng.normal(0.0, 50.0, (a.n, 3))
    a.refresh_pairs()
    i, j = a.pairs.i[0], a.pairs.j[0]
    normal = a.spheres.pos[j] - a.spheres.pos[i]
    normal /= np.linalg.norm(normal)
    spin = 2 * SMALL_ANGLE / a.dt * normal  # twist = dt (w_i + w_j) . n / 2
    a.spheres.omega[i], a.spheres.omega[j] = spin, spin
    return a


def laws_step(a, blocks: bool) -> None:
    """One step of the laws (by blocks, or pair by pair), then the spheres moved by their velocities."""
    args = (a.dt, a.spheres, a.pairs, a.contacts, a.law, a.bond)
    if blocks:
        contact_range(0, a.n_pairs, *args, a.contacts.lanes[0])
    else:
        pair_laws(0, a.n_pairs, *args)
    a.spheres.pos[:] += a.spheres.vel * a.dt


def test_the_blocks_of_lanes_give_the_bits_of_the_pair_by_pair_laws():
    by_blocks = shaken_block()
    by_pairs = copy.deepcopy(by_blocks)
    n = by_blocks.n_pairs
    assert n % G.LANES != 0 and n > 2 * G.LANES  # full blocks and a last one not full
    broke = np.zeros(3, dtype=int)
    for step in range(40):
        laws_step(by_blocks, blocks=True)
        laws_step(by_pairs, blocks=False)
        for name, x in by_pairs.pairs._asdict().items():
            if name != "vectors":
                assert np.array_equal(getattr(by_blocks.pairs, name)[:n], x[:n]), f"step {step}: pairs.{name}"
        for x, y in zip(pair_vectors(by_blocks.pairs, n), pair_vectors(by_pairs.pairs, n)):
            assert np.array_equal(x, y), f"step {step}: pair vectors"
        for x, y in zip(contact_outputs(by_blocks.contacts, n), contact_outputs(by_pairs.contacts, n)):
            assert np.array_equal(x, y), f"step {step}: contact outputs"
        assert np.array_equal(by_blocks.contacts.broke[:n], by_pairs.contacts.broke[:n]), f"step {step}: broke"
        broke += np.bincount(by_pairs.contacts.broke[:n], minlength=3)
    p = by_pairs.pairs
    unbonded = p.state[:n] == G.UNBONDED
    sliding = unbonded & (p.normal[:n] > 0) & np.isclose(np.linalg.norm(pair_vectors(p, n)[1], axis=1),
                                                          0.36 * p.normal[:n], rtol=1e-12)
    apart = unbonded & (p.normal[:n] == 0)
    assert broke[G.TENSILE] > 0 and broke[G.SHEAR] > 0  # both modes broke, through pair_laws
    assert sliding.any() and apart.any() and (p.state[:n] == G.BONDED).any()  # every other path taken
