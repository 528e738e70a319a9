"""FEM failure-index hot spots beside the DEM's first cracks."""

import json

import numpy as np

from compare.hotspots import HOT_SHARE, compare_hotspots, plane_failure_index
from tolerances import ELASTIC  # fem.plane solves directly (spsolve)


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
    assert 0 <= r["early_cracks_in_hot_spots"] <= 1
    for side in ("fem_hot_spots_by_region", "early_cracks_by_region"):
        assert abs(sum(r[side].values()) - 1) < 1e-12
    assert r["hot_share_of_area"] == HOT_SHARE
    assert json.loads((tmp_path / "hotspots.json").read_text())["early_cracks"] == r["early_cracks"]
    assert (tmp_path / "hotspots.png").stat().st_size > 10_000
