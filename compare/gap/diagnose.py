"""The sim-to-real diagnosis of lab records against a simulation (a FEM or DEM result, or the FEM of each
record's own specimen): where the gap is, which unmodelled effect explains it, how far it shrinks on the records
fitted and on held-out ones (the method: docs/diagnosis.md). Returns its result; ``write_diagnosis`` writes the
JSON and the pictures, the caller the page (``reports.diagnosis``)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

from atomicfiles import json_ready, write_json
from compare.gap import dem_tables
from compare.gap.basemodels import load_sim
from compare.gap.cases import Case
from compare.gap.features import BY_NAME, NAMES
from compare.gap.fit import BOOTSTRAP_MIN, SHARED_ERROR_NOTE, bootstrap, shares_model_error
from compare.gap.intervals import profile_intervals
from compare.gap.plots import plot_curves, plot_features, plot_scores
from compare.gap.rank import (
    MOST,
    RESOLVED,
    THRESHOLD,
    candidates_for,
    common_features,
    dem_check,
    held_out_all,
    rank,
    scale_uncertainty,
)
from compare.gap.records import NU_DEFAULT, lab_cases, read_lab
from compare.gap.resolvability import resolvability
from compare.gap.specimens import specimen_entries
from compare.gap.verdict import TIE, candidate_entry, locate_gap, verdict_of


def analyse(cases: list[Case], train: list[str] | None = None, allowed: list[str] | None = None,
            progress: Callable[[str], None] = print, threshold: float = THRESHOLD, held: bool = True,
            uncertainty: bool = True) -> dict:
    """Where, which effect, how far it shrinks (train and held out); the verdict. Returns a JSON-ready dict
    (``Fit`` objects under ``_fits`` for the report).

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    train : list of str or None
        The keys of the records to fit; None: all, with cross-validation for the held-out numbers.
    allowed : list of str or None
        The candidate effects; None for all that apply.
    progress : callable
        Receives one-line progress messages.
    threshold : float
        Smallest score (BIC difference, 1) of a diagnosed effect.
    held : bool
        Compute the held-out numbers.
    uncertainty : bool
        Bootstrap the best candidate over the specimens.

    Returns
    -------
    dict
        ``where``, ``candidates``, ``verdict``, ``messages``, ``criterion`` and ``records``; misfits 1, shrinks %,
        moduli and strengths Pa, parameters in their units.

    Raises
    ------
    ValueError
        An unknown effect in ``allowed``.
    """
    keys = [c.key for c in cases]
    train_keys = keys if train is None else train
    train_cases = [c for c in cases if c.key in train_keys]
    test_cases = [c for c in cases if c.key not in train_keys]
    effects = candidates_for(cases, allowed)
    common_features(cases, effects)
    progress(f"diagnosis: {len(train_cases)} records fitted, {len(test_cases)} held out; "
             f"candidates {', '.join(e.name for e in effects)}")
    ranking = rank(train_cases, effects, progress)
    fits, scores = ranking["fits"], ranking["scores"]
    scale_uncertainty(fits, ranking["dispersion"])
    base = fits["none"]
    for k, f in fits.items():
        if k != "none":
            profile_intervals(train_cases, f)
    ordered = sorted((k for k in fits if k != "none"), key=lambda k: -scores[k])
    if uncertainty and len(train_cases) >= BOOTSTRAP_MIN and ordered and scores[ordered[0]] >= threshold:
        top = fits[ordered[0]]
        top.bootstrap_sigma = bootstrap(train_cases, top.candidate, top)
        top.bootstrap_note = SHARED_ERROR_NOTE if shares_model_error(train_cases) else None
    cross = {}
    if held:
        cross = held_out_all(cases, train, test_cases, train_cases, fits, ordered, progress)
    candidates = []
    for k in ordered:
        f = fits[k]
        candidates.append(candidate_entry(f, base, scores[k], ranking["bic"][k], cross.get(k)))
    resolvable = resolvability(train_cases, effects, base, threshold)
    verdict, messages = verdict_of(candidates, fits, scores, threshold, train_cases, resolvable)
    messages = ranking["messages"] + messages
    checked = dem_check(train_cases, fits[ordered[0]], base) if ordered and scores[ordered[0]] > 0 else None
    if isinstance(checked, list):
        candidates[0]["dem_run"] = {"lost_features": checked, "misfit_after": None, "score": None}
        messages.append(f"a DEM run at the fitted values of {ordered[0]} does not have {', '.join(checked)}: its "
                        "misfit there is not known (the table's runs all have them)")
    elif checked is not None:
        k = ordered[0]
        score = ranking["bic"]["none"] - (checked.chi2 / ranking["dispersion"]
                                          + checked.candidate.k * math.log(max(ranking["n"], 1)))
        candidates[0]["dem_run"] = {
            "at": {e.name: checked.values[e.name] for e in checked.candidate.effects if e.name in dem_tables.DEM_GRIDS},
            "misfit_after": checked.chi2, "score": score,
            "note": "the DEM run at the fitted values in place of its table's interpolation (dem_check)"}
        if scores[k] >= threshold > score:
            messages.append(f"a DEM run at the fitted values of {k} fits worse than its response table promised "
                            f"(misfit {checked.chi2:.4g} against {fits[k].chi2:.4g}, score {score:.3g} below "
                            f"{threshold:g}): the DEM's own steps between the table's runs are as large as the "
                            "effect; more specimens (records and packings) would tell")
    best = fits[candidates[0]["effect"]] if candidates and verdict["diagnosed"] else None
    where = locate_gap(train_cases, base)
    return {
        "where": where,
        "resolvability": resolvable,
        "candidates": candidates,
        "verdict": verdict,
        "messages": messages,
        "criterion": {
            "score": "BIC(model alone) - BIC(model + effect); BIC = chi2 / c + k ln n",
            "n_residuals": ranking["n"], "overdispersion_c": ranking["dispersion"], "threshold": threshold,
            "nuisance_parameters": ranking["n_nuisance"], "degrees_of_freedom": ranking["dof"],
            "outside_signature": "a residual outside the candidate's signature counts at its value without the "
                                 "effect where the fit made it smaller (no credit)",
            "pairs_when_best_single_removes_less_than": MOST,
            "pairs_when_best_single_leaves_per_residual_more_than": RESOLVED, "tie": TIE,
            "model_scatter": {c.base.label: c.base.scatter() for c in cases if c.base.scatter()},
            "model_scatter_note": "the model's own scatter per feature (1, in units of the feature's reference), "
                                  "added in quadrature to its declared resolution: a DEM's response-table steps "
                                  "and, for records that are not its own packing, two packings' difference",
        },
        "records": {"train": sorted(c.key for c in train_cases), "held_out": sorted(c.key for c in test_cases),
                    "held_out_method": ("--train split" if train is not None else
                                        f"{len(cross.get('_folds', []))}-fold cross-validation" if cross else None)},
        "_fits": fits,
        "_best": best,
        "_cross": cross,
    }


def diagnose(lab_paths: list[Path], sim: Path | None = None, train: list[str] | None = None, out: Path | None = None,
             progress: Callable[[str], None] = print, nu: float = NU_DEFAULT, effects: list[str] | None = None,
             features_used: list[str] | None = None, backend=None, threshold: float = THRESHOLD,
             extensometers: bool = True, uncertainty: bool = True, overrides: dict | None = None) -> dict:
    """Diagnose the gap between a simulation (FEM/DEM result folder or curve CSV; None: the FEM of each record's
    specimen) and lab records; write diagnosis.json and its PNGs into ``out`` (``write_diagnosis``).

    Parameters
    ----------
    lab_paths : list of Path
        Lab files or folders.
    sim : Path or None
        A FEM or DEM result folder or a curve CSV (``load_sim``); None for the FEM of each record's specimen.
    train : list of str or None
        Patterns of the records to fit, the rest held out; None: all fitted, 4-fold cross-validation for the held-out
        numbers.
    out : Path or None
        The output folder (DEM runs cached in ``out/dem-runs``); None writes nothing.
    progress : callable
        Receives one-line progress messages.
    nu : float
        Poisson's ratio of the FEM specimens (1).
    effects : list of str or None
        Candidates to try; None for all that apply.
    features_used : list of str or None
        Features compared; None for all both sides have.
    backend : Backend or None
        Where DEM runs execute.
    threshold : float
        Smallest score (BIC difference, 1) of a diagnosed effect.
    extensometers : bool
        False hides them on the training records too.
    uncertainty : bool
        False skips the bootstrap (the Jacobian's errors remain).
    overrides : dict or None
        Specimen fields where the files give none (``read_lab``: shape, lengths in m, age in days).

    Returns
    -------
    dict
        The JSON-ready result (``complete``).

    Raises
    ------
    ValueError
        An unknown feature or effect, no lab record, no usable record, or a ``train`` pattern that selects none.
    FileNotFoundError
        A ``sim`` folder without ``config.toml`` and ``summary.json``.
    """
    start = time.perf_counter()
    only = tuple(features_used) if features_used else None
    if only:
        unknown = set(only) - set(NAMES)
        if unknown:
            raise ValueError(f"unknown feature(s) {sorted(unknown)} (known: {', '.join(NAMES)})")
    records, bad = read_lab(lab_paths, overrides)
    if not records:
        raise ValueError(f"no lab record in {', '.join(map(str, lab_paths))}")
    model = load_sim(sim) if sim is not None else None
    folder = Path(out) / "dem-runs" if out is not None else None
    cases, skipped, train_keys = lab_cases(records, model, train, nu, only, folder, backend, progress, extensometers)
    if not cases:
        raise ValueError("no usable lab record: " + "; ".join(f"{s['record']}: {s['reason']}" for s in skipped))
    result = analyse(cases, train_keys, effects, progress, threshold, uncertainty=uncertainty)
    sim_info = ({"kind": model.kind, "path": str(model.path), "description": model.description} if model else
                {"kind": "fem-specimens", "description": f"linear-elastic FEM of each record's specimen, frictionless "
                 f"platens, nu = {nu:g}; modulus per specimen and strength per material fitted"})
    skipped += [{"record": b["file"], "reason": b["error"]} for b in bad]
    return complete(result, cases, sim_info, skipped, out, start)


def complete(result: dict, cases: list[Case], sim_info: dict, skipped: list[dict], out: Path | None,
             start: float) -> dict:
    """Add the specimens, the simulation, the feature definitions and the run time; write the files into ``out``
    (if given); return the JSON-ready result.

    Parameters
    ----------
    result : dict
        ``analyse``.
    cases : list of Case
        The records and their models.
    sim_info : dict
        ``kind`` and ``description`` of the simulation.
    skipped : list of dict
        ``record`` and ``reason`` of each record left out.
    out : Path or None
        The output folder; None writes nothing.
    start : float
        ``time.perf_counter()`` at the start (s).

    Returns
    -------
    dict
        ``public(result)``.
    """
    result["specimens"] = specimen_entries(cases, result)
    result["skipped_records"] = skipped
    result["sim"] = sim_info
    result["features"] = {f.name: {"unit": f.unit, "phase": f.phase, "scale": f.scale, "reference": f.reference,
                                   "description": f.description} for f in BY_NAME.values()}
    result["run_time_s"] = time.perf_counter() - start
    if out is not None:
        write_diagnosis(result, cases, Path(out))
    return public(result)


FILES = {"json": "diagnosis.json", "html": "diagnosis.html", "curves": "diagnosis-curves.png",
         "features": "diagnosis-features.png", "scores": "diagnosis-scores.png"}
"""The files of a diagnosis in its folder; the page (``html``) is written by ``reports.diagnosis``."""


def write_diagnosis(result: dict, cases: list[Case], out: Path) -> dict:
    """Write ``diagnosis.json`` and the diagnosis's pictures into ``out``; returns the file names (``FILES``).

    Parameters
    ----------
    result : dict
        ``analyse`` with ``specimens`` etc. added (``complete``).
    cases : list of Case
        The records and their models.
    out : Path
        The output folder (created).

    Returns
    -------
    dict of str to str
        ``FILES``.
    """
    out.mkdir(parents=True, exist_ok=True)
    plot_curves(result, cases, out / FILES["curves"])
    plot_features(result, out / FILES["features"])
    plot_scores(result, out / FILES["scores"])
    data = public(result)
    data["files"] = dict(FILES)
    write_json(out / FILES["json"], data)
    return dict(FILES)


def public(result: dict) -> dict:
    """The JSON-ready part of a result (without the fit objects).

    Parameters
    ----------
    result : dict
        A result with ``_``-keys.

    Returns
    -------
    dict
        The other keys, NaN and infinities as None (``json_ready``).
    """
    return json_ready({k: v for k, v in result.items() if not k.startswith("_")})
