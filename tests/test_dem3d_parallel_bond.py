"""Two spheres held by a parallel bond (Potyondy & Cundall 2004): the cement's forces and moments against the
beam's closed forms, and the breaks at the stresses they give (docs/dem3d.md)."""

import math

import numpy as np
import pytest
from dem3d_helpers import DIRECTION, TANGENT, law, one_step, parallel_bond, two_spheres
from scipy.integrate import dblquad
from tolerances import ROUND_OFF

from dem.spheres import groups as G

PB_KN, PB_KS = 1e13, 4e12  # Pa/m
TENSILE, SHEAR = 20e6, 30e6  # Pa
MULTIPLIER = 0.8


def bonded_pair(tensile=TENSILE, shear=SHEAR):
    a = two_spheres(law(ks_over_kn=0.0), parallel_bond(PB_KN, PB_KS, MULTIPLIER, tensile, shear), bonded=True)
    a.run(1)  # at rest: the bond carries nothing
    return a


def cement(a):
    rb = MULTIPLIER * float(a.spheres.radius.min())
    return rb, math.pi * rb**2, math.pi * rb**4 / 4, math.pi * rb**4 / 2


def section_integral(f, rb):
    """The integral of f(r, phi) over the bond's circular cross-section (polar quadrature)."""
    return dblquad(lambda r, phi: f(r, phi) * r, 0.0, 2 * math.pi, 0.0, rb, epsabs=0.0, epsrel=1e-13)[0]


@pytest.mark.parametrize("roll,twist", [(2e-4, 0.0), (0.0, 3e-4)], ids=["roll", "twist"])
def test_roll_and_twist_give_the_beams_moments(roll, twist):
    """Over 50 steps the spheres roll against each other about TANGENT (no sliding at the contact: opposite
    spins), or sphere 1 twists about the normal. The bending moment is the integral of the normal stress
    kn theta y over the section, kn I theta; the twisting moment that of the shear stress ks theta r,
    ks J theta. (Both at once, the frame's twist turns the bending moment by half the twist angle.)"""
    a = bonded_pair(tensile=1e30, shear=1e30)
    rb, _, _, _ = cement(a)
    steps = 50
    w_roll = roll / (steps * a.dt)
    w_twist = twist / (steps * a.dt)
    for _ in range(steps):
        one_step(a, omega1=0.5 * w_roll * TANGENT + w_twist * DIRECTION, omega0=-0.5 * w_roll * TANGENT)
    bending = section_integral(lambda r, phi: PB_KN * roll * (r * math.sin(phi)) ** 2, rb)
    twisting = section_integral(lambda r, phi: PB_KS * twist * r * r, rb)
    scale = 1e-9 * max(bending, twisting)
    np.testing.assert_allclose(a.pairs.pb_bend[0], -bending * TANGENT, rtol=1e-9, atol=scale)
    assert a.pairs.pb_twist[0] == pytest.approx(-twisting, rel=1e-9, abs=scale)
    np.testing.assert_allclose(a.spheres.moment[1], -bending * TANGENT - twisting * DIRECTION, rtol=1e-9,
                               atol=scale)
    np.testing.assert_allclose(a.spheres.moment[0], -a.spheres.moment[1], rtol=ROUND_OFF, atol=scale)
    assert np.abs(a.pairs.pb_shear[0]).max() <= scale / rb and abs(a.pairs.pb_normal[0]) <= scale / rb  # N: round-off


def after_one_step(vel=(0.0, 0.0, 0.0), roll=0.0, twist=0.0, tensile=TENSILE, shear=SHEAR):
    """The bonded pair after one step that pulls sphere 1 by vel dt, rolls the pair by ``roll`` (rad) about
    TANGENT and twists sphere 1 by ``twist`` about the normal."""
    a = bonded_pair(tensile, shear)
    w = roll / a.dt
    one_step(a, vel1=np.asarray(vel) / a.dt, omega1=0.5 * w * TANGENT + twist / a.dt * DIRECTION,
             omega0=-0.5 * w * TANGENT)
    return a


@pytest.mark.parametrize("factor", [1 - 1e-9, 1 + 1e-9])
def test_tension_breaks_at_the_tensile_strength(factor):
    stretch = factor * TENSILE / PB_KN  # m: sigma = kn_pb x stretch
    a = after_one_step(vel=stretch * DIRECTION)
    _, area, _, _ = cement(a)
    if factor < 1:
        assert a.pairs.state[0] == G.BONDED
        assert a.pairs.pb_normal[0] == pytest.approx(-PB_KN * area * stretch, rel=ROUND_OFF)
    else:
        assert a.pairs.state[0] == G.UNBONDED and a.cracks[0, G.CRACK_MODE] == G.TENSILE
        assert a.pairs.pb_normal[0] == 0.0 and np.all(a.spheres.force == 0.0)


@pytest.mark.parametrize("factor", [1 - 1e-9, 1 + 1e-9])
def test_bending_breaks_at_the_stress_its_moment_gives(factor):
    """sigma_max = |M_b| R / I = kn_pb theta R, with a tension of 0.4 x the strength on top: 0.6 from the
    moment."""
    stretch = 0.4 * TENSILE / PB_KN
    rb = MULTIPLIER * 1e-3
    roll = factor * 0.6 * TENSILE / (PB_KN * rb)
    a = after_one_step(vel=stretch * DIRECTION, roll=roll)
    broken = a.pairs.state[0] == G.UNBONDED
    assert broken == (factor > 1)
    if broken:
        assert a.cracks[0, G.CRACK_MODE] == G.TENSILE
    else:
        _, area, inertia, _ = cement(a)
        sigma = -a.pairs.pb_normal[0] / area + np.linalg.norm(a.pairs.pb_bend[0]) * rb / inertia
        assert sigma == pytest.approx((0.4 + 0.6 * factor) * TENSILE, rel=1e-12)


@pytest.mark.parametrize("factor", [1 - 1e-9, 1 + 1e-9])
def test_twist_and_shear_break_at_the_shear_strength(factor):
    """tau_max = |F_s| / A + |M_t| R / J: half from a tangential slip (ks_pb x slip), half from a twist
    (ks_pb theta R)."""
    rb = MULTIPLIER * 1e-3
    slip = 0.5 * SHEAR / PB_KS
    twist = factor * 0.5 * SHEAR / (PB_KS * rb)
    a = after_one_step(vel=slip * TANGENT, twist=twist)
    broken = a.pairs.state[0] == G.UNBONDED
    assert broken == (factor > 1)
    if broken:
        assert a.cracks[0, G.CRACK_MODE] == G.SHEAR and tuple(a.broken) == (0, 1)
    else:
        _, area, _, polar = cement(a)
        np.testing.assert_allclose(a.pairs.pb_shear[0], -PB_KS * area * slip * TANGENT, rtol=1e-12)
        tau = np.linalg.norm(a.pairs.pb_shear[0]) / area + abs(a.pairs.pb_twist[0]) * rb / polar
        assert tau == pytest.approx((0.5 + 0.5 * factor) * SHEAR, rel=1e-12)
