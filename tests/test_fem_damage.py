"""Verification of the continuum damage model and its displacement-controlled solver (issue 7).

1. One element in uniaxial tension: the stress peaks at the tensile limit; the
   work less the stored energy, and the accumulated material dissipation
   sum w Y dd, match the closed-form dissipation of the law at the final kappa
   (tolerance 0.5 %, for two step sizes), which tends to G_f per unit area.
2. Below the first damage threshold the damage solver returns the elastic
   solution of :func:`fem.platens.solve_condition` (round-off tolerance).
3. Mesh regularisation: an imperfect bar in tension dissipates the same energy
   on two meshes (h = 5 and 2.5 mm) to within 3 % with the crack band; without
   it the energy changes by more than 30 % (it halves). The band, held
   laterally by its undamaged neighbours, is strained nearly uniaxially, so its
   stiffness is the constrained modulus M = E (1 - nu) / ((1 + nu)(1 - 2 nu))
   = 1.11 E rather than E, and it dissipates about (E / M) G_f = 0.9 G_f per
   unit area (tolerance 5 %), where a free element dissipates G_f exactly.
4. The study writes a ParaView series that meshio reads back and a curve with units.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest
from tolerances import ELASTIC, solved

from fem.damage import DamageConfig
from fem.damage_solve import DamageNotConverged, DamageSolver
from fem.damage_study import run_damage_study
from fem.elasticity import assemble
from fem.mesh import cube_mesh
from fem.params import FemConfig
from fem.platens import reactions, solve_condition
from fem.specimens import prism_mesh

E, NU = 3.269e9, 0.2
QUIET = {"progress": lambda _: None}


@pytest.mark.parametrize("max_step_strain", [2.5e-4, 1e-4])
def test_one_element_tension_peaks_at_tensile_limit_and_dissipates_fracture_energy(max_step_strain):
    h = 2e-3
    material = DamageConfig(fracture_energy_J_per_m2=100.0, step_strain=max_step_strain,
                            max_step_strain=max_step_strain, stop_fraction=0.01)
    solver = DamageSolver(assemble(cube_mesh(h, 1), E, NU), "both-frictionless", material)
    run = solver.run(max_displacement_m=-0.2 * h, **QUIET)  # negative: extension
    stress = -np.array([r.force_N for r in run.records]) / h**2
    assert stress.max() == pytest.approx(material.tensile_limit_Pa, rel=1e-3)
    assert run.stop_reason == "post_peak"
    assert not run.nonconverged_steps and not run.snap_back_steps
    # closed form in uniaxial stress: eps = kappa f_t / E, sigma = f_t g(kappa); the work per volume is
    # f_t^2/E (1/2 + kappa_f (1 - g)), the stored energy f_t^2/E g kappa / 2
    ft, kf = material.tensile_limit_Pa, float(solver.kappa_f.min())
    kappa = float(run.final_state.kappa.max())
    g = np.exp(-(kappa - 1) / kf)
    dissipation = ft**2 / E * (0.5 + kf * (1 - g) - g * kappa / 2) * h**3
    assert ft**2 / E * (0.5 + kf) * h == pytest.approx(material.fracture_energy_J_per_m2, rel=1e-12)  # kappa -> inf
    # one element in uniaxial stress: the secant iteration ends at a residual of 1e-15, so the tolerance is that of
    # the load steps (measured 1.4e-3 at most)
    assert run.dissipated_J == pytest.approx(dissipation, rel=5e-3)  # work - stored
    assert run.material_dissipation_J == pytest.approx(dissipation, rel=5e-3)  # sum w Y dd
    assert abs(run.balance_residual_J) < 5e-3 * dissipation


@pytest.mark.parametrize("bc", ["fixed", "top-frictionless", "both-frictionless"])
def test_below_the_first_damage_threshold_the_result_is_the_elastic_solution(bc):
    system = assemble(cube_mesh(0.05, 4), E, NU)
    solver = DamageSolver(system, bc, DamageConfig())
    onset = solver.run(max_displacement_m=1e-9, **QUIET).onset_displacement_m
    delta = 0.8 * onset
    run = solver.run(max_displacement_m=delta, **QUIET)
    assert run.stop_reason == "max_strain"
    assert not run.final_state.d.any()
    elastic = solve_condition(system, bc, delta)
    # below the onset the secant iteration is linear: one SuperLU correction (375 free dofs) leaves a residual of
    # 1e-15, far below DamageConfig.tol, so both sides are direct elastic solves
    assert np.allclose(run.final_state.u, elastic.u, rtol=0, atol=ELASTIC * np.abs(elastic.u).max())
    assert run.records[-1].force_N == pytest.approx(-reactions(system, elastic.u)["top_z_N"], rel=ELASTIC)
    # and the onset is where the loading index of that elastic field reaches 1
    assert solver.loading_index_of(elastic.u * onset / delta).max() == pytest.approx(1.0, rel=ELASTIC)


def _imperfect_bar_energy(h_m: float, regularise: bool) -> tuple[float, list[int]]:
    """Energy (J) dissipated by a 10 x 10 x 40 mm bar pulled to 1 % of its peak; strength 10 % low near z = 14.8 mm."""
    width, length = 0.01, 0.04
    across, along = round(width / h_m), round(length / h_m)
    geometry = prism_mesh(width, width, length, across, across, along)
    system = assemble(geometry, E, NU)
    z = geometry.mesh.p[2, geometry.mesh.t].mean(axis=0)
    scale = 1.0 - 0.1 * np.maximum(0.0, 1.0 - np.abs(z - 0.37 * length) / 0.01)
    material = DamageConfig(regularise=regularise, reference_length_m=5e-3, stop_fraction=0.01,
                            max_step_strain=2e-3, max_damage=1 - 1e-6)
    run = DamageSolver(system, "both-frictionless", material, strength_scale=scale).run(
        max_displacement_m=-0.25 * length, **QUIET)
    assert run.stop_reason == "post_peak"
    return run.dissipated_J, run.nonconverged_steps


@pytest.mark.slow
def test_crack_band_makes_the_dissipated_energy_mesh_independent():
    area = 0.01**2
    G_f = DamageConfig().fracture_energy_J_per_m2
    coarse, bad_coarse = _imperfect_bar_energy(5e-3, regularise=True)
    fine, bad_fine = _imperfect_bar_energy(2.5e-3, regularise=True)
    assert not bad_coarse and not bad_fine
    assert abs(fine / coarse - 1) < 0.03
    constrained = (1 + NU) * (1 - 2 * NU) / (1 - NU)  # E / M
    assert coarse / area == pytest.approx(constrained * G_f, rel=0.05)
    # without regularisation the band's softening law is that of a 5 mm element: the finer band dissipates half
    plain_coarse, _ = _imperfect_bar_energy(5e-3, regularise=False)
    plain_fine, _ = _imperfect_bar_energy(2.5e-3, regularise=False)
    # same band width on the 5 mm mesh: the same secant iterations (equal to 2e-13 here), so within their tol
    assert plain_coarse == pytest.approx(coarse, rel=solved(DamageConfig().solver.tol))
    assert plain_fine / plain_coarse < 0.7


def test_coulomb_platens_match_the_elastic_contact_solution_below_the_onset():
    system = assemble(cube_mesh(0.05, 4), E, NU)
    solver = DamageSolver(system, "coulomb", DamageConfig(max_iter=600), mu=0.3)
    delta = 0.8 * solver.run(max_displacement_m=1e-9, **QUIET).onset_displacement_m
    run = solver.run(max_displacement_m=delta, **QUIET)
    assert not run.nonconverged_steps
    admm = solve_condition(system, "coulomb", delta, mu=0.3, contact_tol=1e-10)
    # penalty stick (1000 x the matrix diagonal) against the ADMM solution: the force to 0.1 % (measured 8.8e-5, of
    # which the secant tol makes 6e-6)
    assert run.records[-1].force_N == pytest.approx(-reactions(system, admm.u)["top_z_N"], rel=1e-3)
    # the secant iteration stops at residual 9e-5 < tol = 1e-4, which leaves 3.7e-7 of the work unbalanced (3e-12
    # at tol 1e-9); solved(tol) = 1e-2 would not see the friction work, 3.2e-4 of the work: kept at 1e-4
    assert abs(run.balance_residual_J) < 1e-4 * run.records[-1].work_J  # work = stored + springs + friction


@pytest.mark.parametrize("mu, low, high", [(100.0, 0.0, 0.0), (0.01, 0.9, 1.0)])
def test_coulomb_slip_fraction_is_zero_when_sticking_and_about_one_when_sliding(mu, low, high):
    system = assemble(cube_mesh(0.05, 4), E, NU)
    solver = DamageSolver(system, "coulomb", DamageConfig(), mu=mu)
    delta = 0.8 * solver.run(max_displacement_m=1e-9, **QUIET).onset_displacement_m
    run = solver.run(max_displacement_m=delta, **QUIET)
    assert not run.nonconverged_steps
    for key in ("slip_fraction_top", "slip_fraction_bottom", "slipped_fraction_top", "slipped_fraction_bottom"):
        assert low <= run.friction[key] <= high, key


def test_a_step_that_does_not_converge_stops_is_flagged_or_raises():
    system = assemble(cube_mesh(0.05, 4), E, NU)
    strict = {"max_iter": 2, "max_cutbacks": 0, "tol": 1e-13, "max_strain": 0.008}
    messages = []
    run = DamageSolver(system, "fixed", DamageConfig(**strict)).run(progress=messages.append)  # default: stop
    assert run.stop_reason == "not_converged" and run.failed is not None
    assert run.nonconverged_steps == [run.failed.step] and all(r.converged for r in run.records)
    assert run.reliable_after_step == run.records[-1].step == run.failed.step - 1
    assert any(m.startswith("WARNING") and "did NOT converge" in m for m in messages)
    messages = []
    run = DamageSolver(system, "fixed", DamageConfig(**strict, on_nonconverged="record")).run(progress=messages.append)
    first = run.first_nonconverged_step
    assert first is not None and run.reliable_after_step == first - 1
    assert all(not r.converged for r in run.records if r.step in run.nonconverged_steps)
    assert all(r.after_nonconverged == (r.step > first) for r in run.records)
    assert run.peak.converged
    assert any(m.startswith("WARNING") and "did NOT converge" in m for m in messages)
    with pytest.raises(DamageNotConverged, match="did NOT converge"):
        DamageSolver(system, "fixed", DamageConfig(**strict, on_nonconverged="raise")).run(**QUIET)


def test_a_first_step_that_does_not_converge_is_reported_or_raises():
    system = assemble(cube_mesh(0.05, 4), E, NU)
    with pytest.raises(DamageNotConverged, match="step 1 .*did NOT converge"):
        DamageSolver(system, "coulomb", DamageConfig(max_iter=3, on_nonconverged="raise"), mu=0.05).run(**QUIET)
    messages = []
    run = DamageSolver(system, "coulomb", DamageConfig(max_iter=3), mu=0.05).run(progress=messages.append)
    assert run.stop_reason == "not_converged" and run.nonconverged_steps == [1]
    assert any(m.startswith("WARNING: step 1") for m in messages)


def test_a_linear_solver_failure_is_a_failed_attempt_not_an_abort(monkeypatch):
    from fem import damage_solve
    from fem.linsolve import SolverError

    system = assemble(cube_mesh(0.05, 4), E, NU)
    solver = DamageSolver(system, "fixed", DamageConfig(max_strain=0.01, max_cutbacks=1))
    real, calls = solver.solve_linear, [0]

    def flaky(A, b):
        calls[0] += 1
        if calls[0] > 6:
            raise SolverError("cg did not reach relative residual 0.01")
        return real(A, b)

    monkeypatch.setattr(solver, "solve_linear", flaky)
    messages = []
    run = solver.run(progress=messages.append)
    assert run.stop_reason == "not_converged" and run.failed is not None and "cg did not" in run.failed.error
    assert any("linear solver" in m for m in messages)
    assert damage_solve.DamageNotConverged  # no exception escaped


def test_a_snap_back_is_cut_back_then_flagged():
    # brittle: G_f = 100 J/m^2 on a 12^3 fixed-platen cube jumps from the peak to a low branch in one step
    system = assemble(cube_mesh(0.05, 12), E, NU)
    material = DamageConfig(fracture_energy_J_per_m2=100.0, shear_retention_Pa=0.03 * 10.5e6, max_cutbacks=2)
    messages = []
    run = DamageSolver(system, "fixed", material).run(progress=messages.append)
    assert run.snap_back_steps
    jump = next(r for r in run.records if r.snap_back)
    assert jump.converged and jump.force_drop > material.solver.jump_force_drop
    assert abs(jump.step_balance_residual_J) > material.solver.jump_energy_tol * jump.work_J  # energy lost in the jump
    assert any(m.startswith("WARNING") and "SNAP-BACK" in m for m in messages)
    assert run.peak.step < jump.step


def test_snap_back_band_is_refused_with_a_clear_message():
    with pytest.raises(ValueError, match="fracture_energy_J_per_m2 = 10 J/m\\^2.*snap back"):
        DamageSolver(assemble(cube_mesh(0.05, 4), E, NU), "fixed", DamageConfig(fracture_energy_J_per_m2=10.0))


def test_bad_parameters_name_value_range_and_unit():
    with pytest.raises(ValueError, match="shear_retention_Pa = 1.2e\\+07 must be below shear_limit_Pa"):
        DamageConfig(shear_retention_Pa=12e6)
    with pytest.raises(ValueError, match="tensile_limit_Pa"):
        DamageConfig(tensile_limit_Pa=-1.0)


def test_study_writes_a_series_meshio_reads_and_a_curve_with_units(tmp_path):
    config = FemConfig(cells=4)
    material = DamageConfig(max_strain=0.012)
    data = run_damage_study(config, material, tmp_path, render=False, **QUIET)
    header = (tmp_path / "curve.csv").read_text().splitlines()[0].split(",")
    assert header[:6] == ["step", "displacement_m", "force_N", "strain", "stress_Pa", "iterations"]
    assert "converged" in header
    rows = np.genfromtxt(tmp_path / "curve.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert len(rows) == data["steps"] + 1
    assert rows["force_N"].max() == pytest.approx(data["peak"]["force_N"])
    series = ET.parse(tmp_path / "damage.pvd").getroot().find("Collection")
    files = [d.get("file") for d in series]
    times = [float(d.get("timestep")) for d in series]
    assert times == sorted(times) and times[-1] == pytest.approx(abs(data["end"]["displacement_m"]))
    last = meshio.read(tmp_path / files[-1])
    assert last.cells_dict["hexahedron"].shape == (64, 8)
    damage = last.cell_data_dict["damage"]["hexahedron"]
    assert damage.shape == (64,) and damage.max() > 0
    assert last.point_data["displacement_m"].shape == (125, 3)
    assert {"stress_Pa", "strain", "sigma_zz_Pa"} <= set(last.cell_data_dict)
    assert data["onset"]["first_point_element_class"] == "corner"
    assert data["parameters"]["fracture_energy_J_per_m2"]["paper_reading"]
    assert not data["nonconverged_steps"] and data["reliable_after_step"] == data["steps"]
    assert {"material_dissipation_J", "balance_residual_J", "friction_work_J"} <= set(data["energy"])
    assert {"snap_back", "after_nonconverged", "accepted"} <= set(header)
    assert data["files"]["series"] == "damage.pvd" and (tmp_path / "config.toml").exists()
    assert set(data["flattening"]) >= {"platen_layers_share_elastic", "platen_layers_share_end", "platen_layers_flatten"}


def test_study_refuses_bad_input_before_writing_config_and_clears_stale_files(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    (tmp_path / "damage.pvd").write_text("")
    with pytest.raises(ValueError, match="snap back"):
        run_damage_study(FemConfig(cells=4), DamageConfig(fracture_energy_J_per_m2=10.0), tmp_path, render=False,
                         **QUIET)
    assert not (tmp_path / "config.toml").exists()
    assert not (tmp_path / "summary.json").exists() and not (tmp_path / "damage.pvd").exists()
