"""The 3-D cube's pictures (issue 18): on a hand-made bonded lattice with known broken bonds and forces, the broken
bonds drawn in the slices equal those counted independently from ``cracks.csv`` and by hand, the colours drawn
are the counts' shares, the slices lie on the FEM's planes in the FEM's layout, the clusters are coloured by
their labels, the force chains of the mid slice count the contacts set by hand, and ``write_results`` draws all
three with VTK forced off (matplotlib) as well as with VTK where it renders."""

import csv
import dataclasses

import numpy as np
import pytest
from matplotlib import colormaps
from PIL import Image

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.clusters import MIN_SPHERES
from dem.spheres.compression import CURVE_COLUMNS, start_loading
from dem.spheres.genesis import GenesisReport
from dem.spheres.lattices import simple_cubic
from dem.spheres.params import CubeConfig
from dem.spheres.pictures import FILES, cube_box
from dem.spheres.pictures_clusters import DEBRIS_COLOUR, PALETTE, WINDOW_PX, cluster_colours, render_clusters
from dem.spheres.pictures_slices import (
    FEM_CELLS,
    FEM_SLICES,
    LABEL,
    MIN_BONDS,
    NO_BOND_COLOUR,
    cells_across,
    contact_points,
    render_bond_slices,
)
from dem.spheres.run import write_results
from dem.spheres.vtu import BROKEN, NEVER_BONDED, contact_table
from fem.params import FemConfig
from fem.slices import slice_positions
from plotting import offscreen
from plotting import slice_layout as sl
from tests.dem3d_helpers import DENSITY, KN, R, contact_bond, law
from tests.tolerances import ROUND_OFF

N = 11
"""Spheres per edge of the lattice: side 22 R = 22 mm, 7 cells of 22/7 mm, so that no contact point (at whole
millimetres) lies on a cell's or a slab's face."""
COMPRESSION_N, TENSION_N = 5.0, -1.0
"""The normal forces set by hand on the vertical and on the x-bonds (compression positive)."""
COLOUR_TOL = 2
"""Pixel values (of 255) a drawn colour may differ from the colour map's: its rounding to 8 bits."""


def lattice_test():
    """A bonded N^3 simple cubic lattice between two platens, loading started; then broken by hand: the vertical
    bonds across z = 12 mm (tension) and the x-bonds across x = 2 mm (shear), each logged as the kernel logs a
    break; the vertical pairs carry COMPRESSION_N, the x-pairs TENSION_N, the y-pairs nothing."""
    pos = simple_cubic(N, N, N, R)
    a = Assembly(pos, np.full(len(pos), R), DENSITY, law(), contact_bond())
    a.set_wall(G.BOTTOM, 0.0, KN, 0.0)
    a.set_wall(G.TOP, 2 * N * R, KN, 0.0)
    a.bond_touching()
    a.set_time_step()
    config = CubeConfig(size="quick")
    loading = start_loading(a, config)
    p, m = a.pairs, a.n_pairs
    i, j = p.i[:m], p.j[:m]
    d = pos[j] - pos[i]
    along = np.argmax(np.abs(d), axis=1)  # 0: an x-bond, 1: y, 2: z
    point = contact_points(pos, a.spheres.radius, i, j)
    cut = ((along == 2) & np.isclose(point[:, 2], 12 * R)) | ((along == 0) & np.isclose(point[:, 0], 2 * R))
    for k in np.flatnonzero(cut):
        row = a.cracks[a.n_cracks]
        row[G.CRACK_STEP] = loading.start_step + 1
        row[G.CRACK_X:G.CRACK_Z + 1] = point[k]
        row[G.CRACK_MODE] = G.TENSILE if along[k] == 2 else G.SHEAR
        row[G.CRACK_NX:G.CRACK_NZ + 1] = d[k] / np.linalg.norm(d[k])
        a.broken[0 if along[k] == 2 else 1] += 1
        a.n_cracks += 1
    p.state[:m][cut] = G.UNBONDED
    p.normal[:m] = np.select([along == 2, along == 0], [COMPRESSION_N, TENSION_N], 0.0)
    for step in range(1, 4):  # a made-up curve: the pictures do not read it
        strain = 1e-3 * step
        loading.rows.append([step, step * a.dt, strain * loading.height0_m, strain, 1e6 * (2 - abs(step - 2)),
                             0.0, 0.0, 0.0, 0, 0][: len(CURVE_COLUMNS)])
    return a, loading, config, cut


def genesis_report(a) -> GenesisReport:
    fields = {f.name: 0 for f in dataclasses.fields(GenesisReport)}
    fields.update(n_spheres=a.n, isotropic_stress_Pa=[0.0, 0.0, 0.0], box_m=[[0.0, 0.0]] * 3)
    return GenesisReport(**fields)


def expected_slabs(box, cells):
    """The slabs' y bounds from the docstring's rule: L / cells thick, centred on the FEM's planes, moved inside."""
    side = box[1, 1] - box[1, 0]
    t = side / cells
    planes = slice_positions(FemConfig().cells, FemConfig().slices) / FemConfig().cells
    return [(box[1, 0] + min(max(f * side - t / 2, 0.0), side - t), t) for f in planes]


def counts_from_cracks_csv(path, box, cells) -> np.ndarray:
    """Broken bonds per slab and cell [slice, kx, kz], from the crack log's contact points."""
    with open(path, newline="") as f:
        xyz = np.array([[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in csv.DictReader(f)])
    counts = []
    for low, t in expected_slabs(box, cells):
        inside = xyz[(xyz[:, 1] >= low) & (xyz[:, 1] < low + t)]
        h, _, _ = np.histogram2d(inside[:, 0], inside[:, 2], bins=cells, range=[box[0], box[2]])
        counts.append(h)
    return np.array(counts, dtype=np.int64)


@pytest.fixture
def vtk_off(monkeypatch):
    monkeypatch.setenv(offscreen.ENV_SWITCH, "off")
    offscreen.vtk_offscreen.cache_clear()
    yield
    offscreen.vtk_offscreen.cache_clear()


def test_the_slices_lie_on_the_fem_planes():
    assert (FEM_CELLS, FEM_SLICES) == (FemConfig().cells, FemConfig().slices)
    for cells in (2, 4, 7, 20, 21, 32):
        for n in range(2, cells // 2 + 2):
            assert np.array_equal(sl.plane_fractions(cells, n), slice_positions(cells, n) / cells)
    with pytest.raises(ValueError, match="n_slices = 7"):
        sl.plane_fractions(10, 7)


def test_run_draws_the_broken_bonds_counted_from_cracks_csv(tmp_path, vtk_off):
    a, loading, config, cut = lattice_test()
    summary = write_results(a, loading, genesis_report(a), config, "made by hand", tmp_path)
    pictures = summary["pictures"]
    assert set(FILES) <= set(pictures) and all((tmp_path / FILES[k]).exists() for k in FILES)
    box = cube_box(loading.pos0_m, a.spheres.radius)
    assert box[:, 0] == pytest.approx([0, 0, 0], abs=ROUND_OFF * R)
    assert box[:, 1] == pytest.approx([2 * N * R] * 3, rel=ROUND_OFF)
    cells = cells_across(2 * N * R, a.spheres.radius)
    assert cells == 7  # 22 mm over 1.5 diameters of 2 mm
    slices = pictures["broken_bond_slices"]
    assert slices["cells"] == cells and slices["slab_thickness_m"] == pytest.approx(2 * N * R / 7, rel=ROUND_OFF)
    assert slices["slices_y_m"] == pytest.approx([0.0, 2.2e-3, 5.5e-3, 8.8e-3, 11e-3], rel=ROUND_OFF)
    from_log = counts_from_cracks_csv(tmp_path / "cracks.csv", box, cells)
    assert slices["broken_per_slice"] == from_log.sum(axis=(1, 2)).tolist()
    # the picture's own counts, cell by cell: from the bonds of loading start, not from the crack log
    t = contact_table(a, loading.bonded0)
    start = t["bond_state"] != NEVER_BONDED
    drawn = render_bond_slices(contact_points(loading.pos0_m, a.spheres.radius, t["i"][start], t["j"][start]),
                               t["bond_state"][start] == BROKEN, box, tmp_path / "again.png", cells=cells)
    assert np.array_equal(np.array(drawn["broken_per_cell"]), from_log)
    # by hand, the centre slab y in [9.43, 12.57) mm (the plane y = 11 mm of centres, the y-bonds at 10 and 12):
    # the vertical bonds cut at z = 12 mm (cell kz = 3) of the row y = 11, x = 1, 3, ..., 21 mm over the seven
    # cells of 22/7 mm; the x-bonds cut at x = 2 mm (cell kx = 0) of that row, z = 1, 3, ..., 21 mm
    centre = np.array(drawn["broken_per_cell"][-1])
    by_x = np.array([2, 1, 2, 1, 2, 1, 2])
    assert centre[:, 3].tolist() == (by_x + np.eye(7, dtype=int)[0] * by_x[3]).tolist()
    assert centre[0].tolist() == (by_x + np.eye(7, dtype=int)[3] * by_x[0]).tolist()
    assert centre.sum() == N + N == drawn["broken_per_slice"][-1]
    # the cell (3, 3) of x, z in [9.43, 12.57) mm: 2 x-, 2 y- and 2 z-bonds, one of them broken
    assert drawn["bonds_per_cell"][-1][3][3] == 6
    # the outer layer y in [0, 3.14) mm: the rows y = 1 and 3 mm
    assert drawn["broken_per_slice"][0] == 2 * N + 2 * N
    assert cut.sum() == 2 * N * N == summary["cracks"]["total"] == from_log[0].sum() + (2 * N * N - 4 * N)


def test_the_colours_drawn_are_the_shares(tmp_path):
    a, loading, _, _ = lattice_test()
    t = contact_table(a, loading.bonded0)
    start = t["bond_state"] != NEVER_BONDED
    box = cube_box(loading.pos0_m, a.spheres.radius)
    points = contact_points(loading.pos0_m, a.spheres.radius, t["i"][start], t["j"][start])
    kept = points[:, 0] > 7 * R  # the cells kx = 0, 1 (x < 6.29 mm) hold no bond: grey
    info = render_bond_slices(points[kept], (t["bond_state"][start] == BROKEN)[kept], box, tmp_path / "s.png",
                              cells=7)
    bonds, broken = np.array(info["bonds_per_cell"]), np.array(info["broken_per_cell"])
    share = np.where(bonds >= MIN_BONDS, 100.0 * broken / np.maximum(bonds, 1), np.nan)
    assert info["clim"] == pytest.approx([np.nanmin(share), np.nanmax(share)], rel=ROUND_OFF)
    assert info["label"] == LABEL and "%" in LABEL
    with Image.open(tmp_path / "s.png") as png:
        assert png.info["Software"].startswith("matplotlib")
        image = np.asarray(png.convert("RGB")).astype(int)
    lay = sl.layout(FEM_SLICES, None)
    assert image.shape[:2] == (lay.height, lay.width) == (sl.WINDOW_HEIGHT_PX, sl.PANEL_WIDTH_PX * FEM_SLICES)
    cmap = colormaps[sl.CONTINUOUS_CMAP].resampled(sl.CONTINUOUS_COLOURS)
    grey = np.array([int(NO_BOND_COLOUR[k:k + 2], 16) for k in (1, 3, 5)])
    lo, hi = info["clim"]
    for s, (x0, y0) in enumerate(lay.corners):
        for kx in range(7):
            for kz in range(7):
                col = int(x0 + (kx + 0.5) * lay.side / 7)
                row = lay.height - 1 - int(y0 + (kz + 0.5) * lay.side / 7)
                value = share[s, kx, kz]
                want = grey if np.isnan(value) else np.round(255 * np.array(cmap((value - lo) / (hi - lo))[:3]))
                assert np.abs(image[row, col] - want).max() <= COLOUR_TOL, (s, kx, kz)
    assert np.isnan(share).any() and np.isfinite(share).any()  # both kinds of cell are checked


def two_clusters_and_a_loose_sphere() -> tuple:
    """A bonded 4 x 4 x 2 block on the bottom platen, a bonded 3 x 2 x 2 block on it one gap of R apart in x, and
    one loose sphere: labels 0 (32 spheres), 1 (12) and 2 (1)."""
    low = simple_cubic(4, 4, 2, R)
    high = simple_cubic(3, 2, 2, R) + np.array([9 * R, 0.0, 0.0])
    loose = np.array([[20 * R, 20 * R, R]])
    pos = np.vstack([low, high, loose])
    labels = np.repeat([0, 1, 2], [len(low), len(high), 1])
    return pos, labels


def test_clusters_are_coloured_by_their_labels(tmp_path, vtk_off):
    pos, labels = two_clusters_and_a_loose_sphere()
    assert (labels == 1).sum() >= MIN_SPHERES > (labels == 2).sum()
    rgb, legend = cluster_colours(labels)
    assert np.array_equal(rgb[labels == 0], np.tile(PALETTE[0], (32, 1)))
    assert np.array_equal(rgb[labels == 1], np.tile(PALETTE[1], (12, 1)))
    assert np.array_equal(rgb[labels == 2], [DEBRIS_COLOUR])
    assert [(e["cluster_id"], e["n_spheres"]) for e in legend] == [(0, 32), (1, 12), (None, 1)]
    radius = np.full(len(pos), R)
    box = cube_box(pos, radius)
    info = render_clusters(pos, radius, labels, box, (0.0, box[2, 1]), tmp_path / "c.png")
    assert info["renderer"] == "matplotlib"
    with Image.open(tmp_path / "c.png") as png:
        assert png.info["Software"] == info["software"] and info["software"].startswith("matplotlib")
        image = np.asarray(png.convert("RGB")).reshape(-1, 3).astype(int)
    for colour in (PALETTE[0], PALETTE[1], DEBRIS_COLOUR):  # drawn unshaded: each cluster's colour is there
        want = np.round(255 * np.array(colour))
        assert (np.abs(image - want).max(axis=1) <= COLOUR_TOL).sum() > 20, colour
    unused = np.round(255 * np.array(PALETTE[2]))
    assert (np.abs(image - unused).max(axis=1) <= COLOUR_TOL).sum() == 0


def test_vtk_renders_the_clusters_where_it_can(tmp_path):
    if not offscreen.vtk_offscreen().available:
        pytest.skip(f"VTK cannot render off screen here: {offscreen.vtk_offscreen().reason}")
    pos, labels = two_clusters_and_a_loose_sphere()
    radius = np.full(len(pos), R)
    box = cube_box(pos, radius)
    info = render_clusters(pos, radius, labels, box, (0.0, box[2, 1]), tmp_path / "c.png")
    assert info["renderer"] == "vtk"
    with Image.open(tmp_path / "c.png") as png:
        assert png.info["Software"].startswith("VTK") and png.size == WINDOW_PX
        image = np.asarray(png.convert("RGB")).astype(float)
    # shaded spheres: the pixels of cluster 0's hue (blue over red and green) and of cluster 1's (orange)
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    assert ((b > r + 60) & (b > g + 20)).sum() > 200 and ((r > b + 80) & (g > b + 20)).sum() > 100


def test_force_chains_of_the_mid_slice(tmp_path, vtk_off):
    a, loading, config, _ = lattice_test()
    summary = write_results(a, loading, genesis_report(a), config, "made by hand", tmp_path)
    chains = summary["pictures"]["force_chains_mid"]
    # the slab |y - 11 mm| <= 11/7 mm holds the contact points at y = 10, 11, 12 mm: in the row y = 11 the
    # N (N - 1) vertical pairs (compression) and N (N - 1) x-pairs (tension); the y-pairs carry no force
    assert chains["n_compression"] == N * (N - 1) and chains["n_tension"] == N * (N - 1)
    assert chains["compression_max_N"] == COMPRESSION_N and chains["tension_max_N"] == -TENSION_N
    assert chains["slab_y_m"] == pytest.approx([11e-3 - 11e-3 / 7, 11e-3 + 11e-3 / 7], rel=ROUND_OFF)
    with Image.open(tmp_path / FILES["force_chains_mid"]) as png:
        assert png.info["Software"].startswith("matplotlib")
        image = np.asarray(png.convert("RGB")).astype(int)
    reds = (image[..., 0] > image[..., 2] + 80).sum()
    blues = (image[..., 2] > image[..., 0] + 80).sum()
    assert reds > 1000 and blues > 1000  # both kinds of line (and their colour bars) are drawn


def test_without_vtk_every_picture_is_drawn_by_matplotlib_and_said_so(tmp_path, vtk_off):
    a, loading, config, _ = lattice_test()
    summary = write_results(a, loading, genesis_report(a), config, "made by hand", tmp_path)
    rendering = summary["pictures"]["rendering"]
    assert rendering["vtk_offscreen"] is False and rendering["vtk_unavailable_reason"] == "CUBESTUDY_VTK=off"
    assert rendering["drawn_by"] == {key: "matplotlib" for key in FILES}
    assert rendering["install_for_vtk"].startswith("apt-get install")
    for key, name in FILES.items():
        assert summary["pictures"][key]["file"] == name
        with Image.open(tmp_path / name) as png:
            assert png.info["Software"].startswith("matplotlib"), name
    assert "bonds_per_cell" not in summary["pictures"]["broken_bond_slices"]
    assert "pictures" not in write_results(a, loading, genesis_report(a), config, "made by hand", tmp_path,
                                           render=False)
