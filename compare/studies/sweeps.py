"""The paper's parametric studies (Yu, Tung & Weng 2008, Figs. 12-15) as cached sweeps of DEM runs.

- ``kn``: E against kn with ks scaled proportionally (Fig. 12; paper: linear,
  R2 = 0.9969, dE/dkn = 2.123), beside the truss estimates of Figs. 8-9;
- ``friction``: peak stress against the inter-particle friction angle (Fig. 13);
- ``bond``: peak stress against the bond strength (Fig. 14);
- ``surface``: peak stress over friction angle x bond strength (Fig. 15), with
  the paper's region of interest (35-40 deg, bond ~30) resolved finely, seed
  scatter measured, and a test of the paper's "dent" against a plane fit.

Every study writes ``sweep.csv`` (one row per run), ``fit.json`` and PNG plots
with error bars over seeds. Bond strengths are in N per metre of thickness
(the paper's "kPa/m" read as kN/m: see dem.params.BOND_UNIT_READING).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from atomicfiles import atomic_path, write_csv, write_json
from compare.paper import paper_value
from compare.runs import MODEL_VERSION, Backend, ResultCache, base_config, execute, run_key
from dem.params import DemConfig
from plotting import pyplot

plt = pyplot()

KS_OVER_KN = 2.083e5 / 1e6
PAPER = {
    "kn": {"slope": paper_value("fig12_slope"), "R2": paper_value("fig12_R2"), "truss_quoted": paper_value("truss_slope")},
    "calibration": {"kn_N_m": paper_value("calibrated_kn"), "bond_N": paper_value("calibrated_bond"),
                    "friction_deg": paper_value("dem_friction")},
}
DEFAULT_VALUES = {
    "kn": [5e8, 7.5e8, 1e9, 1.5e9, 2e9],
    "friction": [0.0, 10.0, 20.0, 30.0, 40.0, 50.0],
    "bond": [1e4, 2e4, 3.2e4, 4e4, 5e4],
}
DEFAULT_SURFACE = {
    "friction_deg": [10.0, 20.0, 30.0, 35.0, 37.5, 40.0, 45.0],
    "bond_N": [2e4, 2.5e4, 3e4, 3.5e4, 4e4],
}
REGION_OF_INTEREST = {"friction_deg": (35.0, 40.0), "bond_N": (2.5e4, 3.5e4)}
"""The paper's Fig. 15 'dent': low strength for friction 35-40 deg and bond strength near 30."""

INPUT_COLUMNS = {
    "kn": ["kn_N_m", "ks_N_m", "wall_kn_N_m"],
    "friction": ["friction_deg"],
    "bond": ["bond_normal_N", "bond_shear_N"],
    "surface": ["friction_deg", "bond_normal_N", "bond_shear_N"],
}
RESULT_COLUMNS = ["n_particles", "E_Pa", "peak_stress_Pa", "strain_at_peak", "cracks_tensile", "cracks_shear",
                  "steps", "wall_time_s"]
STUDIES = tuple(INPUT_COLUMNS)


@dataclass
class Sweep:
    """The runs of one study: one configuration per point and seed."""

    study: str
    configs: list[DemConfig]

    @property
    def input_columns(self) -> list[str]:
        """The columns of ``sweep.csv`` that the study varies (``INPUT_COLUMNS``)."""
        return INPUT_COLUMNS[self.study]


def stiffness(kn: float) -> dict:
    """Contact and wall stiffnesses for a given kn (N/m): ks in the paper's ratio, walls as stiff as contacts
    (so that the platen springs in series do not bend the E-kn line).

    Parameters
    ----------
    kn : float
        Normal contact stiffness (N/m per m of thickness).

    Returns
    -------
    dict
        ``kn_N_m``, ``ks_N_m``, ``wall_kn_N_m``, ``wall_ks_N_m`` (N/m per m of thickness).
    """
    return {"kn_N_m": kn, "ks_N_m": kn * KS_OVER_KN, "wall_kn_N_m": kn, "wall_ks_N_m": kn * KS_OVER_KN}


def build_sweep(study: str, size: str, seeds: list[int], values: list[float] | None = None,
                surface: dict | None = None) -> Sweep:
    """Configurations of ``study`` over ``values`` (or the surface grid) and ``seeds``; validated up front.

    Parameters
    ----------
    study : str
        One of ``STUDIES``: ``kn``, ``friction``, ``bond``, ``surface``.
    size : str
        The specimen: ``quick`` or ``paper`` (``compare.runs.SIZES``).
    seeds : list of int
        Packing seeds per point.
    values : list of float or None
        The swept input: kn (N/m per m of thickness), friction angle (deg) or bond strength (N per m of
        thickness); None for ``DEFAULT_VALUES``. Not used by ``surface``.
    surface : dict or None
        ``friction_deg`` (deg) and ``bond_N`` (N per m of thickness) lists of the grid; None for
        ``DEFAULT_SURFACE``.

    Returns
    -------
    Sweep
        One configuration per point and seed.

    Raises
    ------
    ValueError
        An unknown ``study``.
    pydantic.ValidationError
        A value that ``DemConfig`` does not allow.
    """
    if study not in STUDIES:
        raise ValueError(f"study = {study!r} is not one of {', '.join(STUDIES)}")
    points: list[dict] = []
    if study == "surface":
        grid = surface or DEFAULT_SURFACE
        points = [{"friction_deg": f, "bond_normal_N": b, "bond_shear_N": b}
                  for f in grid["friction_deg"] for b in grid["bond_N"]]
    else:
        for v in values or DEFAULT_VALUES[study]:
            if study == "kn":
                points.append(stiffness(v))
            elif study == "friction":
                points.append({"friction_deg": v})
            else:
                points.append({"bond_normal_N": v, "bond_shear_N": v})
    configs = [base_config(size, seed=s, **p) for p in points for s in seeds]
    return Sweep(study, configs)


def run_sweep(sweep: Sweep, out: Path, backend: Backend, progress: Callable[[str], None] = print) -> dict:
    """Run (or fetch from the cache) every run of the sweep; write sweep.csv, fit.json and the plots.

    Parameters
    ----------
    sweep : Sweep
        The runs.
    out : Path
        The study's folder (the cache in ``out/cache``).
    backend : Backend
        Where missing runs execute.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    dict
        The content of ``fit.json``: the study's fit (``fit_kn``, ``fit_friction``, ``fit_bond``, ``fit_surface``),
        the run counts, seeds, backend and specimen (m).
    """
    out = Path(out)
    cache = ResultCache(out / "cache")
    results, computed = execute(sweep.configs, cache, backend, progress)
    rows = [
        [getattr(c, name) for name in sweep.input_columns] + [c.seed] + [r[name] for name in RESULT_COLUMNS]
        + [run_key(c)]
        for c, r in zip(sweep.configs, results)
    ]
    columns = sweep.input_columns + ["seed"] + RESULT_COLUMNS + ["cache_key"]
    write_csv(out / "sweep.csv", columns, rows)
    table = {name: np.array([row[k] for row in rows], dtype=float if name != "cache_key" else object)
             for k, name in enumerate(columns)}
    fit = FITS[sweep.study](table, out)
    fit.update({"study": sweep.study, "runs": len(rows), "computed_now": computed, "model_version": MODEL_VERSION,
                "seeds": sorted({c.seed for c in sweep.configs}), "backend": backend.describe(),
                "specimen": {"width_m": sweep.configs[0].width_m, "r_min_m": sweep.configs[0].r_min_m,
                             "n_particles_mean": float(table["n_particles"].mean())}})
    write_json(out / "fit.json", fit)
    return fit


# ---------------------------------------------------------------------------------------------- fits
def linear_fit(x: np.ndarray, y: np.ndarray) -> dict:
    """Least-squares line y = slope x + intercept with R2 and the standard error of the slope.

    Parameters
    ----------
    x, y : ndarray
        The points (any units).

    Returns
    -------
    dict
        ``slope`` (units of y / x), ``intercept`` (units of y), ``R2`` (1) and ``slope_standard_error`` (None for
        two points).
    """
    A = np.column_stack([x, np.ones_like(x)])
    (slope, intercept), *_ = np.linalg.lstsq(A, y, rcond=None)
    residual = y - (slope * x + intercept)
    ss_res, ss_tot = float((residual**2).sum()), float(((y - y.mean()) ** 2).sum())
    dof = max(len(x) - 2, 1)
    slope_se = math.sqrt(ss_res / dof / float(((x - x.mean()) ** 2).sum())) if len(x) > 2 else None
    return {"slope": float(slope), "intercept": float(intercept), "R2": 1 - ss_res / ss_tot if ss_tot else 1.0,
            "slope_standard_error": slope_se}


def by_value(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct x with the mean and sample standard deviation of y over seeds.

    Parameters
    ----------
    x, y : ndarray
        The runs (any units).

    Returns
    -------
    xs, means, stds : ndarray
        The distinct x, and the mean and standard deviation of y at each (0 for a single run; units of y).
    """
    xs = np.unique(x)
    means = np.array([y[x == v].mean() for v in xs])
    stds = np.array([y[x == v].std(ddof=1) if (x == v).sum() > 1 else 0.0 for v in xs])
    return xs, means, stds


def _errorbar_plot(path, x, y, xlabel, ylabel, title, fit=None, extra=None, xscale=1.0, yscale=1.0):
    xs, means, stds = by_value(x, y)
    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    ax.errorbar(xs * xscale, means * yscale, yerr=stds * yscale, fmt="o", capsize=4, color="black",
                label="mean +- 1 sd over seeds")
    ax.plot(x * xscale, y * yscale, ".", color="0.6", label="single runs")
    if fit is not None:
        line = np.linspace(xs.min(), xs.max(), 50)
        ax.plot(line * xscale, (fit["slope"] * line + fit["intercept"]) * yscale, "-", color="tab:red",
                label=f"fit: R2 = {fit['R2']:.4f}")
    if extra:
        extra(ax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def fit_kn(t: dict, out: Path) -> dict:
    """Fig. 12: E = slope kn + intercept; the slope (per metre of thickness) beside the truss estimates.

    Writes ``E_vs_kn.png``.

    Parameters
    ----------
    t : dict
        ``sweep.csv`` by column (``kn_N_m`` in N/m per m of thickness, ``E_Pa`` in Pa).
    out : Path
        The study's folder.

    Returns
    -------
    dict
        The line (``linear_fit``: slope dE/dkn, 1; intercept, Pa), the truss and lattice slopes (1) and their ratios.
    """
    fit = linear_fit(t["kn_N_m"], t["E_Pa"])
    compact, loose = 2 / math.sqrt(3), 1.0
    hexagonal = 2 * math.sqrt(3) * (1 + KS_OVER_KN) / (3 + KS_OVER_KN)
    fit.update({
        "units": "E in Pa, kn in N/m per m of thickness: the slope is dimensionless",
        "truss_compact_2_over_sqrt3": compact, "truss_loose_1": loose,
        "hexagonal_lattice_with_ks": hexagonal,
        "slope_over_compact": fit["slope"] / compact, "slope_over_loose": fit["slope"] / loose,
        "slope_over_hexagonal_with_ks": fit["slope"] / hexagonal,
        "paper": PAPER["kn"],
        "paper_slope_over_this": PAPER["kn"]["slope"] / fit["slope"],
    })

    def truss(ax):
        k = np.linspace(t["kn_N_m"].min(), t["kn_N_m"].max(), 2)
        ax.plot(k / 1e9, compact * k / 1e9, "--", color="tab:blue", label="compact truss 2 kn / sqrt(3)")
        ax.plot(k / 1e9, loose * k / 1e9, ":", color="tab:green", label="loose truss kn")
        ax.plot(k / 1e9, hexagonal * k / 1e9, "-.", color="tab:purple", label="hexagonal lattice with ks")
        ax.plot(k / 1e9, PAPER["kn"]["slope"] * k / 1e9, "-", color="0.75", label="paper: dE/dkn = 2.123")

    _errorbar_plot(out / "E_vs_kn.png", t["kn_N_m"], t["E_Pa"], "kn (GN/m per m of thickness)", "E, Etan50 (GPa)",
                   f"E vs kn (ks = {KS_OVER_KN:.4f} kn): slope {fit['slope']:.3f}", fit, truss, 1e-9, 1e-9)
    return fit


def fit_friction(t: dict, out: Path) -> dict:
    """Fig. 13: peak stress = slope friction angle + intercept, with the seed scatter per angle; writes
    ``peak_vs_friction.png``.

    Parameters
    ----------
    t : dict
        ``sweep.csv`` by column (``friction_deg`` in deg, ``peak_stress_Pa`` in Pa).
    out : Path
        The study's folder.

    Returns
    -------
    dict
        The line (``linear_fit``: slope in Pa/deg, intercept in Pa), ``per_value`` (``mean_Pa``, ``sd_Pa``) and
        ``seed_cv_mean`` (1).
    """
    fit = linear_fit(t["friction_deg"], t["peak_stress_Pa"])
    fit.update(_scatter(t["friction_deg"], t["peak_stress_Pa"], "friction_deg"))
    _errorbar_plot(out / "peak_vs_friction.png", t["friction_deg"], t["peak_stress_Pa"],
                   "inter-particle friction angle (deg)", "peak stress (MPa)", "Peak stress vs friction (Fig. 13)",
                   fit, yscale=1e-6)
    return fit


def fit_bond(t: dict, out: Path) -> dict:
    """Fig. 14: peak stress = slope bond strength + intercept, with the seed scatter per value; writes
    ``peak_vs_bond.png``.

    Parameters
    ----------
    t : dict
        ``sweep.csv`` by column (``bond_normal_N`` in N per m of thickness, ``peak_stress_Pa`` in Pa).
    out : Path
        The study's folder.

    Returns
    -------
    dict
        The line (``linear_fit``: slope in Pa/N, the bond in N per m of thickness; intercept in Pa),
        ``per_value`` (``mean_Pa``, ``sd_Pa``) and ``seed_cv_mean`` (1).
    """
    fit = linear_fit(t["bond_normal_N"], t["peak_stress_Pa"])
    fit.update(_scatter(t["bond_normal_N"], t["peak_stress_Pa"], "bond_N"))
    _errorbar_plot(out / "peak_vs_bond.png", t["bond_normal_N"], t["peak_stress_Pa"],
                   "bond strength (kN per m of thickness)", "peak stress (MPa)",
                   "Peak stress vs bond strength (Fig. 14)", fit, xscale=1e-3, yscale=1e-6)
    return fit


def _scatter(x: np.ndarray, y: np.ndarray, name: str) -> dict:
    xs, means, stds = by_value(x, y)
    return {"per_value": [{name: float(v), "mean_Pa": float(m), "sd_Pa": float(s)} for v, m, s in zip(xs, means, stds)],
            "seed_cv_mean": float(np.mean(stds / means))}


def fit_surface(t: dict, out: Path) -> dict:
    """Fig. 15: a plane through all runs; the paper's dent tested as the mean residual inside the region of
    interest against its standard error (seed scatter): a dent needs residual < -2 standard errors.

    Writes ``peak_surface.png``.

    Parameters
    ----------
    t : dict
        ``sweep.csv`` by column (``friction_deg`` in deg, ``bond_normal_N`` in N per m of thickness,
        ``peak_stress_Pa`` in Pa).
    out : Path
        The study's folder.

    Returns
    -------
    dict
        ``plane`` (Pa/deg, Pa/N, Pa), ``plane_R2`` (1), ``seed_sd_Pa``, ``roi_mean_residual_Pa``,
        ``roi_standard_error_Pa`` (Pa; None without several seeds), ``dent_found`` and ``verdict``.
    """
    f, b, p = t["friction_deg"], t["bond_normal_N"], t["peak_stress_Pa"]
    A = np.column_stack([f, b, np.ones_like(f)])
    coef, *_ = np.linalg.lstsq(A, p, rcond=None)
    residual = p - A @ coef
    roi = ((f >= REGION_OF_INTEREST["friction_deg"][0]) & (f <= REGION_OF_INTEREST["friction_deg"][1])
           & (b >= REGION_OF_INTEREST["bond_N"][0]) & (b <= REGION_OF_INTEREST["bond_N"][1]))
    points = np.unique(np.column_stack([f, b]), axis=0)
    sds = [p[(f == x) & (b == y)].std(ddof=1) for x, y in points if ((f == x) & (b == y)).sum() > 1]
    seed_sd = float(np.sqrt(np.mean(np.square(sds)))) if sds else None
    inside = residual[roi]
    se = seed_sd / math.sqrt(len(inside)) if seed_sd is not None and len(inside) else None
    mean_inside = float(inside.mean()) if len(inside) else None
    dent = bool(se is not None and mean_inside < -2 * se)
    fit = {
        "plane": {"d_peak_d_friction_Pa_per_deg": float(coef[0]), "d_peak_d_bond_Pa_per_N": float(coef[1]),
                  "intercept_Pa": float(coef[2])},
        "plane_R2": 1 - float((residual**2).sum() / ((p - p.mean()) ** 2).sum()),
        "seed_sd_Pa": seed_sd,
        "region_of_interest": REGION_OF_INTEREST,
        "roi_runs": int(roi.sum()),
        "roi_mean_residual_Pa": mean_inside,
        "roi_standard_error_Pa": se,
        "dent_found": dent,
        "verdict": ("cannot tell: needs several seeds per point and runs inside the region of interest"
                    if se is None else
                    "a dent: the region of interest lies below the plane by more than 2 standard errors of the "
                    "seed scatter" if dent else
                    "no dent beyond seed scatter: the region of interest is within 2 standard errors of the plane"),
    }
    _surface_plot(out / "peak_surface.png", f, b, p, residual, fit)
    return fit


def _surface_plot(path, f, b, p, residual, fit):
    fs, bs = np.unique(f), np.unique(b)
    cell = lambda v, stat: np.array([[stat(v[(f == x) & (b == y)]) for x in fs] for y in bs])  # noqa: E731
    mean = cell(p, np.mean)
    res = cell(residual, np.mean)
    sd = cell(p, lambda v: v.std(ddof=1) if len(v) > 1 else np.nan)
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.4), constrained_layout=True)
    for ax, data, label, cmap in ((axes[0], mean / 1e6, "mean peak stress (MPa)", "viridis"),
                                  (axes[1], res / 1e6, "residual from the plane (MPa)", "coolwarm"),
                                  (axes[2], sd / 1e6, "seed-to-seed standard deviation (MPa)", "magma")):
        lim = np.nanmax(np.abs(data)) if cmap == "coolwarm" else None
        im = ax.imshow(data, origin="lower", aspect="auto", cmap=cmap, vmin=-lim if lim else None, vmax=lim,
                       extent=(-0.5, len(fs) - 0.5, -0.5, len(bs) - 0.5))
        ax.set_xticks(range(len(fs)), [f"{v:g}" for v in fs])
        ax.set_yticks(range(len(bs)), [f"{v / 1e3:g}" for v in bs])
        ax.set_xlabel("friction angle (deg)")
        ax.set_ylabel("bond strength (kN per m)")
        roi_f = [k for k, v in enumerate(fs) if REGION_OF_INTEREST["friction_deg"][0] <= v <= REGION_OF_INTEREST["friction_deg"][1]]
        roi_b = [k for k, v in enumerate(bs) if REGION_OF_INTEREST["bond_N"][0] <= v <= REGION_OF_INTEREST["bond_N"][1]]
        if roi_f and roi_b:
            ax.add_patch(plt.Rectangle((roi_f[0] - 0.5, roi_b[0] - 0.5), len(roi_f), len(roi_b), fill=False,
                                       edgecolor="red", linewidth=2, label="paper's dent region"))
            ax.legend(loc="upper left", fontsize=8)
        fig.colorbar(im, ax=ax, label=label)
    fig.suptitle(f"Peak stress over friction x bond (Fig. 15): {fit['verdict']}", fontsize=9)
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


FITS = {"kn": fit_kn, "friction": fit_friction, "bond": fit_bond, "surface": fit_surface}
