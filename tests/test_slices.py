"""Slice pictures: positions, panel layout read back from the PNG, shared colour scale, paper palette; each
picture test runs with both drawers (VTK off screen, and matplotlib where VTK cannot render)."""

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from pictures import panel_boxes, read_rgb
from system_libs import require_vtk_rendering

from fem.mesh import cube_mesh
from fem.slice_layout import PAPER_COLOURS, layout
from fem.slices import render_slices, slice_positions

L = 0.05
CELLS = 6


@pytest.fixture(scope="module")
def cube():
    return cube_mesh(L, CELLS)


@pytest.fixture(params=["vtk", "matplotlib"])
def renderer(request):
    if request.param == "vtk":
        require_vtk_rendering()
    return request.param


def luminance(img: np.ndarray) -> np.ndarray:
    return img @ np.array([0.299, 0.587, 0.114])


def test_slice_positions_outer_to_centre():
    js = slice_positions(20, 5)
    assert js[0] == 0 and js[-1] == 10 and len(js) == 5
    assert np.all(np.diff(js) >= 1)
    assert np.all(np.abs(np.diff(js) - 10 / 4) <= 0.5)  # evenly spaced up to rounding to the lattice
    assert slice_positions(6, 4).tolist() == [0, 1, 2, 3]
    assert slice_positions(7, 2).tolist() == [0, 3]


@pytest.mark.parametrize("cells, n", [(6, 1), (6, 5), (20, 12), (1, 2)])
def test_slice_positions_bad_count(cells, n):
    with pytest.raises(ValueError, match="n_slices"):
        slice_positions(cells, n)


@pytest.mark.parametrize("n", [2, 4])
def test_picture_has_one_panel_per_slice_z_up(cube, tmp_path, renderer, n):
    path = tmp_path / "z.png"
    info = render_slices(cube, cube.mesh.p[2], path, label="z (mm)", n_slices=n, scale=1e3, renderer=renderer)
    assert info["panels"] == n and info["path"] == str(path) and info["renderer"] == renderer
    img = read_rgb(path)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # smooth colours, not blank
    assert (img == 255).all(axis=2).mean() < 0.9
    boxes = panel_boxes(img)
    assert len(boxes) == n
    widths = [c1 - c0 for _, _, c0, c1 in boxes]
    assert max(widths) - min(widths) <= 2 and min(widths) > 100
    for r0, r1, c0, c1 in boxes:  # viridis brightens with the value: top (z = L) brighter than bottom
        lum = luminance(img[r0:r1, c0:c1]).mean(axis=1)
        assert lum[: len(lum) // 5].mean() > lum[-len(lum) // 5 :].mean() + 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["z.png"]  # no temporary file left


def test_outer_left_centre_right_and_shared_clim(cube, tmp_path, renderer):
    y = cube.mesh.p[1]  # highest on the central slice shown; the far half (y > L/2) is not shown
    info = render_slices(cube, y, tmp_path / "y.png", label="y (mm)", n_slices=4, scale=1e3, renderer=renderer)
    assert info["slices_y_m"] == pytest.approx([0.0, L / 6, 2 * L / 6, L / 2])
    assert info["clim"] == pytest.approx([0.0, 25.0])
    img = read_rgb(tmp_path / "y.png")
    means = [luminance(img[r0:r1, c0:c1]).mean() for r0, r1, c0, c1 in panel_boxes(img)]
    assert len(means) == 4 and np.all(np.diff(means) > 5)  # one shared scale, outer (low) to centre (high)


def test_clim_is_min_max_of_shown_slices_scaled(cube, tmp_path, renderer):
    x, y, z = cube.mesh.p
    field = (x * z - 3.0 * (y - 0.3 * L) ** 2) * 1e9
    info = render_slices(cube, field, tmp_path / "f.png", label="f (GPa m^2)", n_slices=3, scale=1e-9,
                         renderer=renderer)
    js = slice_positions(CELLS, 3)
    shown = cube.to_lattice(field)[:, js, :] * 1e-9
    assert info["clim"] == pytest.approx([shown.min(), shown.max()])
    assert info["clim"][0] > field.min() * 1e-9  # the far faces (y = L) are lower but not shown


def test_paper_palette_only_paper_colours_in_panels(cube, tmp_path, renderer):
    x, _, z = cube.mesh.p
    render_slices(cube, x * z, tmp_path / "p.png", label="x z (m^2)", n_slices=3, palette="paper",
                  renderer=renderer)
    img = read_rgb(tmp_path / "p.png")
    palette = (np.array([to_rgb(c) for c in PAPER_COLOURS.values()]) * 255).round().astype(int)
    boxes = panel_boxes(img)
    assert len(boxes) == 3
    seen = set()
    for r0, r1, c0, c1 in boxes:
        pixels = img[r0:r1, c0:c1].reshape(-1, 3)
        dist = np.abs(pixels[:, None, :] - palette[None, :, :]).max(axis=2)
        assert (dist.min(axis=1) <= 2).all(), "a non-palette colour inside a panel"
        seen |= set(dist.argmin(axis=1).tolist())
        assert (img[r0 + 2, c1 - 3] == palette[0]).all()  # highest x*z (top right) is red
    assert seen == set(range(len(PAPER_COLOURS)))  # x*z spans all seven bands, black (0) included


def test_uniform_field_renders(cube, tmp_path, renderer):
    info = render_slices(cube, np.full(cube.mesh.p.shape[1], -2.0e6), tmp_path / "u.png",
                         label="sigma_zz (MPa)", n_slices=3, scale=1e-6, renderer=renderer)
    assert info["clim"] == pytest.approx([-2.0, -2.0])
    assert len(panel_boxes(read_rgb(tmp_path / "u.png"))) == 3

def test_bad_inputs(cube, tmp_path, renderer):
    with pytest.raises(ValueError, match="nodal_values"):
        render_slices(cube, np.zeros(5), tmp_path / "a.png", label="a", n_slices=2, renderer=renderer)
    with pytest.raises(ValueError, match="palette"):
        render_slices(cube, cube.mesh.p[2], tmp_path / "a.png", label="a", n_slices=2, palette="jet",
                      renderer=renderer)
    with pytest.raises(ValueError, match="window_size"):
        render_slices(cube, cube.mesh.p[2], tmp_path / "a.png", label="a", n_slices=2, window_size=(100, 100),
                      renderer=renderer)
    assert not list(tmp_path.iterdir())
    with pytest.raises(ValueError, match="renderer"):
        render_slices(cube, cube.mesh.p[2], tmp_path / "a.png", label="a", n_slices=2, renderer="opengl")
    assert not list(tmp_path.iterdir())


def test_both_drawers_agree_pixel_for_pixel_inside_the_panels(cube, tmp_path):
    """The two drawers interpolate the nodal values before the colour map: inside each panel the paper
    palette's bands match except along band edges (VTK interpolates on the image's triangles)."""
    require_vtk_rendering()
    x, _, z = cube.mesh.p
    images = {}
    for name in ("vtk", "matplotlib"):
        render_slices(cube, x * z, tmp_path / f"{name}.png", label="x z (m^2)", n_slices=3, palette="paper",
                      renderer=name)
        images[name] = read_rgb(tmp_path / f"{name}.png")
    vtk, mpl = images["vtk"], images["matplotlib"]
    lay = layout(3, None)
    assert vtk.shape == mpl.shape == (lay.height, lay.width, 3)
    for x, y in lay.corners:
        rows, cols = slice(lay.height - y - lay.side, lay.height - y), slice(x, x + lay.side)
        differ = np.abs(vtk[rows, cols] - mpl[rows, cols]).max(axis=2) > 2
        assert differ.mean() < 0.05, f"{differ.mean():.1%} of the panel's pixels differ"  # measured: 1.2 %; flipped: 71 %
