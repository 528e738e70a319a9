"""Two spheres against the closed forms of the 3-D contact and bond laws: the normal force, the contact bond's
strengths, Coulomb sliding and the objectivity of the shear force under rigid rotation (docs/dem3d.md)."""

import math

import numpy as np
import pytest
from dem3d_helpers import BINORMAL, DIRECTION, KN, TANGENT, R, contact_bond, law, one_step, two_spheres
from scipy.spatial.transform import Rotation
from tolerances import ROUND_OFF

from dem.spheres import groups as G
from dem.spheres.laws import pair_vectors


def shear_force(a):
    """The first pair's shear force on j (N)."""
    return pair_vectors(a.pairs, 1)[1][0]


def test_normal_force_is_kn_times_overlap():
    a = two_spheres(law(), contact_bond(), gap=-2e-6)
    assert a.pairs.normal[0] == pytest.approx(KN * 2e-6, rel=ROUND_OFF)
    f = KN * 2e-6 * DIRECTION
    np.testing.assert_allclose(a.spheres.force, [-f, f], rtol=ROUND_OFF, atol=ROUND_OFF * KN * 2e-6)
    assert np.abs(a.spheres.moment).max() == 0.0


def test_separated_unbonded_spheres_carry_nothing():
    a = two_spheres(law(), contact_bond(), gap=1e-7)
    assert a.pairs.normal[0] == 0.0 and np.all(a.spheres.force == 0.0)


def test_contact_bond_breaks_in_tension_exactly_at_its_strength():
    strength = 40.0  # N
    at_strength = strength / KN  # the gap that stretches the bond to its strength
    intact = two_spheres(law(), contact_bond(normal=strength), gap=at_strength * (1 - 1e-9), bonded=True)
    assert intact.pairs.state[0] == G.BONDED and intact.n_cracks == 0
    assert -intact.pairs.normal[0] == pytest.approx(strength, rel=1e-8)
    broken = two_spheres(law(), contact_bond(normal=strength), gap=at_strength * (1 + 1e-9), bonded=True)
    assert broken.pairs.state[0] == G.UNBONDED and broken.n_cracks == 1
    assert tuple(broken.broken) == (1, 0)
    crack = broken.cracks[0]
    assert crack[G.CRACK_MODE] == G.TENSILE and crack[G.CRACK_STEP] == 0
    np.testing.assert_allclose(crack[G.CRACK_X:G.CRACK_Z + 1], (R + 0.5 * at_strength * (1 + 1e-9)) * DIRECTION,
                               rtol=ROUND_OFF)
    np.testing.assert_allclose(crack[G.CRACK_NX:G.CRACK_NZ + 1], DIRECTION, rtol=ROUND_OFF)
    assert broken.pairs.normal[0] == 0.0  # once broken and apart, nothing is carried


@pytest.mark.parametrize("factor,intact", [(1 - 1e-9, True), (1 + 1e-9, False)])
def test_contact_bond_breaks_in_shear_exactly_at_its_strength(factor, intact):
    strength = 40.0
    a = two_spheres(law(), contact_bond(shear=strength), bonded=True)
    speed = factor * strength / (a.law.ks * a.dt)  # one step of this tangential speed shears it to factor x S
    one_step(a, vel1=speed * TANGENT)
    if intact:
        assert a.pairs.state[0] == G.BONDED
        np.testing.assert_allclose(shear_force(a), -factor * strength * TANGENT, rtol=1e-12)
    else:
        assert a.pairs.state[0] == G.UNBONDED and a.cracks[0, G.CRACK_MODE] == G.SHEAR
        assert tuple(a.broken) == (0, 1)
        assert np.all(shear_force(a) == 0.0)  # broken at zero overlap: a frictional contact carrying nothing


def test_sliding_obeys_coulomb():
    """Sphere 1 pressed onto sphere 0 and dragged along the tangent: the shear force grows by ks v dt a step
    until it reaches mu Fn, then stays there, opposing the motion."""
    mu = 0.5
    a = two_spheres(law(friction=mu), contact_bond(), gap=-5e-6)
    speed = mu * KN * 5e-6 / (25 * a.law.ks * a.dt)  # m/s: sliding from the 25th step on
    stick = None
    for k in range(60):
        one_step(a, vel1=speed * TANGENT)
        fn = a.pairs.normal[0]
        fs = np.linalg.norm(shear_force(a))
        assert fs <= mu * fn * (1 + ROUND_OFF)
        if fs < mu * fn * (1 - 1e-9):
            assert stick is None  # no sticking again once sliding
            tilt = speed * a.dt * (k + 1) / (2 * R)  # the normal turns as sphere 1 moves: v_t = v cos(tilt)
            assert fs == pytest.approx(a.law.ks * speed * a.dt * (k + 1), rel=tilt**2)
        elif stick is None:
            stick = k
    assert stick is not None and stick < 59
    direction = shear_force(a) / np.linalg.norm(shear_force(a))
    assert direction @ TANGENT < -0.999  # opposing the drag (the normal turns a little as sphere 1 moves)


@pytest.mark.parametrize("axis", [BINORMAL, DIRECTION, (DIRECTION + TANGENT + BINORMAL) / math.sqrt(3)],
                         ids=["normal turns", "pure twist", "both"])
def test_shear_force_keeps_its_magnitude_and_turns_with_a_rigidly_rotating_pair(axis):
    """A bonded pair holding a shear force rotates rigidly by 1 rad about an axis across the normal, along it,
    or both; the stored shear force keeps its magnitude (both frame rotations are exact) and turns with the
    pair: per step the normal's rotation and the twist compose to the rigid rotation to third order in the
    step's angle (measured: 1e-11 rad after 1 rad about one axis, 3e-8 rad about the skew axis)."""
    a = two_spheres(law(), contact_bond(), bonded=True)
    one_step(a, vel1=1e-3 * TANGENT)  # a shear force along -TANGENT
    a.run(1)  # at rest: the frame of the displaced pair
    f0 = shear_force(a).copy()
    normal0 = a.pairs.normal[0]
    size = np.linalg.norm(f0)
    x0 = a.spheres.pos.copy()
    centre = x0.mean(axis=0)
    spin = np.asarray(axis) * (1.0 / (1000 * a.dt))  # 1 rad in 1000 steps
    for k in range(1, 1001):  # the spin of step k is the turn from step k - 1 to k (velocities lag by half a step)
        turn = Rotation.from_rotvec(spin * a.dt * k)
        a.spheres.pos[:] = centre + turn.apply(x0 - centre)
        a.spheres.vel[:] = np.cross(spin, a.spheres.pos - centre)
        a.spheres.omega[:] = spin
        a.run(1)
        assert np.linalg.norm(shear_force(a)) == pytest.approx(size, rel=1e-12)
    expected = Rotation.from_rotvec(spin * a.dt * 1000).apply(f0)
    angle = math.atan2(np.linalg.norm(np.cross(shear_force(a), expected)), shear_force(a) @ expected)
    print(f"angle between the shear force and the rigidly turned one after 1 rad in 1000 steps: {angle:.2e} rad")
    assert angle < 1000 * (1 / 1000) ** 3  # per step, the two rotations compose to the rigid one to O((w dt)^3)
    assert a.pairs.state[0] == G.BONDED
    assert abs(a.pairs.normal[0] - normal0) <= ROUND_OFF * KN * R  # the distance is kept


@pytest.mark.parametrize("twist", [0.0, 5e-5, -0.2], ids=["no twist", "small twist", "finite twist"])
def test_frame_rotation_is_the_rotation_taking_the_old_normal_onto_the_new_then_the_twist(twist):
    """``rotate_with_frame`` against scipy's rotations for a finite turn of the normal (0.3 rad): the tangential
    vector turned about o x n by the angle between the normals, then about n by the twist (none, small, or
    finite and negative)."""
    from dem.spheres.laws import rotate_with_frame

    old = np.array([0.36, -0.48, 0.8])
    axis = np.cross(old, [1.0, 0.0, 0.0])
    align = Rotation.from_rotvec(0.3 * axis / np.linalg.norm(axis))
    new = align.apply(old)
    v = np.cross(old, [0.2, 0.7, -0.1])  # in the old tangent plane (N)
    expected = Rotation.from_rotvec(twist * new).apply(align.apply(v))
    rows = np.array([v, v])
    rotate_with_frame(rows, 1, *old, *new, twist)
    np.testing.assert_allclose(rows[1], expected, rtol=0, atol=ROUND_OFF * np.linalg.norm(v))
    assert abs(rows[1] @ new) <= ROUND_OFF * np.linalg.norm(v)  # in the new tangent plane
    np.testing.assert_array_equal(rows[0], v)  # the other rows are not touched


@pytest.mark.parametrize("angle", [0.0, 1e-9, -3e-6, 2e-4, -9.99e-3, 1e-2, 0.7, -2.5])
def test_cos_sin_of_the_twist_are_the_librarys_to_round_off(angle):
    """The twist's cosine and sine: below ``SMALL_ANGLE`` a Taylor series whose first omitted term is below
    2.5e-21, at and above it the library's; both within round-off of math.cos and math.sin."""
    from dem.spheres.laws import cos_sin

    c, s = cos_sin(angle)
    assert abs(c - math.cos(angle)) <= 4e-16 and abs(s - math.sin(angle)) <= 4e-16 * max(abs(angle), 1e-300)


@pytest.mark.parametrize("capacity", [10, 3])
def test_the_crack_log_takes_the_breaks_in_pair_order_through_whole_words_and_the_tail(capacity):
    """Breaks flagged in the first and last pair of an 8-pair word, inside one, and in the tail after the last
    whole word (21 pairs) are logged in pair order with their point and normal, and counted by mode; a log with
    room for 3 counts all five and writes the first three."""
    from dem.spheres.laws import log_cracks

    n, n_pairs = 30, 21
    pos = np.column_stack([np.arange(n) * 1e-3, np.zeros(n), np.zeros(n)])
    radius = np.full(n, 0.5e-3)
    spheres = G.Spheres(pos, np.zeros((n, 3)), np.zeros((n, 3)), radius, np.ones(n), np.ones(n),
                        np.zeros(n, np.bool_), np.zeros((n, 3)), np.zeros((n, 3)))
    cap = G.LANES
    i = np.arange(cap, dtype=np.int64) % (n - 1)
    vectors = np.zeros((1, G.N_VECTORS * G.LANES))
    vectors[0, G.NORMAL_X * G.LANES:(G.NORMAL_X + 1) * G.LANES] = 1.0  # every normal along x
    pairs = G.Pairs(i, i + 1, np.zeros(cap, np.int8), vectors, np.zeros(cap), np.zeros(cap), np.zeros((cap, 3)),
                    np.zeros(cap), np.zeros((cap, 3)))
    broke = np.zeros(cap, np.int8)
    flagged = {0: G.TENSILE, 7: G.SHEAR, 8: G.TENSILE, 13: G.SHEAR, 20: G.TENSILE, 22: G.SHEAR}  # 22: not listed
    for c, mode in flagged.items():
        broke[c] = mode
    contacts = G.Contacts(np.zeros((1, G.N_OUTPUTS * G.LANES)), broke, np.zeros((G.CHUNKS, G.N_LANE_ROWS * G.LANES)))
    recorders = G.Recorders(1, np.zeros((1, G.N_REC)), np.zeros((capacity, G.N_CRACK)), np.zeros(2, np.int64))
    assert log_cracks(7, n_pairs, spheres, pairs, contacts, recorders, 0) == 5
    assert recorders.broken.tolist() == [3, 2]
    logged = [c for c in sorted(flagged) if c < n_pairs][:capacity]
    rows = recorders.cracks[: len(logged)]
    assert rows[:, G.CRACK_STEP].tolist() == [7] * len(logged)
    assert rows[:, G.CRACK_MODE].tolist() == [flagged[c] for c in logged]
    np.testing.assert_allclose(rows[:, G.CRACK_X], (np.array(logged) + 0.5) * 1e-3, rtol=ROUND_OFF)
    assert rows[:, G.CRACK_NX].tolist() == [1.0] * len(logged)
    assert not recorders.cracks[len(logged):].any()
