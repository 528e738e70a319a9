"""The DEM's realisation scatter in the misfit, the scan that seeds the fits, and the lab-series twins (every
modulus and the strength unknown, as for real records)."""

import math

import numpy as np
import pytest

from compare.gap import dem_tables
from compare.gap import effects as fx
from compare.gap.basemodels import CurveBase
from compare.gap.cases import PENALTY, Candidate, Case, model_features, residual_maps
from compare.gap.diagnose import analyse
from compare.gap.features import BY_NAME, Curve, features, misfit, residuals
from compare.gap.fit import fit, grid_minima
from compare.gap.validate import twin_makers

H, A = 0.05, 0.0025


def peaked(scale: float = 1.0) -> Curve:
    """A curve with a rounded peak of 30 MPa x ``scale`` and a softening branch (and a crack pattern)."""
    e = np.linspace(0.0, 0.03, 600)
    s = 30e6 * scale * (e / 0.01) * np.exp(1 - e / 0.01)
    return Curve(e, s, pattern={"cones": 0.2, "skins": 0.5, "core": 0.3}, meta={"height_m": H, "area_m2": A})


def test_scatter_adds_to_the_resolution_in_quadrature():
    lab, sim = features(peaked(1.0)), features(peaked(1.03))
    plain = residuals(sim, lab)["peak_stress_Pa"]
    assert plain == pytest.approx(3.0, rel=1e-6)  # 3 % in units of the declared 1 %
    scale = BY_NAME["peak_stress_Pa"].scale
    with_scatter = residuals(sim, lab, scatter={"peak_stress_Pa": 2 * scale})["peak_stress_Pa"]
    assert with_scatter == pytest.approx(plain / math.sqrt(5.0), rel=1e-9)
    assert misfit(sim, lab, ("peak_stress_Pa",), {"peak_stress_Pa": 2 * scale}) == pytest.approx(with_scatter**2)


def test_table_scatter_recovers_independent_scatter_and_ignores_a_linear_trend():
    """Peaks on a linear trend plus Gaussian scatter of 1 %: the pseudo-residual estimate gives 1 % (within the
    sampling error of 200 runs); the trend alone gives none."""
    rng = np.random.default_rng(3)
    v = np.linspace(0.0, 1.0, 201)
    trend = 1.0 + 0.2 * v
    noisy = dem_tables.CurveTable(v, [peaked(t * (1 + 0.01 * rng.standard_normal())) for t in trend])
    got = dem_tables.table_scatter([noisy])["peak_stress_Pa"]
    assert got == pytest.approx(0.01, rel=0.2)
    smooth = dem_tables.CurveTable(v, [peaked(t) for t in trend])
    assert dem_tables.table_scatter([smooth])["peak_stress_Pa"] < 1e-4


def test_interpolation_cov_is_the_leave_one_out_error_with_what_one_step_moves_together():
    """Peaks on a linear trend plus independent 1 % scatter: a run departs from the line through its two
    neighbours (equally spaced) with variance (1 + 1/4 + 1/4) x 1e-4, on the diagonal; a scaled stress moves the
    peak and the secant modulus by the same share, so their covariance is their full correlation halved (the
    shrinkage); a linear trend alone gives none."""
    rng = np.random.default_rng(3)
    v = np.linspace(0.0, 1.0, 201)
    trend = 1.0 + 0.2 * v
    names = ("peak_stress_Pa", "E_sec50_Pa")
    noisy = dem_tables.CurveTable(v, [peaked(t * (1 + 0.01 * rng.standard_normal())) for t in trend])
    pooled = [dem_tables.interpolation_cov(noisy, names, at) for at in v[1:-1:2]]  # every other run's two
    cov = np.mean(pooled, axis=0)
    assert cov[0, 0] == pytest.approx(1.5e-4, rel=0.2)
    assert cov[0, 1] == pytest.approx(0.5 * math.sqrt(cov[0, 0] * cov[1, 1]), rel=1e-3)
    smooth = dem_tables.CurveTable(v, [peaked(t) for t in trend])
    assert np.abs(dem_tables.interpolation_cov(smooth, names, 0.5)).max() < 1e-8
    two = dem_tables.CurveTable(v[:2], [peaked(t) for t in trend[:2]])
    assert not dem_tables.interpolation_cov(two, names, 0.5).any()  # no interior run


def test_interpolation_cov_is_the_error_where_the_value_lies():
    """A table (runs every 0.125) that scatters 2 % above 0.5 and not at all below: at 0.2 the error is none (the
    runs at 0.125 and 0.25, whose neighbours bracket 0.2, lie on the line); at 0.8 it is the mean square departure
    of the runs at 0.75 and 0.875, the two whose neighbours bracket it; beyond the table the nearest interior run's."""
    rng = np.random.default_rng(4)
    v = np.linspace(0.0, 1.0, 9)
    scale = np.where(v > 0.5, 1 + 0.02 * rng.standard_normal(9), 1.0)
    table = dem_tables.CurveTable(v, [peaked((1.0 + 0.2 * t) * s) for t, s in zip(v, scale)])
    names = ("peak_stress_Pa",)
    departures = [d["peak_stress_Pa"] for _, d in dem_tables.departures(table)]  # runs at 0.125 ... 0.875
    assert dem_tables.interpolation_cov(table, names, 0.2)[0, 0] < 1e-12
    at = dem_tables.interpolation_cov(table, names, 0.8)[0, 0]
    assert at == pytest.approx((departures[5] ** 2 + departures[6] ** 2) / 2, rel=1e-12)
    assert at > 1e-5  # the 2 % scatter: far above the smooth half's rounding
    assert dem_tables.interpolation_cov(table, names, 2.0)[0, 0] == pytest.approx(departures[-1] ** 2)


def two_humps(early: float) -> Curve:
    """A polyline with an early hump of ``early`` x the peak at strain 0.01 and the peak (30 MPa) at 0.02."""
    e = np.array([0.0, 0.01, 0.013, 0.02, 0.04])
    return Curve(e, 30e6 * np.array([0.0, early, 0.9, 1.0, 0.3]), pattern={"cones": 0.2, "skins": 0.5, "core": 0.3},
                 meta={"height_m": H, "area_m2": A})


def test_a_dem_tables_rising_features_are_mixed_between_its_runs_not_read_off_its_curve():
    """Two runs whose early humps lie either side of the strain-at-peak level (0.98 of the peak): the table's
    interpolated curve takes its strain at peak from the hump once the mixed hump reaches the level (at w = 1/3),
    a jump of half the strain; the model's features are the runs' mixed with the weights (before and after the
    jump alike), the post-peak ones those of the interpolated curve."""
    table = dem_tables.CurveTable(np.array([0.3, 0.45]), [two_humps(0.975), two_humps(0.99)])
    base = CurveBase(two_humps(0.975), "dem", tables={"heterogeneity": table})
    case = Case("twin", table(0.3), base, ("strain_at_peak", "energy_to_peak_J_m3", "residual_strength_Pa"))
    candidate = Candidate((fx.HETEROGENEITY,))
    ends = [features(table(v)) for v in (0.3, 0.45)]
    assert ends[0]["strain_at_peak"] == pytest.approx(0.0186, rel=5e-3)  # on the peak's flank
    assert ends[1]["strain_at_peak"] == pytest.approx(0.01 * 0.98 / 0.99, rel=5e-3)  # on the hump
    jump = [features(table(0.3 + 0.15 * w))["strain_at_peak"] for w in (0.3, 0.36)]
    assert jump[0] > 1.6 * jump[1]  # the curve's feature steps between w = 0.3 and 0.36
    for w in (0.1, 0.3, 0.36, 0.8):
        got = model_features(case, candidate, {"heterogeneity": {"bond_strength_cov": 0.3 + 0.15 * w}})
        for name in ("strain_at_peak", "energy_to_peak_J_m3", "peak_stress_Pa", "E_tan50_Pa"):
            assert got[name] == pytest.approx((1 - w) * ends[0][name] + w * ends[1][name], rel=1e-9), name
        assert got["residual_strength_Pa"] == features(table(0.3 + 0.15 * w))["residual_strength_Pa"]
    assert model_features(case, candidate, {"heterogeneity": {"bond_strength_cov": 0.45}}) == ends[1]  # a run


def test_grid_minima_are_the_local_minima_lowest_first():
    assert grid_minima(np.array([3.0, 1.0, 2.0, 0.0, 5.0])) == [3, 1]
    cost = np.array([[5.0, 4.0, 5.0], [4.0, 9.0, 4.0], [5.0, 0.5, 5.0]])
    assert grid_minima(cost) == [7, 1, 3, 5]


def test_a_plateau_of_the_scan_is_one_minimum_at_its_centre():
    assert grid_minima(np.array([9.0, 9.0, 1.0, 1.0, 1.0, 1.0, 1.0, 9.0, 9.0, 0.9, 9.0])) == [9, 4, 0]
    assert grid_minima(np.full(21, 30.0)) == [10]  # a feature lost everywhere: one start, not the lower bound
    assert grid_minima(np.array([2.0, np.nan, 1.0, 3.0])) == [2, 0]


def test_fit_finds_a_narrow_global_minimum_away_from_the_starts_of_a_local_fit():
    """A response table with a broad local minimum of the misfit near cov = 0.24 and a narrow exact one at 0.57:
    local fits started at 0.2, 0.5 and 0.8 of the range all fall into the broad one; the scan finds the other."""
    v = np.linspace(0.0, 0.6, 121)
    scale = 1 + 0.5 * (v - 0.24) ** 2 - 0.04 * np.exp(-(((v - 0.57) / 0.01) ** 2))
    table = dem_tables.CurveTable(v, [peaked(s) for s in scale])
    base = CurveBase(peaked(), "dem", tables={"heterogeneity": table})
    lab = table(0.57)
    case = Case("twin", lab, base, ("E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa"))
    got = fit([case], Candidate((fx.HETEROGENEITY,)), uncertainty=False)
    assert got.values["heterogeneity"]["bond_strength_cov"] == pytest.approx(0.57, abs=0.005)
    assert got.chi2 < 1e-3


def series(kind: str, i: int, seed: int = 0):
    u = twin_makers.points([kind], i + 1, seed)[kind][i]
    cases, truth, moduli = twin_makers.series_cases(kind, i, u, twin_makers.noise_rng(seed, kind, i))
    return analyse(cases, None, None, lambda _: None, held=False, uncertainty=False), truth, cases, moduli


@pytest.mark.parametrize("i", [0, 1])
def test_series_without_an_effect_names_none(i):
    result, _, _, _ = series("series_none", i)
    assert not result["verdict"]["diagnosed"]


@pytest.mark.parametrize("kind, effect, param", [("series_compliance", "compliance", "machine_compliance_m_N"),
                                                 ("series_seating", "seating", "seating_gap_m")])
def test_series_compliance_is_not_seating_and_the_reverse(kind, effect, param):
    """Moduli unknown, one specimen with extensometers: the machine effect is named and its parameter recovered,
    and so are the moduli of the specimens measured by the crosshead only."""
    result, truth, cases, moduli = series(kind, 1)
    assert result["verdict"]["effect"] == effect
    got = result["_fits"][effect]
    assert got.values[effect][param] == pytest.approx(truth[effect][param], rel=0.1)
    for c in cases[1:]:
        assert got.nuisance[c.key]["E_Pa"] == pytest.approx(moduli[c.key], rel=0.02)
    assert cases[0].base.kind == "measured" and all(c.free_E for c in cases[1:])


def test_series_friction_from_cubes_and_cylinders():
    result, truth, cases, _ = series("series_friction", 2)
    assert result["verdict"]["effect"] == "friction"
    mu = result["_fits"]["friction"].values["friction"]["platen_mu"]
    assert mu == pytest.approx(truth["friction"]["platen_mu"], rel=0.1)
    assert {c.base.spec.kind for c in cases} == {"prism", "cylinder"}


def test_diagnosis_config_changes_only_where_the_run_stops():
    from compare.runs import base_config

    c = base_config("quick", seed=1)
    d = dem_tables.diagnosis_config(c)
    assert d.stop_fraction == dem_tables.DIAGNOSIS_STOP_FRACTION < c.stop_fraction
    assert d.model_dump() == {**c.model_dump(), "stop_fraction": dem_tables.DIAGNOSIS_STOP_FRACTION}


@pytest.mark.slow
def test_packing_twin_is_another_specimen_without_an_effect(tmp_path):
    maker = twin_makers.TwinMaker(tmp_path, progress=lambda _: None)
    base, twin, truth = maker.make("dem_packing", 0, np.zeros(2))
    assert truth == {} and twin_makers.TRUE_EFFECT["dem_packing"] == "none"
    assert base.config.seed == 1 and not base.own_packing  # its scatter holds the packing's
    a, b = features(base.curve0), features(twin)
    assert a["peak_stress_Pa"] != b["peak_stress_Pa"]  # another packing, another specimen
    assert twin.meta == base.curve0.meta


def _run(curve: Curve) -> dict:
    return {"strain": curve.strain.tolist(), "stress_Pa": curve.stress_Pa.tolist(), "pattern": curve.pattern,
            "height_m": H, "area_m2": A}


def test_packing_scatter_is_the_rms_difference_of_two_packings(monkeypatch):
    """Packings whose curves differ only in their peak stress: the packing scatter of the peak is the root mean
    square of the pairwise relative differences; a feature that does not differ (the strain at peak) has none."""
    from compare.runs import base_config

    scales = 1.0 + np.array([0.0, 0.01, -0.02, 0.015, 0.0, -0.01, 0.03])[: dem_tables.PACKINGS + 1]
    seen = []

    def runs(configs, folder, backend, progress):
        seen.extend(c.seed for c in configs)
        return [_run(peaked(s)) for s in scales]

    monkeypatch.setattr(dem_tables, "dem_runs", runs)
    got = dem_tables.packing_scatter(base_config("quick", seed=1), None, None)
    pairs = [(a - b) / b for i, a in enumerate(scales) for j, b in enumerate(scales) if i < j]
    assert got["peak_stress_Pa"] == pytest.approx(math.sqrt(np.mean(np.square(pairs))), rel=1e-6)
    assert got["strain_at_peak"] < 1e-9
    assert len(set(seen)) == dem_tables.PACKINGS + 1 and seen[0] == 1


def test_a_dem_model_of_its_own_packing_leaves_the_packing_scatter_out(monkeypatch):
    from compare.runs import base_config

    monkeypatch.setattr(dem_tables, "packing_scatter", lambda *a: {"peak_stress_Pa": 0.1})
    monkeypatch.setattr(dem_tables, "table_scatter", lambda tables: {"peak_stress_Pa": 0.02, "E_sec50_Pa": 0.01})
    tables = {name: None for name in dem_tables.DEM_GRIDS}
    config = base_config("quick", seed=1)
    own = CurveBase(peaked(), "dem", config, tables=dict(tables), own_packing=True)
    record = CurveBase(peaked(), "dem", config, tables=dict(tables))
    assert own.scatter() == {"peak_stress_Pa": 0.02, "E_sec50_Pa": 0.01}
    assert record.scatter()["peak_stress_Pa"] == pytest.approx(math.hypot(0.02, 0.1))
    assert CurveBase(peaked(), "measured").scatter() is None


def test_bracket_keeps_only_values_inside_the_range():
    assert twin_makers.bracket(fx.HETEROGENEITY, 0.3) == pytest.approx((0.27, 0.33))
    assert twin_makers.bracket(fx.HETEROGENEITY, 0.58) == pytest.approx((0.522,))  # 0.638 lies beyond the upper 0.6


def test_dem_check_replaces_the_tables_interpolation_by_the_dem_run(monkeypatch):
    """A DEM whose response has a bump of +3 % on the stresses at cov = 0.34, between the table's runs at 0.3
    and 0.375 (where it is nil): a record equal to the table's interpolation at 0.34 is fitted there exactly,
    but the DEM run at the fitted value carries the bump. ``dem_check`` gives that run's misfit, and the
    diagnosis says the run does not confirm the table: the effect (-2.9 % on the stresses) is as large as the
    DEM's step."""
    from compare.runs import base_config

    def response(cov: float) -> Curve:
        return peaked(1.0 - 0.085 * cov + 0.03 * math.exp(-(((cov - 0.34) / 0.01) ** 2)))

    ran = []

    def runs(configs, folder, backend, progress):
        ran.extend(c.bond_strength_cov for c in configs)
        return [_run(response(c.bond_strength_cov)) for c in configs]

    monkeypatch.setattr(dem_tables, "dem_runs", runs)
    base = CurveBase(response(0.0), "dem", base_config("quick", seed=1), own_packing=True)
    lab = base.table(fx.HETEROGENEITY)(0.34)
    case = Case("twin", lab, base, ("E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak"))
    result = analyse([case], allowed=["heterogeneity"], progress=lambda _: None, held=False, uncertainty=False)
    top = result["candidates"][0]
    fitted = top["params"]["bond_strength_cov"]["value"]
    assert fitted == pytest.approx(0.34, abs=2e-3) and top["misfit_after"] < 0.01
    assert ran[-1] == fitted  # the check ran the DEM at the fitted value
    expected = misfit(features(response(fitted)), features(lab), case.use, base.scatter())
    assert expected > 20.0  # the bump: 3 % on the peak and moduli at 1 % resolution
    # the table holds the run resampled on its shape grid (compare.gap.effects.SHAPE_POINTS): equal to 1 %
    assert top["dem_run"]["misfit_after"] == pytest.approx(expected, rel=0.01)
    c, n = result["criterion"]["overdispersion_c"], result["criterion"]["n_residuals"]
    assert top["dem_run"]["score"] == pytest.approx(
        top["misfit_before"] / c - (top["dem_run"]["misfit_after"] / c + math.log(n)), rel=1e-9)
    assert top["dem_run"]["score"] < result["criterion"]["threshold"] <= top["score"]
    assert fitted not in base.table(fx.HETEROGENEITY).values  # the table is left as it was
    assert any("fits worse than its response table promised" in m for m in result["messages"])


def test_records_of_one_packing_are_whitened_by_their_shared_offset(monkeypatch):
    """Three records against one DEM packing (packing difference P = 10 % on the peak, table steps 2 %, declared
    resolution 1 %): the sum of their squared residuals is the generalised least-squares misfit e' C^-1 e with
    C = a I + b 11' (numpy's solve), b = (2 %)^2 + P^2 / 2 what every record shares (the model's table steps and
    its packing's own departure), a = (1 %)^2 + P^2 / 2 the rest; one record keeps its independent residual
    e / sqrt(1 % ^2 + 2 % ^2 + P^2); on the model's own packing only the steps are shared."""
    from compare.runs import base_config

    monkeypatch.setattr(dem_tables, "packing_scatter", lambda *a: {"peak_stress_Pa": 0.1, "residual_strength_Pa": 0.1})
    monkeypatch.setattr(dem_tables, "table_scatter", lambda tables: {"peak_stress_Pa": 0.02, "residual_strength_Pa": 0.02})

    def case(scale: float, own: bool = False, seed: int = 1, use=("peak_stress_Pa",)) -> Case:
        base = CurveBase(peaked(), "dem", base_config("quick", seed=seed), tables=dict.fromkeys(dem_tables.DEM_GRIDS),
                         own_packing=own)
        return Case(f"record {scale} {seed}", peaked(scale), base, use)

    def gls(e, a, b):
        return float(e @ np.linalg.solve(a * np.eye(len(e)) + b * np.ones((len(e), len(e))), e))

    def total(maps):
        return sum(m["peak_stress_Pa"] ** 2 for m in maps)

    scales = [1.05, 0.98, 1.10]
    e = np.array([(1.0 - x) / x for x in scales])  # (model - record) / record peak
    a, b = 0.01**2 + 0.1**2 / 2, 0.02**2 + 0.1**2 / 2
    assert total(residual_maps([case(x) for x in scales], [peaked()] * 3)) == pytest.approx(gls(e, a, b), rel=1e-9)
    one = residual_maps([case(1.05)], [peaked()])[0]["peak_stress_Pa"]
    assert one == pytest.approx(e[0] / math.sqrt(0.01**2 + 0.02**2 + 0.1**2), rel=1e-9)
    # three records alike: the model's error seen once, 3 e^2 / (a + 3 b), not three times, 3 e^2 / (a + b)
    same = residual_maps([case(1.05) for _ in range(3)], [peaked()] * 3)
    assert total(same) == pytest.approx(3 * e[0] ** 2 / (a + 3 * b), rel=1e-9)
    own = residual_maps([case(x, own=True) for x in scales], [peaked()] * 3)
    assert total(own) == pytest.approx(gls(e, 0.01**2, 0.02**2), rel=1e-9)
    # two packings (seeds) are two groups; a record whose model lost the feature keeps its penalty
    mixed = residual_maps([case(1.05), case(0.98, seed=2), case(1.10)], [peaked()] * 3)
    expected = gls(e[[0, 2]], a, b) + e[1] ** 2 / (a + b)
    assert total(mixed) == pytest.approx(expected, rel=1e-9)
    both = ("peak_stress_Pa", "residual_strength_Pa")
    whole = peaked()
    early = Curve(whole.strain[:205], whole.stress_Pa[:205], meta=dict(whole.meta))  # ends just past the peak
    penalised = residual_maps([case(1.05, use=both), case(1.10, use=both)], [whole, early])
    assert penalised[1]["residual_strength_Pa"] == PENALTY  # lost: not whitened, not counted in the mean
    alone = residual_maps([case(1.05, use=both)], [whole])[0]["residual_strength_Pa"]
    assert penalised[0]["residual_strength_Pa"] == pytest.approx(alone, rel=1e-9)


@pytest.mark.slow
def test_bootstrap_over_records_of_one_packing_says_what_it_cannot_see(monkeypatch):
    """Three records with machine compliance against one DEM packing share its error, which resampling them does
    not vary: the bootstrap's spread carries a note; records of three packings (seeds) share nothing and get none."""
    from compare.runs import base_config

    monkeypatch.setattr(dem_tables, "packing_scatter", lambda *a: {"peak_stress_Pa": 0.01, "E_tan50_Pa": 0.01})
    monkeypatch.setattr(dem_tables, "table_scatter", lambda tables: {"peak_stress_Pa": 0.005, "E_tan50_Pa": 0.005})
    use = ("E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak")

    def diagnosed(seeds):
        cases = []
        for i, (scale, seed) in enumerate(zip((1.0, 1.01, 0.99), seeds)):
            base = CurveBase(peaked(), "dem", base_config("quick", seed=seed), tables=dict.fromkeys(dem_tables.DEM_GRIDS))
            lab = fx.COMPLIANCE.transform(peaked(scale), {"machine_compliance_m_N": (1.0 + 0.05 * i) * 1e-9})
            cases.append(Case(f"record {i}", lab, base, use))
        result = analyse(cases, allowed=["compliance"], progress=lambda _: None, held=False)
        assert result["verdict"]["effect"] == "compliance"
        return result["candidates"][0]["params"]["machine_compliance_m_N"]

    shared = diagnosed((1, 1, 1))
    assert shared["bootstrap_sd"] > 0 and "resamples the records, not the DEM packing" in shared["bootstrap_sd_note"]
    apart = diagnosed((1, 2, 3))
    assert apart["bootstrap_sd"] > 0 and apart["bootstrap_sd_note"] is None
