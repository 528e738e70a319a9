"""FEM, DEM and lab side by side on the same measures (paper sections 3-5): E, strength (the FEM's onset of
failure off the singular edges), strain at peak, post-peak slope and the failure pattern. Writes
``reconciliation.json`` and ``curves.png`` (stress-strain on common axes; docs/studies.md).
"""

from __future__ import annotations

import json
from pathlib import Path

import meshio
import numpy as np

from atomicfiles import atomic_path, write_json
from compare.paper import paper_value
from plotting import pyplot

plt = pyplot()

PAPER_LAB = {"E_Pa": paper_value("lab_E"), "strength_Pa": paper_value("lab_strength"),
             "peak_force_N": paper_value("lab_force"), "side_m": paper_value("cube_side"),
             "source": "Yu, Tung & Weng (2008), section 3: mean of the lab tests (crosshead E, Etan50)"}


def fem_measures(fem_folder: Path) -> dict:
    """Apparent modulus (Pa) and the nominal stress at the first failure-index of 1 off the singular edges (Pa).

    Parameters
    ----------
    fem_folder : Path
        An elastic FEM condition's folder (``summary.json``, ``field.vtu``).

    Returns
    -------
    dict
        ``E_Pa`` (Pa), ``first_failure_stress_Pa`` (Pa, compression positive), ``first_failure_strain`` (1),
        ``failure_index_max_regular`` (1), ``hottest_regular_point_over_L`` (1), ``bc`` and ``note``.
    """
    summary = json.loads((Path(fem_folder) / "summary.json").read_text())
    mesh = meshio.read(Path(fem_folder) / "field.vtu")
    field = mesh.point_data
    regular = field["singular_edge"] == 0
    index_max = float(field["failure_index"][regular].max())
    points = mesh.points[regular]
    hottest = points[np.argmax(field["failure_index"][regular])] / summary["side_m"]
    nominal = -summary["nominal_stress_Pa"]
    return {
        "hottest_regular_point_over_L": [round(float(v), 4) for v in hottest],
        "bc": summary["bc"],
        "E_Pa": summary["apparent_modulus_Pa"],
        "first_failure_stress_Pa": nominal / index_max,
        "first_failure_strain": summary["strain"] / index_max,
        "failure_index_max_regular": index_max,
        "note": "linear elastic: failure index scales with the load, so it first reaches 1 at nominal / max index "
                "(the singular contact-face edges left out)",
    }


def dem_curve(dem_folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """Axial strain (1) and stress (Pa) of a DEM run's ``curve.csv``, 2-D or 3-D, read by column name."""
    path = Path(dem_folder) / "curve.csv"
    header = path.read_text().split("\n", 1)[0].split(",")
    curve = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return curve[:, header.index("axial_strain")], curve[:, header.index("axial_stress_Pa")]


def dem_measures(dem_folder: Path) -> dict:
    """Etan50, peak, strain at peak, post-peak secant slope (Pa) and crack regions of a DEM run, 2-D or 3-D.

    Parameters
    ----------
    dem_folder : Path
        A DEM run's folder (``summary.json``, ``curve.csv``).

    Returns
    -------
    dict
        ``E_Pa``, ``strength_Pa``, ``post_peak_slope_Pa`` (Pa; None where the curve ends at its peak),
        ``strain_at_peak`` (1), ``crack_relative_density`` (1 per region; None for the 3-D cube, which has no
        such regions yet) and ``n_particles`` (disks or spheres).
    """
    s = json.loads((Path(dem_folder) / "summary.json").read_text())
    strain, stress = dem_curve(dem_folder)
    k = int(np.argmax(stress))
    post = (stress[-1] - stress[k]) / (strain[-1] - strain[k]) if k < len(stress) - 1 else None
    regions = s.get("crack_regions")
    return {
        "E_Pa": s["E_Pa"], "strength_Pa": s["peak_stress_Pa"], "strain_at_peak": s["strain_at_peak"],
        "post_peak_slope_Pa": post,
        "crack_relative_density": None if regions is None else {
            r: regions[r]["relative_density"] for r in ("cones", "skins", "core")},
        "n_particles": s.get("n_particles", s.get("n_spheres")),
    }


OTHER_DEM = {
    "dem_calibrated": "DEM 2-D calibrated to the lab's E and strength (cubestudy calibrate)",
    "dem3d": "DEM 3-D bonded spheres, the issue's benchmark parameters (not calibrated)",
    "dem3d_calibrated": "DEM 3-D bonded spheres calibrated to the lab's E and strength (cubestudy calibrate --dim 3)",
}
"""The DEM runs beside the paper's 2-D run (``dem``), by key: what each is."""


def reconcile(fem_folder: Path, dem_folder: Path, out: Path, others: dict[str, Path] | None = None) -> dict:
    """The table of E, strength, strain at peak, post-peak slope and failure pattern for lab, FEM and DEM.

    Writes ``reconciliation.json`` and ``curves.png`` into ``out``.

    Parameters
    ----------
    fem_folder : Path
        The elastic FEM condition's folder (fixed platens in ``reproduce``).
    dem_folder : Path
        The DEM run's folder: the paper's 2-D specimen and parameters, as published.
    out : Path
        The output folder.
    others : dict of str to Path, optional
        More DEM runs on the same axes and in the table, by a key of ``OTHER_DEM`` (the calibrated 2-D run, the
        3-D cube); a key whose folder holds no ``summary.json`` is left out and named in the notes.

    Returns
    -------
    dict
        ``table`` (measure to ``lab``, ``fem``, ``dem`` and each of ``others``: Pa for E, strength and slope, 1
        for strain; None where a side has no such measure), ``lab``, ``fem``, ``dem``, ``others`` (key to
        ``label``, ``folder`` and its measures) and ``notes``.
    """
    unknown = set(others or {}) - set(OTHER_DEM)
    if unknown:
        raise ValueError(f"others: unknown DEM run(s) {sorted(unknown)}; allowed {sorted(OTHER_DEM)}")
    fem, dem = fem_measures(fem_folder), dem_measures(dem_folder)
    present = {k: Path(f) for k, f in (others or {}).items() if (Path(f) / "summary.json").exists()}
    extra = {k: dict(label=OTHER_DEM[k], folder=str(f), **dem_measures(f)) for k, f in present.items()}
    lab = dict(PAPER_LAB, strain_at_peak=None, post_peak_slope_Pa=None,
               strain_note="not given by the paper (33 MPa / 3.269 GPa = 0.010 if the curve were linear)")
    sides = {"lab": lab, "fem": dict(fem, strength_Pa=fem["first_failure_stress_Pa"],
                                     strain_at_peak=fem["first_failure_strain"], post_peak_slope_Pa=None),
             "dem": dem, **extra}
    table = {key: {side: m.get(key) for side, m in sides.items()}
             for key in ("E_Pa", "strength_Pa", "strain_at_peak", "post_peak_slope_Pa")}
    table["failure_pattern"] = {
        "lab": "intact cones at the platens, wedges peeling off the lateral faces, intact core (paper, Fig. 4)",
        "fem": "failure index, off the singular edges, highest at (x, y, z) / L = "
               + ", ".join(f"{v:g}" for v in fem["hottest_regular_point_over_L"]),
        "dem": "crack relative density (1 = uniform): " + ", ".join(
            f"{r} {v:.2f}" for r, v in dem["crack_relative_density"].items()),
    }
    notes = {"fem_strength": "the FEM is elastic: its 'strength' is the onset of failure, not a peak",
             "lab_post_peak": "the paper reports no post-peak slope"}
    for key in sorted(set(others or {}) - set(present)):
        notes[f"{key}_missing"] = f"{OTHER_DEM[key]}: no run in {others[key]}"
    if "dem3d" in present:
        notes["dem3d_parameters"] = ("the 3-D cube 'dem3d' has the issue's benchmark parameters: the paper's kn and "
                                     "bond are per metre of a 2-D disk and have no 3-D counterpart; 'dem3d_calibrated' "
                                     "is the cube calibrated to the lab (cubestudy calibrate --dim 3)")
    result = {"table": table, "lab": lab, "fem": fem, "dem": dem, "others": extra, "notes": notes}
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / "reconciliation.json", result)
    _plot(Path(out) / "curves.png", {"dem": Path(dem_folder), **present}, fem, lab)
    return result


DEM_STYLE = {"dem": ("tab:blue", "-", "DEM 2-D as published (the paper's kn and bond)"),
             "dem_calibrated": ("tab:green", "-", "DEM 2-D calibrated to the lab"),
             "dem3d": ("tab:purple", "-", "DEM 3-D bonded spheres (benchmark parameters)"),
             "dem3d_calibrated": ("tab:orange", "-", "DEM 3-D bonded spheres calibrated to the lab")}
"""Colour, line style and legend label of each DEM run on the common axes."""


def _plot(path: Path, dem_folders: dict[str, Path], fem: dict, lab: dict) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.6), constrained_layout=True)
    for key, folder in dem_folders.items():
        colour, style, label = DEM_STYLE[key]
        strain, stress = dem_curve(folder)
        ax.plot(strain * 1e3, stress / 1e6, style, color=colour, label=label, lw=1.0 if key == "dem" else 1.8)
    e = fem["first_failure_strain"]
    ax.plot([0, e * 1e3], [0, fem["first_failure_stress_Pa"] / 1e6], color="tab:red",
            label=f"FEM {fem['bc']} (elastic, to the first failure index of 1)")
    lab_strain = lab["strength_Pa"] / lab["E_Pa"]
    ax.plot([0, lab_strain * 1e3], [0, lab["strength_Pa"] / 1e6], "--", color="black",
            label=f"lab (paper): E = {lab['E_Pa'] / 1e9:g} GPa to {lab['strength_Pa'] / 1e6:g} MPa")
    ax.set_xlabel("axial strain (mm/m)")
    ax.set_ylabel("axial stress (MPa)")
    ax.set_title("Lab, FEM and DEM on common axes", fontsize=10)
    ax.legend(fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def measured_strength_curves(results) -> list[dict]:
    """Stress-strain of each good strength test (``compare.lab.processing`` results) up to its peak: toe-corrected
    crosshead strain (1) and stress (Pa), with its mix and a label naming mix, test and specimen.

    Parameters
    ----------
    results : list of SpecimenResult
        ``compare.lab.processing`` results; flagged records, E-modulus runs and records without geometry are left
        out.

    Returns
    -------
    list of dict
        ``mix``, ``label``, ``strain`` (1) and ``stress_Pa`` (Pa).
    """
    from curves import loading_start, toe_corrected_strain

    curves = []
    for r in results:
        rec = r.record
        if rec.kind == "emod" or r.flags or not (rec.area_m2 and rec.height_m):
            continue
        start, end = loading_start(rec.force_N), int(np.argmax(rec.force_N)) + 1
        curves.append({"mix": str(rec.mix), "label": f"{rec.mix} {r.group} {rec.specimen}",
                       "strain": toe_corrected_strain(rec.displacement_m, r.toe_m or 0.0, rec.height_m)[start:end],
                       "stress_Pa": rec.force_N[start:end] / rec.area_m2})
    return curves


def plot_with_measured(path: Path, dem_folder: Path, fem: dict, curves: list[dict]) -> Path:
    """Measured lab curves beside the DEM and the FEM: on absolute axes, and normalised by each curve's peak
    stress and strain at peak (the shapes compared whatever the specimen size and strength).

    Parameters
    ----------
    path : Path
        The PNG file (written atomically).
    dem_folder : Path
        The DEM run's folder (``curve.csv``).
    fem : dict
        ``fem_measures`` of the FEM condition.
    curves : list of dict
        ``measured_strength_curves``.

    Returns
    -------
    Path
        ``path``.
    """
    strain, stress = dem_curve(dem_folder)
    k = int(np.argmax(stress))
    dem_strain, dem_stress = strain[: k + 1], stress[: k + 1]
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    mixes = sorted({c["mix"] for c in curves})
    shades = {m: plt.get_cmap("Greys")(0.4 + 0.5 * i / max(len(mixes) - 1, 1)) for i, m in enumerate(mixes)}
    labelled = set()
    for c in curves:
        mix = c["mix"]
        colour, label = shades[mix], (f"lab {mix}" if mix not in labelled else None)
        labelled.add(mix)
        left.plot(c["strain"] * 1e3, c["stress_Pa"] / 1e6, color=colour, lw=0.9, label=label)
        j = int(np.argmax(c["stress_Pa"]))
        right.plot(c["strain"] / c["strain"][j], c["stress_Pa"] / c["stress_Pa"][j], color=colour, lw=0.9)
    left.plot(dem_strain * 1e3, dem_stress / 1e6, color="tab:blue", lw=1.6, label="DEM (2-D) to its peak")
    e, s = fem["first_failure_strain"], fem["first_failure_stress_Pa"]
    left.plot([0, e * 1e3], [0, s / 1e6], color="tab:red", lw=1.6, label=f"FEM {fem['bc']} to the first failure")
    right.plot(dem_strain / dem_strain[-1], dem_stress / dem_stress[-1], color="tab:blue", lw=1.6, label="DEM (2-D)")
    right.plot([0, 1], [0, 1], color="tab:red", lw=1.6, label="FEM (linear elastic)")
    left.set_xlabel("axial strain (mm/m; lab: crosshead, toe removed)")
    left.set_ylabel("axial stress (MPa)")
    left.set_title(f"{len(curves)} measured strength tests, FEM and DEM", fontsize=10)
    right.set_xlabel("strain / strain at peak (1)")
    right.set_ylabel("stress / peak stress (1)")
    right.set_title("shapes up to the peak", fontsize=10)
    for ax in (left, right):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return Path(path)
