"""FEM, DEM and lab side by side on the same measures."""

import json

import numpy as np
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


def test_the_calibrated_and_the_3d_runs_join_the_table_and_the_axes(small_dem_run, tmp_path):
    """A 3-D run (its own columns, in another order than 2-D) joins the table with the measures of its curve;
    a DEM run asked for but absent is left out and named."""
    from atomicfiles import write_csv, write_json
    from dem.spheres.compression import CURVE_COLUMNS

    assert main(["fem", "--bc", "fixed", "--cells", "6", "--no-render", "--out", str(tmp_path / "fem")]) == 0
    cube = tmp_path / "dem3d"
    cube.mkdir()
    strain = np.array([0.0, 1e-3, 2e-3, 3e-3, 4e-3])
    stress = np.array([0.0, 1e6, 2e6, 1.5e6, 1.0e6])  # peak 2 MPa at 0.2 %, then -5e8 Pa of slope
    rows = [[i, 0, 0, e, s, 0, 0, 0, 0, 0] for i, (e, s) in enumerate(zip(strain, stress))]
    write_csv(cube / "curve.csv", CURVE_COLUMNS, rows)
    write_json(cube / "summary.json", {"E_Pa": 1e9, "peak_stress_Pa": 2e6, "strain_at_peak": 2e-3, "n_spheres": 7})
    r = reconcile(tmp_path / "fem" / "fixed", small_dem_run, tmp_path / "cmp",
                  others={"dem3d": cube, "dem_calibrated": tmp_path / "absent"})
    t = r["table"]
    assert set(t["E_Pa"]) == {"lab", "fem", "dem", "dem3d"}  # the absent run left out of the table
    assert t["E_Pa"]["dem3d"] == 1e9 and t["strength_Pa"]["dem3d"] == 2e6 and t["strain_at_peak"]["dem3d"] == 2e-3
    assert t["post_peak_slope_Pa"]["dem3d"] == pytest.approx((1.0e6 - 2e6) / (4e-3 - 2e-3), rel=ROUND_OFF)
    assert r["others"]["dem3d"]["n_particles"] == 7 and r["others"]["dem3d"]["crack_relative_density"] is None
    assert "absent" in r["notes"]["dem_calibrated_missing"] and "calibrate --dim 3" in r["notes"]["dem3d_parameters"]
    assert t["E_Pa"]["dem"] == json.loads((small_dem_run / "summary.json").read_text())["E_Pa"]  # the 2-D run kept
    with pytest.raises(ValueError, match="unknown DEM run"):
        reconcile(tmp_path / "fem" / "fixed", small_dem_run, tmp_path / "c3", others={"dem4d": cube})
