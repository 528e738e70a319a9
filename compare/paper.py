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


@dataclass(frozen=True)
class PaperNumber:
    key: str
    what: str
    where: str
    value: float
    unit: str
    source: str | None  # "file.json:dotted.key" or "file.toml:key" under the reproduce folder; None: a reference
    note: str = ""
    role: str = "result"  # "result" (reproduced), "input" (a model parameter), "reference" (quoted, not computed)


PAPER_NUMBERS = (
    PaperNumber("lab_E", "lab Young's modulus (Etan50, crosshead)", "section 3", 3.269e9, "Pa", "dem/summary.json:E_Pa",
                "DEM with the paper's kn = 1e6 kN/m: 2-D random packings give E / kn = 0.7, below the hexagonal "
                "lattice's 1.30; the calibrated kn (cubestudy calibrate) reaches the lab value"),
    PaperNumber("lab_strength", "lab strength (82 kN on 5 x 5 cm)", "section 3", 33e6, "Pa",
                "dem/summary.json:peak_stress_Pa",
                "bond '32 kPa/m' read as 32 kN/m; strength scales as bond force / disk size and the paper gives no size"),
    PaperNumber("lab_force", "lab ultimate load", "section 3", 82e3, "N", "compare/reconciliation.json:lab.peak_force_N",
                "the built-in lab record", "input"),
    PaperNumber("density", "mass density", "section 3", 3500.0, "kg/m3", "dem/config.toml:density_kg_m3",
                "DEM density", "input"),
    PaperNumber("fem_elements", "FEM elements", "section 4.1", 8000, "1", "fem/fixed/summary.json:elements",
                "this folder's FEM was run on another mesh (--cells); the default 20^3 is the paper's"),
    PaperNumber("fem_uniform", "both contact faces frictionless: uniform stress (sigma_zz = -E strain at 1e-3)",
                "section 4.1", -3.269e6, "Pa", "fem/both-frictionless/summary.json:points.center.sigma_zz_Pa",
                "exact on any mesh: a difference means another E or strain was given (--E, --strain)"),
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
    PaperNumber("dem_dt", "DEM time step", "section 4.2", 1e-5, "s", "dem/summary.json:dt_s",
                "the paper's step is about 10 x the critical step of its own stiffness and mm-size disks: refused"),
    PaperNumber("fig12_slope", "dE/dkn (Fig. 12)", "section 5", 2.123, "1", "sweep-kn/fit.json:slope",
                "above the perfect hexagonal lattice's 1.30, which no random packing can exceed"),
    PaperNumber("fig12_R2", "R2 of E vs kn (Fig. 12)", "section 5", 0.9969, "1", "sweep-kn/fit.json:R2",
                "the fit is over every seed's run: seed-to-seed scatter of the specimen lowers R2"),
    PaperNumber("truss_slope", "truss-model estimate of dE/dkn", "section 5", 1.16, "1", None,
                "the paper's figure; its own truss formulas give 2/sqrt(3) = 1.155 (compact) and 1 (loose)", "reference"),
    PaperNumber("calibrated_kn", "calibrated kn", "section 5", 9e8, "N/m", "calibrate/calibration.json:found.kn_N_m",
                "the model's E / kn is lower than the paper's, so more stiffness is needed"),
    PaperNumber("calibrated_bond", "calibrated bond strength '22 kPa/m'", "section 5", 2.2e4, "N",
                "calibrate/calibration.json:found.bond_N",
                "strength scales as bond force / disk size, and the paper gives no disk size; the calibrated kn "
                "differs too (E / kn of random packings)"),
)


def lookup(folder: Path, source: str):
    """The value at ``file.json:dotted.key`` (or a .toml) under ``folder``, or None where it is not there."""
    name, key = source.split(":")
    path = Path(folder) / name
    if not path.exists():
        return None
    value = tomllib.loads(path.read_text()) if path.suffix == ".toml" else json.loads(path.read_text())
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def comparison_rows(folder: Path) -> list[dict]:
    """One row per paper number: value, reproduced (or used) value, relative difference and the note or reason.

    Status: ``matches`` (within 5 %), ``differs`` (with its reason), ``input`` (the paper's value used as a model
    parameter), ``input changed`` (a parameter set to another value than the paper's), ``reference`` (quoted
    by the paper, not computed here) or ``not run`` (the result file is missing).
    """
    rows = []
    for p in PAPER_NUMBERS:
        got = lookup(folder, p.source) if p.source else None
        diff = (got - p.value) / abs(p.value) if isinstance(got, (int, float)) and p.value else None
        if p.role == "reference":
            status = "reference"
        elif got is None:
            status = "not run"
        elif p.role == "input":
            status = "input" if diff is not None and abs(diff) < 1e-9 else "input changed"
        else:
            status = "matches" if diff is not None and abs(diff) <= 0.05 else "differs"
        reason = "" if status == "matches" else p.note
        if status == "not run":
            reason = f"{p.source.split(':')[0]} not found: run the command that makes it"
        rows.append({"key": p.key, "what": p.what, "where": p.where, "unit": p.unit, "paper": p.value,
                     "workbench": got, "relative_difference": diff, "status": status, "reason": reason})
    return rows


def format_value(value, unit: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and (abs(value) >= 1e4 or 0 < abs(value) < 1e-2):
        return f"{value:.4g} {unit}"
    return f"{value:g} {unit}" if isinstance(value, (int, float)) and not math.isnan(value) else f"{value} {unit}"
