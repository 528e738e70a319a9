"""2-D FEM beside the DEM's stresses before the first crack (the paper's dimension simplification)."""

import json

import numpy as np
import pytest
from tolerances import ELASTIC  # fem.plane solves directly (spsolve)

from compare.studies.dimension import compare_dimensions, fem_cells


def test_frictionless_plane_model_gives_a_uniform_normalised_field():
    for mode in ("stress", "strain"):
        np.testing.assert_allclose(fem_cells(0.05, 24, 1e9, 0.2, mode, "frictionless", 4), 1.0, rtol=ELASTIC)


def test_fixed_plane_model_concentrates_stress_at_the_platen_corners():
    field = fem_cells(0.05, 36, 1e9, 0.2, "stress", "fixed", 6)
    assert field[0, 0] > field[0, 2] and field[-1, -1] > field[-1, 3]
    np.testing.assert_allclose(field, field[:, ::-1], rtol=ELASTIC)  # symmetric about the vertical mid-line


def test_comparison_of_a_small_dem_run(small_dem_run, tmp_path):
    r = compare_dimensions(small_dem_run, tmp_path / "cmp", grid=4)
    assert r["platen_fem"] == "fixed" and r["dem_mean_sigma_yy_Pa"] < 0
    assert 0 < r["dem_cell_scatter_cv"] < 0.5
    for misfit in r["misfit_rms"].values():
        assert 0 < misfit < 0.5
    assert json.loads((tmp_path / "cmp" / "dimension.json").read_text())["grid_cells"] == 4
    assert (tmp_path / "cmp" / "dimension.png").stat().st_size > 10_000
    with pytest.raises(FileNotFoundError, match="before the first crack"):
        compare_dimensions(tmp_path / "nothing", tmp_path / "cmp")
