"""mu fitted on perfectly plastic cube / cylinder limit loads and checked on held-out mixes (compare.studies.plastic_ratio)."""

import pytest
from tolerances import solved

from compare.studies import plastic_ratio as pr
from fem.plasticity import PlasticConfig

SIZES = {"cube_side_m": 0.15, "cylinder_diameter_m": 0.1, "cylinder_height_m": 0.3}
F_C = 50e6
NEWTON = solved(PlasticConfig().solver.tol)  # the limit loads are Newton-solved (PlasticSolver's default tol)


def test_mu_is_read_off_the_rising_curve_and_none_above_it():
    curve = [{"mu": m, "ratio": 1 + 2 * m} for m in (0.0, 0.1, 0.2)]
    assert pr.mu_for(1.1, curve) == pytest.approx(0.05)
    assert pr.ratio_at(0.15, curve) == pytest.approx(1.3)
    assert pr.mu_for(1.5, curve) is None and pr.mu_for(0.9, curve) is None and pr.ratio_at(None, curve) is None
    with pytest.raises(RuntimeError, match="does not rise"):
        pr.mu_for(1.1, [{"mu": 0.0, "ratio": 1.0}, {"mu": 0.1, "ratio": 1.2}, {"mu": 0.2, "ratio": 1.1}])


@pytest.fixture(scope="module")
def coarse():
    mp = pytest.MonkeyPatch()
    mp.setattr(pr, "CELLS", 4)
    mp.setattr(pr, "MESHES", (4,))
    mp.setattr(pr, "MU_GRID", (0.05, 0.1, 0.15, 0.2))
    yield pr.Limits(SIZES, F_C)
    mp.undo()


def test_frictionless_platens_give_f_c_in_both_shapes_and_friction_raises_the_cube_more(coarse):
    assert coarse.stress("cube", 0.0)["limit_Pa"] == pytest.approx(F_C, rel=NEWTON)
    assert coarse.stress("cylinder", 0.0)["limit_Pa"] == pytest.approx(F_C, rel=NEWTON)
    assert coarse.ratio(0.0) == pytest.approx(1.0, rel=NEWTON)
    assert 1.0 < coarse.ratio(0.1) < coarse.ratio(0.2) < coarse.ratio(None)


@pytest.mark.slow
def test_a_mu_hidden_in_synthetic_ratios_is_recovered_and_one_mu_predicts_the_others_mean(coarse):
    hidden = {"A": 0.08, "B": 0.12, "C": 0.1}  # each mix's ratio made by a run at its own mu, off the grid
    measured = {m: coarse.ratio(mu) for m, mu in hidden.items()}
    result = pr.fit_and_check(coarse, measured, progress=lambda _: None)
    fit = result["all_mixes"]
    # the mean ratio's mu: the curve's linear interpolation against a run there
    assert result["checks"]["ratio_run_at_fitted_mu"] == pytest.approx(fit["target_ratio"], rel=2e-3)
    assert fit["platen_mu"] == pytest.approx(0.1, abs=0.005)
    out = result["leave_one_mix_out"]
    assert set(out) == set(hidden) and out["A"]["fit_on"] == ["B", "C"]
    for m, row in out.items():  # the same specimens for every mix: the prediction is the others' mean ratio
        others = [measured[x] for x in hidden if x != m]
        assert row["predicted_ratio"] == pytest.approx(sum(others) / 2, rel=1e-9)
    assert out["B"]["error_pct"] < 0 < out["A"]["error_pct"]  # B's mu is the largest, A's the smallest
    assert result["ratio_curve"][0] == {"mu": 0.0, "ratio": pytest.approx(1.0, rel=NEWTON),
                                        "cube_limit_Pa": pytest.approx(F_C, rel=NEWTON),
                                        "cylinder_limit_Pa": pytest.approx(F_C, rel=NEWTON)}
    other = result["checks"]["ratio_at_fitted_mu_other"]
    assert set(other) == {"psi_10", "phi_37", "nu_0.15", "nu_0.25", "plateau_0.0003"}
    assert other["phi_37"] > result["checks"]["ratio_run_at_fitted_mu"]  # more pressure-sensitive: more confinement
    assert f"mu = {fit['platen_mu']:.3f}" in result["summary"] and "docs/plasticity.md" in result["summary"]
    assert not result["left_out"]


def test_a_ratio_above_the_curve_leaves_mu_unfitted_and_says_so(coarse):
    result = pr.fit_and_check(coarse, {"A": 3.0}, progress=lambda _: None)
    assert result["all_mixes"]["platen_mu"] is None and not result["leave_one_mix_out"]
    assert "lies outside the plastic ratio curve" in result["summary"] and result["checks"] == {}
    assert "no mu reaches it" in result["summary"]
    between = (coarse.ratio(0.2) + coarse.ratio(None)) / 2  # above the grid, below fixed platens
    result = pr.fit_and_check(coarse, {"A": between}, progress=lambda _: None)
    assert result["all_mixes"]["platen_mu"] is None
    assert "a mu above 0.2 would reach it (extend MU_GRID)" in result["all_mixes"]["note"]


def test_a_bad_strength_is_refused_before_any_run():
    with pytest.raises(ValueError, match=r"f_c_Pa = nan .*\[unit: Pa\]"):
        pr.plastic_ratio_check(SIZES, float("nan"), {"A": 1.1}, progress=None)


class _NoPlateauAt(pr.Limits):
    """Limits whose cylinder run at one mu stops without a plateau."""

    def stress(self, name, mu, **case):
        out = super().stress(name, mu, **case)
        if name == "cylinder" and mu == 0.1:
            return {**out, "reached_plateau": False, "stop_reason": "max_strain"}
        return out


@pytest.mark.slow
def test_a_run_without_a_plateau_is_left_out_of_the_curve_and_named(coarse):
    limits = _NoPlateauAt(SIZES, F_C)
    limits._limits, limits._systems = coarse._limits, coarse._systems  # reuse the coarse runs
    result = pr.fit_and_check(limits, {"A": 1.1}, progress=lambda _: None)
    assert [r["mu"] for r in result["ratio_curve"]] == [0.0, 0.05, 0.15, 0.2]
    assert result["left_out"] == ["mu = 0.1: no plateau (cube plateau, cylinder max_strain)"]
    assert "left out: mu = 0.1" in result["summary"]


@pytest.mark.slow
def test_the_tension_cut_off_case_runs_at_the_fitted_mu_and_says_how_far_it_moves_the_ratio(coarse):
    limits = pr.Limits(SIZES, F_C, tensile_strength_Pa=4e6)
    limits._limits, limits._systems = coarse._limits, coarse._systems  # the runs without the cut-off are shared
    result = pr.fit_and_check(limits, {"A": coarse.ratio(0.1)}, progress=lambda _: None)
    other = result["checks"]["ratio_at_fitted_mu_other"]
    run = result["checks"]["ratio_run_at_fitted_mu"]
    assert other["tension_4e+06"] == pytest.approx(run, rel=0.01)  # a tension limit hardly moves it
    assert any(k.endswith("|f_t=4e+06") for k in result["runs"])
    assert f"With a tension cut-off at 4 MPa the ratio there is {other['tension_4e+06']:.5f}" in result["summary"]
    with pytest.raises(ValueError, match="tension = True needs"):
        coarse.stress("cube", 0.1, tension=True)
    with pytest.raises(ValueError, match=r"tensile_strength_Pa = 3e\+07 .*between 0 and 2\.14286e\+07.*\[unit: Pa\]"):
        pr.plastic_ratio_check(SIZES, F_C, {"A": 1.1}, progress=None, tensile_strength_Pa=3e7)
