"""The diagnosis's pictures: lab, model before and model with the diagnosed effect for each record
(``plot_curves``), the misfit per feature and per phase before and after (``plot_features``), every candidate's
score (``plot_scores``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from atomicfiles import atomic_path
from compare.gap.cases import Candidate, predict
from compare.gap.features import PHASES, phase_shares
from plotting import pyplot

plt = pyplot()

MAX_PANELS = 12
"""Records drawn at most in ``plot_curves``."""


def _model_curves(result: dict, case):
    fits, best, cross = result["_fits"], result["_best"], result["_cross"]
    n0 = fits["none"].nuisance.get(case.key)
    if n0 is None:
        n0 = next((c["nuisance_before"][case.key] for k, c in cross.items()
                   if k != "_folds" and case.key in c.get("nuisance_before", {})), None)
    before = predict(case, Candidate(()), {}, n0.get("E_Pa"), n0.get("ucs_Pa")) if n0 is not None else None
    after = None
    if best is not None:
        nb = best.nuisance.get(case.key) or cross.get(best.candidate.name, {}).get("nuisance", {}).get(case.key)
        if nb is not None:
            after = predict(case, best.candidate, best.values, nb.get("E_Pa"), nb.get("ucs_Pa"))
    return before, after


def plot_curves(result: dict, cases: list, path: Path) -> None:
    """Lab, model alone and model with the diagnosed effect of each record (the first ``MAX_PANELS``), stress (MPa)
    against strain (mm/m), as a PNG.

    Parameters
    ----------
    result : dict
        ``analyse`` with its ``_fits``, ``_best`` and ``_cross``.
    cases : list of Case
        The records and their models.
    path : Path
        The PNG file (written atomically).
    """
    shown = cases[:MAX_PANELS]
    cols = min(4, len(shown))
    rows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False, constrained_layout=True)
    best = result["_best"]
    for ax, case in zip(axes.ravel(), shown):
        before, after = _model_curves(result, case)
        for curve, style, label in ((case.lab, {"color": "black", "lw": 1.2}, "lab (crosshead)"),
                                    (before, {"color": "0.5", "lw": 1.0, "ls": "--"}, "model"),
                                    (after, {"color": "tab:red", "lw": 1.0}, f"model + {best and best.candidate.name}")):
            if curve is not None:
                ax.plot((curve.strain - curve.strain[0]) * 1e3, curve.stress_Pa / 1e6, label=label, **style)
        held = "" if case.key in result["records"]["train"] else " (held out)"
        ax.set_title(f"{case.key}{held}", fontsize=8)
        ax.set_xlabel("strain (mm/m)", fontsize=8)
        ax.set_ylabel("stress (MPa)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    for ax in axes.ravel()[len(shown):]:
        ax.set_visible(False)
    if len(cases) > MAX_PANELS:
        fig.suptitle(f"first {MAX_PANELS} of {len(cases)} records", fontsize=9)
    _save(fig, path)


def plot_features(result: dict, path: Path) -> None:
    """The misfit per feature (resolutions^2) and its share per phase (1), model alone and with the diagnosed effect,
    as a PNG.

    Parameters
    ----------
    result : dict
        ``analyse``.
    path : Path
        The PNG file (written atomically).
    """
    before = result["where"]["per_feature_misfit"]
    best = result["candidates"][0] if result["candidates"] and result["verdict"]["diagnosed"] else None
    after = best["per_feature_after"] if best else {}
    names = sorted(before, key=lambda n: -before[n])
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.4), constrained_layout=True,
                                      gridspec_kw={"width_ratios": [3, 1.2]})
    x = np.arange(len(names))
    left.bar(x - 0.2, [before[n] for n in names], 0.4, color="0.6", label="model alone")
    if best:
        left.bar(x + 0.2, [after.get(n, 0.0) for n in names], 0.4, color="tab:red", label=f"+ {best['effect']}")
    left.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    left.set_yscale("symlog", linthresh=1.0)
    left.set_ylabel("misfit: sum of squared residuals (resolutions^2)")
    left.set_title("misfit per feature (training records)", fontsize=10)
    left.legend(fontsize=8)
    shares_before = result["where"]["phase_shares"]
    shares_after = phase_shares({n: math.sqrt(v) for n, v in after.items()}) if best else None
    bottoms = np.zeros(2 if best else 1)
    colours = plt.get_cmap("tab10")
    for i, phase in enumerate(PHASES):
        values = [shares_before[phase]] + ([shares_after[phase]] if best else [])
        right.bar(range(len(values)), values, bottom=bottoms, color=colours(i), label=phase)
        bottoms += values
    right.set_xticks(range(len(bottoms)), ["model alone"] + ([f"+ {best['effect']}"] if best else []), fontsize=8)
    right.set_ylabel("share of the misfit (1)")
    right.set_title("share per phase of the curve", fontsize=10)
    right.legend(fontsize=7)
    _save(fig, path)


def plot_scores(result: dict, path: Path) -> None:
    """Every candidate's score (BIC difference, 1) against the threshold, as a PNG.

    Parameters
    ----------
    result : dict
        ``analyse``.
    path : Path
        The PNG file (written atomically).
    """
    cands = result["candidates"]
    fig, ax = plt.subplots(figsize=(7, 0.45 * max(len(cands), 2) + 1.2), constrained_layout=True)
    y = np.arange(len(cands))
    ax.barh(y, [c["score"] for c in cands], color=["tab:red" if c["score"] >= result["criterion"]["threshold"]
                                                     else "0.6" for c in cands])
    ax.axvline(result["criterion"]["threshold"], color="black", ls="--", lw=1, label="threshold")
    ax.set_yticks(y, [c["effect"] for c in cands], fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("symlog", linthresh=10.0)
    ax.set_xlabel("score = BIC(model) - BIC(model + effect)")
    ax.legend(fontsize=8)
    _save(fig, path)


def _save(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
