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
        if r["status"] not in ("matches", "input"):
            assert r["reason"], r["key"]
    by = {r["key"]: r for r in rows}
    assert by["lab_strength"]["status"] == "matches"  # within 5 %
    assert by["lab_E"]["status"] == "differs" and "kn" in by["lab_E"]["reason"]
    assert by["fem_elements"]["status"] == "not run" and "not found" in by["fem_elements"]["reason"]
    assert by["dem_kn"]["status"] == "input" and by["dem_kn"]["workbench"] == 1e9
    assert by["dem_ks"]["status"] == "input changed" and by["dem_ks"]["reason"]  # 1e8 is not the paper's 2.083e8
    assert by["density"]["status"] == "not run"  # not in this config.toml
    assert by["truss_slope"]["status"] == "reference" and by["truss_slope"]["reason"]
