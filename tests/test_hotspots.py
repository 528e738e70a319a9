"""FEM failure-index hot spots beside the DEM's first cracks."""

import json

import numpy as np
from tolerances import ELASTIC  # fem.plane solves directly (spsolve)

from compare.studies.hotspots import HOT_SHARE, compare_hotspots, plane_failure_index


def test_fixed_platen_index_is_hottest_at_the_platen_corners_and_symmetric():
    index = plane_failure_index(20, "fixed")
    assert index.max() in (index[0, 0], index[-1, -1], index[0, -1], index[-1, 0])
    np.testing.assert_allclose(index, index[::-1, :], rtol=ELASTIC)
    np.testing.assert_allclose(index, index[:, ::-1], rtol=ELASTIC)


def test_frictionless_platen_index_is_uniform():
    index = plane_failure_index(10, "frictionless")
    np.testing.assert_allclose(index, index.mean(), rtol=ELASTIC)


def test_hot_spots_beside_the_early_cracks_of_a_small_run(small_dem_run, tmp_path):
    r = compare_hotspots(small_dem_run, tmp_path)
    assert r["platen_fem"] == "fixed" and r["early_cracks"] > 0
    # the early cracks are the bonds the DEM's own recorder counts as broken at the peak row of its curve
    curve = np.genfromtxt(small_dem_run / "curve.csv", delimiter=",", names=True)
    peak = int(np.argmax(curve["axial_stress_Pa"]))
    assert r["early_cracks"] == curve["bonds_broken_tensile"][peak] + curve["bonds_broken_shear"][peak]
    # the hot spots are the top 10 % of the 41 x 41 nodes of the plane FEM's index: 169 nodes (ties aside)
    index = plane_failure_index(40, "fixed")
    assert (index >= np.quantile(index, 1 - HOT_SHARE)).sum() == 169
    assert 0 <= r["early_cracks_in_hot_spots"] <= 1
    assert json.loads((tmp_path / "hotspots.json").read_text())["early_cracks"] == r["early_cracks"]
    assert (tmp_path / "hotspots.png").stat().st_size > 10_000
