"""Two-disk checks of the contact and bond laws, energy and damping (Cundall & Strack; PFC contact bond)."""

import math

import numpy as np
import pytest
from dem_helpers import R, config, kinetic_energy, two_disks

from dem import kernels as K


def test_normal_force_is_kn_times_overlap():
    cfg = config()
    s = two_disks(cfg, gap=-2e-6)
    assert s.normal[0] == pytest.approx(cfg.kn_N_m * 2e-6, rel=1e-12)
    np.testing.assert_allclose(s.force, [[-cfg.kn_N_m * 2e-6, 0.0], [cfg.kn_N_m * 2e-6, 0.0]], rtol=1e-12)


def test_separated_unbonded_disks_carry_nothing():
    s = two_disks(config(), gap=+1e-6)
    assert s.normal[0] == 0.0 and np.all(s.force == 0.0)


def _tension_after(gap, cfg):
    s = two_disks(cfg, gap=gap, bonded=True)
    s.run(1, 1)
    return s


def test_bond_breaks_in_tension_exactly_at_its_strength():
    cfg = config()
    at_strength = cfg.bond_normal_N / cfg.kn_N_m  # gap that stretches the bond to its strength
    intact = _tension_after(at_strength * (1 - 1e-9), cfg)
    assert intact.state[0] == K.BONDED
    assert -intact.normal[0] == pytest.approx(cfg.bond_normal_N, rel=1e-8)
    broken = _tension_after(at_strength * (1 + 1e-9), cfg)
    assert broken.state[0] == K.UNBONDED and broken.n_cracks == 1
    assert broken.cracks[0, 3] == K.TENSILE
    assert broken.normal[0] == 0.0  # once broken and apart, nothing is carried
    assert broken.cracks[0, 1] == pytest.approx(R + 0.5 * at_strength, rel=1e-6)  # at the contact point


def test_bond_breaks_in_shear_exactly_at_its_strength():
    cfg = config()
    s = two_disks(cfg, gap=0.0, bonded=True)
    v = 1e-3  # m/s tangential (along t = +y for n = +x)
    per_step = cfg.ks_N_m * v * s.dt
    expected_break = math.floor(cfg.bond_shear_N / per_step) + 1
    for k in range(1, expected_break + 2):
        s.vel[1] = (0.0, v)
        s.run(1, 1)
        if s.state[0] != K.BONDED:
            break
        assert abs(s.shear[0]) == pytest.approx(per_step * k, rel=1e-9)
        assert abs(s.shear[0]) <= cfg.bond_shear_N
    assert k == expected_break
    assert s.cracks[0, 3] == K.SHEAR


def test_sliding_after_breaking_obeys_coulomb():
    cfg = config(bond_shear_N=200.0)
    s = two_disks(cfg, gap=-1e-6, bonded=True)
    limit = cfg.friction * cfg.kn_N_m * 1e-6  # 577 N > the bond's shear strength
    shear, bonded = [], []
    for _ in range(2000):
        s.vel[1] = (0.0, 1e-2)
        s.run(1, 1)
        shear.append(abs(s.shear[0]))
        bonded.append(s.state[0] == K.BONDED)
    shear, bonded = np.array(shear), np.array(bonded)
    assert bonded[0] and not bonded[-1] and s.cracks[0, 3] == K.SHEAR
    assert shear[bonded].max() <= cfg.bond_shear_N
    assert np.all(shear <= limit * (1 + 1e-12))
    assert shear[-1] == pytest.approx(limit, rel=1e-12)  # sliding at mu Fn
    assert np.sum(np.isclose(shear, limit, rtol=1e-12)) > 100


def _collision_energy_error(dt_fraction):
    cfg = config(local_damping=0.0, friction_deg=0.0)
    s = two_disks(cfg, gap=1e-7, fixed=False)
    s.dt = dt_fraction * s.dt_critical
    s.vel[0] = (0.05, 0.0)
    s.vel[1] = (-0.05, 0.0)
    e0 = kinetic_energy(s)
    for _ in range(200):
        s.run(50, 50)
        if s.vel[0, 0] < 0 and s.normal[0] == 0.0:
            break
    assert s.vel[0, 0] < 0 < s.vel[1, 0]  # they bounced
    return abs(kinetic_energy(s) - e0) / e0


def test_undamped_collision_conserves_energy_to_the_integrator_order():
    coarse, fine = _collision_energy_error(0.2), _collision_energy_error(0.05)
    assert coarse < 5e-3
    assert fine < coarse / 2  # the error falls with the step


def test_local_damping_removes_the_predicted_energy_per_half_cycle():
    """A bonded pair oscillating about its rest length: with local damping alpha the amplitude
    ratio per half cycle is sqrt((1 - alpha) / (1 + alpha)) (the force is scaled by (1 - alpha)
    while it accelerates the disk and by (1 + alpha) while it brakes it)."""
    alpha = 0.3
    cfg = config(local_damping=alpha, bond_normal_N=1e9, bond_shear_N=1e9, ks_N_m=0.0)
    s = two_disks(cfg, gap=-1e-6, bonded=True, fixed=False)
    s.fixed[0] = True
    s.dt = 0.01 * s.dt_critical
    gaps = []
    for _ in range(20000):
        s.run(1, 1)
        gaps.append(s.pos[1, 0] - 2 * R)
    gaps = np.array(gaps)
    first_max = gaps[(np.diff(np.sign(np.diff(gaps))) < 0).nonzero()[0][0] + 1]
    assert first_max / 1e-6 == pytest.approx(math.sqrt((1 - alpha) / (1 + alpha)), rel=1e-2)


def _parallel(**kw):
    base = dict(bond_model="parallel", pb_kn_Pa_m=1e12, pb_ks_Pa_m=1e11, pb_tensile_Pa=4e7, pb_shear_Pa=4e7,
                ks_N_m=0.0)
    return config(**{**base, **kw})


def _drive(s, velocity=(0.0, 0.0), omega=0.0, steps=100000):
    """Impose the motion of disk 1 step by step until the bond breaks; returns the last intact pb forces."""
    last = None
    for k in range(1, steps + 1):
        s.vel[1] = velocity
        s.omega[1] = omega
        s.run(1, 1)
        if s.state[0] != K.BONDED:
            return k, last
        last = s.pb[0].copy()
    raise AssertionError("the parallel bond never broke")


def test_parallel_bond_breaks_in_tension_at_its_strength():
    cfg = _parallel()
    s = two_disks(cfg, gap=0.0, bonded=True)
    area = 2 * R * cfg.thickness_m
    v = 1e-2
    per_step = cfg.pb_kn_Pa_m * area * v * s.dt
    k, last = _drive(s, velocity=(v, 0.0))
    assert k == math.ceil(cfg.pb_tensile_Pa * area / per_step - 1e-9)
    assert last[0] == pytest.approx(-per_step * (k - 1), rel=1e-9)  # Fn = -kn_pb A (separation)
    assert s.cracks[0, 3] == K.TENSILE


def test_parallel_bond_resists_bending_and_breaks_at_the_outer_fibre():
    """Relative rotation theta gives M = -kn_pb I theta; tension at the outer fibre |M| R / I breaks it."""
    cfg = _parallel(pb_ks_Pa_m=0.0)
    s = two_disks(cfg, gap=0.0, bonded=True)
    inertia = 2.0 / 3.0 * R**3 * cfg.thickness_m
    omega = 100.0  # rad/s
    per_step = cfg.pb_kn_Pa_m * inertia * omega * s.dt
    k, last = _drive(s, omega=omega)
    assert last[2] == pytest.approx(-per_step * (k - 1), rel=1e-9)
    assert abs(last[2]) * R / inertia < cfg.pb_tensile_Pa <= per_step * k * R / inertia * (1 + 1e-9)
    assert s.cracks[0, 3] == K.TENSILE


def test_parallel_bond_breaks_in_shear_at_its_strength():
    cfg = _parallel(pb_tensile_Pa=1e12)
    s = two_disks(cfg, gap=0.0, bonded=True)
    area = 2 * R * cfg.thickness_m
    v = 0.1
    per_step = cfg.pb_ks_Pa_m * area * v * s.dt
    k, last = _drive(s, velocity=(0.0, v))
    assert abs(last[1]) == pytest.approx(per_step * (k - 1), rel=1e-9)
    assert k == math.ceil(cfg.pb_shear_Pa * area / per_step - 1e-9)
    assert s.cracks[0, 3] == K.SHEAR


def test_bonded_pair_survives_neighbour_list_rebuilds_beyond_the_skin():
    """A bond stretched past the Verlet skin stays in the pair list, still bonded and in tension."""
    cfg = config(bond_normal_N=1e12, bond_shear_N=1e12)
    s = two_disks(cfg, gap=0.0, bonded=True)
    stretch = 3 * s.skin  # well past the candidate range ri + rj + skin
    s.pos[1, 0] += stretch
    s.run(1, 1, rebuild_first=True)
    assert s.n_pairs == 1 and s.state[0] == K.BONDED
    assert s.normal[0] == pytest.approx(-cfg.kn_N_m * stretch, rel=1e-12)
    # an unbonded pair that far apart is dropped by the rebuild
    t = two_disks(config(), gap=0.0)
    t.pos[1, 0] += stretch
    t.run(1, 1, rebuild_first=True)
    assert t.n_pairs == 0
