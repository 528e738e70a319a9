"""The picture of one condition of the 3-D FEM-beside-DEM study: FEM and DEM sigma_zz on the layers of cells
from the outer face (y = 0) to the centre, on one colour scale, and the FEM failure index on the same layers
with the DEM's early cracks (``compare.studies.fem_dem3d``; ``docs/studies.md``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from atomicfiles import atomic_path
from fem.slice_layout import CONTINUOUS_CMAP, PLATEN_COLOUR, colour_limits
from plotting import pyplot

plt = pyplot()

STRESS_LABEL = "-sigma_zz, compression positive (MPa)"
INDEX_LABEL = "FEM failure index (1)"


def layers(grid: int) -> list[int]:
    """The layers of cells along y shown, outer face (0) to the centre (``(grid - 1) // 2``)."""
    return list(range((grid - 1) // 2 + 1))


def layer_title(j: int, grid: int, side_mm: float) -> str:
    """'y = a-b mm', marked (outer) and (centre)."""
    h = side_mm / grid
    text = f"y = {j * h:.0f}-{(j + 1) * h:.0f} mm"
    if j == 0:
        text += " (outer)"
    if j == (grid - 1) // 2:
        text += " (centre)" if grid % 2 else " (inner)"
    return text


def draw_platens(ax, side_mm: float) -> None:
    """Grey bars below and above the panel: the platens."""
    for y0 in (-0.06 * side_mm, side_mm):
        ax.add_patch(plt.Rectangle((-0.03 * side_mm, y0), 1.06 * side_mm, 0.06 * side_mm, color=PLATEN_COLOUR,
                                   clip_on=False))


def plot_condition(path: Path, arrays: dict, record: dict, side_m: float, title: str) -> dict:
    """Draw the condition's PNG: rows FEM sigma_zz, DEM sigma_zz (one scale, MPa), FEM failure index with the
    early cracks of each layer (its own scale, 1).

    Parameters
    ----------
    path : Path
        The PNG file.
    arrays : dict
        ``fem_sigma_zz_Pa``, ``dem_sigma_zz_Pa`` (grid^3, [x, y, z]), ``failure_index`` (cells^3), ``hot`` and
        ``early_cracks`` (fractions of the box) from ``compare_condition``.
    record : dict
        The condition's record (the numbers in the titles).
    side_m : float
        The cube's side (m).
    title : str
        The picture's title.

    Returns
    -------
    dict
        The path, the colour range of the stress (MPa) and the layers drawn.
    """
    fem, dem = -arrays["fem_sigma_zz_Pa"] * 1e-6, -arrays["dem_sigma_zz_Pa"] * 1e-6
    grid = fem.shape[0]
    shown = layers(grid)
    lo, hi = colour_limits(np.concatenate([fem[:, shown].ravel(), dem[:, shown].ravel()]))
    index = arrays["failure_index"]
    cells = index.shape[0]
    ilo, ihi = colour_limits(index)
    side_mm = side_m * 1e3
    extent = (0.0, side_mm, 0.0, side_mm)
    fig, axes = plt.subplots(3, len(shown), figsize=(3.1 * len(shown) + 1.6, 9.6), squeeze=False,
                             constrained_layout=True)
    field = record["field"]
    rows = [(f"FEM ({record['platen_fem']}" + (f", mu = {record['mu_fem']:.3g}" if record["mu_fem"] else "") + ")",
             fem), (f"DEM ({record['platen_dem']}), before the first crack", dem)]
    for r, (name, values) in enumerate(rows):
        for c, j in enumerate(shown):
            ax = axes[r, c]
            im = ax.imshow(values[:, j, :].T, origin="lower", extent=extent, vmin=lo, vmax=hi, cmap=CONTINUOUS_CMAP)
            ax.set_title(f"{name}\n{layer_title(j, grid, side_mm)}", fontsize=8)
            draw_platens(ax, side_mm)
    fig.colorbar(im, ax=axes[:2, :].ravel().tolist(), label=STRESS_LABEL, shrink=0.8)
    cracks = arrays["early_cracks"]
    for c, j in enumerate(shown):
        ax = axes[2, c]
        lo_y, hi_y = j / grid, (j + 1) / grid
        k0, k1 = int(np.floor(lo_y * cells)), max(int(np.ceil(hi_y * cells)), int(np.floor(lo_y * cells)) + 1)
        im2 = ax.imshow(index[:, k0:k1, :].mean(axis=1).T, origin="lower", extent=extent, vmin=ilo, vmax=ihi,
                        cmap="inferno")
        near = ((cracks[:, 1] >= lo_y) & (cracks[:, 1] < hi_y)) | ((cracks[:, 1] > 1 - hi_y) & (cracks[:, 1] <= 1 - lo_y))
        hot = arrays["hot"]
        if hot is not None and hot[:, k0:k1, :].any():
            centres = (np.arange(cells) + 0.5) / cells * side_mm
            ax.contour(centres, centres, hot[:, k0:k1, :].mean(axis=1).T, levels=[0.5], colors="white",
                       linewidths=1.0)
        ax.plot(cracks[near, 0] * side_mm, cracks[near, 2] * side_mm, "o", ms=2.5, mfc="none", mec="cyan")
        ax.set_title(f"FEM failure index, DEM early cracks\n{layer_title(j, grid, side_mm)} and its mirror",
                     fontsize=8)
        draw_platens(ax, side_mm)
    fig.colorbar(im2, ax=axes[2, :].ravel().tolist(), label=INDEX_LABEL, shrink=0.8)
    for ax in axes.ravel():
        ax.set_xlabel("x (mm)", fontsize=8)
        ax.set_ylabel("z (mm)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlim(-0.05 * side_mm, 1.05 * side_mm)
        ax.set_ylim(-0.08 * side_mm, 1.08 * side_mm)
    hs = record["hot_spots"]
    share = hs.get("early_cracks_in_hot_spots")
    fig.suptitle(f"{title}\nshape difference {field['shape_difference']:.3f} (noise floor "
                 f"{field['noise_floor']:.3f}); symmetrised {field['shape_difference_symmetrised']:.3f} "
                 f"({field['noise_floor_symmetrised']:.3f}); early cracks in the hottest 10 %: "
                 + ("no hot spots" if hs.get("hot_spots", 0) is None else
                    f"{100 * share:.0f} %" if share is not None else "none")
                 + "\nbottom row: white line, the FEM's hottest 10 % of the volume; cyan, the DEM's bonds broken "
                   "before the peak", fontsize=9)
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return {"path": str(path), "clim_MPa": [lo, hi], "layers_y": shown}
