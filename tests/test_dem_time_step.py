"""The critical time step is a bound: bonded hexagonal lattices, ks / kn = 0, 0.2083, 1, with and without local
damping, are stable just below it, and their measured stability limit lies above it (docs/dem.md, "The time
step")."""

import copy
import math

import numpy as np
import pytest
from dem_helpers import config, kinetic_energy, lattice

from dem.errors import Diverged
from dem.params import DemConfig
from dem.specimen import critical_time_step, default_time_step

KN = 1e9
STEPS = 3000
"""Steps of one stability trial: an unstable mode grows by at least 1 + 2 sqrt(2 eps) a step at eps above the
limit (central differences), 1e3-fold within 3000 steps for eps >= 1e-5."""
GROWTH = 10.0
"""A trial is unstable when the kinetic energy ends above GROWTH x its start (or the run diverges): a stable
undamped lattice keeps its energy, exchanging at most all of it with the springs (a factor 1 / (1 - (omega dt /
2)^2) in the discrete energy, below 2 at 0.7 x the limit), a damped one loses it."""


def hex_lattice(ks_over_kn: float, damping: float):
    cfg = config(kn_N_m=KN, ks_N_m=ks_over_kn * KN, local_damping=damping, bond_normal_N=1e12,
                 bond_shear_N=1e12, friction_deg=0.0)
    return lattice("hex", 8, 8, cfg)


def unit(spec) -> float:
    """2 sqrt(m / kn) of the lattice's disks (s)."""
    return 2 * math.sqrt(float(spec.mass[0]) / KN)


def stable(base, dt: float, steps: int = STEPS) -> bool:
    s = copy.deepcopy(base)
    rng = np.random.default_rng(7)
    s.vel[:] = rng.normal(0.0, 1e-3, s.vel.shape)  # m/s: every mode excited, none of the highest left out
    s.omega[:] = rng.normal(0.0, 1e-3 / float(s.radius[0]), s.omega.shape)
    s.dt = dt
    start = kinetic_energy(s)
    try:
        s.run(steps, steps)
    except Diverged:
        return False
    return kinetic_energy(s) <= GROWTH * start


def stability_limit(base) -> float:
    """The largest stable step (s), by bisection to 0.5 % between the critical step and 3 x it."""
    lo, hi = base.dt_critical, 3 * base.dt_critical
    assert stable(base, lo) and not stable(base, hi)
    while hi / lo > 1.005:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(base, mid) else (lo, mid)
    return lo


CASES = [(ks, damping) for ks in (0.0, 0.2083, 1.0) for damping in (0.0, 0.7)]


@pytest.mark.parametrize("ks_over_kn,damping", CASES)
def test_the_critical_step_is_below_the_measured_stability_limit(ks_over_kn, damping):
    base = hex_lattice(ks_over_kn, damping)
    critical = base.dt_critical
    assert stable(base, 0.99 * critical, steps=20_000)
    limit = stability_limit(base)
    print(f"ks/kn {ks_over_kn}, damping {damping}: critical {critical / unit(base):.4f}, "
          f"measured limit {limit / unit(base):.4f} x 2 sqrt(m / kn)")
    assert critical < limit


def test_the_default_step_of_the_paper_configuration_is_the_earlier_one():
    """0.4 x the earlier bound 2 sqrt(m / ((1 + alpha) 6 kn)), bit for bit, for the paper's disks."""
    c = DemConfig()
    for r in (c.r_min_m, 0.45e-3, 0.9 * c.r_min_m):
        m = c.density_kg_m3 * math.pi * r**2 * c.thickness_m
        earlier = 2.0 * math.sqrt(m / ((1.0 + c.local_damping) * (6.0 * c.kn_N_m)))
        assert default_time_step(c, r) == 0.4 * earlier
        assert critical_time_step(c, r) == pytest.approx(earlier / math.sqrt(2), rel=1e-15)
