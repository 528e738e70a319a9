"""The diagnosis checked on real records whose answer it is not told, and applied to the paper's own lab test.

- ``emod_check``: E-modulus runs carry crosshead and extensometers. The
  extensometers of the held-out runs are hidden; the machine compliance
  (and seating) is fitted on the training runs (whose extensometers give
  the specimen's own strain), and each held-out run's specimen modulus is
  recovered from its crosshead curve alone and compared with the lab's own
  extensometer modulus (its XML). Run for a given split and leave-one-out;
  and once with every extensometer hidden, where the compliance cannot be
  told from the specimens' moduli.
- ``strength_ratio_check``: the cube / cylinder strength ratio of mixes
  tested as both, explained by platen friction (end restraint, slenderness)
  on the FEM specimens of their geometry: mu fitted on some mixes and the
  ratio predicted for the others (leave one mix out). The FEM strength is a
  heuristic (volume mean of the elastic failure index), so mu is conditional
  on it, the mesh, nu and the failure criterion: the result carries a
  ``sensitivity`` block (the ceiling of the ratio per mesh and nu) and a
  ``caveat``; ``damage_ceiling`` checks that ceiling with real limit loads
  (the peak of the damage model, ``fem.damage``, on the records' cube and
  O-grid cylinder under fixed and frictionless platens, with the paper's
  strengths and with a Model Code 2010 concrete of the mixes' cylinder
  strength, ``concrete_like``); and ``compare.studies.plastic_ratio`` fits mu again on
  real limit loads of a perfectly plastic (Drucker-Prager) concrete, the
  never-softening extreme, which can reach the measured ratios. The records are told apart
  by their own fields (kind, shape, mix, age), not by their file names.
- ``diagnose_paper``: the paper's 5 cm cube, its E from crosshead
  displacement without an extensometer: what a diagnosis can and cannot say
  about the specimen's modulus and the DEM stiffness kn calibrated to it.
"""

from __future__ import annotations

import glob
import math
import time
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from atomicfiles import atomic_path, write_json
from fem.damage import DamageConfig

from compare.gap import effects as fx
from compare.gap.basemodels import ElasticBase
from compare.gap.diagnose import (
    EXCLUDED_FLAGS,
    NU_DEFAULT,
    Case,
    analyse,
    complete,
    diagnose,
    public,
    read_lab,
    record_keys,
)
from compare.gap.features import Curve
from compare.lab.processing import lab_files, process
from compare.paper import paper_value
from compare.studies.plastic_ratio import FRICTION_ANGLE_DEG as PLASTIC_FRICTION_ANGLE_DEG
from compare.studies.plastic_ratio import plastic_ratio_check
from compare.studies.plastic_ratio import plot as plastic_plot


def _emod_runs(paths: list[Path]) -> tuple[list, list[Path]]:
    """The E-modulus runs among the files (``kind == 'emod'``, whatever their names) with their lab XML attached,
    and the files to diagnose: those runs and every lab XML (the summaries they are matched to)."""
    records, _ = read_lab(paths)
    runs = [r for r in records if r.kind == "emod"]
    summaries = [p for p in lab_files(paths) if p.suffix.lower() == ".xml"]
    return runs, [r.source for r in runs] + summaries


def first_of_each_mix(runs: list, keys: dict[Path, str]) -> list[str]:
    """Keys of the first usable run (by key) of each mix (``LabRecord.mix``; runs without one count as one mix)."""
    usable = [r for r, res in zip(runs, process(runs)) if not set(res.flags) & set(EXCLUDED_FLAGS)]
    first = {}
    for r in sorted(usable, key=lambda r: keys[r.source]):
        first.setdefault(r.mix or "(no mix)", keys[r.source])
    return sorted(first.values())


def _errors(result: dict, keys: list[str]) -> dict:
    rows = {k: result["specimens"][k] for k in keys if result["specimens"][k].get("E_specimen_vs_lab_xml_pct")
            is not None}
    err = np.array([r["E_specimen_vs_lab_xml_pct"] for r in rows.values()])
    return {
        "per_record": {k: {"E_specimen_Pa": r["E_specimen_Pa"], "standard_error_Pa": r["E_specimen_standard_error_Pa"],
                           "E_lab_xml_Pa": r["E_lab_xml_Pa"], "error_pct": r["E_specimen_vs_lab_xml_pct"],
                           "E_crosshead_Pa": r["E_crosshead_Pa"]} for k, r in rows.items()},
        "mean_error_pct": float(err.mean()) if len(err) else None,
        "rms_error_pct": float(np.sqrt(np.mean(err**2))) if len(err) else None,
        "max_abs_error_pct": float(np.abs(err).max()) if len(err) else None,
    }


def _params(result: dict) -> dict | None:
    best = result["candidates"][0] if result["verdict"]["diagnosed"] else None
    return {"effect": best["effect"], "params": best["params"]} if best else None


def emod_check(paths: list[Path], out: Path, train: list[str] | None = None,
               progress: Callable[[str], None] = print) -> dict:
    """E_specimen from the crosshead curve (extensometers hidden) against the lab XML (see the module docstring).

    ``train``: patterns of the training runs (default: the first usable run
    of each mix, ``LabRecord.mix`` from the lab XML, by key). The runs are
    found by their content (``kind == 'emod'``), not their names. Writes
    ``emod_check.json`` and the diagnosis of the split into ``out/split``.
    """
    start = time.perf_counter()
    out = Path(out)
    runs, files = _emod_runs(paths)
    keys = record_keys([r.source for r in runs])
    if train is None:
        train = [glob.escape(k) for k in first_of_each_mix(runs, keys)]
    progress(f"emod check: {len(runs)} runs, training on {', '.join(train)}")
    split = diagnose(files, train=train, out=out / "split", progress=progress)
    held = split["records"]["held_out"]
    loo = {}
    usable = split["records"]["train"] + held
    for k in usable:
        progress(f"emod check, leave one out: {k}")
        r = diagnose(files, train=[x for x in usable if x != k], progress=lambda _: None, uncertainty=False)
        loo[k] = {"fit": _params(r), **_errors(r, [k])["per_record"].get(k, {})}
    errs = np.array([v["error_pct"] for v in loo.values() if "error_pct" in v])
    hidden = diagnose(files, train=None, progress=lambda _: None, extensometers=False)
    result = {
        "split": {"train": split["records"]["train"], "held_out": held, "fit": _params(split),
                  "verdict": split["verdict"]["text"], **_errors(split, held),
                  "held_out_shrink_pct": split["candidates"][0]["held_out_shrink_pct"] if split["candidates"] else None},
        "leave_one_out": {"per_record": loo, "mean_error_pct": float(errs.mean()) if len(errs) else None,
                          "rms_error_pct": float(np.sqrt(np.mean(errs**2))) if len(errs) else None,
                          "max_abs_error_pct": float(np.abs(errs).max()) if len(errs) else None},
        "all_extensometers_hidden": {"verdict": hidden["verdict"]["text"], "messages": hidden["messages"]},
        "skipped_records": split["skipped_records"],
        "method": "crosshead curve of each held-out run (extensometers hidden) corrected for the machine compliance "
                  "and seating fitted on the training runs; E_specimen = EN 12390-13 secant of the corrected curve; "
                  "compared with the lab XML's extensometer modulus",
        "run_time_s": time.perf_counter() - start,
    }
    result = public(result)
    write_json(out / "emod_check.json", result)
    return result


STRENGTH_AGE_DAYS = 28.0
"""Age of the strength tests compared (d); a mix without both shapes at this age uses the latest age that has both."""
SENSITIVITY_CELLS = (8, 12, 16)
"""Elements across the smallest lateral dimension of the FEM specimens of the sensitivity block."""
SENSITIVITY_NU = (0.15, 0.2, 0.25)
"""Poisson's ratios of the sensitivity block."""
MEASURE = ("strength = platen stress at which the volume mean of the linear-elastic Mohr-Coulomb/Rankine failure "
           "index (fem.failure, the paper's phi and strengths) reaches 1, over the material's uniaxial strength "
           "(compare.gap.effects, Response.capacity_ratio)")
CAVEAT = ("the FEM strength is a heuristic (the volume mean of an elastic failure index), not a failure criterion: "
          "the local onset off the platen edges gives a cube / cylinder ratio of only 1.00-1.04 (local_onset_ratio). "
          "The fitted mu is conditional on that measure, on the FEM mesh, on the assumed nu and on the failure "
          "criterion (the paper's phi and strengths, not the mix's): see the sensitivity block for the ceiling of "
          "the ratio (fixed platens) per mesh and nu.")


def _strength_records(paths: list[Path]) -> tuple[list, dict[str, str], list[dict]]:
    """The strength tests (cube and cylinder records, not E-modulus runs) of each mix at one age, by their own
    fields (``shape``, ``mix``, ``age_days``), whatever the files are called; their keys (``record_keys``) and the
    mixes left out with the reason."""
    records, _ = read_lab(paths)
    tests = [r for r in records if r.kind != "emod" and r.shape in ("cube", "cylinder")]
    chosen, left_out = [], []
    for mix in sorted({r.mix or "(no mix)" for r in tests}):
        own = [r for r in tests if (r.mix or "(no mix)") == mix and r.age_days is not None]
        ages = {a for a in {r.age_days for r in own} if {r.shape for r in own if r.age_days == a} >= {"cube", "cylinder"}}
        if not ages:
            left_out.append({"mix": mix, "reason": "no age with both cube and cylinder strength tests"})
            continue
        age = STRENGTH_AGE_DAYS if STRENGTH_AGE_DAYS in ages else max(ages)
        chosen += [r for r in own if r.age_days == age]
    keys = record_keys([r.source for r in chosen])
    return chosen, {keys[r.source]: r for r in chosen}, left_out


def strength_ratio_check(paths: list[Path], out: Path, progress: Callable[[str], None] = print,
                         sensitivity: bool = True, uncertainty: bool = True) -> dict:
    """Platen friction fitted to the cube and cylinder strengths of all mixes but one, the held-out mix's ratio
    predicted; for every mix in turn. Uses the strength tests of each mix at 28 days (``LabRecord`` fields, not
    file names). Writes ``strength_ratio_check.json`` and the diagnosis of all mixes together into ``out/all``.

    ``sensitivity``: the ceiling of the ratio (fixed platens) and the ratio at the fitted mu on finer meshes and
    other Poisson's ratios (``SENSITIVITY_CELLS``, ``SENSITIVITY_NU``; about a minute and a half on 2 cores),
    the damage model's limit loads (``damage_ceiling``, about 10 min) and mu fitted on the plastic limit loads
    (``compare.studies.plastic_ratio``, about 4.6 min; the ratio at the fitted mu also with a tension cut-off at the Model
    Code f_ctm of ``concrete_like``);
    ``uncertainty`` False skips the bootstrap of the all-mixes fit."""
    start = time.perf_counter()
    out = Path(out)
    records, by_key, left_out = _strength_records(paths)
    if not records:
        raise ValueError(f"no mix with both cube and cylinder strength tests in {', '.join(map(str, paths))}")
    files = [r.source for r in records]
    meta = {k: {"mix": r.mix or "(no mix)", "shape": r.shape, "age_days": r.age_days} for k, r in by_key.items()}
    mixes = sorted({m["mix"] for m in meta.values()})
    options = {"effects": ["friction"], "features_used": ["peak_stress_Pa"]}
    together = diagnose(files, out=out / "all", progress=progress, uncertainty=uncertainty, **options)
    per_mix = {}
    for m in (mixes if len(mixes) > 1 else []):
        progress(f"strength ratio check: {m} held out")
        fit_on = [x for x in mixes if x != m]
        train = [glob.escape(k) for k, v in meta.items() if v["mix"] != m]
        r = diagnose(files, train=train, progress=lambda _: None, uncertainty=False, **options)
        per_mix[m] = {"fit_on": fit_on, "fit": _params(r), **_ratios(r, meta, m)}
    all_mixes = {"fit": _params(together), **_ratios(together, meta, None)}
    block = (_sensitivity(all_mixes["cylinder_aspect"], all_mixes["platen_mu"],
                          {m: v["measured_ratio"] for m, v in all_mixes["ratios"].items()}, progress)
             if sensitivity else None)
    used = [by_key[k] for k in together["specimens"] if k in by_key]
    measured = {m: v["measured_ratio"] for m, v in all_mixes["ratios"].items()}
    sizes, f_cm = (specimen_sizes(used), _mean_cylinder_strength(together, meta)) if sensitivity else (None, None)
    limit = damage_ceiling(sizes, f_cm, measured, progress) if sensitivity else None
    if sensitivity:
        f_ctm = concrete_like(f_cm, PLASTIC_FRICTION_ANGLE_DEG)["tensile_limit_Pa"]
        plastic = plastic_ratio_check(sizes, f_cm, measured, progress, tensile_strength_Pa=f_ctm)
    else:
        plastic = None
    caveat = CAVEAT + "".join(" " + b["summary"] for b in (block, limit, plastic) if b)
    all_mixes["verdict"] = f"{together['verdict']['text']}. Caveat: {caveat}"
    result = public({
        "mixes": mixes, "records": {k: meta[k] for k in sorted(meta)}, "mixes_left_out": left_out,
        "all_mixes": all_mixes,
        "leave_one_mix_out": per_mix,
        "leave_one_mix_out_note": None if per_mix else "one mix only: no other mix to fit mu on",
        "method": "FEM cube (H/D = 1) and cylinder (H/D of the records) with Coulomb platens, linear elastic, "
                  f"nu = {NU_DEFAULT:g}, {fx.FEM_CELLS} elements across; {MEASURE}: a heuristic measure of "
                  "capacity in which the confined platen zones carry more, not a failure criterion; the material "
                  "strength of each mix fitted on its records, mu shared. mu is conditional on the mesh, nu and "
                  "the failure criterion (sensitivity)",
        "caveat": caveat,
        "local_onset_ratio": _onset_ratio(together),
        "sensitivity": block,
        "damage_limit_loads": limit,
        "plastic_limit_loads": plastic,
        "run_time_s": time.perf_counter() - start,
    })
    if plastic is not None:
        plastic_plot(plastic, out / "plastic-ratio.png")
    write_json(out / "strength_ratio_check.json", result)
    return result


def _ratios(result: dict, meta: dict[str, dict], mix: str | None) -> dict:
    """Measured cube / cylinder strength ratio of each mix (``meta``: key -> mix and shape of its record), and the
    FEM's at the fitted mu."""
    spec = result["specimens"]
    mu = result["candidates"][0]["params"]["platen_mu"]["value"] if result["candidates"] else 0.0
    out = {}
    for m in sorted({meta[k]["mix"] for k in spec if k in meta}):
        if mix is not None and m != mix:
            continue
        of = {shape: [s["strength_Pa"] for k, s in spec.items() if k in meta and meta[k]["mix"] == m
                      and meta[k]["shape"] == shape and s["strength_Pa"]] for shape in ("cube", "cylinder")}
        if of["cube"] and of["cylinder"]:
            out[m] = {"measured_ratio": float(np.mean(of["cube"]) / np.mean(of["cylinder"])),
                      "n_cubes": len(of["cube"]), "n_cylinders": len(of["cylinder"])}
    aspect = _cylinder_aspect(result)
    predicted = _model_ratio(mu, aspect, "capacity_ratio")
    for row in out.values():
        row["predicted_ratio"] = predicted
        row["error_pct"] = 100 * (predicted / row["measured_ratio"] - 1)
    return {"platen_mu": mu, "cylinder_aspect": aspect, "ratios": out}


def _mean_cylinder_strength(result: dict, meta: dict[str, dict]) -> float:
    """Mean measured strength (Pa) of the cylinders of ``result``'s records (``meta``: key -> shape)."""
    return float(np.mean([s["strength_Pa"] for k, s in result["specimens"].items()
                          if k in meta and meta[k]["shape"] == "cylinder" and s["strength_Pa"]]))


def _cylinder_aspect(result: dict) -> float:
    """Mean slenderness H / D of the cylinders' FEM specimens."""
    return float(np.mean([s["model_spec"]["aspect"] for s in result["specimens"].values()
                          if (s.get("model_spec") or {}).get("kind") == "cylinder"]))


def _model_ratio(mu: float, aspect: float, measure: str) -> float:
    cond = "coulomb" if mu > 0 else "both-frictionless"
    cube = fx.fem_response(fx.FemSpec("prism", 1.0, NU_DEFAULT, cond, mu))
    cyl = fx.fem_response(fx.FemSpec("cylinder", aspect, NU_DEFAULT, cond, mu))
    return getattr(cube, measure) / getattr(cyl, measure)


def _onset_ratio(result: dict) -> dict:
    aspect = _cylinder_aspect(result)
    return {f"mu_{m:g}": _model_ratio(m, aspect, "onset_ratio") for m in (0.0, 0.1, 0.2, 0.3, 0.5)}


def capacity(kind: str, aspect: float, nu: float, condition: str, mu: float | None, cells: int) -> float:
    """``Response.capacity_ratio`` of compare.gap.effects (the same measure, ``MEASURE``) on a mesh of ``cells``
    elements across: compare.gap.effects fixes its mesh (FEM_CELLS), so the sensitivity solves here."""
    from fem.failure import failure_index, principal_stresses
    from fem.params import FailureCriterion
    from fem.specimens import SpecimenShape, element_jacobians, solve_specimen

    criterion = FailureCriterion()
    lateral = 0.1
    shape = (SpecimenShape.cylinder(lateral, round(aspect, 3) * lateral) if kind == "cylinder"
             else SpecimenShape.prism(lateral, lateral, round(aspect, 3) * lateral))
    s = solve_specimen(shape, 1e9, nu, condition, mu, cells_across=cells, method="direct")
    mesh = s.system.cube.mesh
    index, _ = failure_index(principal_stresses(s.stress_Pa), criterion)
    weights = element_jacobians(mesh)[:, 8:].mean(axis=1)
    mean = float(np.average(index[mesh.t].mean(axis=0), weights=weights))
    return s.platen_stress_Pa / mean / criterion.uniaxial_compressive_strength_Pa


def _sensitivity(aspect: float, mu: float, measured: dict[str, float], progress: Callable[[str], None]) -> dict:
    """The ceiling of the cube / cylinder ratio (both fixed platens: the ratio rises monotonically with mu from 1
    at mu = 0 to it) on each mesh and nu, the FEM ratio at the fitted ``mu`` (one parameter varied at a time about
    the diagnosis' FEM_CELLS and NU_DEFAULT) and the mixes whose measured ratio lies above the ceiling."""
    start = time.perf_counter()
    progress(f"strength ratio check: sensitivity to the mesh ({SENSITIVITY_CELLS}) and nu ({SENSITIVITY_NU})")
    cube, cyl, ceiling, unreachable = {}, {}, {}, {}
    for cells in SENSITIVITY_CELLS:
        c = f"cells_{cells}"
        cube[c], cyl[c], ceiling[c], unreachable[c] = {}, {}, {}, {}
        for nu in SENSITIVITY_NU:
            n = f"nu_{nu:g}"
            a = capacity("prism", 1.0, nu, "fixed", None, cells)
            b = capacity("cylinder", aspect, nu, "fixed", None, cells)
            cube[c][n], cyl[c][n], ceiling[c][n] = a, b, a / b
            unreachable[c][n] = sorted(m for m, r in measured.items() if r > a / b)
    at_mu = {}
    for cells, nu in [(x, NU_DEFAULT) for x in SENSITIVITY_CELLS] + [(fx.FEM_CELLS, x) for x in SENSITIVITY_NU
                                                                     if x != NU_DEFAULT]:
        ratio = (capacity("prism", 1.0, nu, "coulomb", mu, cells) / capacity("cylinder", aspect, nu, "coulomb", mu,
                                                                              cells) if mu > 0 else 1.0)
        at_mu[f"cells_{cells}"] = at_mu.get(f"cells_{cells}", {})
        at_mu[f"cells_{cells}"][f"nu_{nu:g}"] = ratio
    finest = f"cells_{max(SENSITIVITY_CELLS)}"
    lines = []
    for n in ceiling[finest]:
        above = unreachable[finest][n]
        lines.append(f"nu = {n[3:]}: ceiling {ceiling[finest][n]:.3f}, "
                     + (f"{', '.join(above)} above it (cannot be reached by any mu)" if above else
                        "every measured ratio below it"))
    summary = (f"On the finest mesh ({max(SENSITIVITY_CELLS)} elements across) the fixed-platen ceiling of the ratio "
               f"is, at " + "; ".join(lines) + " (measured " +
               ", ".join(f"{m} {r:.3f}" for m, r in sorted(measured.items())) + ").")
    return {
        "measure": MEASURE, "cylinder_aspect": aspect, "cells": list(SENSITIVITY_CELLS), "nu": list(SENSITIVITY_NU),
        "ceiling_ratio": ceiling, "cube_capacity_fixed": cube, "cylinder_capacity_fixed": cyl,
        "measured_ratio": measured, "above_ceiling": unreachable,
        "fitted_mu": mu, "fitted_mu_at": {"cells": fx.FEM_CELLS, "nu": NU_DEFAULT},
        "ratio_at_fitted_mu": at_mu,
        "ratio_at_fitted_mu_note": "the FEM ratio at the mu fitted on the diagnosis' mesh and nu, on the other "
                                   "meshes (nu = 0.2) and nu (the diagnosis' mesh): the prediction that mu would "
                                   "give there; mu itself is refitted only on the diagnosis' mesh and nu",
        "summary": summary, "run_time_s": time.perf_counter() - start,
    }


DAMAGE_CELLS = (4, 8, 12)
"""Elements across the specimens of the damage-model limit loads (``damage_ceiling``)."""
DAMAGE_MATERIALS = {"paper": (0.0, 30.0), "mix": (30.0,)}
"""Materials of those limit loads and their shear-onset friction angles (deg): the paper's strengths and fracture
energy (``DamageConfig`` defaults), Tresca (the paper's reading) and Mohr-Coulomb; and a normal concrete of the
mixes' mean cylinder strength (``concrete_like``), Mohr-Coulomb (with Tresca its fixed-platen ratio was 1.014 /
1.004 / 1.004 at 4 / 8 / 12 elements on the BAM mixes, and those runs took about 9 min on 2 cores; the
Mohr-Coulomb ones take about 1.5 min)."""
DAMAGE_STRENGTHS = ("tensile_limit_Pa", "shear_limit_Pa", "shear_retention_Pa", "fracture_energy_J_per_m2")
"""The material fields of a damage run reported with each limit load."""


def concrete_like(f_cm_Pa: float, friction_angle_deg: float) -> dict:
    """Damage-model strengths (``fem.damage.DamageConfig`` fields, SI) of a normal concrete of mean cylinder
    strength ``f_cm_Pa``, after the fib Model Code 2010 (section 5.1.5): tensile strength
    f_ctm = 0.30 (f_cm - 8 MPa)^(2/3) up to C50, 2.12 ln(1 + f_cm / 10 MPa) above (eq. 5.1-3a, b, MPa);
    fracture energy G_F = 73 f_cm^0.18 J/m^2 (eq. 5.1-9, f_cm in MPa); the shear-onset cohesion that gives f_cm in
    uniaxial compression, f_s = f_cm (1 - sin phi) / (2 cos phi) (``fem.damage``: Tresca f_cm / 2); and the paper's
    shear retention ratio beta = tau_r / f_s (4.5 / 10.5)."""
    f_cm = f_cm_Pa / 1e6
    if not 20.0 <= f_cm <= 128.0:
        raise ValueError(f"f_cm_Pa = {f_cm_Pa:g} is not allowed: the mean cylinder strength of a Model Code 2010 "
                         "concrete, C12 to C120, lies between 2e7 and 1.28e8 [unit: Pa]")
    f_ctm = 0.30 * (f_cm - 8.0) ** (2.0 / 3.0) if f_cm <= 58.0 else 2.12 * math.log(1.0 + f_cm / 10.0)
    phi = math.radians(friction_angle_deg)
    f_s = f_cm_Pa * (1.0 - math.sin(phi)) / (2.0 * math.cos(phi))
    defaults = DamageConfig.model_fields
    beta = defaults["shear_retention_Pa"].default / defaults["shear_limit_Pa"].default
    return {"tensile_limit_Pa": f_ctm * 1e6, "shear_limit_Pa": f_s, "shear_retention_Pa": beta * f_s,
            "fracture_energy_J_per_m2": 73.0 * f_cm**0.18, "friction_angle_deg": friction_angle_deg}


def specimen_sizes(records: list) -> dict[str, float]:
    """Mean cube side and cylinder diameter and height (m) of the strength ``records`` (``LabRecord``)."""
    def mean(shape: str, name: str) -> float:
        values = [getattr(r, name) for r in records if r.shape == shape and getattr(r, name)]
        if not values:
            raise ValueError(f"no {shape} record gives its {name} [unit: m]: the damage limit loads need the "
                             "specimens' size")
        return float(np.mean(values))

    return {"cube_side_m": mean("cube", "side_m"), "cylinder_diameter_m": mean("cylinder", "diameter_m"),
            "cylinder_height_m": mean("cylinder", "height_m")}


def damage_ceiling(sizes: dict[str, float], f_cm_Pa: float, measured: dict[str, float],
                   progress: Callable[[str], None] = print) -> dict:
    """The cube / cylinder strength ratio from real limit loads: the peak platen stress of the damage model
    (``fem.damage``) on the records' cube and cylinder (``sizes``, ``specimen_sizes``) under fixed platens (full
    end restraint: the ceiling that friction can reach) and frictionless ones (the floor), for each material and
    shear onset of ``DAMAGE_MATERIALS`` (the paper's strengths; a concrete of mean cylinder strength ``f_cm_Pa``,
    ``concrete_like``) and mesh of ``DAMAGE_CELLS``. The peak is
    that of a converged step; a run that failed to converge before its peak is marked."""
    from fem.damage_solve import DamageSolver
    from fem.elasticity import assemble
    from fem.specimens import SpecimenShape, specimen_mesh

    start = time.perf_counter()
    if not math.isfinite(f_cm_Pa):
        raise ValueError(f"f_cm_Pa = {f_cm_Pa} is not allowed: the mixes' mean cylinder strength, a finite "
                         "number of Pa (no cylinder record has a strength?)")
    concrete_like(f_cm_Pa, DAMAGE_MATERIALS["mix"][0])  # a strength it refuses stops here, before any run
    side = sizes["cube_side_m"]
    shapes = {"cube": SpecimenShape.prism(side, side, side),
              "cylinder": SpecimenShape.cylinder(sizes["cylinder_diameter_m"], sizes["cylinder_height_m"])}
    materials = {"paper": lambda phi: {"friction_angle_deg": phi}, "mix": lambda phi: concrete_like(f_cm_Pa, phi)}
    systems = {}  # (shape, cells) -> (stiffness system, section area): the same for every material

    def system_of(name: str, cells: int):
        if (name, cells) not in systems:
            mesh = specimen_mesh(shapes[name], cells)
            systems[name, cells] = (assemble(mesh, TYPICAL_E_PA, NU_DEFAULT), mesh.volume_m3 / shapes[name].height_m)
        return systems[name, cells]

    rows = []
    for material, angles in DAMAGE_MATERIALS.items():
        for phi in angles:
            strengths = materials[material](phi)
            config = DamageConfig(**strengths, stop_fraction=0.9, max_iter=150)
            for cells in DAMAGE_CELLS:
                row = {"material": material, "friction_angle_deg": phi, "cells": cells,
                       "strengths": {k: v for k, v in config.model_dump().items() if k in DAMAGE_STRENGTHS}}
                for name in shapes:
                    system, area = system_of(name, cells)
                    for bc in ("fixed", "both-frictionless"):
                        run = DamageSolver(system, bc, config).run(progress=lambda _: None)
                        key = f"{name}_{'fixed' if bc == 'fixed' else 'frictionless'}"
                        row[f"{key}_peak_Pa"] = run.peak.force_N / area
                        first = run.first_nonconverged_step
                        row[f"{key}_converged_to_peak"] = first is None or first > run.peak.step
                row["ceiling_ratio"] = row["cube_fixed_peak_Pa"] / row["cylinder_fixed_peak_Pa"]
                row["floor_ratio"] = row["cube_frictionless_peak_Pa"] / row["cylinder_frictionless_peak_Pa"]
                row["above_ceiling"] = sorted(m for m, r in measured.items() if r > row["ceiling_ratio"])
                rows.append(row)
                progress(f"strength ratio check: damage limit loads, {material} strengths, phi = {phi:g} deg, "
                         f"{cells} cells: ratio {row['floor_ratio']:.3f} (frictionless) to {row['ceiling_ratio']:.3f} "
                         "(fixed)")
    finest = [r for r in rows if r["cells"] == max(DAMAGE_CELLS)]

    def ceilings(material: str, phi: float) -> str:
        return ", ".join(format(r["ceiling_ratio"], ".3f") for r in rows
                         if r["material"] == material and r["friction_angle_deg"] == phi)

    cells = ", ".join(str(c) for c in DAMAGE_CELLS)
    named = {"paper": "the paper's strengths", "mix": f"a concrete of the mixes' f_cm = {f_cm_Pa / 1e6:.1f} MPa"}
    summary = ("Real limit loads (the damage model's peak on the records' "
               f"{side * 1e3:.0f} mm cube and {sizes['cylinder_diameter_m'] * 1e3:.0f} x "
               f"{sizes['cylinder_height_m'] * 1e3:.0f} mm cylinder): the cube / cylinder ratio under fixed platens "
               "is " + "; ".join(f"{ceilings(m, phi)} at {cells} elements across with {named[m]} and a shear onset "
                                 f"of phi = {phi:g} deg" for m, angles in DAMAGE_MATERIALS.items() for phi in angles)
               + " (frictionless: " + ", ".join(sorted({format(r["floor_ratio"], ".3f") for r in rows})) + ")"
               + _trend(rows)
               + (", and on the finest mesh the measured ratios lie above it for "
                  + "; ".join(f"{r['material']} strengths, phi = {r['friction_angle_deg']:g} deg ("
                              + ", ".join(r["above_ceiling"]) + ")" for r in finest if r["above_ceiling"])
                  if any(r["above_ceiling"] for r in finest) else "")
               + ". End restraint alone explains the measured ratios only as far as the damage model's ceiling "
                 "reaches them.")
    return {"method": "fem.damage on the records' cube and cylinder (mean sizes; the same number of elements "
                      "across each, so the cylinder's are smaller by its diameter / the cube's side), E = "
                      f"{TYPICAL_E_PA:g} Pa (a typical concrete; the Model Code's E_ci of the mix would be "
                      "21.5 GPa (f_cm / 10 MPa)^(1/3)), nu = "
                      f"{NU_DEFAULT:g}; materials: the paper's tensile limit, shear limit, fracture energy and shear "
                      "retention (DamageConfig defaults), and a Model Code 2010 concrete of the mixes' mean "
                      "cylinder strength (concrete_like; the Model Code's f_cm is that of 150 x 300 mm cylinders, "
                      "the records' are as measured); peak platen stress over the section's area",
            "sizes_m": sizes, "f_cm_Pa": f_cm_Pa, "rows": rows, "measured_ratio": measured,
            "summary": summary, "run_time_s": time.perf_counter() - start}


def _trend(rows: list[dict]) -> str:
    """How the fixed-platen ceiling moves with the mesh, per material and friction angle, as measured in ``rows``."""
    parts = []
    for material, angles in DAMAGE_MATERIALS.items():
        for phi in angles:
            c = [r["ceiling_ratio"] for r in sorted(rows, key=lambda r: r["cells"])
                 if r["material"] == material and r["friction_angle_deg"] == phi]
            if len(c) < 2:
                continue
            steps = np.diff(c)
            how = "falls" if np.all(steps < 0) else "rises" if np.all(steps > 0) else "is not monotone"
            parts.append(f"with {material} strengths at phi = {phi:g} deg it {how} as the mesh is refined")
    return (": " + "; ".join(parts)) if parts else ""


PAPER_CUBE = {"side_m": paper_value("cube_side"), "E_crosshead_Pa": paper_value("lab_E"),
              "strength_Pa": paper_value("lab_strength"), "calibrated_kn_N_m": paper_value("calibrated_kn"),
              "source": "Yu, Tung & Weng (2008), sections 3 and 5 (crosshead E, no extensometer; calibrated kn); "
                        "the numbers from compare.paper"}
TYPICAL_E_PA = 30e9
"""A typical modulus of a normal concrete or mortar (Pa), to show the compliance it would take."""


def diagnose_paper(out: Path, compliance_reference_m_N: float | None = None,
                   progress: Callable[[str], None] = print) -> dict:
    """The paper's lab test diagnosed: one crosshead record of a 5 cm cube (E, strength) against the FEM of
    the cube with its own modulus and strength. Writes the diagnosis into ``out`` and ``paper.json`` /
    ``paper-modulus.png``: the specimen modulus and the calibrated kn as functions of the machine compliance,
    at ``compliance_reference_m_N`` (e.g. the BAM press's, from ``emod_check``) where given."""
    start = time.perf_counter()
    out = Path(out)
    p = PAPER_CUBE
    side, E, strength = p["side_m"], p["E_crosshead_Pa"], p["strength_Pa"]
    area, height = side**2, side
    stress = np.linspace(0.0, strength, 200)
    meta = {"height_m": height, "area_m2": area}
    lab = Curve(stress / E, stress, failed=True, post_peak=False, label="paper lab cube", meta=meta)
    spec = fx.FemSpec("prism", 1.0, 0.2)
    base = ElasticBase(spec, None, None, stress, True, meta, label="linear-elastic FEM cube 5 cm")
    case = Case("paper-cube-5cm", lab, base, ("E_tan50_Pa", "peak_stress_Pa"), "paper", free_E=True,
                free_ucs=True, E_guess=E, ucs_guess=strength)
    result = analyse([case], None, ["seating", "compliance", "friction"], progress)
    sim = {"kind": "fem-specimens", "description": "linear-elastic FEM of the 5 cm cube, frictionless platens, "
           "nu = 0.2, its modulus and strength fitted (the paper gives E and the strength only)"}
    diagnosis = complete(result, [case], sim, [], out, start)
    fixed = fx.fem_response(fx.FemSpec("prism", 1.0, 0.2, "fixed")).E_ratio
    k_app = E * area / height

    def specimen_E(C: float, ratio: float) -> float:
        return height / (area * (1 / k_app - C)) / ratio

    C_typical = 1 / k_app - height / (area * TYPICAL_E_PA)
    conclusion = {
        "crosshead_stiffness_N_m": k_app,
        "E_specimen_lower_bound_Pa": specimen_E(0.0, fixed),
        "E_specimen_lower_bound_note": "no machine compliance and fully restrained platens (FEM E_app / E = "
                                       f"{fixed:.4f} for the cube, nu = 0.2); any compliance raises it",
        "E_specimen_upper_bound_Pa": None,
        "upper_bound_note": "none from this record: E_specimen -> infinity as C -> 1 / k = "
                            f"{1 / k_app:.4g} m/N",
        "compliance_for_typical_E_m_N": C_typical,
        "typical_E_Pa": TYPICAL_E_PA,
        "kn_scaling": "the DEM's E is linear in kn (Fig. 12, compare.studies.sweeps): kn for the specimen = calibrated kn "
                      f"x E_specimen / {E / 1e9:.4g} GPa",
    }
    if compliance_reference_m_N is not None:
        C = compliance_reference_m_N
        conclusion["at_reference_compliance"] = {
            "compliance_m_N": C, "note": "the compliance fitted on the BAM press's E-modulus runs: another "
                                         "machine, an assumption, not a measurement of the paper's",
            "E_specimen_frictionless_Pa": specimen_E(C, 1.0), "E_specimen_fixed_platens_Pa": specimen_E(C, fixed),
            "kn_N_m_frictionless": p["calibrated_kn_N_m"] * specimen_E(C, 1.0) / E,
            "kn_N_m_fixed_platens": p["calibrated_kn_N_m"] * specimen_E(C, fixed) / E,
        }
    _paper_plot(out / "paper-modulus.png", specimen_E, k_app, fixed, compliance_reference_m_N, p)
    result = public({"paper": p, "diagnosis": {"verdict": diagnosis["verdict"], "messages": diagnosis["messages"],
                                               "candidates": diagnosis["candidates"]},
                     "conclusion": conclusion, "files": {"plot": "paper-modulus.png",
                                                         "diagnosis": "diagnosis.html"}})
    write_json(out / "paper.json", result)
    return result


def _paper_plot(path: Path, specimen_E, k_app: float, fixed: float, C_ref: float | None, p: dict) -> None:
    C = np.linspace(0.0, 0.9 / k_app, 200)
    fig, ax = plt.subplots(figsize=(7, 4.4), constrained_layout=True)
    for ratio, label in ((1.0, "frictionless platens"), (fixed, "fixed platens")):
        ax.plot(C * 1e9, [specimen_E(c, ratio) / 1e9 for c in C], label=f"E specimen, {label}")
    if C_ref is not None:
        ax.axvline(C_ref * 1e9, color="black", ls="--", lw=1, label=f"BAM press C = {C_ref * 1e9:.3g} mm/MN")
    E_GPa = p["E_crosshead_Pa"] / 1e9
    ax.axhline(E_GPa, color="0.5", ls=":", label=f"paper's crosshead E = {E_GPa:.4g} GPa")
    ax.set_yscale("log")
    ax.set_xlabel("machine compliance C (mm/MN = 1e-9 m/N)")
    ax.set_ylabel("specimen modulus (GPa)")
    right = ax.secondary_yaxis("right", functions=(lambda e: e * p["calibrated_kn_N_m"] / 1e9 / E_GPa,
                                                   lambda k: k * E_GPa / (p["calibrated_kn_N_m"] / 1e9)))
    right.set_ylabel("kn for that modulus (GN/m per m)")
    ax.set_title("5 cm cube, one crosshead record: specimen modulus against the unknown compliance", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
