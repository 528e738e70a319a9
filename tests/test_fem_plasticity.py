"""Drucker-Prager perfect plasticity (fem.plasticity) and its limit-load solver (fem.plastic_solve)."""

import math

import numpy as np
import pytest
from tolerances import solved

from fem.elasticity import assemble, elastic_moduli
from fem.plastic_solve import PlasticSolver
from fem.plasticity import DruckerPrager, PlasticConfig, return_map, tangent_apply, tangent_coefficients
from fem.specimens import SpecimenShape, specimen_mesh

NEWTON = solved(PlasticConfig().solver.tol)  # the limit loads are Newton-solved (PlasticSolver's default tol, 1e-6)

E, NU, FC = 30e9, 0.2, 50e6


def material(psi=10.0, phi=30.0):
    return DruckerPrager(compressive_strength_Pa=FC, friction_angle_deg=phi, dilation_angle_deg=psi)


def symmetric(rng, n, scale):
    a = rng.normal(size=(n, 3, 3)) * scale
    return 0.5 * (a + a.transpose(0, 2, 1))


@pytest.mark.parametrize("phi", [20.0, 30.0, 45.0])
def test_the_cone_matches_mohr_coulomb_in_uniaxial_and_triaxial_compression(phi):
    m = material(psi=0.0, phi=phi)
    s = math.sin(math.radians(phi))
    k_p = (1 + s) / (1 - s)
    confinement = np.array([0.0, 5e6, 20e6])
    axial = FC + k_p * confinement  # Mohr-Coulomb on the compressive meridian
    stress = np.zeros((3, 3, 3))
    stress[:, 0, 0] = stress[:, 1, 1] = -confinement
    stress[:, 2, 2] = -axial
    assert np.allclose(m.yield_function(stress), 0.0, atol=1e-9 * FC)
    tension = np.zeros((3, 3))
    tension[2, 2] = 3 * FC * (1 - s) / (3 + s)
    assert abs(m.yield_function(tension)) < 1e-9 * FC
    assert m.yield_function(np.diag([0.0, 0.0, -0.99 * FC])) < 0 < m.yield_function(np.diag([0.0, 0.0, -1.01 * FC]))


@pytest.mark.parametrize("psi", [0.0, 10.0, 30.0])
def test_the_return_lands_on_the_surface_and_elastic_points_keep_hookes_law(psi):
    m = material(psi)
    rng = np.random.default_rng(3)
    strain = symmetric(rng, 400, 2e-3)
    mapped = return_map(strain, np.zeros_like(strain), m, E, NU)
    modes = np.bincount(mapped["mode"], minlength=3)
    assert np.all(modes > 0), modes  # elastic, cone and apex points all drawn
    cone, apex, elastic = (mapped["mode"] == k for k in (1, 2, 0))
    assert np.abs(m.yield_function(mapped["stress"][cone])).max() < 1e-8 * FC
    # an apex return is hydrostatic, on the surface, and its plastic strain lies in the potential's normal cone
    assert np.allclose(mapped["stress"][apex], mapped["stress"][apex][:, :1, :1] * np.eye(3))
    assert np.abs(m.yield_function(mapped["stress"][apex])).max() < 1e-8 * FC
    apex_dep = mapped["plastic_strain"][apex]
    apex_dev = apex_dep - np.trace(apex_dep, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    assert np.all(np.trace(apex_dep, axis1=1, axis2=2)
                  >= math.sqrt(2) * m.eta_bar * np.linalg.norm(apex_dev, axis=(1, 2)) * (1 - 1e-9))
    G, K = elastic_moduli(E, NU)
    tr = np.trace(strain[elastic], axis1=1, axis2=2)
    hooke = 2 * G * (strain[elastic] - tr[:, None, None] / 3 * np.eye(3)) + K * tr[:, None, None] * np.eye(3)
    assert np.allclose(mapped["stress"][elastic], hooke, rtol=1e-12, atol=1e-6)
    # the plastic strain's direction is the flow potential's: tr(dEp) = sqrt(2) eta_bar |dev dEp|
    dep = mapped["plastic_strain"][cone]
    dev = dep - np.trace(dep, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    assert np.allclose(np.trace(dep, axis1=1, axis2=2), math.sqrt(2) * m.eta_bar * np.linalg.norm(dev, axis=(1, 2)),
                       rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("psi", [0.0, 10.0, 30.0])
def test_the_consistent_tangent_is_the_derivative_of_the_return_map(psi):
    m = material(psi)
    rng = np.random.default_rng(5)
    strain = symmetric(rng, 60, 2e-3)
    start = symmetric(rng, 60, 2e-4)  # a converged plastic strain
    mapped = return_map(strain, start, m, E, NU)
    assert (mapped["mode"] == 1).sum() > 10
    c = tangent_coefficients(mapped, m, E, NU)
    d = symmetric(rng, 60, 1e-9)
    plus, minus = (return_map(strain + sign * d, start, m, E, NU)["stress"] for sign in (1, -1))
    numeric = (plus - minus) / 2
    analytic = tangent_apply(c, mapped["n"], d)
    keep = mapped["mode"] != 2  # the apex tangent is regularised on purpose
    assert np.abs(numeric[keep] - analytic[keep]).max() < 1e-5 * np.abs(numeric[keep]).max()


@pytest.mark.parametrize("shape, bc, psi, mu", [
    (SpecimenShape.prism(0.15, 0.15, 0.15), "fixed", 10.0, 0.0),
    (SpecimenShape.cylinder(0.1, 0.2), "fixed", 0.0, 0.0),
    (SpecimenShape.prism(0.15, 0.15, 0.15), "coulomb", 0.0, 0.1),
    (SpecimenShape.cylinder(0.1, 0.2), "coulomb", 10.0, 0.3),
])
def test_the_assembled_tangent_is_the_derivative_of_the_out_of_balance_force(shape, bc, psi, mu):
    mesh = specimen_mesh(shape, 3)
    solver = PlasticSolver(assemble(mesh, E, NU), bc, material(psi), mu=mu)
    run = solver.run(max_strain=0.004, progress=lambda _: None)
    rng = np.random.default_rng(0)
    u = run.u.copy()
    u[solver.sup.free] += rng.normal(size=solver.sup.free.size) * 1e-3 * np.abs(u).max()
    slip = run.slip  # the converged slip: the perturbed state has points in stick and in slip
    state = solver._state(u, run.plastic_strain, slip)
    assert (state["mapped"]["mode"] == 1).sum() > 10
    if slip is not None:
        assert 0 < state["friction"]["sliding"].sum() < state["friction"]["sliding"].size  # stick and slip both
    tangent = solver._tangent(state)
    du = rng.normal(size=solver.sup.free.size) * 1e-7 * np.abs(u).max()

    def out_of_balance(v):
        w = u.copy()
        w[solver.sup.free] += v
        return solver._state(w, run.plastic_strain, slip)["full"][solver.sup.free]

    numeric = (out_of_balance(du) - out_of_balance(-du)) / 2
    assert np.abs(numeric - tangent @ du).max() < 1e-6 * np.abs(numeric).max()


def test_a_dilation_angle_above_the_friction_angle_is_refused():
    with pytest.raises(ValueError, match="dilation_angle_deg = 40 .*between 0 and the friction angle 30.*deg"):
        material(psi=40.0)
    with pytest.raises(ValueError, match="compressive_strength_Pa"):
        DruckerPrager(compressive_strength_Pa=-1.0, friction_angle_deg=30.0, dilation_angle_deg=0.0)


def system(shape, cells):
    mesh = specimen_mesh(shape, cells)
    return assemble(mesh, E, NU), mesh.volume_m3 / shape.height_m


CUBE = SpecimenShape.prism(0.15, 0.15, 0.15)


@pytest.mark.parametrize("bbar", [True, False])
def test_frictionless_platens_reach_the_uniaxial_strength_with_a_uniform_stress(bbar):
    sys, area = system(CUBE, 4)
    solver = PlasticSolver(sys, "both-frictionless", material(), bbar=bbar)
    run = solver.run(progress=lambda _: None)
    assert run.limit_force_N / area == pytest.approx(FC, rel=NEWTON)  # measured 4e-16
    assert run.reached_plateau
    stress = solver._map(run.u, np.zeros_like(run.plastic_strain))["stress"]  # trial stress: uniform strain
    assert np.allclose(stress, stress[0, 0], rtol=0, atol=NEWTON * FC)


def test_the_cylinder_mesh_reaches_the_uniaxial_strength_between_frictionless_platens():
    sys, area = system(SpecimenShape.cylinder(0.1, 0.2), 4)
    run = PlasticSolver(sys, "both-frictionless", material()).run(progress=lambda _: None)
    assert run.limit_force_N / area == pytest.approx(FC, rel=NEWTON)


@pytest.fixture(scope="module")
def cube_limits():
    sys, area = system(CUBE, 4)
    m = material(psi=0.0)
    runs = {"fixed": PlasticSolver(sys, "fixed", m).run(max_strain=0.05, progress=lambda _: None),
            "frictionless": PlasticSolver(sys, "both-frictionless", m).run(progress=lambda _: None)}
    for mu in (1e-4, 0.1, 0.2, 1e3):
        runs[mu] = PlasticSolver(sys, "coulomb", m, mu=mu).run(max_strain=0.05, progress=lambda _: None)
    assert all(r.reached_plateau and r.stop_reason == "plateau" for r in runs.values())
    return {k: r.limit_force_N / area for k, r in runs.items()}


def test_coulomb_platens_go_from_frictionless_to_fixed_as_mu_grows(cube_limits):
    c = cube_limits
    assert c[1e-4] == pytest.approx(c["frictionless"], rel=1e-3)
    assert c[1e3] == pytest.approx(c["fixed"], rel=0.01)  # the stick spring is a penalty, 10 x the diagonal
    assert c["frictionless"] < c[0.1] < c[0.2] < c[1e3]
    assert c["fixed"] > 1.3 * FC  # the confined platen zones carry far more than f_c without softening


def test_coulomb_needs_a_positive_mu():
    sys, _ = system(CUBE, 2)
    with pytest.raises(ValueError, match=r"mu = 0.0 must be > 0 .*dimensionless"):
        PlasticSolver(sys, "coulomb", material(), mu=0.0)


def test_a_run_without_a_plateau_says_so():
    sys, _ = system(CUBE, 3)
    short = PlasticSolver(sys, "fixed", material(psi=0.0)).run(max_strain=0.003, progress=lambda _: None)
    assert short.stop_reason == "max_strain" and not short.reached_plateau
    messages = []
    stuck = PlasticSolver(sys, "fixed", material(psi=0.0), max_iter=1, max_cutbacks=1).run(progress=messages.append)
    assert stuck.stop_reason == "not_converged" and not stuck.reached_plateau
    assert len(stuck.steps) == 1 and "no equilibrium" in messages[-1]
