"""Elastic cube: exact answers, assembly, nodal stress convention, symmetry, equilibrium, convergence."""

import numpy as np
import pytest
from fem_helpers import lattice
from skfem import Basis, ElementHex1
from tolerances import ELASTIC

from fem.elasticity import assemble, assemble_reference, nodal_stress
from fem.linsolve import solve_with_prescribed
from fem.mesh import cube_mesh
from fem.params import FemConfig
from fem.platens import reactions
from fem.study import run_condition, summary


@pytest.mark.parametrize("order", [1, 2])
def test_replicated_assembly_equals_full_scikit_fem_assembly(order):
    cube = cube_mesh(0.05, 3)
    K = assemble(cube, 3.269e9, 0.2, order).K
    R = assemble_reference(cube, 3.269e9, 0.2, order)
    assert abs(K - R).max() <= 1e-12 * abs(R).max()


@pytest.mark.parametrize("cells,order,solver", [(6, 1, "direct"), (10, 1, "cg"), (4, 2, "direct"), (6, 1, "amg")])
def test_both_frictionless_is_uniform_uniaxial_stress(cells, order, solver, cache):
    cfg = FemConfig(bc="both-frictionless", cells=cells, order=order, solver=solver)
    r = run_condition(cfg, cache)
    expected = -cfg.E_Pa * cfg.strain
    np.testing.assert_allclose(r.fields["sigma_zz_Pa"], expected, rtol=ELASTIC)
    for other in ("sigma_xx_Pa", "sigma_yy_Pa", "sigma_xy_Pa", "sigma_xz_Pa", "sigma_yz_Pa"):
        assert np.abs(r.fields[other]).max() <= ELASTIC * abs(expected)
    assert summary(r)["reaction_force_N"] == pytest.approx(expected * cfg.side_m**2, rel=ELASTIC)
    # lateral expansion nu*strain about the supported bottom centre (CG: 2e-9 of its largest value)
    u = r.fields["displacement_m"]
    x = r.system.cube.mesh.p[0]
    np.testing.assert_allclose(u[:, 0], cfg.nu * cfg.strain * (x - cfg.side_m / 2),
                               atol=ELASTIC * cfg.nu * cfg.strain * cfg.side_m / 2)


def test_patch_test_affine_boundary_displacement_gives_exact_uniform_stress():
    """Any affine displacement prescribed on the boundary is reproduced inside, with its exact stress."""
    E, nu = 3.269e9, 0.2
    system = assemble(cube_mesh(0.05, 5), E, nu)
    grad = np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.25, -0.1, 0.7]]) * 1e-3
    components = np.array(system.basis.split_indices())  # (3, npoints): every point, interior included
    p = system.basis.doflocs[:, components[0]]
    exact = grad @ p + np.array([[1e-6], [-2e-6], [3e-6]])
    on_boundary = np.any((p < 1e-12) | (p > 0.05 - 1e-12), axis=0)
    assert (~on_boundary).sum() == 4**3  # the 4^3 interior vertices of the 5^3 mesh are free
    dofs = components[:, on_boundary]
    # SuperLU (its tol is unused): compared within the elastic solve's tolerance
    u, _ = solve_with_prescribed(system.K, np.zeros(system.K.shape[0]), dofs.ravel(), exact[:, on_boundary].ravel(), "direct", 1e-12)
    inside = components[:, ~on_boundary]
    np.testing.assert_allclose(u[inside], exact[:, ~on_boundary], rtol=0, atol=ELASTIC * np.abs(exact).max())
    eps = 0.5 * (grad + grad.T)
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    sigma = 2 * mu * eps + lam * np.trace(eps) * np.eye(3)
    s = nodal_stress(system, u)
    np.testing.assert_allclose(s, np.broadcast_to(sigma[:, :, None], s.shape), rtol=0,
                               atol=ELASTIC * np.abs(sigma).max())


def test_nodal_stress_equals_gauss_point_extrapolation_average(cache):
    """The corner evaluation equals CalculiX/Abaqus practice: extrapolate 2x2x2 Gauss values, then average."""
    r = run_condition(FemConfig(bc="fixed", cells=4), cache)
    system, u = r.system, r.solution.u
    g = 1 / np.sqrt(3)
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T  # (8, 3)
    gauss = Basis(system.cube.mesh, system.basis.elem, quadrature=(((1 + g * signs) / 2).T, np.full(8, 1 / 8)))
    grad = gauss.interpolate(u).grad  # (3, 3, nelems, 8)
    eps = 0.5 * (grad + grad.transpose(1, 0, 2, 3))
    E, nu = system.E_Pa, system.nu
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    szz = 2 * mu * eps[2, 2] + lam * np.einsum("ii...->...", eps)  # (nelems, 8) at the Gauss points
    # trilinear shape functions of the Gauss-point cell, evaluated at the element corners (+-sqrt(3))
    corner = (2 * ElementHex1().doflocs - 1) / g  # (8, 3), in mesh.t order
    shape = np.prod((1 + corner[:, None, :] * signs[None, :, :]) / 2, axis=2)  # (corner, gauss point)
    at_corners = szz @ shape.T  # (nelems, 8)
    vertex = system.cube.mesh.t.T
    average = np.bincount(vertex.ravel(), at_corners.ravel()) / np.bincount(vertex.ravel())
    np.testing.assert_allclose(r.fields["sigma_zz_Pa"], average, rtol=1e-10)


def test_fixed_case_is_symmetric_about_both_vertical_mid_planes(cache):
    r = run_condition(FemConfig(bc="fixed", cells=8), cache)
    szz = lattice(r, "sigma_zz_Pa")
    vm = lattice(r, "von_mises_Pa")
    ux = lattice(r, "displacement_m")[0]
    scale = np.abs(szz).max()
    for field in (szz, vm):  # SuperLU (1701 free dofs)
        np.testing.assert_allclose(field, field[::-1, :, :], atol=ELASTIC * scale)
        np.testing.assert_allclose(field, field[:, ::-1, :], atol=ELASTIC * scale)
        np.testing.assert_allclose(field, field.transpose(1, 0, 2), atol=ELASTIC * scale)
    np.testing.assert_allclose(ux, -ux[::-1, :, :], atol=1e-12)
    # and it is not symmetric about the horizontal mid-plane when only the top slides
    t = run_condition(FemConfig(bc="top-frictionless", cells=8), cache)
    tz = lattice(t, "sigma_zz_Pa")
    assert np.abs(tz - tz[:, :, ::-1]).max() > 1e-3 * np.abs(tz).max()


@pytest.mark.parametrize("bc", ["fixed", "top-frictionless", "both-frictionless"])
def test_volume_integral_of_sigma_zz_equals_reaction_times_height(bc, cache):
    """Virtual work with the test field v = z e_z (in the FE space): the integral of sigma_zz over the
    cube, by Gauss quadrature of the element stresses, equals the top reaction times L; the bottom
    reaction balances the top one and no net lateral force acts."""
    r = run_condition(FemConfig(bc=bc, cells=8), cache)
    basis = r.system.basis
    grad = basis.interpolate(r.solution.u).grad  # (3, 3, nelems, nqp)
    E, nu = r.system.E_Pa, r.system.nu
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    szz = 2 * mu * grad[2, 2] + lam * (grad[0, 0] + grad[1, 1] + grad[2, 2])
    integral = float((szz * basis.dx).sum())
    react = reactions(r.system, r.solution.u)
    # both identities hold up to the solve's residual on the free dofs
    assert integral == pytest.approx(react["top_z_N"] * r.config.side_m, rel=ELASTIC)
    assert react["top_z_N"] + react["bottom_z_N"] == pytest.approx(0.0, abs=ELASTIC * abs(react["top_z_N"]))


def test_restraint_stiffens_the_cube_in_the_paper_order(cache):
    """Fixed > top-frictionless > both-frictionless = E*strain*L^2 (end restraint raises the apparent modulus)."""
    f = {bc: summary(run_condition(FemConfig(bc=bc, cells=8), cache))["reaction_force_N"] for bc in ("fixed", "top-frictionless", "both-frictionless")}
    assert f["fixed"] < f["top-frictionless"] < f["both-frictionless"] < 0


@pytest.mark.slow
def test_mesh_convergence_interior_converges_corner_does_not(cache):
    values = {}
    for n in (10, 20, 40):
        s = summary(run_condition(FemConfig(bc="fixed", cells=n, solver="cg"), cache))
        values[n] = (s["reaction_force_N"], s["points"]["center"]["sigma_zz_Pa"], s["points"]["top_corner"]["sigma_zz_Pa"])
        assert s["points"]["top_corner"]["singular"] and not s["points"]["center"]["singular"]
    R, C, K = (np.array([values[n][i] for n in (10, 20, 40)]) for i in range(3))
    # reaction and centre value: successive differences shrink, and are small
    assert abs(R[2] - R[1]) < 0.5 * abs(R[1] - R[0])
    assert abs(R[2] - R[1]) < 1e-3 * abs(R[2])
    assert abs(C[2] - C[1]) < abs(C[1] - C[0])
    assert abs(C[2] - C[1]) < 3e-4 * abs(C[2])
    # the corner is singular: its magnitude keeps growing and the increments do not shrink
    assert abs(K[0]) < abs(K[1]) < abs(K[2])
    assert abs(K[2] - K[1]) > abs(K[1] - K[0])
