"""Coulomb platen friction: limits mu = 0 and mu -> infinity, monotonicity, Coulomb's law per point."""

import numpy as np
import pytest
from tolerances import solved

from fem.params import FemConfig
from fem.platens import ContactNotConverged, reactions
from fem.study import run_condition

CELLS = 8
CONTACT_TOL = 1e-11


def coulomb(mu, cache, **kw):
    return run_condition(FemConfig(bc="coulomb", mu=mu, cells=CELLS, contact_tol=CONTACT_TOL, **kw), cache)


def test_mu_zero_reproduces_both_frictionless(cache):
    c = coulomb(0.0, cache)
    f = run_condition(FemConfig(bc="both-frictionless", cells=CELLS), cache)
    scale = abs(f.fields["sigma_zz_Pa"]).max()
    # ADMM to CONTACT_TOL against SuperLU: measured 3.8e-11
    np.testing.assert_allclose(c.fields["sigma_zz_Pa"], f.fields["sigma_zz_Pa"], atol=solved(CONTACT_TOL) * scale)
    assert reactions(c.system, c.solution.u)["top_z_N"] == pytest.approx(reactions(f.system, f.solution.u)["top_z_N"],
                                                                         rel=solved(CONTACT_TOL))
    assert not c.solution.contact["stick"].any()  # without friction nothing is held


def test_large_mu_reproduces_fixed(cache):
    c = coulomb(10.0, cache)
    f = run_condition(FemConfig(bc="fixed", cells=CELLS), cache)
    scale = abs(f.fields["sigma_zz_Pa"]).max()
    np.testing.assert_allclose(c.fields["sigma_zz_Pa"], f.fields["sigma_zz_Pa"], atol=solved(CONTACT_TOL) * scale)
    np.testing.assert_allclose(c.fields["von_mises_Pa"], f.fields["von_mises_Pa"], atol=solved(CONTACT_TOL) * scale)
    assert reactions(c.system, c.solution.u)["top_z_N"] == pytest.approx(reactions(f.system, f.solution.u)["top_z_N"],
                                                                         rel=solved(CONTACT_TOL))
    assert c.solution.contact["stick"].all()


def test_reaction_grows_and_slip_zone_shrinks_with_mu(cache):
    mus = [0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0]
    runs = [coulomb(mu, cache) for mu in mus]
    force = np.array([-reactions(r.system, r.solution.u)["top_z_N"] for r in runs])
    slip = np.array([r.solution.contact["slip_fraction_top"] for r in runs])
    assert np.all(np.diff(force) >= -solved(CONTACT_TOL) * force[-1])  # mu = 0.5 and 1.0 both stick everywhere
    assert np.all(np.diff(force)[slip[:-1] > 0] > 0)  # strictly while anything still slips
    assert np.all(np.diff(slip) <= 0)
    assert slip[0] > 0.9 and slip[-1] == 0.0
    assert 0.0 < slip[3] < 1.0  # a genuine stick/slip mix at mu = 0.15
    # slip starts at the edges: where anything sticks, the face centre sticks
    for r in runs[1:]:
        c = r.solution.contact
        centre = np.argmin(np.linalg.norm(c["points_m"][:2] - 0.025, axis=0))
        assert c["stick"][centre]


@pytest.mark.parametrize("mu", [0.1, 0.2])
def test_every_contact_point_obeys_coulombs_law(mu, cache):
    r = coulomb(mu, cache)
    c = r.solution.contact
    g = r.system.K @ r.solution.u
    t_body = g[np.vstack([r.system.dofs_on_plane(2, 0.0).T, r.system.dofs_on_plane(2, 0.05).T])[:, :2]]
    np.testing.assert_allclose(t_body, c["tangential_force_N"], atol=solved(CONTACT_TOL) * c["normal_force_N"].max())
    size = np.linalg.norm(t_body, axis=1)
    limit = mu * c["normal_force_N"]
    assert np.all(c["normal_force_N"] > 0)
    assert np.all(size <= limit * (1 + solved(CONTACT_TOL)) + 1e-9)
    slip = ~c["stick"]
    assert slip.any() and c["stick"].any()
    np.testing.assert_allclose(size[slip], limit[slip], rtol=solved(CONTACT_TOL))
    # friction opposes slip: force and slip anti-parallel
    s = c["slip_m"][slip]
    cosine = np.sum(t_body[slip] * s, axis=1) / (size[slip] * np.linalg.norm(s, axis=1))
    assert np.all(cosine < -0.999)
    # stick points do not move laterally
    dofs = np.vstack([r.system.dofs_on_plane(2, 0.0).T, r.system.dofs_on_plane(2, 0.05).T])
    assert np.abs(r.solution.u[dofs[c["stick"], :2]]).max() <= solved(CONTACT_TOL) * r.config.platen_displacement_m


def test_friction_is_symmetric_about_the_mid_planes(cache):
    r = coulomb(0.15, cache)
    c = r.solution.contact
    on_top = c["face"] == "top"
    pts = c["points_m"][:, on_top]
    stick = c["stick"][on_top]
    key = {tuple(np.round(p[:2] * 1e6)): s for p, s in zip(pts.T, stick)}
    for (x, y), s in key.items():
        assert key[(round(50000 - x), y)] == s
        assert key[(y, x)] == s


def test_iteration_limit_is_reported_not_passed_silently(cache):
    with pytest.raises(ContactNotConverged, match="did not converge in 3 iterations"):
        coulomb(0.15, cache, contact_max_iter=3)


def test_one_load_step_equals_the_incremental_path(cache):
    one = coulomb(0.15, cache)
    five = coulomb(0.15, cache, contact_load_steps=5)
    delta = one.config.platen_displacement_m
    assert np.abs(one.solution.u - five.solution.u).max() < solved(CONTACT_TOL) * delta  # measured 3.8e-11
    assert np.array_equal(one.solution.contact["stick"], five.solution.contact["stick"])
    assert five.solution.contact["load_steps"] == 5 and len(five.solution.contact["iterations_per_load_step"]) == 5


def test_iterative_inner_solver_reaches_the_contact_tolerance(cache):
    direct = coulomb(0.15, cache)
    cg = run_condition(FemConfig(bc="coulomb", mu=0.15, cells=CELLS, solver="cg", contact_tol=CONTACT_TOL), cache)
    assert cg.solution.solves[0].method == "cg"
    assert np.abs(cg.solution.u - direct.solution.u).max() < solved(CONTACT_TOL) * direct.config.platen_displacement_m


def test_frictional_contact_edges_are_labelled_singular(cache):
    from fem.study import summary

    s = summary(coulomb(0.15, cache))
    assert s["points"]["top_corner"]["singular"] and s["sigma_zz_min_singular"]
    assert not summary(coulomb(0.0, cache))["points"]["top_corner"]["singular"]
