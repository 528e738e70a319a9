"""Force chains of the 3-D cube in a mid slice: the sphere-sphere normal forces of the contacts whose contact
point lies in a slab around the mid-plane y = y_mid, drawn in the x-z plane as lines between the two centres,
width and colour by the force's magnitude, compression and tension in two colour maps with their colour bars
(N). Drawn with matplotlib (a 2-D picture, as the 2-D model's force chains, ``dem.pictures``). What it shows is in
``docs/dem3d.md``, "Pictures".
"""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.colors import Normalize

from plotting import pyplot
from plotting.png import write_png

COMPRESSION_CMAP = "Blues"
TENSION_CMAP = "Reds"
CMAP_FLOOR = 0.35
"""The colour maps are used from this fraction up, so that the weakest lines stay visible on white."""
MAX_LINE_PX = 4.0
"""Line width (px) of the largest force drawn; the others in proportion to their magnitude."""
SPHERE_COLOUR = "0.93"
PLATEN_COLOUR = "0.45"
FIGSIZE_IN, DPI = (7.2, 8.0), 130
MM = 1e3


def mid_slab(points: np.ndarray, box: np.ndarray, thickness_m: float) -> np.ndarray:
    """The contacts whose contact point lies within ``thickness_m`` / 2 of the box's mid-plane in y (bool)."""
    middle = 0.5 * (box[1, 0] + box[1, 1])
    return np.abs(points[:, 1] - middle) <= 0.5 * thickness_m


def render_force_chains(pos: np.ndarray, radius: np.ndarray, i: np.ndarray, j: np.ndarray, normal_N: np.ndarray,
                        points: np.ndarray, box: np.ndarray, platens_m: tuple[float, float], thickness_m: float,
                        path, *, title: str = "", max_width_px: float = MAX_LINE_PX) -> dict:
    """Draw the normal contact forces in the mid slab as lines in the x-z plane into a PNG.

    Parameters
    ----------
    pos : ndarray, shape (n, 3)
        Centres (m).
    radius : ndarray, shape (n,)
        Radii (m).
    i, j : ndarray of int
        The pairs' spheres.
    normal_N : ndarray
        Their normal forces (N, compression positive; zero for a pair not in contact, which is not drawn).
    points : ndarray, shape (k, 3)
        Their contact points (m).
    box : ndarray, shape (3, 2)
        The cube (m), for the mid-plane and the view.
    platens_m : tuple of float
        The bottom and top platens' planes (m).
    thickness_m : float
        The slab's thickness (m).
    path : Path
        The PNG.
    title : str
        The picture's title.
    max_width_px : float
        Line width (px) of the largest force.

    Returns
    -------
    dict
        path; slab_y_m (its bounds, m); n_compression, n_tension (lines drawn); compression_max_N,
        tension_max_N (largest magnitudes drawn, 0 if none); renderer (matplotlib) and software.
    """
    plt = pyplot()
    force = np.asarray(normal_N, dtype=float)
    inside = mid_slab(points, box, thickness_m)
    comp, tens = inside & (force > 0.0), inside & (force < 0.0)
    comp_max = float(force[comp].max()) if comp.any() else 0.0
    tens_max = float(-force[tens].min()) if tens.any() else 0.0
    scale = max(comp_max, tens_max)
    middle = 0.5 * (box[1, 0] + box[1, 1])
    fig = plt.figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    try:
        ax = fig.add_subplot()
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("z (mm)")
        ax.set_title(f"{title}\nslab {thickness_m * MM:.2f} mm thick around y = {(middle - box[1, 0]) * MM:.1f} mm; "
                     f"line width proportional to |force|, {max_width_px:g} px = {scale:.3g} N; grey discs: the "
                     "spheres centred in the slab", fontsize=8)
        near = np.abs(pos[:, 1] - middle) <= 0.5 * thickness_m
        d = 2.0 * radius[near] * MM
        ax.add_collection(EllipseCollection(d, d, np.zeros(len(d)), units="xy", offsets=pos[near][:, [0, 2]] * MM,
                                            offset_transform=ax.transData, facecolors=SPHERE_COLOUR,
                                            edgecolors="none", zorder=1))
        width_pt = max_width_px * 72.0 / DPI
        ends = np.stack([pos[i][:, [0, 2]], pos[j][:, [0, 2]]], axis=1) * MM
        bars = []
        for sel, cmap_name, top, name, z in ((comp, COMPRESSION_CMAP, comp_max, "compression", 3),
                                             (tens, TENSION_CMAP, tens_max, "tension", 4)):
            cmap = mpl.colormaps[cmap_name]
            cmap = mpl.colors.ListedColormap(cmap(np.linspace(CMAP_FLOOR, 1.0, 256)), name=f"{cmap_name}_floor")
            norm = Normalize(0.0, top if top > 0 else 1.0)
            if sel.any():
                magnitude = np.abs(force[sel])
                order = np.argsort(magnitude)  # the strongest on top
                ax.add_collection(LineCollection(ends[sel][order], colors=cmap(norm(magnitude[order])),
                                                 linewidths=magnitude[order] / scale * width_pt, capstyle="round",
                                                 zorder=z))
            bars.append((cmap, norm, f"{name}: |normal force| (N), {int(sel.sum())} contacts"))
        x0, x1 = box[0] * MM
        span = x1 - x0
        for z0, z1 in ((platens_m[0] * MM - 0.03 * span, platens_m[0] * MM),
                       (platens_m[1] * MM, platens_m[1] * MM + 0.03 * span)):
            ax.fill_between([x0 - 0.04 * span, x1 + 0.04 * span], z0, z1, color=PLATEN_COLOUR, lw=0, zorder=2)
        ax.set_xlim(x0 - 0.06 * span, x1 + 0.06 * span)
        ax.set_ylim(platens_m[0] * MM - 0.06 * span, platens_m[1] * MM + 0.06 * span)
        for cmap, norm, label in reversed(bars):  # compression nearest the axes
            bar = fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, orientation="horizontal",
                               fraction=0.04, pad=0.02, aspect=40)
            bar.set_label(label, fontsize=8)
            bar.ax.tick_params(labelsize=7)
        fig.canvas.draw()
        image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    finally:
        plt.close(fig)
    software = f"matplotlib {mpl.__version__}"
    write_png(image, path, software)
    return {"path": str(Path(path)),
            "slab_y_m": [float(middle - 0.5 * thickness_m - box[1, 0]), float(middle + 0.5 * thickness_m - box[1, 0])],
            "n_compression": int(comp.sum()), "n_tension": int(tens.sum()), "compression_max_N": comp_max,
            "tension_max_N": tens_max, "renderer": "matplotlib", "software": software}
