"""The FEM failure-index hot spots beside the DEM's first cracks (paper sections 4.1 and 5).

The plane FEM of the DEM's square gives the Mohr-Coulomb / Rankine index at every node, the DEM the bonds broken
before the peak; the share of those cracks in the hottest 10 % of the area, and the regions (``dem.regions``)
where each side puts its damage (docs/studies.md).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from atomicfiles import atomic_path, write_json
from compare.paper import paper_value
from compare.studies.dimension import PLATEN_OF_DEM
from dem.compression import load_loading
from dem.params import DemConfig
from dem.regions import AREA_FRACTION, REGIONS, classify
from fem.failure import failure_index, principal_stresses
from fem.params import FailureCriterion
from fem.plane import solve_plane
from plotting import pyplot

plt = pyplot()

HOT_SHARE = 0.10
"""The hot spots: the nodes whose failure index is in the top 10 %."""


def plane_failure_index(cells: int, platen: str, mode: str = "stress", criterion: FailureCriterion | None = None):
    """(cells+1, cells+1) failure index on the unit-normalised square, indexed [i (x), j (y)].

    The plane model: side 1 m, the paper's lab E, nu = 0.2, nominal strain 1e-3.

    Parameters
    ----------
    cells : int
        Elements per side.
    platen : str
        ``fixed`` or ``frictionless``.
    mode : str
        ``stress`` or ``strain`` (plane).
    criterion : FailureCriterion or None
        Cohesion and tensile strength (Pa), friction angle (deg); None for the defaults.

    Returns
    -------
    ndarray (cells + 1, cells + 1)
        The failure index at the nodes (1).
    """
    r = solve_plane(1.0, cells, paper_value("lab_E"), 0.2, mode, platen, strain=1e-3)
    index, _ = failure_index(principal_stresses(r.stress_Pa), criterion or FailureCriterion())
    order = np.lexsort((r.points_m[1], r.points_m[0]))
    return index[order].reshape(cells + 1, cells + 1)


def early_cracks(dem_folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """Normalised positions (xi, eta) of the bonds that broke before the peak stress of a DEM run: in the steps
    before the curve's peak row (a row of step R is recorded after R steps, so it holds the bonds broken in steps
    0 to R - 1).

    Parameters
    ----------
    dem_folder : Path
        The DEM run's folder (``curve.csv``, ``cracks.csv``, ``checkpoint.npz``).

    Returns
    -------
    xi, eta : ndarray
        Positions across and along the load, over the loading box's width and the current height between the
        platens, clipped to [0, 1] (1).
    """
    dem_folder = Path(dem_folder)
    curve = np.loadtxt(dem_folder / "curve.csv", delimiter=",", skiprows=1, ndmin=2)
    peak_step = curve[int(np.argmax(curve[:, 4])), 0]
    rows = [line.split(",") for line in (dem_folder / "cracks.csv").read_text().splitlines()[1:]]
    steps = np.array([float(r[0]) for r in rows])
    xy = np.array([[float(r[1]), float(r[2])] for r in rows]).reshape(-1, 2)
    before = steps < peak_step
    x0, x1, y0, y1 = load_loading(dem_folder / "checkpoint.npz").box_m
    closed = np.interp(steps[before], curve[:, 0], curve[:, 2])  # the platens' travel at each crack
    xi = (xy[before, 0] - x0) / (x1 - x0)
    eta = (xy[before, 1] - (y0 + closed / 2)) / ((y1 - y0) - closed)
    return np.clip(xi, 0, 1), np.clip(eta, 0, 1)


def compare_hotspots(dem_folder: Path, out: Path, cells: int = 40) -> dict:
    """Where the FEM index is hot and where the DEM cracked first; writes hotspots.json and hotspots.png.

    Parameters
    ----------
    dem_folder : Path
        The DEM run's folder.
    out : Path
        The output folder.
    cells : int
        Elements per side of the plane FEM.

    Returns
    -------
    dict
        ``early_cracks`` (count), ``early_cracks_in_hot_spots`` and ``index_at_cracks_over_mean`` (1; None without
        early cracks), the shares of hot spots and cracks by region (1) and the platens.
    """
    config = DemConfig(**tomllib.loads((Path(dem_folder) / "config.toml").read_text()))
    platen = PLATEN_OF_DEM[config.platen]
    index = plane_failure_index(cells, platen)
    axis = np.linspace(0.0, 1.0, cells + 1)
    hot_level = float(np.quantile(index, 1 - HOT_SHARE))
    xi, eta = early_cracks(dem_folder)
    at_cracks = RegularGridInterpolator((axis, axis), index)(np.column_stack([xi, eta])) if len(xi) else np.zeros(0)
    X, Y = np.meshgrid(axis, axis, indexing="ij")
    hot = index >= hot_level
    fem_regions = classify(X[hot], Y[hot])
    crack_regions = classify(xi, eta)
    result = {
        "platen_dem": config.platen,
        "platen_fem": platen,
        "early_cracks": int(len(xi)),
        "hot_share_of_area": HOT_SHARE,
        "early_cracks_in_hot_spots": float((at_cracks >= hot_level).mean()) if len(xi) else None,
        "index_at_cracks_over_mean": float(at_cracks.mean() / index.mean()) if len(xi) else None,
        "fem_hot_spots_by_region": {r: float((fem_regions == r).mean()) for r in REGIONS},
        "early_cracks_by_region": {r: float((crack_regions == r).mean()) if len(xi) else None for r in REGIONS},
        "region_area_share": AREA_FRACTION,
        "note": "2-D plane-stress FEM of the DEM square; early cracks are those before the peak stress",
    }
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / "hotspots.json", result)
    _plot(Path(out) / "hotspots.png", index, hot_level, xi, eta, result)
    return result


def _plot(path: Path, index, hot_level, xi, eta, result) -> None:
    fig, ax = plt.subplots(figsize=(6.2, 5.4), constrained_layout=True)
    im = ax.imshow(index.T, origin="lower", extent=(0, 1, 0, 1), cmap="inferno")
    ax.contour(np.linspace(0, 1, index.shape[0]), np.linspace(0, 1, index.shape[1]), index.T, levels=[hot_level],
               colors="cyan", linewidths=1.2)
    ax.plot(xi, eta, "o", ms=3, mfc="none", mec="lime", label=f"DEM bonds broken before the peak ({len(xi)})")
    share = result["early_cracks_in_hot_spots"]
    ax.set_title("FEM failure index (plane stress, platens " + result["platen_fem"] + ")\ncyan: hottest 10 % of the area"
                 + (f"; {100 * share:.0f} % of the early cracks inside" if share is not None else ""), fontsize=9)
    ax.set_xlabel("x / W")
    ax.set_ylabel("y / H")
    ax.legend(loc="lower center", fontsize=8, bbox_to_anchor=(0.5, -0.25))
    fig.colorbar(im, ax=ax, label="failure index max(Mohr-Coulomb, Rankine) (1)")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
