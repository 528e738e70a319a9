"""The diagnosis checked on the cube / cylinder strength ratio of mixes tested as both: platen friction (end
restraint and slenderness) fitted on some mixes with the FEM of the records' specimens, the held-out mix's ratio
predicted (leave one mix out). The FEM strength is a heuristic (the volume mean of the elastic failure index); the
FEM limit-load studies that check it are passed in (``compare.studies.cube_cylinder.limit_studies``)."""

from __future__ import annotations

import glob
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from atomicfiles import write_json
from compare.gap.diagnose import diagnose, public
from compare.gap.fem_responses import FEM_CELLS, FemSpec, fem_response
from compare.gap.records import NU_DEFAULT, read_lab, record_keys
from compare.gap.validate.emod import fitted_effect
from compare.runs import provenance

STRENGTH_AGE_DAYS = 28.0
"""Age of the strength tests compared (d); a mix without both shapes at this age uses the latest age that has both."""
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
                         limit_studies: Callable | None = None, uncertainty: bool = True) -> dict:
    """Platen friction fitted to the cube and cylinder strengths of all mixes but one, the held-out mix's ratio
    predicted; for every mix in turn. Uses the strength tests of each mix at 28 days (``LabRecord`` fields, not
    file names). Writes ``strength_ratio_check.json`` and the diagnosis of all mixes together into ``out/all``.

    ``limit_studies``: the FEM studies of the ratio that check the fit (``compare.studies.cube_cylinder.
    limit_studies``: the ratio's ceiling on finer meshes and other nu, the damage model's and the perfectly
    plastic concrete's limit loads; about 16 min on 2 cores), called as ``limit_studies(aspect, mu, measured,
    records, f_cm_Pa, out, progress, fitted_at)``; None leaves them out. ``uncertainty`` False skips the
    bootstrap of the all-mixes fit.

    Parameters
    ----------
    paths : list of Path
        Lab files or folders with cube and cylinder strength tests.
    out : Path
        The output folder.
    progress : callable
        Receives one-line progress messages.
    limit_studies : callable or None
        The FEM limit-load studies, as above.
    uncertainty : bool
        Bootstrap the all-mixes fit.

    Returns
    -------
    dict
        The content of ``strength_ratio_check.json``: ``all_mixes`` and ``leave_one_mix_out`` (``platen_mu``, 1;
        measured and predicted ratios, 1; ``error_pct``, %), ``local_onset_ratio`` (1) and the limit-load blocks.

    Raises
    ------
    ValueError
        No mix with both cube and cylinder strength tests.
    """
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
        per_mix[m] = {"fit_on": fit_on, "fit": fitted_effect(r), **_ratios(r, meta, m)}
    all_mixes = {"fit": fitted_effect(together), **_ratios(together, meta, None)}
    measured = {m: v["measured_ratio"] for m, v in all_mixes["ratios"].items()}
    block = limit = plastic = None
    if limit_studies is not None:
        used = [by_key[k] for k in together["specimens"] if k in by_key]
        fitted_at = {"cells": FEM_CELLS, "nu": NU_DEFAULT, "measure": MEASURE}
        block, limit, plastic = limit_studies(all_mixes["cylinder_aspect"], all_mixes["platen_mu"], measured, used,
                                              _mean_cylinder_strength(together, meta), out, progress, fitted_at)
    caveat = CAVEAT + "".join(" " + b["summary"] for b in (block, limit, plastic) if b)
    all_mixes["verdict"] = f"{together['verdict']['text']}. Caveat: {caveat}"
    result = public({
        "mixes": mixes, "records": {k: meta[k] for k in sorted(meta)}, "mixes_left_out": left_out,
        "all_mixes": all_mixes,
        "leave_one_mix_out": per_mix,
        "leave_one_mix_out_note": None if per_mix else "one mix only: no other mix to fit mu on",
        "method": "FEM cube (H/D = 1) and cylinder (H/D of the records) with Coulomb platens, linear elastic, "
                  f"nu = {NU_DEFAULT:g}, {FEM_CELLS} elements across; {MEASURE}: a heuristic measure of "
                  "capacity in which the confined platen zones carry more, not a failure criterion; the material "
                  "strength of each mix fitted on its records, mu shared. mu is conditional on the mesh, nu and "
                  "the failure criterion (sensitivity)",
        "caveat": caveat,
        "local_onset_ratio": _onset_ratio(together),
        "sensitivity": block,
        "damage_limit_loads": limit,
        "plastic_limit_loads": plastic,
        "run_time_s": time.perf_counter() - start,
        "provenance": provenance(),
    })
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
    cube = fem_response(FemSpec("prism", 1.0, NU_DEFAULT, cond, mu))
    cyl = fem_response(FemSpec("cylinder", aspect, NU_DEFAULT, cond, mu))
    return getattr(cube, measure) / getattr(cyl, measure)


def _onset_ratio(result: dict) -> dict:
    aspect = _cylinder_aspect(result)
    return {f"mu_{m:g}": _model_ratio(m, aspect, "onset_ratio") for m in (0.0, 0.1, 0.2, 0.3, 0.5)}
