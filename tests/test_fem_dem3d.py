"""FEM beside DEM in 3-D (compare/studies/fem_dem3d.py, dimension3d.py): the shape-difference metric and its
noise floor against known fields, the symmetrisation, the FEM cell means of known fields, the hot spots, the
mapping of platen conditions and of the 2-D parameters, the lattice ratios against the closed forms, and a
small cube end to end."""

import copy
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from compare.studies.dimension3d import lattice_ratios, mapped_2d_config, mean_radius_2d
from compare.studies.fem_dem3d import (
    FEM_OF_DEM,
    compare_fem_dem3d,
    condition_config,
    fem_cells,
    fem_config,
    hot_cells,
    load_cube,
    noise_floor,
    shape_difference,
    share_in,
    symmetrised,
    symmetry_operator,
)
from dem.spheres.genesis import make_cube
from dem.spheres.params import CubeConfig
from fem.mesh import cube_mesh

SMALL = {"r_min_m": 2.3e-3}
"""A cube of about 600 spheres (the smallest the cube's bounds allow), for the end-to-end tests."""


# ---------------------------------------------------------------------------------------------------- metric
def test_shape_difference_is_zero_for_fields_that_differ_by_a_factor():
    rng = np.random.default_rng(1)
    f = -rng.uniform(1.0, 2.0, (4, 4, 4))
    assert shape_difference(f, f) == 0.0
    assert shape_difference(3.7 * f, f) == pytest.approx(0.0, abs=1e-15)


def test_shape_difference_of_a_known_perturbation():
    """f uniform, d = m (1 + e) with e of mean 0: the RMS of e; and a shifted pattern on a non-uniform f."""
    e = np.zeros((5, 5, 5))
    e[0] = 0.2
    e[-1] = -0.2  # mean 0, RMS 0.2 sqrt(2 / 5)
    assert shape_difference(-2e6 * (1 + e), np.full((5, 5, 5), -1.0)) == pytest.approx(0.2 * math.sqrt(0.4), rel=1e-12)
    f = 1.0 + 0.1 * np.cos(np.arange(125) * 0.3).reshape(5, 5, 5)
    d = f + 0.05 * e  # the perturbation has mean 0, so the means stay
    expected = np.sqrt(np.mean((d / d.mean() - f / f.mean()) ** 2))
    assert expected == pytest.approx(0.05 * 0.2 * math.sqrt(0.4) / f.mean(), rel=0.02)
    assert shape_difference(d, f) == pytest.approx(expected, rel=1e-12)


def test_noise_floor_is_the_rms_standard_error_over_the_mean():
    se = np.array([[[1.0, 3.0]]])
    assert noise_floor(se, -2.0) == pytest.approx(math.sqrt(5.0) / 2.0)
    assert noise_floor(np.array([1.0, np.nan, 1.0]), 4.0) == pytest.approx(0.25)  # an empty cell is skipped


def test_symmetrisation_keeps_symmetric_fields_and_averages_the_errors():
    grid = 5
    S = symmetry_operator(grid)
    assert S.sum(axis=1) == pytest.approx(np.ones(grid**3))
    c = np.arange(grid) - 2.0
    X, Y, Z = np.meshgrid(c, c, c, indexing="ij")
    symmetric = X**2 + Y**2 + 3 * Z**2
    se = np.ones_like(symmetric)
    field, error = symmetrised(symmetric, se)
    np.testing.assert_allclose(field, symmetric, atol=1e-12)
    assert symmetrised(X, se)[0] == pytest.approx(np.zeros_like(X), abs=1e-12)  # odd in x: gone
    assert symmetrised(X * Y - Y**2, se)[0] == pytest.approx(-0.5 * (X**2 + Y**2), abs=1e-12)  # x <-> y averaged
    # the centre cell is its own image: its error stays; a general cell has 16 distinct images: 1/4
    assert error[2, 2, 2] == pytest.approx(1.0)
    assert error[0, 1, 0] == pytest.approx(0.25)


# ---------------------------------------------------------------------------------------------------- FEM side
def test_fem_cell_means_of_a_linear_field_are_the_cell_centres():
    cube = cube_mesh(0.05, 4)
    system = SimpleNamespace(cube=cube)
    result = SimpleNamespace(system=system, fields={"x_m": cube.mesh.p[0], "z_m": cube.mesh.p[2]})
    grid = 5  # not a divisor of the mesh: the trilinear field is linear anyway
    centres = (np.arange(grid) + 0.5) / grid * 0.05
    np.testing.assert_allclose(fem_cells(result, "x_m", grid), np.broadcast_to(centres[:, None, None], (5, 5, 5)),
                               rtol=1e-12)
    np.testing.assert_allclose(fem_cells(result, "z_m", grid), np.broadcast_to(centres[None, None, :], (5, 5, 5)),
                               rtol=1e-12)


def test_both_frictionless_fem_cells_are_uniform():
    from fem.study import run_condition

    r = run_condition(fem_config(condition_config(CubeConfig(size="quick"), "frictionless"), 4, 0.3))
    cells = fem_cells(r, "sigma_zz_Pa", 3)
    assert cells == pytest.approx(np.full((3, 3, 3), -r.config.E_Pa * r.config.strain), rel=1e-9)
    assert hot_cells(fem_cells(r, "failure_index", 4, samples=2)) is None


def test_hot_cells_are_the_top_tenth_and_shares_count_points_in_them():
    index = np.arange(1000, dtype=float).reshape(10, 10, 10)  # the top 10 %: i = 9
    hot = hot_cells(index)
    assert hot.sum() == 100
    assert hot[9].all() and not hot[:9].any()
    points = np.array([[0.95, 0.5, 0.5], [0.91, 0.1, 0.9], [0.5, 0.5, 0.5], [0.05, 0.95, 0.95]])
    assert share_in(points, hot) == 0.5
    assert share_in(np.zeros((0, 3)), hot) is None


# ---------------------------------------------------------------------------------------------------- mappings
def test_platen_conditions_map_to_the_fem_ones():
    base = CubeConfig(size="quick")
    assert FEM_OF_DEM == {"bonded": "fixed", "frictionless": "both-frictionless", "frictional": "coulomb"}
    bonded = fem_config(condition_config(base, "bonded"), 6, 0.25)
    assert (bonded.bc, bonded.mu, bonded.cells, bonded.nu, bonded.side_m) == ("fixed", 0.0, 6, 0.25, base.cube_side_m)
    assert fem_config(condition_config(base, "frictionless"), 6, 0.2).bc == "both-frictionless"
    rough = CubeConfig(size="quick", platen="frictional", platen_friction=0.5)
    coulomb = fem_config(rough, 6, 0.2)
    assert (coulomb.bc, coulomb.mu) == ("coulomb", 0.5)
    assert fem_config(base, 6, 0.2).mu == pytest.approx(math.tan(math.radians(20.0)), rel=1e-6)  # the default platen
    assert condition_config(base, "bonded").platen == "bonded"
    assert condition_config(condition_config(base, "bonded"), "frictional").platen_friction == base.platen_friction


def test_the_2d_parameters_are_the_3d_ones_per_layer_of_spheres():
    cube = CubeConfig(size="quick", platen="frictional", platen_friction=0.3)
    r3 = 2.0e-3
    two = mapped_2d_config(cube, r3)
    D = 2 * r3
    assert two.kn_N_m == pytest.approx(cube.kn_N_m / D)
    assert two.ks_N_m / two.kn_N_m == pytest.approx(cube.ks_N_m / cube.kn_N_m)
    assert two.wall_kn_N_m == pytest.approx(cube.wall_kn_N_m / D)
    assert two.bond_normal_N == pytest.approx(cube.bond_normal_N / D * mean_radius_2d(two) / r3)
    assert (two.friction_deg, two.radius_ratio, two.platen, two.platen_friction) == (20.0, 1.66, "frictional", 0.3)
    # the same axial strain rate: 2 v / H in both
    assert 2 * two.platen_speed_m_s / two.height_m == pytest.approx(2 * cube.platen_speed_m_s / cube.cube_side_m)
    with pytest.raises(ValueError, match="bond_model"):
        mapped_2d_config(CubeConfig(size="quick", bond_model="parallel"), r3)


@pytest.mark.parametrize("k", [0.0, 0.2083, 1.0])
def test_lattice_ratios_follow_the_closed_forms_of_both_dimensions(k):
    """E of the hexagonal lattice (2-D, per metre kn / 2R, docs/dem.md) over the face-centred cubic one
    (docs/dem3d.md), and the simple cubic against the square lattice, from the two closed forms."""
    kn, R = 1e7, 1e-3
    ks = k * kn
    kn2, ks2 = kn / (2 * R), ks / (2 * R)
    e_hex = 2 * math.sqrt(3) * kn2 * (kn2 + ks2) / (3 * kn2 + ks2)
    e_fcc = math.sqrt(2) * kn * (kn + 3 * ks) / (R * (3 * kn + ks))
    r = lattice_ratios(k)
    assert r["hexagonal_over_fcc"] == pytest.approx(e_hex / e_fcc, rel=1e-12)
    assert r["square_over_simple_cubic"] == pytest.approx(kn2 / (kn / (2 * R)), rel=1e-12)
    nu = (kn - ks) / (3 * kn + ks)
    assert r["nu_hexagonal_and_fcc"] == pytest.approx(nu)
    assert r["hexagonal_over_fcc_plane_strain"] == pytest.approx(e_hex / (e_fcc / (1 - nu**2)), rel=1e-12)


# ---------------------------------------------------------------------------------------------------- end to end
@pytest.fixture(scope="module")
def small_cube():
    config = CubeConfig(platen="bonded", **SMALL)
    return config, make_cube(config)[0]


def test_the_state_kept_is_the_last_one_before_the_first_break(small_cube):
    config, cube = small_cube
    test = load_cube(cube, config, stop_fraction=0.8)
    kept = test.before_crack
    assert kept.n_cracks == 0 and test.end.n_cracks > 0
    assert kept.step - test.loading.start_step == test.before_crack_step
    nxt = copy.deepcopy(kept)
    nxt.run(1)
    assert nxt.n_cracks >= 1
    np.testing.assert_array_equal(nxt.cracks[0], test.end.cracks[0])  # the run's first break, the step after
    assert cube.n_cracks == 0 and cube.step < kept.step  # the genesis cube is not changed
    assert "0.8 x peak" in test.stop_reason


def test_small_cube_end_to_end(tmp_path):
    result = compare_fem_dem3d(tmp_path, conditions=("bonded",), grid=3, fem_cells_per_edge=6, dimension=False,
                               cube_overrides=SMALL, progress=lambda _: None)
    on_disk = json.loads((tmp_path / "fem_dem3d.json").read_text())
    assert on_disk["conditions"]["bonded"]["field"] == result["conditions"]["bonded"]["field"]
    assert on_disk["provenance"]["commit"] is not None
    c = result["conditions"]["bonded"]
    assert (c["platen_fem"], c["mu_fem"], c["nu_fem"]) == ("fixed", 0.0, 0.2)  # no frictionless run: nu 0.2
    b = c["before_first_crack"]
    assert b["boundary_average_sigma_zz_Pa"] == pytest.approx(b["platen_sigma_zz_Pa"], rel=1e-9)
    assert b["volume_average_sigma_zz_Pa"] == pytest.approx(b["boundary_average_sigma_zz_Pa"]
                                                            - b["unbalanced_sigma_zz_Pa"], rel=1e-9)
    assert abs(b["unbalanced_sigma_zz_Pa"]) < 0.05 * abs(b["platen_sigma_zz_Pa"])  # near rest, quasi-static
    f = c["field"]
    assert f["dem_mean_sigma_zz_Pa"] < 0
    assert 0 < f["noise_floor_symmetrised"] < f["noise_floor"]
    assert 0 < f["shape_difference"] < 2
    h = c["hot_spots"]
    assert h["early_cracks"] > 0 and 0 <= h["early_cracks_in_hot_spots"] <= 1 and 0 < h["bonds_in_hot_spots"] < 1
    assert h["hot_cells_share"] == pytest.approx(0.10, abs=0.01)
    assert (tmp_path / "fem_dem3d-bonded.png").stat().st_size > 10_000
    assert c["curve"]["peak_stress_Pa"] > 0
    from reports.dem3d import fem_dem3d_part  # the report shows these figures and the picture

    results = tmp_path / "results"
    results.mkdir()
    (results / "compare3d").symlink_to(tmp_path, target_is_directory=True)
    part = fem_dem3d_part(results)
    assert (f"<td>bonded</td><td>fixed</td><td class=\"num\">{f['shape_difference']:.3g} </td>"
            f"<td class=\"num\">{f['noise_floor']:.3g} </td><td class=\"num\">"
            f"{100 * h['early_cracks_in_hot_spots']:.3g} %</td>") in part
    assert '<img src="compare3d/fem_dem3d-bonded.png"' in part


@pytest.mark.slow
def test_small_cube_with_the_2d_comparison(tmp_path):
    result = compare_fem_dem3d(tmp_path, conditions=("frictionless",), grid=3, fem_cells_per_edge=6,
                               cube_overrides=SMALL, progress=lambda _: None)
    c = result["conditions"]["frictionless"]
    assert c["platen_fem"] == "both-frictionless"
    assert c["hot_spots"]["hot_spots"] is None  # a uniform FEM field has none
    nu = result["dimension"]["nu_3d"]
    row = result["dimension"]["conditions"]["frictionless"]
    assert row["E_2d_Pa"] > 0 and row["E_3d_Pa"] > 0 and row["peak_2d_Pa"] > 0
    assert row["E_2d_over_3d"] == pytest.approx(row["E_2d_Pa"] / row["E_3d_Pa"])
    dem_nu = c["curve"]["poisson_ratio"]
    if dem_nu is not None and 0.0 < dem_nu < 0.5:  # the FEM takes the DEM's own nu
        assert nu == c["nu_fem"] == dem_nu
        assert row["E_2d_over_3d_plane_strain"] == pytest.approx(row["E_2d_over_3d"] * (1 - nu**2))
    else:  # one the FEM cannot take (this 600-sphere cube's moved from 0.45 to 0.56 with round-off alone)
        assert nu is None and c["nu_fem"] == 0.2 and row["E_2d_over_3d_plane_strain"] is None
    assert row["config_2d"]["platen"] == "frictionless"
    assert list((tmp_path / "cache").glob("*.json"))  # the 2-D run went through the execution layer's cache


@pytest.mark.parametrize("kwargs, word", [({"conditions": ("glued",)}, "conditions"), ({"grid": 1}, "grid"),
                                          ({"grid": 12, "fem_cells_per_edge": 10}, "grid"),
                                          ({"stop_fraction": 1.0}, "stop_fraction")])
def test_bad_input_is_refused_before_anything_runs(tmp_path, kwargs, word):
    with pytest.raises(ValueError, match=word):
        compare_fem_dem3d(tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()
