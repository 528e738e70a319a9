"""DEM outputs: Love-Weber particle stress, particle/bond VTU files, crack-profile and force-chain PNGs.

One small specimen (r_min = 0.7 mm, ~770 disks) is built for the module: its
state right after genesis (relaxed, in equilibrium) and after a platen test
past the peak (both crack modes present).
"""

import copy
import math

import meshio
import numpy as np
import pytest
from pictures import read_rgb
from tolerances import solved

from dem import kernels as K
from dem.compression import compress, start_loading
from dem.genesis import make_specimen
from dem.params import DemConfig
from dem.particles_vtk import (
    pair_forces,
    particle_stress,
    particle_volume,
    wall_forces,
    write_bonds_vtu,
    write_particles_vtu,
)
from dem.pictures import plot_cracks, plot_force_chains
from dem.specimen import Specimen


@pytest.fixture(scope="module")
def specimens():
    cfg = DemConfig(r_min_m=0.7e-3, max_strain=0.05)
    spec, _ = make_specimen(cfg)
    genesis = copy.deepcopy(spec)
    compress(spec, start_loading(spec))
    return genesis, spec


@pytest.fixture(scope="module")
def genesis(specimens):
    return specimens[0]


@pytest.fixture(scope="module")
def failed(specimens):
    return specimens[1]


def two_disks(r=1e-3, overlap=2e-5, thickness=0.5):
    """Two equal disks on the x axis, i = 0 at the origin, j = 1 to its right, one pair."""
    cfg = DemConfig(thickness_m=thickness)
    spec = Specimen(pos=np.array([[0.0, 0.0], [2 * r - overlap, 0.0]]), radius=np.array([r, r]), config=cfg)
    spec.n_pairs = 1
    spec.pi[0], spec.pj[0] = 0, 1
    return spec


# ------------------------------------------------------------------ particle stress


def test_two_disks_pressed_together_have_the_known_compressive_stress():
    """Contact at x_c = x_i + l n, l = r - overlap / 2; the force on i is -F n (F > 0 compression), so
    sigma_xx(i) = (1 / V) l (-F) = -F l / (pi r^2 t); the same for j (branch -l n, force +F n).
    A shear force S on j along t = (0, 1): i gets -S along y at branch +l x, so sigma_xy = -S l / V."""
    r, overlap, t, F, S = 1e-3, 2e-5, 0.5, 1200.0, 300.0
    spec = two_disks(r, overlap, t)
    spec.normal[0], spec.shear[0] = F, S
    sigma = particle_stress(spec)
    V = math.pi * r**2 * t
    arm = r - overlap / 2
    for p in (0, 1):
        assert sigma[p, 0, 0] == pytest.approx(-F * arm / V, rel=1e-12)
        assert sigma[p, 0, 0] < 0  # compression negative
        assert sigma[p, 0, 1] == pytest.approx(-S * arm / V, rel=1e-12)
        assert sigma[p, 1, 0] == 0.0 and sigma[p, 1, 1] == 0.0
    # a bond in tension gives positive stress of the same size
    spec.normal[0], spec.shear[0] = -F, 0.0
    assert particle_stress(spec)[:, 0, 0] == pytest.approx([F * arm / V] * 2, rel=1e-12)
    sym = particle_stress(spec, symmetric=True)
    assert np.allclose(sym, np.transpose(sym, (0, 2, 1)))


def test_disk_between_platens_has_the_diametral_average_stress():
    """A disk squeezed by the two platens with force P at distance g from its centre:
    sigma_yy = -2 g P / (pi r^2 t). A stale force on an inactive side wall must not count."""
    r, g, t, P = 1e-3, 0.99e-3, 1.0, 5e3
    spec = Specimen(pos=np.array([[0.01, 0.02]]), radius=np.array([r]), config=DemConfig(thickness_m=t))
    spec.wall_pos[:] = (0.02 - g, 0.02 + g, 0.0, 0.04)
    spec.wall_active[:] = (True, True, False, False)
    spec.wall_normal_force[0] = (P, P, 7e3, 0.0)  # LEFT is inactive: a leftover from genesis
    sigma = particle_stress(spec)
    assert sigma[0, 1, 1] == pytest.approx(-2 * g * P / (math.pi * r**2 * t), rel=1e-12)
    assert sigma[0, 0, 0] == 0.0


def test_reconstructed_forces_match_the_kernel(failed):
    """One step of the real kernels with the particles and platens held still: the contact forces
    rebuilt from the stored state sum to the kernel's net force and moment on every particle, and
    sum_i V_i sigma_i + sum_i x_i (x) F_i equals the wall term sum_c x_c (x) f_c exactly."""
    spec = copy.deepcopy(failed)
    spec.fixed[:] = True
    spec.wall_vel[:] = 0.0
    spec.run(1, 1)
    p, w = pair_forces(spec), wall_forces(spec)
    net = np.zeros((spec.n, 2))
    np.add.at(net, p["j"], p["force_on_j_N"])
    np.add.at(net, p["i"], -p["force_on_j_N"])
    np.add.at(net, w["particle"], w["force_on_particle_N"])
    scale = np.abs(p["normal_N"]).max()
    assert np.abs(net - spec.force).max() < 1e-9 * scale
    sigma = particle_stress(spec)
    V = particle_volume(spec)
    moment = V * (sigma[:, 0, 1] - sigma[:, 1, 0])  # b x f summed: the contact-force moment
    assert np.abs(moment - spec.moment).max() < 1e-9 * scale * spec.radius.max()
    total = (V[:, None, None] * sigma).sum(axis=0)
    residual = (spec.pos[:, :, None] * spec.force[:, None, :]).sum(axis=0)
    wall = (w["point"][:, :, None] * w["force_on_particle_N"][:, None, :]).sum(axis=0)
    assert np.abs(total + residual - wall).max() < 1e-9 * abs(wall[1, 1])


def test_relaxed_specimen_averages_to_the_platen_stress(genesis):
    """In equilibrium the particle stresses add up to the boundary term sum_c x_c (x) f_c over the wall
    contacts (internal contacts cancel: both disks share the contact point); for the platens
    sum V_i sigma_yy,i = -F H, i.e. the mean over the W x H box is -F / (W t). After genesis the
    unbalanced ratio is below 1e-3 and the left-over sum_i x_i (x) F_i is ~0.12 % of F H here (the mean stress
    0.08 % off): 5-11 times the ratio the relaxation reached (1.3e-4). It only guarantees its unbalanced_ratio,
    so both are compared within solved(unbalanced_ratio) = 10 %."""
    spec = genesis
    assert spec.unbalanced_ratio() < 1e-3
    sigma = particle_stress(spec)
    V = particle_volume(spec)
    total = (V[:, None, None] * sigma).sum(axis=0)
    w = wall_forces(spec)
    wall = (w["point"][:, :, None] * w["force_on_particle_N"][:, None, :]).sum(axis=0)
    relaxed = solved(spec.config.unbalanced_ratio)
    assert np.abs(total - wall).max() < relaxed * abs(wall[1, 1])
    c = spec.config
    H = spec.wall_pos[K.TOP] - spec.wall_pos[K.BOTTOM]
    F = w["force_on_particle_N"][w["wall"] == K.BOTTOM, 1].sum()
    assert F > 0
    mean_yy = total[1, 1] / (c.width_m * H * c.thickness_m)
    assert mean_yy == pytest.approx(-F / (c.width_m * c.thickness_m), rel=relaxed)
    assert abs(total[0, 0]) < 0.01 * abs(total[1, 1])  # free side faces: no lateral load


# ------------------------------------------------------------------ VTU


def test_particles_vtu_reads_back_with_all_fields(failed, tmp_path):
    path = tmp_path / "particles.vtu"
    write_particles_vtu(failed, path)
    mesh = meshio.read(path)
    n = failed.n
    assert np.allclose(mesh.points[:, :2], failed.pos) and np.all(mesh.points[:, 2] == 0)
    assert mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == n
    shapes = {"radius_m": (n,), "velocity_m_s": (n, 3), "angular_velocity_rad_s": (n,), "stress_Pa": (n, 9),
              "sigma_yy_Pa": (n,), "n_bonds": (n,)}
    for name, shape in shapes.items():
        assert mesh.point_data[name].shape == shape, name
    sigma = particle_stress(failed)
    stress = mesh.point_data["stress_Pa"].reshape(n, 3, 3)
    assert np.allclose(stress[:, :2, :2], sigma) and np.all(stress[:, 2, :] == 0) and np.all(stress[:, :, 2] == 0)
    assert np.allclose(mesh.point_data["sigma_yy_Pa"], sigma[:, 1, 1])
    assert np.allclose(mesh.point_data["radius_m"], failed.radius)
    assert np.allclose(mesh.point_data["velocity_m_s"][:, :2], failed.vel)
    assert mesh.point_data["n_bonds"].sum() == 2 * failed.n_bonds
    assert [f.name for f in tmp_path.iterdir()] == ["particles.vtu"]  # no temporary left behind


def test_bonds_vtu_has_one_line_per_contact(failed, tmp_path):
    path = tmp_path / "bonds.vtu"
    write_bonds_vtu(failed, path)
    mesh = meshio.read(path)
    contacts = failed.contacts()
    assert mesh.cells[0].type == "line" and len(mesh.cells[0].data) == len(contacts)
    assert np.array_equal(mesh.cells[0].data[:, 0], failed.pi[contacts])
    assert mesh.cell_data["bonded"][0].sum() == failed.n_bonds
    assert np.allclose(mesh.cell_data["normal_force_N"][0], failed.normal[contacts])


# ------------------------------------------------------------------ pictures


def colour_masks(img):
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return {
        "red": (r > 170) & (g < 100) & (b < 100),
        "blue": (b > 160) & (r < 100) & (g < 140),
        "black": (r < 60) & (g < 60) & (b < 60),
    }


def inside(mask, box, inset=4):
    """The mask cut to the plot area, ``inset`` px in from the frame."""
    r0, r1, c0, c1 = box
    return mask[r0 + inset:r1 - inset, c0 + inset:c1 - inset]


def extent(mask):
    rows, cols = np.nonzero(mask)
    return rows.max() - rows.min() + 1, cols.max() - cols.min() + 1, cols.mean()


def test_crack_picture_of_the_failed_specimen(failed, tmp_path):
    assert failed.broken[0] > 0 and failed.broken[1] > 0  # the fixture fails in both modes
    out = plot_cracks(failed, tmp_path / "cracks.png", title="failed")
    assert out["tensile"] == failed.broken[0] and out["shear"] == failed.broken[1]
    img = read_rgb(out["path"])
    assert 850 <= img.shape[1] <= 1000 and 850 <= img.shape[0] <= 1100
    masks = colour_masks(img)
    assert inside(masks["red"], out["axes_px"]).sum() > 20 * out["tensile"]  # segments, not just the legend
    assert inside(masks["blue"], out["axes_px"]).sum() > 20 * out["shear"]
    grey = (np.abs(img - 219).max(axis=2) < 6)  # the disks' light grey
    assert inside(grey, out["axes_px"]).mean() > 0.3


def test_crack_segments_lie_along_the_crack_face(failed, tmp_path):
    """One tensile break of a horizontal bond (normal angle 0) on the right: a vertical red segment;
    one shear break of a vertical bond (angle pi / 2) on the left: a horizontal blue segment."""
    spec = copy.copy(failed)
    W, H = spec.config.width_m, spec.config.height_m
    spec.cracks = np.array([[0, 0.75 * W, 0.5 * H, K.TENSILE, 0.0], [0, 0.25 * W, 0.5 * H, K.SHEAR, np.pi / 2]])
    spec.n_cracks = 2
    out = plot_cracks(spec, tmp_path / "two.png")
    assert (out["tensile"], out["shear"]) == (1, 1)
    masks = colour_masks(read_rgb(out["path"]))
    red_h, red_w, red_x = extent(inside(masks["red"], out["axes_px"]))
    blue_h, blue_w, blue_x = extent(inside(masks["blue"], out["axes_px"]))
    assert red_h > 4 * red_w and blue_w > 4 * blue_h
    assert red_x > blue_x
    # length: the mean diameter
    x0, x1, y0, y1 = out["view_m"]
    px_per_m = (out["axes_px"][3] - out["axes_px"][2]) / (x1 - x0)
    assert (out["axes_px"][1] - out["axes_px"][0]) / (y1 - y0) == pytest.approx(px_per_m, rel=0.02)  # equal aspect
    assert 0.5 < red_h / (2 * spec.radius.mean() * px_per_m) < 2.0
    spec.n_cracks = 0
    empty = plot_cracks(spec, tmp_path / "none.png")
    masks = colour_masks(read_rgb(empty["path"]))
    assert inside(masks["red"], empty["axes_px"]).sum() == 0 and inside(masks["blue"], empty["axes_px"]).sum() == 0


def test_force_chain_picture_of_the_failed_specimen(failed, tmp_path):
    out = plot_force_chains(failed, tmp_path / "forces.png")
    c = failed.contacts()
    f = failed.normal[c]
    assert out["n_compression"] == (f > 0).sum() and out["n_tension"] == (f < 0).sum()
    assert out["compression_max_N"] == pytest.approx(f.max()) and out["tension_max_N"] == pytest.approx(-f.min())
    masks = colour_masks(read_rgb(out["path"]))
    assert inside(masks["black"], out["axes_px"]).sum() > 2000
    assert inside(masks["red"], out["axes_px"]).sum() > 20


def test_force_lines_are_coloured_and_sized_by_force(failed, tmp_path):
    """All forces zero but one compressive contact (F) and one tensile (F / 2): nothing else is drawn,
    the compressive line is black and 3 px wide, the tensile one red and half as wide."""
    spec = copy.copy(failed)
    spec.normal = np.zeros_like(failed.normal)
    out = plot_force_chains(spec, tmp_path / "zero.png")
    assert out["n_compression"] == out["n_tension"] == 0
    masks = colour_masks(read_rgb(out["path"]))
    assert inside(masks["black"], out["axes_px"]).sum() == 0 and inside(masks["red"], out["axes_px"]).sum() == 0
    c = failed.contacts()
    mid = 0.5 * (failed.pos[failed.pi[c]] + failed.pos[failed.pj[c]])
    W = failed.config.width_m
    left = c[np.argmin(np.hypot(mid[:, 0] - 0.25 * W, mid[:, 1] - 0.5 * W))]
    right = c[np.argmin(np.hypot(mid[:, 0] - 0.75 * W, mid[:, 1] - 0.5 * W))]
    spec.normal[left], spec.normal[right] = 4e4, -2e4
    out = plot_force_chains(spec, tmp_path / "two.png")
    assert (out["n_compression"], out["n_tension"]) == (1, 1)
    assert out["compression_max_N"] == 4e4 and out["tension_max_N"] == 2e4
    img = read_rgb(out["path"])
    r0, r1, c0, c1 = out["axes_px"]
    plot = img[r0 + 4:r1 - 4, c0 + 4:c1 - 4]
    masks = colour_masks(plot)
    assert masks["black"].sum() > 0 and masks["red"].sum() > 0
    assert extent(masks["black"])[2] < extent(masks["red"])[2]  # compression on the left
    px_per_m = (c1 - c0) / (out["view_m"][1] - out["view_m"][0])

    def width_px(mask, pair):
        """Ink (darkening below the local background, 1 = full) per pixel of line length."""
        length = np.linalg.norm(failed.pos[failed.pj[pair]] - failed.pos[failed.pi[pair]]) * px_per_m
        rows, cols = np.nonzero(mask)
        box = plot[max(rows.min() - 6, 0):rows.max() + 7, max(cols.min() - 6, 0):cols.max() + 7]
        ink = (np.median(box[..., 1]) - box[..., 1]).clip(0) / np.median(box[..., 1])
        return ink.sum() / length

    w_black, w_red = width_px(masks["black"], left), width_px(masks["red"], right)
    assert 2.0 < w_black < 4.2
    assert 0.35 < w_red / w_black < 0.7


def test_force_chain_window_zooms_to_a_local_area(failed, tmp_path):
    window = (0.019, 0.031, 0.019, 0.031)
    out = plot_force_chains(failed, tmp_path / "zoom.png", window=window)
    c = failed.contacts()
    mid = 0.5 * (failed.pos[failed.pi[c]] + failed.pos[failed.pj[c]])
    sel = (mid[:, 0] >= window[0]) & (mid[:, 0] <= window[1]) & (mid[:, 1] >= window[2]) & (mid[:, 1] <= window[3])
    f = failed.normal[c][sel]
    assert out["view_m"] == list(window)
    assert 0 < out["n_compression"] == (f > 0).sum()
    assert out["n_tension"] == (f < 0).sum()
    full = plot_force_chains(failed, tmp_path / "full.png")
    assert out["n_compression"] < full["n_compression"]
    with pytest.raises(ValueError, match="window"):
        plot_force_chains(failed, tmp_path / "bad.png", window=(0.03, 0.02, 0.0, 0.01))
