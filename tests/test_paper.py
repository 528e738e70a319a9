"""The paper-vs-workbench table: every paper number has a row, and no row is without a value or a reason."""

import json

from compare.paper import PAPER_NUMBERS, comparison_rows


def test_every_row_has_a_value_or_an_explanation(tmp_path):
    (tmp_path / "dem").mkdir()
    (tmp_path / "dem" / "summary.json").write_text(json.dumps({"E_Pa": 0.72e9, "peak_stress_Pa": 33.5e6, "porosity": 0.151,
                                                               "dt_s": 3e-7}))
    (tmp_path / "dem" / "config.toml").write_text("kn_N_m = 1e9\nks_N_m = 1e8\n")
    rows = comparison_rows(tmp_path)
    assert [r["key"] for r in rows] == [p.key for p in PAPER_NUMBERS]
    assert len({p.key for p in PAPER_NUMBERS}) == len(PAPER_NUMBERS)
    for r in rows:
        assert r["paper"] is not None
        assert r["workbench"] is not None or r["reason"], r["key"]
        if r["status"] != "matches":
            assert r["reason"], r["key"]
    by = {r["key"]: r for r in rows}
    assert by["lab_strength"]["status"] == "matches"  # within 5 %
    assert by["lab_E"]["status"] == "differs" and "kn" in by["lab_E"]["reason"]
    assert by["fem_elements"]["status"] == "not run" and "not found" in by["fem_elements"]["reason"]
    assert by["dem_kn"]["status"] == "input" and by["dem_kn"]["workbench"] == 1e9
    assert by["dem_ks"]["status"] == "input changed" and by["dem_ks"]["reason"]  # 1e8 is not the paper's 2.083e8
    assert by["density"]["status"] == "not run" and "missing in dem/config.toml" in by["density"]["reason"]
    assert by["truss_slope"]["status"] == "reference" and by["truss_slope"]["reason"]


def test_model_defaults_are_the_papers_numbers():
    """fem/ and dem/ cannot import compare/, so their paper defaults are checked against the one list here."""
    from compare.paper import paper_value
    from dem.params import DemConfig
    from dem.run import PAPER_STRENGTH_PA
    from fem.params import FemConfig

    dem, fem = DemConfig(), FemConfig()
    assert (dem.kn_N_m, dem.ks_N_m, dem.bond_normal_N) == (paper_value("dem_kn"), paper_value("dem_ks"),
                                                           paper_value("dem_bond"))
    assert (dem.porosity, dem.friction_deg, dem.density_kg_m3) == (paper_value("dem_porosity"),
                                                                   paper_value("dem_friction"), paper_value("density"))
    assert dem.width_m == dem.height_m == paper_value("dem_size") == paper_value("cube_side") == fem.side_m
    assert fem.E_Pa == paper_value("lab_E") and PAPER_STRENGTH_PA == paper_value("lab_strength")
    assert fem.cells**3 == paper_value("fem_elements")


def test_a_null_result_and_a_missing_key_are_told_apart_from_a_missing_file(tmp_path):
    (tmp_path / "dem").mkdir()
    (tmp_path / "dem" / "summary.json").write_text(json.dumps({"E_Pa": None, "peak_stress_Pa": 33e6}))
    by = {r["key"]: r for r in comparison_rows(tmp_path)}
    assert by["lab_E"]["status"] == "no value" and "null" in by["lab_E"]["reason"]
    assert by["dem_porosity"]["status"] == "not run" and "porosity missing in dem/summary.json" in by["dem_porosity"]["reason"]
    assert by["fem_elements"]["reason"] == "fem/fixed/summary.json not found: run cubestudy reproduce"


def test_the_csv_keeps_reasons_with_commas_in_one_cell(tmp_path):
    import csv

    from compare.paper import COLUMNS, write_comparison_csv

    rows = write_comparison_csv(tmp_path)
    with open(tmp_path / "paper_vs_workbench.csv", newline="") as fh:
        read = list(csv.DictReader(fh))
    assert list(read[0]) == COLUMNS and len(read) == len(rows)
    assert [r["reason"] for r in read] == [r["reason"] for r in rows]
    assert any("," in r["reason"] for r in rows)
