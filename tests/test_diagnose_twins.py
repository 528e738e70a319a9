"""Synthetic twins diagnosed blind: no effect gives no effect; compliance is not seating and the reverse;
a small validation on the FEM twins (the 20-per-effect run is ``compare.gap.validate.twins.validate``, a command)."""

import numpy as np
import pytest

from compare.gap import dem_tables
from compare.gap import effects as fx
from compare.gap.diagnose import analyse
from compare.gap.fem_responses import FemSpec
from compare.gap.rank import THRESHOLD
from compare.gap.validate import twin_makers, twins


def diagnose_twin(kind: str, i: int = 1, seed: int = 0, maker=None):
    maker = maker or twin_makers.TwinMaker(None)
    base, clean, truth = maker.make(kind, i, twin_makers.points([kind], i + 1, seed)[kind][i])
    case = twin_makers.twin_case(base, clean, twin_makers.noise_rng(seed, kind, i), f"{kind}-{i}")
    return analyse([case], None, None, lambda _: None, held=False, uncertainty=False), truth


@pytest.mark.parametrize("i", [1, 3])
def test_no_effect_twin_gives_no_effect(i):
    result, _ = diagnose_twin("none", i)
    assert not result["verdict"]["diagnosed"]
    assert all(c["score"] < THRESHOLD for c in result["candidates"])


@pytest.mark.parametrize("i", [1, 3, 5])
def test_compliance_twin_is_compliance_not_seating(i):
    result, truth = diagnose_twin("compliance", i)
    assert result["verdict"]["effect"] == "compliance"
    fitted = result["_fits"]["compliance"].values["compliance"]["machine_compliance_m_N"]
    assert fitted == pytest.approx(truth["compliance"]["machine_compliance_m_N"], rel=0.1)


@pytest.mark.parametrize("i", [1, 3, 5])
def test_seating_twin_is_seating_not_compliance(i):
    result, truth = diagnose_twin("seating", i)
    assert result["verdict"]["effect"] == "seating"
    fitted = result["_fits"]["seating"].values["seating"]["seating_gap_m"]
    assert fitted == pytest.approx(truth["seating"]["seating_gap_m"], rel=0.1)


@pytest.mark.slow
def test_dem_twins_of_the_closed_form_effects(tmp_path):
    """On the DEM base (one cached run): none, compliance and seating twins named right among the cheap effects.

    The DEM's scatter comes from its three response tables (29 runs), computed on two dask workers."""
    from compare.runs import Backend

    maker = twin_makers.TwinMaker(tmp_path, backend=Backend("local", workers=2), progress=lambda _: None)
    for kind in ("none", "compliance", "seating"):
        base, clean, _ = maker.make(kind, 0, twin_makers.points([kind], 1, 7)[kind][0])
        case = twin_makers.twin_case(base, clean, twin_makers.noise_rng(7, kind, 0), kind)
        result = analyse([case], None, ["seating", "compliance"], lambda _: None, held=False, uncertainty=False)
        assert (result["verdict"]["effect"] or "none") == kind


def test_small_validation_on_fem_twins():
    summary = twins.validate(3, seed=1, kinds=["friction", "dimension"], progress=lambda _: None)
    for kind in ("friction", "dimension"):
        assert summary["per_kind"][kind]["named_right_pct"] == 100.0
        assert summary["per_kind"][kind]["recovered_pct"] == 100.0
    assert summary["confusion"]["friction"]["friction"] == 3


def test_validation_on_two_workers_gives_the_serial_rows():
    """The twins diagnosed as dask tasks on two worker processes give the rows of the serial run, in its order
    (only the time each diagnosis took differs)."""
    from compare.runs import Backend

    kinds = ["friction", "dimension"]
    serial = twins.validate(2, seed=2, kinds=kinds, progress=lambda _: None)
    parallel = twins.validate(2, seed=2, kinds=kinds, progress=lambda _: None, backend=Backend("local", workers=2))
    drop = lambda rows: [{k: v for k, v in r.items() if k != "diagnosis_time_s"} for r in rows]
    assert drop(parallel["cases"]) == drop(serial["cases"])
    assert [r["twin"] for r in serial["cases"]] == ["friction"] * 2 + ["dimension"] * 2


def test_noise_and_resampling_keep_the_curve():
    base, clean, _ = twin_makers.TwinMaker(None).make("friction", 0, np.array([0.5, 0.5]))
    lab = twin_makers.noisy(clean, np.random.default_rng(1))
    assert len(lab.strain) != len(clean.strain)
    assert lab.stress_Pa.max() == pytest.approx(clean.stress_Pa.max(), rel=0.01)
    assert fx.FRICTION.name in {e.name for e in fx.applicable("fem", base.spec)}


# ---------------------------------------------------------------------------------------------- scoring rules

from dataclasses import replace as _replace  # noqa: E402

from compare.gap.basemodels import CurveBase, ElasticBase  # noqa: E402
from compare.gap.cases import Candidate, Case  # noqa: E402
from compare.gap.features import Curve  # noqa: E402
from compare.gap.fit import Fit, at_bound
from compare.gap.fit import fit as fit_cases  # noqa: E402
from compare.gap.specimens import E_specimen_error, E_specimen_prediction, record_spread  # noqa: E402

H, A, E = 0.05, 0.0025, 3.0e9


class StressScale(fx.Effect):
    """A made-up effect that scales the stress (moving moduli, peak and energy)."""

    def transform(self, curve, values):
        return _replace(curve, stress_Pa=curve.stress_Pa * values["stress_factor"])


def _stress_scale(signature):
    return StressScale("stress_scale", "stress scale (test)",
                       (fx.Param("stress_factor", "1", 0.5, 2.0, "factor on the stress"),), frozenset(signature),
                       frozenset({"curve"}), "stress_factor", "-", "-")


def _softening(scale=1.0):
    e = np.linspace(0.0, 0.02, 400)
    s = scale * 30e6 * (e / 0.01) * np.exp(1 - e / 0.01)
    return Curve(e, s, meta={"height_m": H, "area_m2": A})


def _scaled_case():
    lab = _softening(1.2)
    case = Case("scaled", lab, CurveBase(_softening(), "curve", label="curve"), ())
    case.use = tuple(n for n, v in case.lab_features.items() if v is not None)
    return case


@pytest.mark.parametrize("signature, named", [
    ({"toe_strain", "strain_at_peak"}, False),  # could lower the misfit only outside its signature
    ({"E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "energy_to_peak_J_m3", "residual_strength_Pa"}, True),
])
def test_no_credit_outside_the_signature(monkeypatch, signature, named):
    """An effect that removes the misfit only through features outside its signature earns nothing: those
    residuals count at their no-effect values (misfit after = before, score <= 0, not named); the same effect
    with those features in its signature is named (the test can fail)."""
    effect = _stress_scale(signature)
    monkeypatch.setitem(fx.EFFECTS, effect.name, effect)
    result = analyse([_scaled_case()], None, [effect.name], lambda _: None, held=False, uncertainty=False)
    c = result["candidates"][0]
    assert c["misfit_after_fitted"] < 0.01 * c["misfit_before"]  # the fit itself removes the misfit ...
    assert result["_fits"][effect.name].values[effect.name]["stress_factor"] == pytest.approx(1.2, rel=1e-3)
    if named:
        assert result["verdict"]["effect"] == effect.name and c["shrink_pct"] > 99
    else:  # ... but gets no credit for it
        assert not result["verdict"]["diagnosed"]
        assert c["misfit_after"] == pytest.approx(c["misfit_before"], rel=1e-9)
        assert c["score"] < 0 and c["shrink_pct"] == pytest.approx(0.0, abs=1e-6)
        assert set(c["credit_denied_outside_signature"]) >= {"E_tan50_Pa", "peak_stress_Pa"}


def _compliance_case(C_lab=1e-7, key="c"):
    s = np.linspace(0.0, 30e6, 200)
    clean = Curve(s / E, s, failed=False, post_peak=False, meta={"height_m": H, "area_m2": A})
    lab = fx.COMPLIANCE.transform(clean, {"machine_compliance_m_N": C_lab})
    return Case(key, lab, CurveBase(clean, "curve"), ("E_tan50_Pa",))


@pytest.mark.parametrize("C", [3e-8, 1e-7 * (1 - 1e-5)])
def test_E_specimen_error_is_the_closed_form_derivative(C):
    """1/E_specimen = 1/E_crosshead - C A / H, so its standard error is E_specimen^2 A / H x sigma_C: central
    differences inside the range and a one-sided one next to the upper bound (no division by ~0)."""
    p = fx.COMPLIANCE.params[0]
    assert not at_bound(p, C)
    case, sd = _compliance_case(), 1e-9
    fit = Fit(Candidate((fx.COMPLIANCE,)), {"compliance": {p.name: C}}, 0.0, 1, {}, {},
              sigma={"compliance": {p.name: sd}}, cov=np.array([[sd * sd]]))
    from compare.gap.specimens import corrected

    E_spec = corrected(case, fit.candidate, fit.values)["E_specimen_Pa"]
    se, why = E_specimen_error(case, fit, E_spec)
    assert why is None
    assert se == pytest.approx(E_spec ** 2 * A / H * sd, rel=0.02)


def test_record_spread_is_the_standard_deviation_of_each_records_own_fit():
    """Three records on machines of compliance 2, 5 and 8 x 1e-8 m/N, each against its own clean curve: fitted
    alone each gives its own compliance, and their spread is the sample standard deviation 3e-8 m/N."""
    cases = [_compliance_case(C, key=f"r{i}") for i, C in enumerate((2e-8, 5e-8, 8e-8))]
    joint = fit_cases(cases, Candidate((fx.COMPLIANCE,)), uncertainty=False)
    spread = record_spread(cases, joint)
    assert spread["n"] == 3
    assert spread["sd"]["compliance"]["machine_compliance_m_N"] == pytest.approx(3e-8, rel=1e-3)
    assert record_spread(cases[:1], joint)["sd"] == {}


def test_prediction_interval_of_E_specimen_is_the_closed_form_at_the_spread_ends():
    """A held-out record's compliance is one more draw: C +- t(0.95; n - 1) s sqrt(1 + 1/n), and its modulus at
    those ends is 1 / (1/E + (C_lab - C) A / H) (the record made with C_lab); a wider confidence interval is
    kept; without a spread the confidence interval is returned as it is."""
    from scipy import stats

    p = fx.COMPLIANCE.params[0]
    case, C, s, n = _compliance_case(), 3e-8, 4e-9, 5
    fit = Fit(Candidate((fx.COMPLIANCE,)), {"compliance": {p.name: C}}, 0.0, 1, {}, {})
    spread = {"n": n, "sd": {"compliance": {p.name: s}}}
    w = stats.t.ppf(0.95, n - 1) * s * np.sqrt(1 + 1 / n)
    E_at = lambda c: 1.0 / (1.0 / E + (1e-7 - c) * A / H)
    lo, hi = E_specimen_prediction(case, fit, spread, (None, None))
    assert lo == pytest.approx(E_at(C - w), rel=1e-4) and hi == pytest.approx(E_at(C + w), rel=1e-4)
    assert E_specimen_prediction(case, fit, spread, (0.5 * lo, 2 * hi)) == (0.5 * lo, 2 * hi)
    assert E_specimen_prediction(case, fit, {"n": 1, "sd": {}}, (1.0, 2.0)) == (1.0, 2.0)


def test_E_specimen_error_at_a_bound_is_none_with_a_reason():
    p = fx.COMPLIANCE.params[0]
    case = _compliance_case()
    fit = Fit(Candidate((fx.COMPLIANCE,)), {"compliance": {p.name: p.upper}}, 0.0, 1, {}, {},
              sigma={"compliance": {p.name: 1e-9}}, cov=np.array([[1e-18]]))
    se, why = E_specimen_error(case, fit, E)
    assert se is None and "bound" in why


def test_identifiability_of_log_and_bounded_parameters():
    """No compliance in the record: the fit drives the log-scaled compliance towards 0, where its standard error
    is many times its value (> 100 %: not identifiable, though it is small against the range); a value at a bound
    is at_bound."""
    case = _compliance_case(0.0)
    result = analyse([case], None, ["compliance"], lambda _: None, held=False, uncertainty=False)
    p = result["candidates"][0]["params"]["machine_compliance_m_N"]
    assert not p["identifiable"] and p["relative_standard_error"] > 1
    assert p["standard_error"] < 0.5 * (p["upper"] - p["lower"])  # the old range rule would have passed it
    q = fx.COMPLIANCE.params[0]
    assert at_bound(q, q.lower) and at_bound(q, q.upper) and not at_bound(q, 1e-9)
    result = analyse([_compliance_case(5e-9)], None, ["compliance"], lambda _: None, held=False, uncertainty=False)
    p = result["candidates"][0]["params"]["machine_compliance_m_N"]
    assert p["value"] == pytest.approx(5e-9, rel=0.01) and p["identifiable"]


def test_overdispersion_counts_the_nuisance_parameters():
    """A crosshead record with its own modulus and strength fitted: n - k - 2 degrees of freedom; none left ->
    c = 1 with a message."""
    s = np.linspace(0.0, 30e6, 200)
    lab = Curve(s / E, s, failed=True, post_peak=False, meta={"height_m": H, "area_m2": A})
    base = ElasticBase(FemSpec("prism", 1.0, 0.2), None, None, lab.stress_Pa, True, dict(lab.meta))
    case = Case("x", lab, base, ("E_tan50_Pa", "peak_stress_Pa"), "g", free_E=True, free_ucs=True, E_guess=E,
                ucs_guess=30e6)
    result = analyse([case], None, ["compliance"], lambda _: None, held=False, uncertainty=False)
    crit = result["criterion"]
    assert crit["nuisance_parameters"] == 2 and crit["degrees_of_freedom"] == 2 - 1 - 2
    assert crit["overdispersion_c"] == 1.0
    assert any("over-dispersion c cannot be estimated" in m for m in result["messages"])


def test_a_strength_below_the_records_second_reading_fails_as_a_ramp():
    """A fit's trial strength below the record's second reading leaves a model that fails at once: its curve is
    the ramp from zero to that strength, not a curve of two points; above it, the readings up to it."""
    s = np.linspace(0.0, 30e6, 200)
    base = ElasticBase(FemSpec("prism", 1.0, 0.2), None, None, s, True, {"height_m": H, "area_m2": A})
    low = base.curve([], E, 0.1e6)
    ratio = low.stress_Pa.max() / 0.1e6  # the FEM's capacity over the uniaxial strength
    assert low.failed and len(low.stress_Pa) >= 3 and low.stress_Pa[0] == 0.0
    assert np.all(np.diff(low.stress_Pa) > 0)
    high = base.curve([], E, 15e6)
    assert high.stress_Pa[-1] == pytest.approx(15e6 * ratio, rel=1e-12)
    assert np.array_equal(high.stress_Pa[:-1], s[s < 15e6 * ratio])


def test_dem_twins_on_the_paper_specimen_run_only_that_specimen(tmp_path, monkeypatch):
    from compare.runs import base_config

    paper, quick = base_config("paper"), base_config("quick")
    assert paper.width_m != quick.width_m
    config = twin_makers.dem_base_config("dem_friction", "paper")
    assert (config.width_m, config.r_min_m, config.platen) == (paper.width_m, paper.r_min_m, "frictionless")
    assert twin_makers.dem_base_config("heterogeneity", "paper").platen == paper.platen
    seen = []
    monkeypatch.setattr(dem_tables, "dem_runs", lambda configs, *a, **k: seen.extend(configs))
    twin_makers.TwinMaker(tmp_path, dem_size="paper").prefetch(["dem_friction", "dem_packing"],
                                                         twin_makers.points(["dem_friction", "dem_packing"], 2, 0))
    assert len(seen) > 2 * 3 and {(c.width_m, c.r_min_m) for c in seen} == {(paper.width_m, paper.r_min_m)}
    with pytest.raises(ValueError, match="dem_size"):
        twin_makers.dem_base_config(None, "huge")
