"""The 3-D cube's outputs and its failure mechanism, measured (issue 18, step 4): the bonded clusters on hand-made
assemblies with known answers (two blocks, cones of known half-angle, a cluster on a platen, a peeled skin), the
contact table with parallel-bond moments and a broken bond gone from the list, and the quick cube's
``particles.vtu``, ``contacts.vtu``, ``clusters.csv`` and ``summary.json`` read back against its arrays."""

import csv
import json
import math

import meshio
import numpy as np
import pytest

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.checkpoint import read_state
from dem.spheres.clusters import CLUSTER_COLUMNS, MIN_SPHERES, cluster_shapes, measure_clusters, ranked_clusters
from dem.spheres.compression import pair_keys
from dem.spheres.lattices import simple_cubic
from dem.spheres.laws import pair_vectors, set_pair_vectors
from dem.spheres.params import CubeConfig
from dem.spheres.run import run_cube
from dem.spheres.vtu import BROKEN, INTACT, NEVER_BONDED, contact_table, write_contacts_vtu
from tests.dem3d_helpers import DENSITY, KN, R, contact_bond, law, parallel_bond
from tests.tolerances import ROUND_OFF

CONE_TOL_DEG = 2.0
"""The cone fit on a lattice: the farthest centre of a layer lies up to one lattice spacing inside the cone's
surface, which tilts the fitted line by up to about a spacing over the height; measured 0.1-1.3 deg on simple
cubic cones of 12 layers (half-angles 20-60 deg), 0.03-0.7 deg on 20 layers."""


def sphere_volume(r):
    return 4.0 / 3.0 * math.pi * r**3


def two_blocks() -> Assembly:
    """A bonded 4 x 3 x 2 block standing on the bottom platen and a bonded 2 x 2 x 3 block floating above it,
    one gap of R between them, the top platen far above."""
    low = simple_cubic(4, 3, 2, R)
    high = simple_cubic(2, 2, 3, R) + np.array([0.0, 0.0, 5 * R])  # lowest centre 6 R: a gap of R
    a = Assembly(np.vstack([low, high]), np.full(len(low) + len(high), R), DENSITY, law(), contact_bond())
    a.set_wall(G.BOTTOM, 0.0, KN, 0.0)
    a.set_wall(G.TOP, 20 * R, KN, 0.0)
    a.bond_touching()
    return a


def test_two_separate_blocks_are_two_clusters_with_exact_counts_and_volumes():
    a = two_blocks()
    labels, summary, _ = measure_clusters(a, a.spheres.pos.copy(), np.zeros(0, dtype=np.int64))
    assert np.array_equal(labels, np.repeat([0, 1], [24, 12]))  # the larger block first
    assert summary["n_clusters"] == 2 and summary["n_single_spheres"] == 0
    big, small = summary["largest"]
    assert (big["n_spheres"], small["n_spheres"]) == (24, 12)
    assert big["volume_m3"] == pytest.approx(24 * sphere_volume(R), rel=ROUND_OFF)
    assert small["volume_m3"] == pytest.approx(12 * sphere_volume(R), rel=ROUND_OFF)
    assert big["volume_share"] == pytest.approx(24 / 36, rel=ROUND_OFF)
    # extents of the sphere surfaces: heights 2 and 3 layers, base widths the mean of x and y
    assert big["height_m"] == pytest.approx(4 * R, rel=ROUND_OFF)
    assert big["base_width_m"] == pytest.approx(0.5 * (8 * R + 6 * R), rel=ROUND_OFF)
    assert small["height_m"] == pytest.approx(6 * R, rel=ROUND_OFF)
    assert small["height_over_base"] == pytest.approx(6 / 4, rel=ROUND_OFF)
    # the lower block stands on the bottom platen, the upper touches neither: it has no cone
    assert big["touches_bottom"] and not big["touches_top"]
    assert not small["touches_bottom"] and not small["touches_top"]
    assert small["half_angle_bottom_deg"] is None and small["half_angle_top_deg"] is None
    assert big["half_angle_top_deg"] is None
    assert big["half_angle_bottom_deg"] == pytest.approx(0.0, abs=1e-9)  # a prism: its layers all alike


def test_clusters_are_ranked_by_size_then_by_first_sphere():
    # spheres 0-1 bonded, 2 alone, 3-4-5 a chain, 6-7 bonded
    labels = ranked_clusters(8, np.array([0, 3, 4, 6]), np.array([1, 4, 5, 7]))
    assert labels.tolist() == [1, 1, 3, 0, 0, 0, 2, 2]


def cone(alpha_deg: float, layers: int = 12) -> np.ndarray:
    """Centres of a simple cubic lattice (spacing 2 R) inside a cone of half-angle ``alpha_deg`` whose base
    lies on z = 0 (the lowest centres at z = R, touching it) and whose apex is ``layers`` spacings high."""
    t = math.tan(math.radians(alpha_deg))
    height = layers * 2 * R
    m = int(height * t / R) + 3
    pos = simple_cubic(2 * m, 2 * m, layers, R)
    axis = pos[:, :2].mean(axis=0)
    inside = np.linalg.norm(pos[:, :2] - axis, axis=1) <= (height - pos[:, 2]) * t
    return pos[inside]


@pytest.mark.parametrize("alpha", [20.0, 30.0, 45.0, 60.0])
def test_a_bonded_cone_on_a_platen_gives_its_half_angle(alpha):
    pos = cone(alpha)
    r = np.full(len(pos), R)
    (shape,) = cluster_shapes(pos, r, np.zeros(len(pos), dtype=np.int64), 0.0, 1.0, [0])
    assert shape["touches_bottom"] and not shape["touches_top"]
    assert shape["half_angle_bottom_deg"] == pytest.approx(alpha, abs=CONE_TOL_DEG)
    assert shape["half_angle_top_deg"] is None
    # the same cone hanging from the top platen
    flipped = pos * np.array([1.0, 1.0, -1.0]) + np.array([0.0, 0.0, 1.0])
    (shape,) = cluster_shapes(flipped, r, np.zeros(len(pos), dtype=np.int64), -1.0, 1.0, [0])
    assert shape["touches_top"] and not shape["touches_bottom"]
    assert shape["half_angle_top_deg"] == pytest.approx(alpha, abs=CONE_TOL_DEG)


def test_two_cones_on_both_platens_are_fitted_from_each():
    """A cluster touching both platens: each cone is fitted from the half of the gap nearer its platen."""
    low, high = cone(45.0), cone(30.0)
    gap = 2 * 12 * 2 * R  # the cones' apexes meet in the middle
    high = high * np.array([1.0, 1.0, -1.0]) + np.array([0.0, 0.0, gap])
    pos = np.vstack([low, high])
    (shape,) = cluster_shapes(pos, np.full(len(pos), R), np.zeros(len(pos), dtype=np.int64), 0.0, gap, [0])
    assert shape["touches_bottom"] and shape["touches_top"]
    assert shape["half_angle_bottom_deg"] == pytest.approx(45.0, abs=CONE_TOL_DEG)
    assert shape["half_angle_top_deg"] == pytest.approx(30.0, abs=CONE_TOL_DEG)


def test_skin_that_peels_off_is_counted_detached():
    """A 6 x 6 x 6 bonded block on the bottom platen; the bonds joining the 36 spheres of its x = 0 face to the
    rest are broken, those within the face kept (a slab held together). Standing on the platen, the slab holds
    its spheres; lifted off it, its 36 spheres are the skin come off, and nothing else is."""
    pos = simple_cubic(6, 6, 6, R)
    a = Assembly(pos, np.full(len(pos), R), DENSITY, law(), contact_bond())
    a.set_wall(G.BOTTOM, 0.0, KN, 0.0)
    a.set_wall(G.TOP, 20 * R, KN, 0.0)
    a.bond_touching()
    p, c = a.pairs, slice(0, a.n_pairs)
    bonded0 = pair_keys(p.i[c][p.state[c] == G.BONDED], p.j[c][p.state[c] == G.BONDED], a.n)
    face = np.isclose(pos[:, 0], R)
    across = face[p.i[c]] != face[p.j[c]]
    p.state[c][across] = G.UNBONDED  # the face's 36 spheres: one cluster, cut from the rest
    skin = (np.isclose(pos[:, 0], R) | np.isclose(pos[:, 0], 11 * R) | np.isclose(pos[:, 1], R)
            | np.isclose(pos[:, 1], 11 * R))  # within r_max = R of a side face: the outer layer
    # a cluster of 36 >= MIN_SPHERES touching a platen holds its spheres: none detached
    _, summary, _ = measure_clusters(a, pos.copy(), bonded0)
    assert summary["skin"]["n_skin"] == int(skin.sum()) == 6 * 6 * 4 - 4 * 6
    assert summary["skin"]["n_detached"] == 0
    # lift the face's spheres off the platen: now it is detached
    a.spheres.pos[face, 2] += 0.5 * R
    _, summary, _ = measure_clusters(a, pos.copy(), bonded0)
    assert summary["skin"]["n_detached"] == 36
    assert summary["skin"]["share_detached"] == pytest.approx(36 / skin.sum(), rel=ROUND_OFF)
    assert summary["largest"][1]["n_spheres"] == 36 >= MIN_SPHERES and not summary["largest"][1]["touches_bottom"]


def test_contact_table_holds_the_parallel_bond_moments_and_the_bonds_gone_from_the_list(tmp_path):
    """Three spheres in a row touching, parallel-bonded; the stored moments come out as magnitudes, a pair
    unbonded since loading start is broken, and a bond of loading start gone from the list is a broken line
    with no force."""
    pos = np.array([[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0], [4 * R, 0.0, 0.0], [20 * R, 0.0, 0.0]])
    a = Assembly(pos, np.full(4, R), DENSITY, law(), parallel_bond())
    a.bond_touching()
    assert a.n_pairs == 2 and a.pairs.state[:2].tolist() == [G.BONDED, G.BONDED]
    p = a.pairs
    p.pb_twist[0], p.pb_bend[0] = -3.0e-4, [0.0, 3e-4, 4e-4]
    set_pair_vectors(p, pair_vectors(p, 1)[0], [[0.0, 1.0, 0.0]])  # the shear force on j, its normal kept
    p.normal[0], p.pb_shear[0] = 7.0, [0.0, 2.0, 0.0]
    p.state[1] = G.UNBONDED  # broken in the test
    bonded0 = np.sort(pair_keys([0, 1, 2], [1, 2, 3], a.n))  # the pair (2, 3) has left the list
    t = contact_table(a, bonded0)
    assert t["i"].tolist() == [0, 1, 2] and t["j"].tolist() == [1, 2, 3]
    assert t["bond_state"].tolist() == [INTACT, BROKEN, BROKEN]
    assert t["normal_force_N"][0] == 7.0 and t["shear_force_N"][0] == pytest.approx(3.0, rel=ROUND_OFF)
    assert t["pb_twist_N_m"][0] == 3.0e-4 and t["pb_bending_N_m"][0] == pytest.approx(5e-4, rel=ROUND_OFF)
    assert t["normal_force_N"][2] == 0.0 and t["pb_bending_N_m"][2] == 0.0
    write_contacts_vtu(a, bonded0[:1], tmp_path / "contacts.vtu")  # (1, 2) and (2, 3): never bonded
    mesh = meshio.read(tmp_path / "contacts.vtu")
    assert mesh.cells_dict["line"].tolist() == [[0, 1], [1, 2]]
    assert mesh.cell_data["bond_state"][0].tolist() == [INTACT, NEVER_BONDED]
    assert mesh.cell_data["pb_twist_N_m"][0][0] == 3.0e-4


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """The quick cube (about 2000 spheres, frictional platens) run to half its peak past it: its folder,
    summary and end state."""
    out = tmp_path_factory.mktemp("cube3d_outputs")
    config = CubeConfig(size="quick")
    summary = run_cube(config, out, progress=lambda _: None)
    return out, summary, read_state(out / "checkpoint.npz", config)


@pytest.mark.slow
def test_particles_vtu_reads_back_as_the_assembly(quick):
    out, _, state = quick
    a, loading = state.assembly, state.loading
    mesh = meshio.read(out / "particles.vtu")
    assert np.array_equal(mesh.points, a.spheres.pos)
    assert mesh.cells_dict["vertex"].ravel().tolist() == list(range(a.n))
    d = mesh.point_data
    assert np.array_equal(d["radius_m"], a.spheres.radius)
    assert np.array_equal(d["velocity_m_s"], a.spheres.vel) and np.array_equal(d["spin_rad_s"], a.spheres.omega)
    genesis = read_state(out / "genesis.npz", CubeConfig(size="quick")).assembly  # loading starts from it
    assert np.array_equal(d["displacement_m"], a.spheres.pos - genesis.spheres.pos)
    intact = a.pairs.state[: a.n_pairs] == G.BONDED
    assert d["n_bonds"].sum() == 2 * intact.sum()
    labels = ranked_clusters(a.n, a.pairs.i[: a.n_pairs][intact], a.pairs.j[: a.n_pairs][intact])
    assert np.array_equal(d["cluster_id"], labels)
    assert np.array_equal(loading.pos0_m, genesis.spheres.pos)


@pytest.mark.slow
def test_contacts_vtu_holds_every_pair_and_every_broken_bond(quick):
    out, summary, state = quick
    a = state.assembly
    mesh = meshio.read(out / "contacts.vtu")
    lines, d = mesh.cells_dict["line"], {k: v[0] for k, v in mesh.cell_data.items()}
    m = a.n_pairs
    assert np.array_equal(lines[:m], np.column_stack([a.pairs.i[:m], a.pairs.j[:m]]))
    assert np.array_equal(d["normal_force_N"][:m], a.pairs.normal[:m])
    shear = np.linalg.norm(pair_vectors(a.pairs, m)[1], axis=1)
    assert np.allclose(d["shear_force_N"][:m], shear, rtol=ROUND_OFF, atol=0)
    assert "pb_twist_N_m" not in d  # contact bonds: no moments
    state_ = d["bond_state"]
    assert (state_ == INTACT).sum() == (a.pairs.state[:m] == G.BONDED).sum()
    # every bond of loading start is intact or broken now, and the broken ones are the test's cracks
    assert (state_ != NEVER_BONDED).sum() == summary["bonds_at_loading_start"]
    with open(out / "cracks.csv") as f:
        test_cracks = sum(float(row["step"]) >= 0 for row in csv.DictReader(f))
    assert (state_ == BROKEN).sum() == test_cracks > 0
    assert np.all(d["normal_force_N"][m:] == 0.0)  # broken, separated, gone from the list


@pytest.mark.slow
def test_clusters_in_summary_and_csv(quick):
    out, summary, state = quick
    stored = json.loads((out / "summary.json").read_text())["clusters"]
    assert stored["largest"][0]["n_spheres"] == summary["clusters"]["largest"][0]["n_spheres"]
    with open(out / "clusters.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CLUSTER_COLUMNS
    assert len(rows) == stored["n_clusters_listed"] >= 1
    assert all(int(row["n_spheres"]) >= MIN_SPHERES for row in rows)
    big = stored["largest"][0]
    assert int(rows[0]["n_spheres"]) == big["n_spheres"]
    assert float(rows[0]["volume_m3"]) == pytest.approx(big["volume_m3"], rel=1e-9)  # written to 10 digits
    a = state.assembly
    volume = 4.0 / 3.0 * math.pi * a.spheres.radius**3
    mesh = meshio.read(out / "particles.vtu")
    assert big["volume_m3"] == pytest.approx(volume[mesh.point_data["cluster_id"] == 0].sum(), rel=ROUND_OFF)
    sizes = np.bincount(mesh.point_data["cluster_id"])
    assert stored["n_clusters"] == len(sizes) and big["n_spheres"] == sizes[0]
    skin = stored["skin"]
    assert 0 <= skin["n_detached"] <= skin["n_skin"] and skin["n_skin"] > 0


@pytest.mark.slow
def test_the_report_section_shows_the_cubes_measures_and_clusters(quick, tmp_path):
    from reports.dem3d import dem3d_section

    out, summary, _ = quick
    (tmp_path / "dem3d").symlink_to(out, target_is_directory=True)
    page = dem3d_section(tmp_path)
    assert f"<td class=\"num\">{summary['n_spheres']}</td>" in page
    assert f"{summary['peak_stress_Pa'] / 1e6:.4g} MPa" in page and f"{summary['E_Pa'] / 1e9:.4g} GPa" in page
    first = summary["clusters"]["largest"][0]
    assert f"<td>cluster 1</td><td class=\"num\">{first['n_spheres']}</td>" in page
    skin = summary["clusters"]["skin"]
    assert f"{skin['n_detached']} of {skin['n_skin']}" in page
    core = summary["crack_regions"]["core"]  # where the cracks sit
    assert (f"<td>core</td><td class=\"num\">0.083</td><td class=\"num\">{core['count']}</td>"
            f"<td class=\"num\">{core['relative_density']:.2f} ± {core['relative_density_se']:.2f}</td>") in page
    for key in ("broken_bond_slices", "clusters_3d", "force_chains_mid"):  # the run's pictures, shown
        assert f'<img src="dem3d/{summary["pictures"][key]["file"]}"' in page
    assert "cubestudy dem --dim 3" in dem3d_section(tmp_path / "elsewhere")  # missing: the command that makes it
