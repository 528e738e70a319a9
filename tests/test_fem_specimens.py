"""Lab specimens (fem.specimens): prism and O-grid cylinder meshes, closed forms, platen-condition limits."""

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError
from skfem import Basis, ElementHex1
from tolerances import ELASTIC, ROUND_OFF, solved

from fem.elasticity import assemble, nodal_stress
from fem.linsolve import solve_with_prescribed
from fem.params import FemConfig
from fem.platens import reactions, solve_condition
from fem.specimens import (
    SpecimenShape,
    cylinder_mesh,
    element_jacobians,
    lateral_vertices,
    prism_mesh,
    singular_vertices,
    solve_specimen,
)
from fem.study import run_condition

E, NU, STRAIN = 30e9, 0.2, 1e-3
CUBE = SpecimenShape.cube(0.15)
CYLINDER = SpecimenShape.cylinder(0.1, 0.3)
CONTACT_TOL = 1e-11


def test_cylinder_mesh_is_valid_and_its_volume_is_the_inscribed_polygon_prism():
    D, H = 0.099, 0.3
    assert cylinder_mesh(D, H, 8).cells == {"core": 8, "ring": 4, "height": 48, "around": 32, "across": 16}
    for core, error in [(8, 6.4e-3), (16, 1.6e-3)]:  # 1 - N sin(2 pi / N) / (2 pi), N = 4 core sides
        m = cylinder_mesh(D, H, core, cells_height=3)
        assert element_jacobians(m.mesh).min() > 0 and m.mesh.is_valid()
        N, R = 4 * core, D / 2
        polygon = N / 2 * R**2 * math.sin(2 * math.pi / N) * H
        volume = Basis(m.mesh, ElementHex1()).dx.sum()
        assert volume == pytest.approx(polygon, rel=ROUND_OFF)
        assert m.volume_m3 == pytest.approx(polygon, rel=ROUND_OFF)
        assert 1 - volume / (math.pi * R**2 * H) == pytest.approx(error, abs=0.05e-3)
        side = lateral_vertices(m)
        np.testing.assert_allclose(np.hypot(*m.mesh.p[:2, side]), R, rtol=ROUND_OFF)  # side nodes on the circle
        assert side.sum() == N * (m.cells["height"] + 1)


def test_prism_mesh_of_the_paper_cube_reproduces_the_cube_study(cache):
    cube = run_condition(FemConfig(bc="fixed", cells=6), cache)
    system = assemble(prism_mesh(0.05, 0.05, 0.05, 6, 6, 6), FemConfig().E_Pa, 0.2)
    u = solve_condition(system, "fixed", 0.05e-3).u
    np.testing.assert_allclose(u, cube.solution.u, rtol=0, atol=ELASTIC * 0.05e-3)  # two direct solves


@pytest.mark.parametrize("shape,cells", [(SpecimenShape.prism(0.1, 0.08, 0.2), 4), (SpecimenShape.cylinder(0.1, 0.05), 16)],
                         ids=["prism", "cylinder"])
def test_frictionless_platens_give_uniform_uniaxial_stress(shape, cells):
    # the prism (927 free dofs) is solved by SuperLU, the cylinder (5222) by Jacobi-CG to solver_tol
    r = solve_specimen(shape, E, NU, "both-frictionless", cells_across=cells, strain=STRAIN)
    sigma = -E * STRAIN
    np.testing.assert_allclose(r.stress_Pa[2, 2], sigma, rtol=ELASTIC)
    off = r.stress_Pa.reshape(9, -1)[[0, 1, 3, 4, 5, 6, 7]]
    assert np.abs(off).max() <= ELASTIC * E * STRAIN
    assert r.reaction_N == pytest.approx(E * STRAIN * r.area_m2, rel=ELASTIC)
    assert -reactions(r.system, r.solution.u)["bottom_z_N"] == pytest.approx(-r.reaction_N, rel=ELASTIC)
    assert r.apparent_modulus_Pa == pytest.approx(E, rel=ELASTIC)
    # lateral expansion nu * strain * (x, y), up to the rigid shift the three-dof support leaves
    p = r.system.cube.mesh.p[:2]
    u = r.system.nodal_displacement(r.solution.u)[:2]
    expected = NU * STRAIN * (p - p.mean(axis=1, keepdims=True))
    np.testing.assert_allclose(u - u.mean(axis=1, keepdims=True), expected, rtol=0,
                               atol=ELASTIC * np.abs(expected).max())
    assert r.onset_stress_Pa == pytest.approx(r.mid_height_onset_stress_Pa, rel=ELASTIC)
    assert r.onset_stress_Pa == pytest.approx(FemConfig().failure.uniaxial_compressive_strength_Pa, rel=ELASTIC)
    assert json.loads(json.dumps(r.summary()))["apparent_modulus_over_E"] == pytest.approx(1, rel=ELASTIC)
    if shape.kind == "cylinder":
        assert r.area_m2 / shape.nominal_area_m2 == pytest.approx(1 - 6.4e-3, abs=0.05e-3)  # within 1 %: 32 sides
    else:
        assert r.area_m2 == pytest.approx(0.1 * 0.08, rel=ROUND_OFF)


def test_cylinder_stiffness_has_the_rigid_modes_as_null_space_and_passes_the_patch_test():
    system = assemble(cylinder_mesh(0.1, 0.15, 4, 2, 6), E, NU)
    K, B = system.K, system.rigid_body_modes
    assert np.abs(K @ B).max() <= 1e-9 * abs(K).max() * np.abs(B).max()
    # affine displacement u = G x on the whole boundary: the interior and the stress are exact
    G = np.array([[1.0, -0.4, 0.3], [0.2, -0.6, 0.5], [-0.7, 0.1, 0.8]]) * 1e-4
    vertex_dofs = system.basis.nodal_dofs  # (3, nvertices)
    p = system.cube.mesh.p
    u_exact = np.empty(K.shape[0])
    u_exact[vertex_dofs] = G @ p
    boundary = vertex_dofs[:, system.cube.mesh.boundary_nodes()].ravel()
    assert boundary.size < 0.6 * K.shape[0]  # a genuine interior
    u, _ = solve_with_prescribed(K, np.zeros(K.shape[0]), boundary, u_exact[boundary], "direct", 1e-12)
    np.testing.assert_allclose(u, u_exact, rtol=0, atol=ELASTIC * np.abs(u_exact).max())  # SuperLU: tol unused
    lam, mu = E * NU / ((1 + NU) * (1 - 2 * NU)), E / (2 * (1 + NU))
    strain = 0.5 * (G + G.T)
    expected = 2 * mu * strain + lam * np.trace(strain) * np.eye(3)
    np.testing.assert_allclose(nodal_stress(system, u), np.broadcast_to(expected[:, :, None], (3, 3, p.shape[1])),
                               atol=ELASTIC * np.abs(expected).max())


@pytest.mark.parametrize("shape", [CUBE, CYLINDER], ids=["cube", "cylinder"])
def test_coulomb_mu_zero_is_frictionless_and_large_mu_is_fixed(shape):
    frictionless = solve_specimen(shape, E, NU, "both-frictionless")
    fixed = solve_specimen(shape, E, NU, "fixed")
    for mu, ref in [(0.0, frictionless), (10.0, fixed)]:
        c = solve_specimen(shape, E, NU, "coulomb", mu, contact_tol=CONTACT_TOL)
        scale = np.abs(ref.stress_Pa).max()
        # ADMM to CONTACT_TOL against SuperLU (cube 2022, cylinder 4158 free dofs): measured 1.8e-10 at most
        np.testing.assert_allclose(c.stress_Pa, ref.stress_Pa, atol=solved(CONTACT_TOL) * scale)
        assert c.reaction_N == pytest.approx(ref.reaction_N, rel=solved(CONTACT_TOL))
        stick = c.solution.contact["stick"]
        assert stick.all() if mu > 0 else not stick.any()
        assert c.contact_iterations > 1
        np.testing.assert_array_equal(c.singular, ref.singular)


def test_end_restraint_stiffens_the_cube_more_than_the_slender_cylinder():
    """E_app / E at 8 cells across, nu = 0.2: cube fixed 1.0295, cylinder (H/D = 3) fixed 1.0082."""
    ratio = {}
    for name, shape in (("cube", CUBE), ("cylinder", CYLINDER)):
        runs = [solve_specimen(shape, E, NU, "coulomb", mu) for mu in (0.1, 0.2, 0.5)]
        fixed = solve_specimen(shape, E, NU, "fixed")
        ratio[name] = np.array([r.apparent_modulus_Pa for r in runs] + [fixed.apparent_modulus_Pa]) / E
        # ADMM at the default contact_tol: mu = 0.5 already sticks everywhere, so its step to fixed is the ADMM
        # error alone (+5e-12 cube, +3e-11 cylinder here), of either sign
        stiffer = np.diff(ratio[name]) >= -solved(FemConfig().solver.contact_tol)
        assert np.all(stiffer) and ratio[name][0] > 1  # more friction, stiffer
        assert fixed.singular.sum() == 2 * (16 if name == "cylinder" else 32)  # vertices on both contact perimeters
    assert ratio["cube"][-1] == pytest.approx(1.0295, abs=5e-4)
    assert ratio["cylinder"][-1] == pytest.approx(1.0082, abs=5e-4)
    assert ratio["cylinder"][-1] - 1 < 0.5 * (ratio["cube"][-1] - 1)
    assert np.all(ratio["cylinder"] < ratio["cube"])


def test_singular_edges_follow_the_restrained_faces():
    m = cylinder_mesh(0.1, 0.3, 4, 2, 12)
    ring = 4 * 4
    assert singular_vertices(m, "fixed", None).sum() == 2 * ring
    assert singular_vertices(m, "top-frictionless", None).sum() == ring
    assert not singular_vertices(m, "both-frictionless", None).any()
    assert not singular_vertices(m, "coulomb", 0.0).any()
    assert singular_vertices(m, "coulomb", 0.3).sum() == 2 * ring


def test_bad_inputs_name_the_parameter_and_the_range():
    with pytest.raises(ValidationError, match="a cylinder needs diameter_m"):
        SpecimenShape(kind="cylinder", height_m=0.3)
    with pytest.raises(ValidationError, match="width_m is not a dimension of a cylinder"):
        SpecimenShape(kind="cylinder", diameter_m=0.1, height_m=0.3, width_m=0.1)
    with pytest.raises(ValidationError, match="height_m"):
        SpecimenShape.cube(-0.15)
    with pytest.raises(ValueError, match="cells_core = 5 is not allowed: an even integer >= 2"):
        cylinder_mesh(0.1, 0.3, 5)
    with pytest.raises(ValueError, match="mu = 0.2 .* only used by condition = 'coulomb'"):
        solve_specimen(CUBE, E, NU, "fixed", 0.2)
    with pytest.raises(ValueError, match=r"nu = 0.5 is not allowed: -1 < nu < 0.5 \[unit: dimensionless\]"):
        solve_specimen(CUBE, E, 0.5, "fixed")
    with pytest.raises(ValueError, match="condition = 'glued' is not one of"):
        solve_specimen(CUBE, E, NU, "glued")
    assert SpecimenShape.from_lab("cube", side_m=0.15) == CUBE
    assert SpecimenShape.from_lab("cylinder", diameter_m=0.1, height_m=0.3) == CYLINDER
