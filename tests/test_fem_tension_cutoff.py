"""Drucker-Prager cone with a Rankine tension cut-off (fem.tension_cutoff) and its limit loads (fem.plastic_solve)."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize
from tolerances import solved

from fem import tension_cutoff as tc
from fem.elasticity import assemble, elastic_moduli
from fem.plastic_solve import PlasticSolver
from fem.plasticity import DruckerPrager, PlasticConfig, return_map, tangent_apply, tangent_coefficients
from fem.specimens import SpecimenShape, specimen_mesh

E, NU, FC, FT = 30e9, 0.2, 50e6, 4e6
G, K = elastic_moduli(E, NU)
LAM = K - 2 * G / 3
D_PRINCIPAL = LAM * np.ones((3, 3)) + 2 * G * np.eye(3)


def material(psi=0.0, f_t=FT, phi=30.0):
    return DruckerPrager(compressive_strength_Pa=FC, friction_angle_deg=phi, dilation_angle_deg=psi,
                         tensile_strength_Pa=f_t)


def principal(t, m):
    sig, dgamma = np.empty(3), np.empty(4)
    mode = tc.principal_return(np.asarray(t, float), G, K, m.eta, m.eta_bar, m.xi_c, m.tensile_strength_Pa, sig,
                               dgamma)
    return sig, dgamma, mode


def trials(rng, n):
    """Sorted (descending) trial principal stresses (Pa) around the admissible set, tension and compression."""
    t = rng.normal(size=(n, 3)) * 0.6 * FC + rng.uniform(-0.8, 0.3, (n, 1)) * FC
    return -np.sort(-t, axis=1)


def test_the_cone_alone_carries_its_own_tensile_strength_and_the_cut_off_must_lie_below_it():
    m = material(f_t=None)
    s = math.sin(math.radians(30.0))
    assert m.cone_tensile_strength_Pa == pytest.approx(3 * FC * (1 - s) / (3 + s), rel=1e-12)
    assert abs(m.yield_function(np.diag([m.cone_tensile_strength_Pa, 0.0, 0.0]))) < 1e-9 * FC
    with pytest.raises(ValueError, match=r"tensile_strength_Pa = 3e\+07 .*between 0 and 2\.14286e\+07, the lower of "
                                         r"the cone's own uniaxial tensile strength .*\[unit: Pa\]"):
        material(f_t=30e6)
    with pytest.raises(ValueError, match="tensile_strength_Pa"):
        material(f_t=0.0)
    steep = material(f_t=None, phi=50.0)  # above phi = 36.87 deg the apex lies inside the cone's tensile strength
    apex = steep.xi_c / steep.eta
    assert steep.tensile_strength_limit_Pa == pytest.approx(apex) and apex < steep.cone_tensile_strength_Pa
    with pytest.raises(ValueError, match="apex mean stress"):
        material(f_t=1.05 * apex, phi=50.0)


def test_hydrostatic_tension_returns_to_f_t_with_a_volumetric_plastic_strain():
    m = material()
    strain = np.eye(3) * 3 * FT / (3 * K)  # trial mean stress 3 f_t
    mapped = return_map(strain[None], np.zeros((1, 3, 3)), m, E, NU)
    assert np.allclose(mapped["stress"][0], FT * np.eye(3), rtol=1e-12, atol=1e-9 * FC)
    assert np.allclose(mapped["plastic_strain"][0], 2 * FT / (3 * K) * np.eye(3), rtol=1e-10, atol=1e-18)
    assert mapped["mode"][0] == tc.TENSION


def test_uniaxial_strain_in_tension_holds_sigma_1_at_f_t_and_the_cone_elsewhere():
    m = material()
    for e in (2 * FT / E, 20 * FT / E):
        mapped = return_map(np.diag([e, 0.0, 0.0])[None], np.zeros((1, 3, 3)), m, E, NU)
        s = np.linalg.eigvalsh(mapped["stress"][0])
        assert s[-1] == pytest.approx(FT, rel=1e-12)
        assert m.yield_function(mapped["stress"][0]) <= 1e-9 * FC


def _closest_point(t, m):
    """The associated return as an independent optimisation: the admissible stress nearest the trial in the
    complementary-energy norm (SLSQP on the principal stresses, in units of f_c)."""
    C = np.linalg.inv(D_PRINCIPAL) * FC
    tt = t / FC

    def cone(x):
        p = x.sum() / 3
        return -(math.sqrt(0.5 * np.sum((x - p) ** 2)) + m.eta * p - m.xi_c / FC)

    cons = [{"type": "ineq", "fun": cone}] + [{"type": "ineq", "fun": lambda x, i=i: FT / FC - x[i]} for i in range(3)]
    start = np.minimum(tt, FT / FC) - 0.01
    best = minimize(lambda x: (x - tt) @ C @ (x - tt), start, constraints=cons, method="SLSQP",
                    options={"ftol": 1e-15, "maxiter": 500})
    return best.x * FC


def test_the_associated_return_is_the_closest_admissible_stress():
    m = material(psi=30.0)
    rng = np.random.default_rng(1)
    seen = set()
    for t in trials(rng, 150):
        sig, dgamma, mode = principal(t, m)
        if mode == tc.ELASTIC:
            continue
        seen.add((mode, int(np.count_nonzero(dgamma[:3] > 0))))
        assert np.abs(sig - _closest_point(t, m)).max() < 2e-5 * FC, (t, mode)
    # every active set drawn: cone; one, two, three planes; cone and one plane, cone and two planes
    assert {(tc.CONE, 0), (tc.TENSION, 1), (tc.TENSION, 2), (tc.TENSION, 3), (tc.CONE_TENSION, 1),
            (tc.CONE_TENSION, 2)} <= seen, seen


@pytest.mark.parametrize("phi, psi, share, scale", [
    (30.0, 0.0, 0.08 / 0.43, 1.0), (30.0, 10.0, 0.08 / 0.43, 1.0),
    (50.0, 0.0, 0.65, 5.0), (55.0, 15.0, 0.4, 5.0), (45.0, 45.0, 0.9, 5.0), (40.0, 0.0, 0.9, 5.0)])
def test_the_return_obeys_the_flow_rule_and_complementarity(phi, psi, share, scale):
    """``share``: f_t over its largest allowed value; ``scale``: of the trials, in units of the default ones (the
    larger reach the cone's apex)."""
    m = material(psi=psi, phi=phi, f_t=share * material(f_t=None, phi=phi).tensile_strength_limit_Pa)
    rng = np.random.default_rng(2)
    modes = set()
    for t in scale * trials(rng, 4000):
        sig, dgamma, mode = principal(t, m)
        assert mode != tc.NO_RETURN, t
        modes.add(mode)
        f_t = m.tensile_strength_Pa
        window = tc.YIELD_TOL * max(m.xi_c, abs(t[0]), abs(t[2]))  # the return accepts a surface within this (Pa)
        assert np.all(dgamma >= 0) and sig.max() <= f_t + window
        p = sig.mean()
        q = math.sqrt(0.5 * np.sum((sig - p) ** 2))
        cone = q + m.eta * p - m.xi_c
        assert cone <= 1e-9 * scale * FC
        flow = np.zeros(3)  # D times the flow directions: Rankine planes and the cone's potential
        for i in range(3):
            flow += dgamma[i] * D_PRINCIPAL[:, i]
        if dgamma[3] > 0:
            assert abs(cone) <= 1e-9 * scale * FC  # a multiplier only on an active surface
            flow += dgamma[3] * (G * (sig - p) / q + K * m.eta_bar)
        for i in range(3):
            if dgamma[i] > 0:
                assert sig[i] == pytest.approx(f_t, rel=1e-9)
        assert np.abs(sig - (t - flow)).max() < 1e-7 * scale * FC
    assert {tc.ELASTIC, tc.CONE, tc.TENSION, tc.CONE_TENSION} <= modes


def test_first_yield_is_the_nearer_of_the_cone_and_the_cut_off():
    m = material()
    stress = np.array([np.diag([1e6, 0.0, 0.0]), np.diag([0.0, 0.0, -1e6]), -1e6 * np.eye(3),
                       np.diag([0.1e6, -0.5e6, -3e6])])
    scale = tc.first_yield_scale(stress, m)
    assert scale[0] == pytest.approx(FT / 1e6)  # uniaxial tension: the cut-off, not the cone's 0.43 f_c
    assert scale[1] == pytest.approx(FC / 1e6)  # uniaxial compression: the cone's f_c
    assert scale[2] == np.inf  # hydrostatic compression reaches neither
    # a mixed state: the cone first (its index is homogeneous of degree 1 in the stress), before 0.1 MPa x scale = f_t
    cone = m.xi_c / (m.yield_function(stress[3]) + m.xi_c)
    assert cone < FT / 0.1e6 and scale[3] == pytest.approx(cone)
    assert abs(m.yield_function(stress[3] * scale[3])) < 1e-9 * FC


def symmetric(rng, n, scale):
    a = rng.normal(size=(n, 3, 3)) * scale
    return 0.5 * (a + a.transpose(0, 2, 1))


def test_below_the_cut_off_the_map_is_the_cone_alone_and_keeps_the_principal_directions():
    rng = np.random.default_rng(3)
    strain = symmetric(rng, 2000, 2e-3) - 1e-3 * np.eye(3)
    start = symmetric(rng, 2000, 2e-4)
    with_cut, without = (return_map(strain, start, material(psi=10.0, f_t=f), E, NU) for f in (FT, None))
    top = np.linalg.eigvalsh(without["stress"])[:, -1]
    below = top < FT
    assert 100 < below.sum() < len(top)
    assert np.abs(with_cut["stress"][below] - without["stress"][below]).max() < 1e-9 * FC
    assert np.array_equal(with_cut["mode"][below], without["mode"][below])
    trial = return_map(strain, start, material(f_t=0.4 * FC), E, NU)  # every point commutes
    elastic = strain - start
    sigma_trial = 2 * G * elastic + LAM * np.trace(elastic, axis1=1, axis2=2)[:, None, None] * np.eye(3)
    assert np.abs(trial["stress"] @ sigma_trial - sigma_trial @ trial["stress"]).max() < 1e-6 * FC**2


def _voigt_column(j):
    r, c = tc.VOIGT[j]
    e = np.zeros((3, 3))
    if r == c:
        e[r, r] = 1.0
    else:
        e[r, c] = e[c, r] = 0.5
    return e


def test_the_tangent_is_the_cones_closed_form_there_and_the_maps_derivative_everywhere():
    rng = np.random.default_rng(4)
    strain = symmetric(rng, 600, 2e-3) - 1e-3 * np.eye(3)
    start = symmetric(rng, 600, 2e-4)
    m = material(psi=10.0)
    mapped = tc.cutoff_return_map(strain, start, m, E, NU, tangent=True)
    D = mapped["tangent"]
    cone = mapped["mode"] == tc.CONE
    reference = return_map(strain, start, material(psi=10.0, f_t=None), E, NU)
    c = tangent_coefficients(reference, m, E, NU)
    for j in range(6):
        column = tangent_apply(c, reference["n"], np.broadcast_to(_voigt_column(j), strain.shape))
        voigt = np.stack([column[:, a, b] for a, b in tc.VOIGT], axis=-1)
        assert np.abs(D[cone][:, :, j] - voigt[cone]).max() < 1e-5 * E
    d = symmetric(rng, 600, 1e-9)  # central differences of the map in a random direction, every mode
    plus, minus = (tc.cutoff_return_map(strain + s * d, start, m, E, NU)["stress"] for s in (1, -1))
    numeric = (plus - minus) / 2
    dv = np.stack([d[:, a, b] * (1 if a == b else 2) for a, b in tc.VOIGT], axis=-1)
    applied = np.einsum("nij,nj->ni", D, dv)
    numeric_v = np.stack([numeric[:, a, b] for a, b in tc.VOIGT], axis=-1)
    for mode in (tc.ELASTIC, tc.CONE, tc.TENSION, tc.CONE_TENSION):
        sel = mapped["mode"] == mode
        assert sel.sum() > 10, mode
        assert np.abs(applied[sel] - numeric_v[sel]).max() < 1e-4 * np.abs(numeric_v).max(), mode


CUBE = SpecimenShape.prism(0.15, 0.15, 0.15)


def test_the_assembled_tangent_is_the_derivative_of_the_out_of_balance_force():
    mesh = specimen_mesh(SpecimenShape.cylinder(0.1, 0.2), 3)
    solver = PlasticSolver(assemble(mesh, E, NU), "coulomb", material(psi=10.0, f_t=1e6), mu=0.3)
    run = solver.run(max_strain=0.004, progress=lambda _: None)
    rng = np.random.default_rng(0)
    u = run.u.copy()
    u[solver.sup.free] += rng.normal(size=solver.sup.free.size) * 1e-3 * np.abs(u).max()
    state = solver._state(u, run.plastic_strain, run.slip)
    assert (state["mapped"]["mode"] >= tc.TENSION).sum() > 5
    tangent = solver._tangent(state)
    du = rng.normal(size=solver.sup.free.size) * 1e-7 * np.abs(u).max()

    def out_of_balance(v):
        w = u.copy()
        w[solver.sup.free] += v
        return solver._state(w, run.plastic_strain, run.slip)["full"][solver.sup.free]

    numeric = (out_of_balance(du) - out_of_balance(-du)) / 2
    assert np.abs(numeric - tangent @ du).max() < 1e-4 * np.abs(numeric).max()


def test_the_voigt_stiffness_of_the_elastic_tangent_is_the_elastic_stiffness():
    mesh = specimen_mesh(CUBE, 2)
    solver = PlasticSolver(assemble(mesh, E, NU), "fixed", material())
    D = np.zeros((solver.op.nelems, solver.op.npoints, 6, 6))
    D[..., :3, :3] = LAM
    D[..., range(3), range(3)] += 2 * G
    D[..., range(3, 6), range(3, 6)] = G
    zero = {k: np.zeros((solver.op.nelems, solver.op.npoints)) for k in ("dev", "nn", "nt", "tn", "tt")}
    zero["dev"][:], zero["tt"][:] = 2 * G, K
    n = np.zeros((solver.op.nelems, solver.op.npoints, 3, 3))
    assert np.allclose(solver.bar.stiffness_values_voigt(D), solver.bar.stiffness_values(zero, n),
                       rtol=1e-10, atol=1e-10 * E)


def _limit(bc, f_t, cells=4, mu=0.0):
    mesh = specimen_mesh(CUBE, cells)
    run = PlasticSolver(assemble(mesh, E, NU), bc, material(f_t=f_t), mu=mu).run(max_strain=0.05,
                                                                                 progress=lambda _: None)
    assert run.reached_plateau
    return run.limit_force_N / (mesh.volume_m3 / CUBE.height_m), run


def test_a_step_whose_iterate_has_no_return_is_cut_back_not_fatal(monkeypatch):
    mesh = specimen_mesh(CUBE, 2)
    solver = PlasticSolver(assemble(mesh, E, NU), "fixed", material(f_t=0.01 * FC))
    real, calls = solver._map, {"n": 0}

    def flaky(u, plastic):
        calls["n"] += 1
        if calls["n"] == 8:  # one iterate after first yield
            raise tc.NoReturn("no consistent active set (test)")
        return real(u, plastic)

    monkeypatch.setattr(solver, "_map", flaky)
    run = solver.run(max_strain=0.05, progress=lambda _: None)
    assert calls["n"] > 8 and run.reached_plateau

    def never(u, plastic):
        raise tc.NoReturn("none")

    monkeypatch.setattr(solver, "_map", never)
    failed = solver.equilibrate(run.u, run.plastic_strain, None, run.steps[-1].delta_m)
    assert failed == {"converged": False, "residual": math.inf, "error": "none"}


def test_frictionless_platens_still_reach_f_c_with_no_point_in_tension():
    limit, run = _limit("both-frictionless", FT)
    assert limit == pytest.approx(FC, rel=solved(PlasticConfig().solver.tol))  # Newton-solved; measured 1.8e-13
    assert not np.any(run.mode >= tc.TENSION)


def test_a_lower_tensile_strength_never_raises_the_fixed_platen_limit():
    limits = {f: _limit("fixed", f) for f in (None, 0.2 * FC, 0.05 * FC, 0.01 * FC)}
    values = [v[0] for v in limits.values()]
    # Newton-solved limits (measured 1.5e-9 from a run at tol 1e-10); None and 0.2 f_c agree to 3e-13, the lower
    # cut-offs fall by 1.8e-3 and 8e-3
    assert all(a >= b * (1 - solved(PlasticConfig().solver.tol)) for a, b in zip(values, values[1:])), values
    assert values[-1] < values[0]
    assert np.any(limits[0.01 * FC][1].mode >= tc.TENSION)
    assert values[-1] > FC  # the confined core still carries more than the uniaxial strength
