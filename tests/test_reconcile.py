"""FEM, DEM and lab side by side on the same measures."""

import json

import pytest

from compare.cli import main
from compare.studies.reconcile import PAPER_LAB, reconcile


def test_reconciliation_table_of_small_runs(small_dem_run, tmp_path):
    assert main(["fem", "--bc", "fixed", "--cells", "8", "--no-render", "--out", str(tmp_path / "fem")]) == 0
    r = reconcile(tmp_path / "fem" / "fixed", small_dem_run, tmp_path / "cmp")
    t = r["table"]
    assert set(t) == {"E_Pa", "strength_Pa", "strain_at_peak", "post_peak_slope_Pa", "failure_pattern"}
    assert t["E_Pa"]["lab"] == PAPER_LAB["E_Pa"] and t["strength_Pa"]["lab"] == PAPER_LAB["strength_Pa"]
    fem = r["fem"]
    # elastic: the onset stress and strain lie on the apparent modulus line
    assert fem["first_failure_stress_Pa"] == pytest.approx(fem["E_Pa"] * fem["first_failure_strain"], rel=1e-9)
    assert 0 < fem["failure_index_max_regular"] < 1  # at strain 1e-3 nothing fails yet
    assert t["E_Pa"]["fem"] > PAPER_LAB["E_Pa"]  # fixed platens stiffen the cube above E
    assert t["post_peak_slope_Pa"]["dem"] < 0  # the DEM softens
    assert "cones" in t["failure_pattern"]["dem"] and "/ L =" in t["failure_pattern"]["fem"]
    assert json.loads((tmp_path / "cmp" / "reconciliation.json").read_text())["table"]["E_Pa"]["lab"] == 3.269e9
    assert (tmp_path / "cmp" / "curves.png").stat().st_size > 10_000
