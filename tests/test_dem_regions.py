"""The regions where damage is counted (``dem.regions``): the cube's platen pyramids, skins and core have the
volume shares derived in the module's docstring, reduce to the square's regions on the mid-plane, keep the
cube's symmetries, and the damage distribution counts hand-placed cracks and bonds exactly."""

import numpy as np
import pytest

from dem.regions import REGIONS, VOLUME_FRACTION, classify, classify_cube, cube_damage_distribution


def test_cube_regions_have_their_volume_shares():
    # 2e6 uniform points: the binomial standard error of a share is at most 3.5e-4
    rng = np.random.default_rng(7)
    region = classify_cube(*rng.random((3, 2_000_000)))
    for name in REGIONS:
        assert (region == name).mean() == pytest.approx(VOLUME_FRACTION[name], abs=2e-3)
    assert VOLUME_FRACTION == pytest.approx({"cones": 1 / 3, "skins": 7 / 12, "core": 1 / 12})
    assert sum(VOLUME_FRACTION.values()) == pytest.approx(1.0, abs=1e-15)


def test_cube_regions_on_the_mid_plane_are_the_squares():
    rng = np.random.default_rng(8)
    xi, zeta = rng.random((2, 10_000))
    assert np.array_equal(classify_cube(xi, np.full_like(xi, 0.5), zeta), classify(xi, zeta))


def test_cube_regions_keep_the_cubes_symmetries():
    rng = np.random.default_rng(9)
    xi, eta, zeta = rng.random((3, 10_000))
    region = classify_cube(xi, eta, zeta)
    assert np.array_equal(region, classify_cube(eta, xi, zeta))  # x and y swapped
    assert np.array_equal(region, classify_cube(1 - xi, eta, zeta))  # mirrored in x
    assert np.array_equal(region, classify_cube(xi, 1 - eta, zeta))
    assert np.array_equal(region, classify_cube(xi, eta, 1 - zeta))  # top platen as bottom


def test_known_points_lie_in_their_regions():
    points = np.array([
        [0.5, 0.5, 0.05],  # under the middle of the bottom platen
        [0.5, 0.5, 0.95],  # under the top one
        [0.05, 0.5, 0.5],  # at the middle of a side face
        [0.5, 0.97, 0.4],  # near another side face
        [0.55, 0.45, 0.52],  # near the centre, nearer the side faces than the platens
        [0.3, 0.3, 0.5],  # d = 0.2 at mid-height: core
    ])
    assert classify_cube(*points.T).tolist() == ["cones", "cones", "skins", "skins", "core", "core"]


def test_damage_distribution_counts_placed_cracks_and_bonds():
    box = (0.0, 0.05, 0.0, 0.05, 0.0, 0.05)  # a 5 cm cube (m)
    cracks = 0.05 * np.array([[0.5, 0.5, 0.1], [0.5, 0.5, 0.9], [0.02, 0.5, 0.5], [0.5, 0.5, 0.5]])
    bonds = 0.05 * np.array([[0.5, 0.5, 0.1], [0.5, 0.4, 0.2], [0.02, 0.5, 0.5], [0.98, 0.5, 0.5],
                             [0.5, 0.02, 0.5], [0.52, 0.5, 0.5]])
    broken = np.array([True, False, True, False, False, True])
    d = cube_damage_distribution(cracks, box, bonds, box, broken)
    assert d["total"] == 4 and d["bonds_at_loading_start"] == 6 and d["broken_share"] == pytest.approx(0.5)
    assert d["mean_box_volume_m3"] == pytest.approx(0.05**3)
    assert [d[r]["count"] for r in REGIONS] == [2, 1, 1]
    assert d["cones"]["relative_density"] == pytest.approx(0.5 / (1 / 3))
    assert d["cones"]["relative_density_se"] == pytest.approx(np.sqrt(0.5 * 0.5 / 4) * 3)
    assert d["core"]["density_per_m3"] == pytest.approx(1 / (0.05**3 / 12))
    assert [d[r]["bonds_at_loading_start"] for r in REGIONS] == [2, 3, 1]
    assert [d[r]["bonds_broken"] for r in REGIONS] == [1, 1, 1]
    assert d["skins"]["broken_share"] == pytest.approx(1 / 3)
    assert d["core"]["relative_broken_share"] == pytest.approx(1 / 0.5)
    assert "cones 1/3" in d["definition"] and "Fig. 10b" in d["paper"]


def test_a_crack_is_placed_in_the_box_of_its_step():
    # one point, 10 mm from a side face at mid-width and 5 mm above mid-height of a 50 mm cube: in the core of
    # the box of loading start, under the top platen once the platens have closed in by 30 mm (z 15-35 mm)
    point = np.array([[0.025, 0.015, 0.030]] * 2)
    z0, z1 = np.array([0.0, 0.015]), np.array([0.05, 0.035])
    d = cube_damage_distribution(point, (0.0, 0.05, 0.0, 0.05, z0, z1), np.zeros((0, 3)), (0, 1, 0, 1, 0, 1),
                                 np.zeros(0, dtype=bool))
    assert d["core"]["count"] == 1 and d["cones"]["count"] == 1 and d["skins"]["count"] == 0
    assert d["mean_box_volume_m3"] == pytest.approx(0.05 * 0.05 * (0.05 + 0.02) / 2)
    assert d["broken_share"] == 0.0 and d["cones"]["relative_broken_share"] == 0.0


def test_crack_boxes_close_in_with_the_platens():
    from dem.spheres.run import crack_boxes

    pos0 = np.array([[0.001, 0.002, 0.001], [0.009, 0.008, 0.009]])
    radius = np.array([0.001, 0.001])
    curve = np.zeros((2, 10))
    curve[:, 0], curve[:, 2] = [50, 100], [0.0005, 0.001]  # step, platen displacement (m)
    x0, x1, y0, y1, z0, z1 = crack_boxes(pos0, radius, curve, np.array([0, 25, 75, 100]))
    assert (x0, x1, y0, y1) == pytest.approx((0.0, 0.01, 0.001, 0.009))
    assert z0 == pytest.approx([0.0, 0.000125, 0.000375, 0.0005])  # linear from no closure at step 0
    assert z1 == pytest.approx(0.01 - z0)
