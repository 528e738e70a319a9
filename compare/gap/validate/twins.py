"""Synthetic twins: lab-like records made by the workbench's own models with one effect switched on at a random
value (plus measurement noise and resampling), diagnosed blind; the confusion matrix and parameter recovery.

The kinds of twin (``TWINS``: on the FEM, on the DEM, lab series with every modulus unknown, another DEM
packing), their ranges (``RANGES``) and noise (``NOISE``), and what they found: docs/diagnosis.md."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from atomicfiles import atomic_path, write_json
from compare.gap import effects as fx
from compare.gap.cases import Case
from compare.gap.diagnose import analyse, public
from compare.gap.intervals import draws_rank
from compare.gap.resolvability import is_resolvable
from compare.gap.validate.coverage import (
    CONFIDENCE,
    SBC_DRAWS,
    TARGET,
    TELL_APART,
    coverage_summary,
    rank_histogram,
    twins_needed,
)
from compare.gap.validate.twin_makers import (
    DEM_SIZES,
    DEM_TWINS,
    NOISE,
    ON_DEM,
    RANGES,
    RECOVERY,
    SERIES_TWINS,
    TRUE_EFFECT,
    TWINS,
    TwinMaker,
    noise_rng,
    points,
    series_cases,
    twin_case,
)
from compare.runs import Backend, provenance
from plotting import pyplot

plt = pyplot()
CASES = 50
"""Twins per kind by default: with 45 of 50 inside, the Clopper-Pearson 90 % interval of a coverage is 80.1-96.0 %,
so 90 % is told from 80 % and 97 % (``compare.gap.validate.coverage.twins_needed``: 44 with 40 inside)."""
COSTLY = (*SERIES_TWINS, *DEM_TWINS, "dem_packing")
"""The kinds whose twins cost most (``costly_cases``): a lab series fits every specimen's modulus, a DEM twin is
a DEM run."""
CANNOT_TELL = "cannot tell"
"""What a twin's verdict named where its best effects tie (``compare.gap.verdict.TIE``): no effect, not a wrong one."""
RATIO_SHOWN = (0.25, 4.0)
"""Range of fitted / true values drawn as dots in the recovery plot; those beyond are drawn at its edge."""


def validate(cases_per_effect: int = CASES, seed: int = 0, out: Path | None = None, kinds: list[str] | None = None,
             backend=None, progress: Callable[[str], None] = print, dem_size: str = "quick",
             costly_cases: int | None = None, brackets: bool = False) -> dict:
    """Diagnose ``cases_per_effect`` blind twins of each kind; the coverage of their 90 % intervals, the rank
    histograms, the confusion matrix and parameter recovery.

    Writes ``twins.json``, ``twins.png`` and ``twins-sbc.png`` into ``out`` (the page: ``reports.twins``) (DEM runs
    cached in ``out/dem-runs``).

    Parameters
    ----------
    cases_per_effect : int
        Twins per kind.
    seed : int
        Seed of the effects' values and of the noise.
    out : Path or None
        The output folder; None writes nothing (FEM twins only).
    kinds : list of str or None
        The kinds of twin (``TWINS``); None for all.
    backend : Backend or None
        Where the DEM runs and the twins' diagnoses execute (None: serial, in this process).
    progress : callable
        Receives one-line progress messages.
    dem_size : str
        The DEM specimen of the twins made on the DEM (``DEM_SIZES``).
    costly_cases : int or None
        Twins per costly kind: the lab series (every modulus fitted, ``SERIES_TWINS``) and those re-run on the DEM
        (``DEM_TWINS``, ``dem_packing``); None: ``cases_per_effect``.
    brackets : bool
        Re-run each DEM twin at (1 -+ RECOVERY) x its value too (``TwinMaker.resolvability``: whether the DEM
        resolves it within 10 %).

    Returns
    -------
    dict
        The summary (``summarise``) with the run's settings, ``run_time_s`` (s) and every case.

    Raises
    ------
    ValueError
        An unknown ``dem_size``, or DEM twins without ``out``.
    """
    start = time.perf_counter()
    kinds = list(kinds or TWINS)
    if dem_size not in DEM_SIZES:
        raise ValueError(f"dem_size = {dem_size!r} is not one of {', '.join(DEM_SIZES)}")
    if out is None and any(k in ON_DEM or k in DEM_TWINS or k == "dem_packing" for k in kinds):
        raise ValueError("DEM twins need an output folder for their cached runs (out)")
    counts = {k: (costly_cases or cases_per_effect) if k in COSTLY else cases_per_effect for k in kinds}
    draws = {k: points([k], counts[k], seed)[k] for k in kinds}
    folder = Path(out) / "dem-runs" if out is not None else None
    with (backend or Backend("serial")).session() as b:  # one cluster: the DEM runs, then every twin's diagnosis
        TwinMaker(folder, b, progress, dem_size).prefetch(kinds, draws, brackets)
        jobs = [(kind, b.submit(diagnose_twin, kind, i, draws[kind][i], seed, folder, dem_size, brackets))
                for kind in kinds for i in range(counts[kind])]
        rows = []
        for n, (kind, job) in enumerate(jobs):
            rows.append(job.result())
            if n + 1 == len(jobs) or jobs[n + 1][0] != kind:
                mine = [r["diagnosis_time_s"] for r in rows if r["twin"] == kind]
                progress(f"twins {kind}: {len(mine)} diagnosed, {sum(mine):.1f} s of diagnosis "
                         f"({time.perf_counter() - start:.0f} s elapsed) on {b.describe()}")
    summary = summarise(rows, kinds)
    summary.update({"cases_per_effect": cases_per_effect, "cases_per_kind": counts, "seed": seed,
                    "dem_size": dem_size, "noise": NOISE, "ranges": RANGES,
                    "twins_needed": twins_needed(), "coverage_target_pct": [100 * x for x in TARGET],
                    "coverage_tell_apart_pct": [100 * x for x in TELL_APART],
                    "coverage_confidence": CONFIDENCE, "sbc_draws": SBC_DRAWS,
                    "recovery_tolerance": RECOVERY, "run_time_s": time.perf_counter() - start,
                    "load_average": list(os.getloadavg()),
                    "provenance": provenance(), "cases": rows})
    summary = public(summary)
    if out is not None:
        write_json(Path(out) / "twins.json", summary)
        plot(summary, Path(out) / "twins.png")
        plot_ranks(summary, Path(out) / "twins-sbc.png")
    return summary


_MAKERS: dict = {}
"""Each process's ``TwinMaker`` per (DEM-runs folder, specimen): its DEM models are built once per worker."""


def diagnose_twin(kind: str, i: int, u: np.ndarray, seed: int, folder: Path | None, dem_size: str = "quick",
                  brackets: bool = False) -> dict:
    """Twin ``i`` of ``kind`` made and diagnosed blind: one task of ``validate``, run wherever its backend puts
    it. Every twin meets its model as it was built (a DEM model's tables are left as they were by each diagnosis,
    ``compare.gap.rank.dem_check``), so the rows do not depend on which process diagnosed which twin, nor in
    which order.

    Parameters
    ----------
    kind : str
        One of ``TWINS``.
    i : int
        The twin's index.
    u : ndarray
        Its point in the unit square (``points``).
    seed : int
        Seed of the noise.
    folder : Path or None
        Where the DEM runs are cached (None: FEM twins only).
    dem_size : str
        The DEM specimen (``DEM_SIZES``).
    brackets : bool
        Re-run a DEM twin at (1 -+ RECOVERY) x its value too (``TwinMaker.resolvability``).

    Returns
    -------
    dict
        The twin's row (``_row``) with ``diagnosis_time_s`` (s).
    """
    t0 = time.perf_counter()
    if kind in SERIES_TWINS:
        cases, truth, moduli = series_cases(kind, i, u, noise_rng(seed, kind, i))
        result = analyse(cases, None, None, lambda _: None, held=False, uncertainty=False)
        row = _row(kind, i, truth, result, cases[-1].base, seed)
        row["E_relative_errors"] = _modulus_errors(result, cases, moduli)
    else:
        key = (None if folder is None else str(folder), dem_size)
        if key not in _MAKERS:
            _MAKERS[key] = TwinMaker(folder, None, lambda _: None, dem_size)
        maker = _MAKERS[key]
        base, clean, truth = maker.make(kind, i, u)
        case = twin_case(base, clean, noise_rng(seed, kind, i), f"{kind}-{i}")
        result = analyse([case], None, None, lambda _: None, held=False, uncertainty=False)
        row = _row(kind, i, truth, result, base, seed)
        if kind in DEM_TWINS and brackets:
            row.update(maker.resolvability(kind, u, case))
    row["diagnosis_time_s"] = time.perf_counter() - t0
    return row


def _row(kind: str, i: int, truth: dict, result: dict, base, seed: int = 0) -> dict:
    verdict = result["verdict"]
    named = verdict["effect"] if verdict["diagnosed"] else CANNOT_TELL if verdict["status"] == "cannot_tell" else "none"
    true_effect = TRUE_EFFECT.get(kind, kind)
    row = {"twin": kind, "i": i, "base": base.label, "true_effect": true_effect, "named": named,
           "status": verdict.get("status"), "suspected": verdict.get("suspected"), "tied": verdict.get("tied"),
           "wrong": named not in ("none", CANNOT_TELL, true_effect),
           "top_score": result["candidates"][0]["score"] if result["candidates"] else None,
           "truth": truth, "recovered": None, "fitted": None}
    row.update(_interval_row(kind, i, truth, result, true_effect, seed))
    if true_effect != "none":
        effect = fx.EFFECTS[true_effect]
        fitted = result["_fits"][true_effect].values[true_effect][effect.primary]
        actual = truth[true_effect][effect.primary]
        row["fitted"] = fitted
        row["true_value"] = actual
        row["relative_error"] = (fitted / actual - 1) if effect.param(effect.primary).choices is None else None
        row["recovered"] = (fitted == actual if effect.param(effect.primary).choices is not None
                            else abs(fitted / actual - 1) <= RECOVERY)
    return row


def _interval_row(kind: str, i: int, truth: dict, result: dict, true_effect: str, seed: int) -> dict:
    """The twin's 90 % intervals against the truth: for an effect twin, per parameter of the true effect's fit
    whether the true value is inside, the interval's width relative to it and the SBC rank of the truth
    (``draws_rank``), and whether the truth is a change the records resolve (``is_resolvable``); for a no-effect
    twin, per candidate effect whether its interval holds the no-change value."""
    res = result.get("resolvability", {})
    if true_effect == "none":
        held = {}
        for name, entry in res.items():
            iv = result["_fits"][name].intervals.get(name, {}).get(entry["param"]) if name in result["_fits"] else None
            if iv is not None:
                v0 = entry["no_change"]
                held[name] = bool(v0 in iv["set"]) if "set" in iv else bool(iv["lower"] <= v0 <= iv["upper"])
        return {"no_change_inside": held, "resolvable": None}
    effect = fx.EFFECTS[true_effect]
    ivs = result["_fits"][true_effect].intervals.get(true_effect, {})
    rng = np.random.default_rng([seed, TWINS.index(kind), i, 2])
    out = {"intervals": {}, "resolvable": (is_resolvable(res[true_effect], truth[true_effect][effect.primary])
                                           if true_effect in res else None)}
    for name, iv in ivs.items():
        p, actual = effect.param(name), truth[true_effect][name]
        if "set" in iv:
            out["intervals"][name] = {"inside": actual in iv["set"], "set": iv["set"], "true": actual}
            continue
        out["intervals"][name] = {
            "inside": bool(iv["lower"] <= actual <= iv["upper"]), "lower": iv["lower"], "upper": iv["upper"],
            "value": iv["value"], "true": actual,
            "relative_width": (iv["upper"] - iv["lower"]) / abs(actual) if actual else None,
            "rank": draws_rank(iv, p.to_unit(min(max(actual, p.lower), p.upper)), rng, SBC_DRAWS)}
    return out


def _modulus_errors(result: dict, cases: list[Case], moduli: dict) -> list[float]:
    """Relative errors of the specimen moduli fitted with the named effect (or with none) on the records modelled
    by the FEM (not the one with extensometers)."""
    verdict = result["verdict"]
    fit = result["_fits"][verdict["effect"] if verdict["diagnosed"] else "none"]
    out = []
    for c in cases:
        E = fit.nuisance[c.key]["E_Pa"]
        if E is not None:
            out.append(E / moduli[c.key] - 1)
    return out


def summarise(rows: list[dict], kinds: list[str]) -> dict:
    """Confusion matrix (twin kind x named effect), the share named right, and parameter recovery per kind.

    Parameters
    ----------
    rows : list of dict
        One row per twin.
    kinds : list of str
        The kinds of twin.

    Returns
    -------
    dict
        ``labels``, ``confusion`` (kind to named effect to count), ``per_kind`` (shares in %, median relative errors
        in 1) and ``target``.
    """
    labels = sorted({r["named"] for r in rows} | {TRUE_EFFECT.get(k, k) for k in kinds})
    matrix = {k: {lab: 0 for lab in labels} for k in kinds}
    for r in rows:
        matrix[r["twin"]][r["named"]] += 1
    per = {}
    for k in kinds:
        mine = [r for r in rows if r["twin"] == k]
        right = [r for r in mine if r["named"] == r["true_effect"]]
        rec = [r for r in mine if r["recovered"] is not None]
        errs = [abs(r["relative_error"]) for r in mine if r.get("relative_error") is not None]
        resolvable = [r for r in mine if r.get("resolvable")]
        judged = [r for r in mine if r.get("resolvable") is not None]
        per[k] = {"n": len(mine), "named_right_pct": 100 * len(right) / len(mine) if mine else None,
                  **_calibration(mine),
                  "recovered_pct": 100 * sum(r["recovered"] for r in rec) / len(rec) if rec else None,
                  "recovered_when_named_pct": (100 * sum(r["recovered"] for r in right if r["recovered"] is not None)
                                               / len(right) if right and rec else None),
                  "median_abs_relative_error": float(np.median(errs)) if errs else None,
                  "resolvable_pct": 100 * len(resolvable) / len(judged) if judged else None,
                  "median_abs_E_error": (float(np.median([abs(e) for r in mine for e in r["E_relative_errors"]]))
                                         if any(r.get("E_relative_errors") for r in mine) else None),
                  "recovered_when_resolvable_pct": (100 * sum(bool(r["recovered"]) for r in resolvable)
                                                    / len(resolvable) if resolvable else None)}
    return {"labels": labels, "confusion": matrix, "per_kind": per, "outside_target": outside_target(per),
            "target": ("coverage of the stated 90 % interval within 85-95 % per kind; the right effect named in "
                       ">= 90 % of the twins whose effect the records resolve; a wrong effect named in <= 5 % of all"),
            "earlier_target": "the right effect named in >= 90 % of the twins; its parameter within 10 %"}


def outside_target(per_kind: dict) -> dict:
    """How many kinds with a continuous true value (an SBC rank) have their primary coverage outside ``TARGET``,
    beside the number that intervals of exactly 90 % would leave outside with the same counts of twins
    (``compare.gap.validate.coverage.chance_in_target``): whether the misses are more than the count of twins
    explains.

    Parameters
    ----------
    per_kind : dict
        ``summarise``'s ``per_kind``.

    Returns
    -------
    dict
        ``kinds`` (those counted), ``outside`` (their names), ``expected_if_right`` (1) and, as the spread of that
        count, ``sd_if_right`` (1).
    """
    counted = [k for k, v in per_kind.items() if v.get("primary") in v.get("sbc", {})]
    chances = [v["coverage"][v["primary"]]["chance_in_target_pct"] / 100 for k, v in per_kind.items() if k in counted]
    return {"kinds": counted,
            "outside": [k for k in counted if not per_kind[k]["coverage"][per_kind[k]["primary"]]["meets_target"]],
            "expected_if_right": float(sum(1 - c for c in chances)),
            "sd_if_right": float(np.sqrt(sum(c * (1 - c) for c in chances)))}


def _calibration(mine: list[dict]) -> dict:
    """A kind's coverage (per parameter; the primary one first), rank histograms, right effect among the
    resolvable twins, wrong effect among all, and the median relative interval width."""
    out = {"coverage": {}, "sbc": {}}
    params = list(dict.fromkeys(name for r in mine for name in r.get("intervals", {})))
    for name in params:
        rows = [r["intervals"][name] for r in mine if name in r.get("intervals", {})]
        out["coverage"][name] = coverage_summary([x["inside"] for x in rows])
        ranks = [x["rank"] for x in rows if x.get("rank") is not None]
        if ranks:
            out["sbc"][name] = {**rank_histogram(ranks), "ranks": ranks}
        widths = [x["relative_width"] for x in rows if x.get("relative_width") is not None]
        out["coverage"][name]["median_relative_width"] = float(np.median(widths)) if widths else None
    held = [v for r in mine for v in r.get("no_change_inside", {}).values()]
    if held:
        out["coverage"]["no_change (every candidate)"] = coverage_summary(held)
    resolvable = [r for r in mine if r.get("resolvable")]
    wrong = [r for r in mine if r["wrong"]]
    out.update({
        "primary": params[0] if params else ("no_change (every candidate)" if held else None),
        "resolvable_count": len(resolvable),
        "named_right_when_resolvable_pct": (100 * sum(r["named"] == r["true_effect"] for r in resolvable)
                                            / len(resolvable) if resolvable else None),
        "named_right_when_resolvable_count": sum(r["named"] == r["true_effect"] for r in resolvable),
        "wrong_effect_pct": 100 * len(wrong) / len(mine) if mine else None, "wrong_effect_count": len(wrong),
        "not_resolvable_count": sum(r.get("status") == "not_resolvable" for r in mine),
        "cannot_tell_count": sum(r.get("status") == "cannot_tell" for r in mine),
        "cannot_tell_with_true_count": sum(r.get("status") == "cannot_tell" and r["true_effect"] in r["tied"]
                                           for r in mine)})
    return out


def plot(summary: dict, path: Path) -> None:
    """The confusion matrix and the fitted / true value of each twin's parameter (1), as a PNG.

    Parameters
    ----------
    summary : dict
        ``validate``.
    path : Path
        The PNG file (written atomically).
    """
    kinds, labels = list(summary["confusion"]), summary["labels"]
    M = np.array([[summary["confusion"][k][lab] for lab in labels] for k in kinds])
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    top = max(1, int(M.max()))
    left.imshow(M, cmap="Blues", vmin=0, vmax=top)  # from zero: a lone kind's single count is dark, not pale
    for i in range(len(kinds)):
        for j in range(len(labels)):
            left.text(j, i, str(M[i, j]), ha="center", va="center", fontsize=8,
                      color="white" if M[i, j] > top / 2 else "black")
    left.set_xticks(range(len(labels)), labels, rotation=35, ha="right", fontsize=8)
    left.set_yticks(range(len(kinds)), kinds, fontsize=8)
    left.set_xlabel("effect named by the diagnosis")
    left.set_ylabel("twin (effect switched on)")
    left.set_title("confusion matrix", fontsize=10)
    shown = [k for k in kinds if any(r["twin"] == k and r.get("relative_error") is not None for r in summary["cases"])]
    for x, k in enumerate(shown):
        ratios = [r["fitted"] / r["true_value"] for r in summary["cases"] if r["twin"] == k
                  and r.get("relative_error") is not None]
        jitter = np.linspace(-0.25, 0.25, len(ratios))
        ratios = np.asarray(ratios)
        inside = (ratios >= RATIO_SHOWN[0]) & (ratios <= RATIO_SHOWN[1])
        colour = f"C{x % 10}"
        right.scatter(x + jitter[inside], ratios[inside], s=12, color=colour)
        for beyond, edge, marker in ((ratios > RATIO_SHOWN[1], RATIO_SHOWN[1], "^"),
                                     (ratios < RATIO_SHOWN[0], RATIO_SHOWN[0], "v")):
            right.scatter(x + jitter[beyond], np.full(beyond.sum(), edge), s=30, marker=marker, color=colour)
    right.set_ylim(RATIO_SHOWN[0] / 1.1, RATIO_SHOWN[1] * 1.1)
    right.axhspan(1 - RECOVERY, 1 + RECOVERY, color="0.9", zorder=0)
    right.set_xticks(range(len(shown)), shown, rotation=30, ha="right", fontsize=8)
    right.set_yscale("log")
    right.set_ylabel("fitted / true value of the effect's parameter")
    right.set_title(f"parameter recovery (band: +- {100 * RECOVERY:g} %;\ntriangles: beyond {RATIO_SHOWN[0]:g} or "
                    f"{RATIO_SHOWN[1]:g}; dimension: the mode)", fontsize=9)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)


def plot_ranks(summary: dict, path: Path) -> None:
    """The SBC rank histogram of each kind's primary parameter (Talts et al. 2018), one panel per kind (a kind
    without a continuous true value says so), as a PNG:
    flat within its binomial band when the stated uncertainty is right, a U when it is too narrow, a hump when
    too wide, a slope when biased.

    Parameters
    ----------
    summary : dict
        ``validate``.
    path : Path
        The PNG file (written atomically).
    """
    from scipy import stats

    kinds = list(summary["per_kind"])
    cols = 4
    rows = max(1, -(-len(kinds) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), constrained_layout=True, squeeze=False)
    for ax in axes.ravel()[len(kinds):]:
        ax.axis("off")
    for ax, k in zip(axes.ravel(), kinds):
        v = summary["per_kind"][k]
        name = next((n for n in v["coverage"] if n in v["sbc"]), None)
        if name is None:  # no continuous true value: no rank (a discrete one, or no effect)
            cov = v["coverage"].get(v["primary"]) if v["primary"] else None
            ax.text(0.5, 0.5, f"{k}\nno continuous true value: no rank" + (
                f"\ncoverage {cov['inside']}/{cov['n']} ({v['primary']})" if cov else ""),
                ha="center", va="center", fontsize=8, transform=ax.transAxes)
            ax.axis("off")
            continue
        h = v["sbc"][name]
        edges = np.asarray(h["edges"])
        ax.bar(edges[:-1], h["counts"], width=np.diff(edges), align="edge", color="C0", edgecolor="white")
        n = sum(h["counts"])
        band = stats.binom.ppf([0.05, 0.95], n, 1 / len(h["counts"]))
        ax.axhspan(band[0], band[1], color="0.85", zorder=0)
        ax.axhline(h["expected"], color="0.4", lw=0.8)
        cov = v["coverage"][name]
        ax.set_title(f"{k}: {name}\ncoverage {cov['inside']}/{cov['n']}", fontsize=8)
        ax.set_xlabel(f"rank of the truth among {h['draws']} draws (1)", fontsize=7)
        ax.set_ylabel("twins (1)", fontsize=7)
        ax.tick_params(labelsize=7)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
