"""Every number the paper reports, in one place, and the workbench's value beside it.

Yu, Tung & Weng (2008). Each entry names where the paper gives it, its value
in SI, and the result that reproduces it (a path into the results of
``cubestudy reproduce``: ``fem/<bc>`` and ``dem`` summaries and configs, sweep
fits, calibration). An entry that is an input of the model is reported with
the value used; every entry carries the reason for a difference.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from atomicfiles import write_csv


@dataclass(frozen=True)
class PaperNumber:
    key: str
    what: str
    where: str
    value: float | str  # SI; a text for a qualitative finding
    unit: str
    source: str | None  # "file.json:dotted.key" or "file.toml:key" under the reproduce folder; None: a reference
    note: str = ""  # why the workbench's value differs (results), what the input means (inputs), or context
    role: str = "result"  # "result" (reproduced), "input" (a model parameter), "reference" (quoted, not computed)
    command: str = "cubestudy reproduce"  # what makes the source file
    detail: str | None = None  # a further source whose text is added to the reason (e.g. a verdict)


REPRODUCE = "cubestudy reproduce"
SWEEPS = "cubestudy reproduce (without --skip-sweeps)"

PAPER_NUMBERS = (
    PaperNumber("lab_E", "lab Young's modulus (Etan50, crosshead)", "section 3", 3.269e9, "Pa", "dem/summary.json:E_Pa",
                "DEM with the paper's kn = 1e6 kN/m: 2-D random packings give E / kn = 0.7, below the hexagonal "
                "lattice's 1.30; the calibrated kn (cubestudy calibrate) reaches the lab value"),
    PaperNumber("lab_strength", "lab strength (82 kN on 5 x 5 cm)", "section 3", 33e6, "Pa",
                "dem/summary.json:peak_stress_Pa",
                "bond '32 kPa/m' read as 32 kN/m; strength scales as bond force / disk size and the paper gives no size"),
    PaperNumber("lab_force", "lab ultimate load", "section 3", 82e3, "N", None,
                "the built-in lab record (compare/reconcile.py); 33 MPa x 25 cm^2 = 82.5 kN", "reference"),
    PaperNumber("cube_side", "cube side (lab and FEM)", "section 3", 0.05, "m", "fem/fixed/summary.json:side_m",
                "the FEM cube's side (--side)", "input"),
    PaperNumber("pressing_rate", "constant pressing rate", "section 3", 5e-5, "m/s", "dem/config.toml:platen_speed_m_s",
                "the DEM platens move 1000 x faster to keep the explicit run short; it stays quasi-static (platen "
                "speed / wave speed ~1e-4, halving the speed changes the peak by 0.2 %: dem/summary.json "
                "quasi_static). The FEM here is static, so no rate enters it", "input"),
    PaperNumber("density", "mass density", "section 3", 3500.0, "kg/m3", "dem/config.toml:density_kg_m3",
                "DEM density", "input"),
    PaperNumber("lab_smoothness", "surface smoothness of the specimen (ISRM)", "section 3", 2e-5, "m", None,
                "lab practice; the models' platen faces are flat", "reference"),
    PaperNumber("lab_failure_time", "time to fracture (ISRM)", "section 3", "5-10 min", "", None,
                "lab practice; at 5e-5 m/s a 5 cm cube is shortened by 1.5-3 cm in that time", "reference"),
    PaperNumber("lab_sand_cement", "sand / cement ratio s/c", "section 3", 3.0, "1", None,
                "mortar mix: not a model input", "reference"),
    PaperNumber("lab_water_cement", "water / cement ratio w/c", "section 3", 0.6, "1", None,
                "mortar mix: not a model input", "reference"),
    PaperNumber("lab_age", "age at test (3 days in moulds, 2 weeks cured, then dried)", "section 3", 21.0, "days", None,
                "not a model input; the BAM records (cubestudy lab) carry their own ages", "reference"),
    PaperNumber("lab_capacity", "testing machine capacity (100 t)", "section 3", 9.81e5, "N", None,
                "the machine's stiffness, not its capacity, enters the crosshead curve (machine compliance)",
                "reference"),
    PaperNumber("lab_strain_traced", "strain traced after failure", "section 3", 0.02, "1", None,
                "the DEM test runs to 50 % post-peak instead (stop_fraction)", "reference"),
    PaperNumber("fem_elements", "FEM elements", "section 4.1", 8000, "1", "fem/fixed/summary.json:elements",
                "this folder's FEM was run on another mesh (--cells); the default 20^3 is the paper's"),
    PaperNumber("fem_uniform", "both contact faces frictionless: uniform stress (sigma_zz = -E strain at 1e-3)",
                "section 4.1", -3.269e6, "Pa", "fem/both-frictionless/summary.json:points.center.sigma_zz_Pa",
                "exact on any mesh: a difference means another E or strain was given (--E, --strain)"),
    PaperNumber("damage_tensile", "brittle damage: tensile limit", "section 4.1", 12e6, "Pa",
                "fem-damage/paper/config.toml:damage.tensile_limit_Pa",
                "principal tension at the onset of damage (fem.damage)", "input"),
    PaperNumber("damage_shear", "brittle damage: shear limit", "section 4.1", 10.5e6, "Pa",
                "fem-damage/paper/config.toml:damage.shear_limit_Pa",
                "shear stress at the onset of damage (pressure-insensitive; the workbench adds this shear mode: LS-DYNA's "
                "MAT_096 starts cracks in tension only)", "input"),
    PaperNumber("damage_toughness", "brittle damage: fracture toughness '8 MPa'", "section 4.1", 8000.0, "J/m2",
                "fem-damage/paper/config.toml:damage.fracture_energy_J_per_m2",
                "LS-DYNA's fracture toughness is an energy per crack area, so 'MPa' is read as 8 N/mm = 8000 J/m^2 "
                "(about 50-100 x a usual concrete value)", "input"),
    PaperNumber("damage_retention", "brittle damage: shear retention '4.5 MPa'", "section 4.1", 4.5e6, "Pa",
                "fem-damage/paper/config.toml:damage.shear_retention_Pa",
                "LS-DYNA's retention is a fraction; 4.5 MPa is read as the shear strength a fully damaged point keeps",
                "input"),
    PaperNumber("damage_flattening", "brittle damage: the layers next to the contact faces flatten after the onset",
                "section 4.1", "the first layers flatten", "1",
                "compare/damage.json:variants.paper.flattening.platen_layers_share_end",
                "the platen layers' share of the shortening at the end of the paper-number run (compare/damage.json "
                "has the rule and the brittle variants that do flatten)",
                detail="compare/damage.json:verdict"),
    PaperNumber("dem_kn", "DEM normal stiffness kn", "section 4.2", 1e9, "N/m", "dem/config.toml:kn_N_m",
                "1e6 kN/m per m of thickness", "input"),
    PaperNumber("dem_ks", "DEM shear stiffness ks", "section 4.2", 2.083e8, "N/m", "dem/config.toml:ks_N_m",
                "2.083e5 kN/m per m of thickness", "input"),
    PaperNumber("dem_bond", "DEM bond strength '32 kPa/m'", "section 4.2", 3.2e4, "N", "dem/config.toml:bond_normal_N",
                "read as a contact-bond force of 32 kN per m of thickness", "input"),
    PaperNumber("dem_porosity", "DEM cavity ratio (porosity)", "section 4.2", 0.15, "1", "dem/summary.json:porosity",
                "packed to the target with overlaps subtracted; the stress release before bonding loosens it a little"),
    PaperNumber("dem_friction", "DEM contact friction angle", "section 4.2", 20.0, "deg", "dem/config.toml:friction_deg",
                "inter-particle friction of the DEM", "input"),
    PaperNumber("dem_size", "DEM specimen width (0.05 m x 0.05 m x 1 m)", "section 4.2", 0.05, "m",
                "dem/config.toml:width_m", "the DEM square's side (--width, --height; thickness 1 m)", "input"),
    PaperNumber("dem_dt", "DEM time step", "section 4.2", 1e-5, "s", "dem/summary.json:dt_s",
                "the paper's step is about 19 x the critical step (5.3e-7 s) of its own stiffness and mm-size disks: refused"),
    PaperNumber("fig12_slope", "dE/dkn (Fig. 12)", "section 5", 2.123, "1", "sweep-kn/fit.json:slope",
                "above the perfect hexagonal lattice's 1.30, which no random packing can exceed", command=SWEEPS),
    PaperNumber("fig12_R2", "R2 of E vs kn (Fig. 12)", "section 5", 0.9969, "1", "sweep-kn/fit.json:R2",
                "the fit is over every seed's run: seed-to-seed scatter of the specimen lowers R2", command=SWEEPS),
    PaperNumber("truss_slope", "truss-model estimate of dE/dkn", "section 5", 1.16, "1", None,
                "the paper's figure; its own truss formulas give 2/sqrt(3) = 1.155 (compact) and 1 (loose)", "reference"),
    PaperNumber("fig15_dent", "Fig. 15: P particularly low for psi 35-40 deg and bond ~30 kPa/m (a dent)", "section 5",
                "a dent below the plane", "Pa", "sweep-surface/fit.json:roi_mean_residual_Pa",
                "mean residual of the region's runs from the plane fit of the whole surface (negative: a dent)",
                command=SWEEPS, detail="sweep-surface/fit.json:verdict"),
    PaperNumber("calibrated_kn", "calibrated kn", "section 5", 9e8, "N/m", "calibrate/calibration.json:found.kn_N_m",
                "the model's E / kn is lower than the paper's, so more stiffness is needed", command=SWEEPS),
    PaperNumber("calibrated_bond", "calibrated bond strength '22 kPa/m'", "section 5", 2.2e4, "N",
                "calibrate/calibration.json:found.bond_N",
                "strength scales as bond force / disk size, and the paper gives no disk size; the calibrated kn "
                "differs too (E / kn of random packings)", command=SWEEPS),
)


def paper_value(key: str) -> float:
    """The paper's value (SI) of the number ``key`` of PAPER_NUMBERS: the one place the paper's numbers live.

    Parameters
    ----------
    key : str
        ``PaperNumber.key``, e.g. ``lab_E``.

    Returns
    -------
    float
        The value in the entry's unit (SI; a text for a qualitative finding).

    Raises
    ------
    KeyError
        ``key`` is not one of ``PAPER_NUMBERS``.
    """
    for p in PAPER_NUMBERS:
        if p.key == key:
            return p.value
    raise KeyError(f"{key!r} is not one of the paper's numbers in compare/paper.py")


MISSING = object()


def lookup(folder: Path, source: str):
    """The value at ``file.json:dotted.key`` (or a .toml) under ``folder``; MISSING where the file or key is absent
    (a null value is returned as None).

    Parameters
    ----------
    folder : Path
        The results folder of ``cubestudy reproduce``.
    source : str
        ``file:dotted.key``, the file relative to ``folder``.

    Returns
    -------
    object
        The value as stored (in the unit its key names), None, or ``MISSING``.
    """
    name, key = source.split(":")
    path = Path(folder) / name
    if not path.exists():
        return MISSING
    value = tomllib.loads(path.read_text()) if path.suffix == ".toml" else json.loads(path.read_text())
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return MISSING
        value = value[part]
    return value


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def comparison_rows(folder: Path) -> list[dict]:
    """One row per paper number: value, reproduced (or used) value, relative difference and the reason.

    Status: ``matches`` (within 5 %), ``differs`` (with its reason), ``input`` (the paper's value used as a model
    parameter), ``input changed`` (a parameter set to another value than the paper's), ``qualitative`` (a finding
    compared in words), ``reference`` (quoted by the paper, not computed here), ``no value`` (the result is
    null: its reason says why) or ``not run`` (the file or key is missing: the reason names the command).

    Parameters
    ----------
    folder : Path
        The results folder of ``cubestudy reproduce``.

    Returns
    -------
    list of dict
        Keys ``COLUMNS``: ``paper`` and ``workbench`` in ``unit`` (SI), ``relative_difference`` (1; None where not
        both are numbers), ``status`` and ``reason``.
    """
    rows = []
    for p in PAPER_NUMBERS:
        got = lookup(folder, p.source) if p.source else MISSING
        diff = (got - p.value) / abs(p.value) if _number(got) and _number(p.value) and p.value else None
        reason = p.note
        if p.role == "reference":
            status = "reference"
        elif got is MISSING:
            name, key = p.source.split(":")
            status = "not run"
            reason = (f"{name} not found: run {p.command}" if not (Path(folder) / name).exists()
                      else f"{key} missing in {name}: made by an older version? run {p.command}")
        elif got is None:
            status = "no value"
            reason = f"{p.source} is null: the run gave no such measure (see its summary)"
        elif p.role == "input":
            status = "input" if diff is not None and abs(diff) < 1e-9 else "input changed"
            if status == "input changed":
                reason = f"set to {format_value(got, p.unit)} in {p.source.split(':')[0]} instead of the paper's " \
                         f"value ({p.note})"
        elif not _number(p.value):
            status = "qualitative"
        else:
            status = "matches" if diff is not None and abs(diff) <= 0.05 else "differs"
        if status == "matches":
            reason = ""
        if p.detail and status not in ("not run", "reference"):
            extra = lookup(folder, p.detail)
            if extra is not MISSING and extra is not None:
                reason = f"{reason}; {extra}" if reason else str(extra)
        rows.append({"key": p.key, "what": p.what, "where": p.where, "unit": p.unit, "paper": p.value,
                     "workbench": None if got is MISSING else got, "relative_difference": diff, "status": status,
                     "reason": reason})
    return rows


COLUMNS = ["key", "what", "where", "unit", "paper", "workbench", "relative_difference", "status", "reason"]


def write_comparison_csv(folder: Path) -> list[dict]:
    """Write ``folder/paper_vs_workbench.csv`` (one row per paper number, COLUMNS); returns the rows.

    Parameters
    ----------
    folder : Path
        The results folder of ``cubestudy reproduce``.

    Returns
    -------
    list of dict
        The rows (``comparison_rows``).
    """
    rows = comparison_rows(folder)
    write_csv(Path(folder) / "paper_vs_workbench.csv", COLUMNS,
              [[("" if r[c] is None else r[c]) for c in COLUMNS] for r in rows])
    return rows


def format_value(value, unit: str) -> str:
    """A paper or workbench value as text with its unit: 4 significant digits for large or small floats; '-' for None.

    Parameters
    ----------
    value : float, int, str or None
        The value in ``unit``.
    unit : str
        The unit, appended.

    Returns
    -------
    str
        The text.
    """
    if value is None:
        return "-"
    if isinstance(value, float) and (abs(value) >= 1e4 or 0 < abs(value) < 1e-2):
        return f"{value:.4g} {unit}"
    text = f"{value:g}" if isinstance(value, (int, float)) and not math.isnan(value) else f"{value}"
    return f"{text} {unit}".strip()
