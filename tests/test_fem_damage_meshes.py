"""The damage solver on meshes that are not uniform tensor grids (the O-grid cylinder of fem.specimens): the
per-element operators equal the shared ones on a uniform mesh, and uniform stress gives the closed-form peak."""

import numpy as np
import pytest
from tolerances import solved

from fem import damage_solve, gauss_points
from fem.damage import DamageConfig
from fem.elasticity import assemble
from fem.specimens import SpecimenShape, specimen_mesh

QUIET = lambda _: None  # noqa: E731


def test_per_element_operators_equal_the_shared_ones_on_a_uniform_mesh(monkeypatch):
    system = assemble(specimen_mesh(SpecimenShape.prism(0.05, 0.05, 0.05), 4), 3e9, 0.2)
    config = DamageConfig(stop_fraction=0.8)
    shared = damage_solve.DamageSolver(system, "fixed", config)
    assert shared.op.uniform
    monkeypatch.setattr(gauss_points, "translates_of_first", lambda _: False)
    own = damage_solve.DamageSolver(system, "fixed", config)
    assert not own.op.uniform
    u = np.random.default_rng(0).normal(size=system.K.shape[0]) * 1e-5
    assert np.allclose(own.op.strain(u), shared.op.strain(u), rtol=1e-12, atol=1e-18)
    integrity = np.random.default_rng(1).uniform(0.1, 1.0, (own.op.nelems, own.op.npoints))
    assert abs(own.op.assemble(integrity) - shared.op.assemble(integrity)).max() <= 1e-9 * abs(shared.op.K).max()
    a, b = own.run(progress=QUIET), shared.run(progress=QUIET)
    # two runs of the secant iteration on operators equal to round-off: equal to 2e-15 (peak) and 7e-12 (d) while
    # they take the same steps, within the iteration's tol should one accept a step the other cuts back
    assert a.peak.force_N == pytest.approx(b.peak.force_N, rel=solved(config.solver.tol))
    assert np.allclose(a.final_state.d, b.final_state.d, atol=solved(config.solver.tol))


def test_frictionless_cylinder_peaks_at_twice_the_shear_limit():
    """Frictionless platens leave the cylinder in uniaxial stress: the Tresca shear onset (sigma / 2 = f_s) is
    reached everywhere at once, and the peak is 2 f_s whatever the O-grid's element shapes."""
    shape = SpecimenShape.cylinder(0.1, 0.2)
    mesh = specimen_mesh(shape, 4)
    config = DamageConfig(stop_fraction=0.8)
    solver = damage_solve.DamageSolver(assemble(mesh, 30e9, 0.2), "both-frictionless", config)
    assert not solver.op.uniform
    run = solver.run(progress=QUIET)
    area = mesh.volume_m3 / shape.height_m
    assert run.peak.force_N / area == pytest.approx(2 * config.shear_limit_Pa, rel=1e-6)
    h = solver.op.element_size_m
    assert h.shape == (solver.op.nelems, 1) and np.ptp(h) > 0  # each element its own crack band
