"""The paper's "dimension simplification", made visible: the DEM's stresses before the first crack beside a
2-D plane-stress and a plane-strain FEM of the same square and platens, compared as shapes of sigma_yy on a grid
of cells, with the DEM's own cell-to-cell scatter as the noise floor (docs/studies.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from atomicfiles import atomic_path, write_json
from dem import kernels as K
from dem.particles_vtk import cell_stress
from dem.specimen import Specimen
from fem.plane import solve_plane
from plotting import pyplot

plt = pyplot()

PLATEN_OF_DEM = {"bonded": "fixed", "frictionless": "frictionless", "frictional": "fixed"}
"""The plane model's platen for each DEM platen condition (a frictional DEM platen is closest to fixed
here: the plane model has no Coulomb contact; said in the output)."""


def fem_cells(side_m: float, cells: int, E: float, nu: float, mode: str, platen: str, grid: int) -> np.ndarray:
    """(grid, grid) mean-normalised sigma_yy of the plane model at the cell centres.

    Parameters
    ----------
    side_m : float
        Side of the square (m).
    cells : int
        FEM elements per side.
    E : float
        Young's modulus (Pa); the normalised field does not depend on it.
    nu : float
        Poisson's ratio (1).
    mode : str
        ``stress`` or ``strain`` (plane).
    platen : str
        ``fixed`` or ``frictionless``.
    grid : int
        Cells per side of the comparison grid.

    Returns
    -------
    ndarray (grid, grid)
        sigma_yy / its mean (1), rows y, columns x.
    """
    r = solve_plane(side_m, cells, E, nu, mode, platen)
    axis = np.linspace(0.0, side_m, cells + 1)
    order = np.lexsort((r.points_m[1], r.points_m[0]))  # x-major, as the lattice [i, j]
    lattice = r.stress_Pa[1, 1][order].reshape(cells + 1, cells + 1)
    centres = (np.arange(grid) + 0.5) / grid * side_m
    X, Y = np.meshgrid(centres, centres)  # rows: y, columns: x
    values = RegularGridInterpolator((axis, axis), lattice)(np.column_stack([X.ravel(), Y.ravel()]))
    values = values.reshape(grid, grid)
    return values / values.mean()


def compare_dimensions(dem_folder: Path, out: Path, grid: int = 6, fem_cells_per_grid: int = 6,
                       nu: float = 0.2) -> dict:
    """Compare the DEM's cell stresses before its first crack with the plane-stress and plane-strain models.

    Writes ``dimension.json`` and ``dimension.png`` into ``out``.

    Parameters
    ----------
    dem_folder : Path
        The DEM run's folder (``before_first_crack.npz``).
    out : Path
        The output folder.
    grid : int
        Cells per side of the comparison grid.
    fem_cells_per_grid : int
        FEM elements per grid cell and side.
    nu : float
        Poisson's ratio of the plane models (1).

    Returns
    -------
    dict
        ``dem_mean_sigma_yy_Pa`` (Pa), ``dem_cell_scatter_cv`` (1), ``misfit_rms`` per plane model (1, of the
        mean-normalised fields), the platens and ``note``.

    Raises
    ------
    FileNotFoundError
        The DEM folder holds no state before the first crack.
    """
    dem_folder, out = Path(dem_folder), Path(out)
    state_file = dem_folder / "before_first_crack.npz"
    if not state_file.exists():
        raise FileNotFoundError(f"{state_file}: no DEM state before the first crack (run `cubestudy dem` first)")
    spec = Specimen.load(state_file)
    x0 = float((spec.pos[:, 0] - spec.radius).min())
    x1 = float((spec.pos[:, 0] + spec.radius).max())
    box = (x0, x1, float(spec.wall_pos[K.BOTTOM]), float(spec.wall_pos[K.TOP]))
    dem_yy = cell_stress(spec, box, grid, grid)[:, :, 1, 1]
    dem_norm = dem_yy / dem_yy.mean()
    platen = PLATEN_OF_DEM[spec.config.platen]
    side = box[3] - box[2]
    models = {mode: fem_cells(side, grid * fem_cells_per_grid, 1e9, nu, mode, platen, grid)
              for mode in ("stress", "strain")}
    result = {
        "dem_state": str(state_file),
        "grid_cells": grid,
        "platen_dem": spec.config.platen,
        "platen_fem": platen,
        "nu_fem": nu,
        "dem_mean_sigma_yy_Pa": float(dem_yy.mean()),
        "dem_cell_scatter_cv": float(dem_norm.std()),
        "misfit_rms": {f"plane_{mode}": float(np.sqrt(np.mean((field - dem_norm) ** 2))) for mode, field in models.items()},
        "note": "fields normalised by their means; the DEM scatter is the noise floor of the misfit"
                + ("; the DEM's frictional platen is modelled as fixed" if spec.config.platen == "frictional" else ""),
    }
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "dimension.json", result)
    _plot(out / "dimension.png", dem_norm, models, result)
    return result


def _plot(path: Path, dem: np.ndarray, models: dict, result: dict) -> None:
    fields = [("DEM before the first crack", dem)] + [(f"FEM plane {m}", f) for m, f in models.items()]
    lo = min(f.min() for _, f in fields)
    hi = max(f.max() for _, f in fields)
    fig, axes = plt.subplots(1, 3, figsize=(12, 4), constrained_layout=True)
    for ax, (title, field) in zip(axes, fields):
        im = ax.imshow(field, origin="lower", vmin=lo, vmax=hi, cmap="viridis", extent=(0, 1, 0, 1))
        misfit = result["misfit_rms"].get(title.replace("FEM plane ", "plane_"))
        ax.set_title(title + (f"\nRMS misfit {misfit:.3f}" if misfit is not None else
                              f"\ncell scatter {result['dem_cell_scatter_cv']:.3f}"), fontsize=10)
        ax.set_xlabel("x / W")
        ax.set_ylabel("y / H")
    fig.colorbar(im, ax=axes, label="sigma_yy / mean sigma_yy (1)")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
