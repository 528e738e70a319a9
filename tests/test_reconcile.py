"""FEM, DEM and lab side by side on the same measures."""

import json

import pytest
from tolerances import ELASTIC, ROUND_OFF

from compare.cli import main
from compare.studies.reconcile import fem_measures, reconcile


def test_reconciliation_table_of_small_runs(small_dem_run, tmp_path):
    assert main(["fem", "--bc", "fixed", "--cells", "8", "--no-render", "--out", str(tmp_path / "fem")]) == 0
    r = reconcile(tmp_path / "fem" / "fixed", small_dem_run, tmp_path / "cmp")
    t = r["table"]
    assert set(t) == {"E_Pa", "strength_Pa", "strain_at_peak", "post_peak_slope_Pa", "failure_pattern"}
    assert t["E_Pa"]["lab"] == 3.269e9 and t["strength_Pa"]["lab"] == 33e6  # the paper's lab, section 3
    fem = r["fem"]
    summary = json.loads((tmp_path / "fem" / "fixed" / "summary.json").read_text())
    apparent = -summary["reaction_force_N"] / summary["side_m"] ** 2 / summary["strain"]  # |F| / A / strain
    assert t["E_Pa"]["fem"] == pytest.approx(apparent, rel=ROUND_OFF)
    assert t["E_Pa"]["fem"] > 3.269e9  # fixed platens stiffen the cube above E
    assert 0 < fem["failure_index_max_regular"] < 1  # at strain 1e-3 nothing fails yet
    # the onset: the same cube solved again at the onset strain reaches an index of 1 off the singular edges
    onset = tmp_path / "onset"
    assert main(["fem", "--bc", "fixed", "--cells", "8", "--strain", repr(fem["first_failure_strain"]), "--no-render",
                 "--out", str(onset)]) == 0
    assert fem_measures(onset / "fixed")["failure_index_max_regular"] == pytest.approx(1.0, rel=ELASTIC)
    assert t["strength_Pa"]["fem"] == pytest.approx(apparent * fem["first_failure_strain"], rel=ELASTIC)
    assert t["post_peak_slope_Pa"]["dem"] < 0  # the DEM softens
    assert "cones" in t["failure_pattern"]["dem"] and "/ L =" in t["failure_pattern"]["fem"]
    assert json.loads((tmp_path / "cmp" / "reconciliation.json").read_text())["table"]["E_Pa"]["lab"] == 3.269e9
    assert (tmp_path / "cmp" / "curves.png").stat().st_size > 10_000
