"""The candidates ranked: each applicable effect and, where needed, pairs fitted and scored by the Bayesian
information criterion with an over-dispersion (Kass & Raftery 1995), the best checked on the DEM itself, and
every candidate's misfit on held-out records (a --train split or k-fold cross-validation; docs/diagnosis.md)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from itertools import combinations

from compare.gap import dem_tables
from compare.gap import effects as fx
from compare.gap.basemodels import CurveBase
from compare.gap.cases import Candidate, Case
from compare.gap.features import features
from compare.gap.fit import Fit, credit, fit
from dem.errors import Diverged

THRESHOLD = 10.0
"""Smallest score (BIC difference) of a diagnosed effect."""
MOST = 0.8
"""Pairs of effects are tried when no single effect removes this share of the misfit ..."""
RESOLVED = 4.0
"""... or when the best single effect leaves more than this misfit per residual (2 resolutions RMS)."""


def candidates_for(cases: list[Case], allowed: list[str] | None = None) -> list[fx.Effect]:
    """Effects that act on every case's model (those named in ``allowed``, if given).

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    allowed : list of str or None
        Effect names (``--effects``); None for all.

    Returns
    -------
    list of Effect
        In the order of ``EFFECTS``.

    Raises
    ------
    ValueError
        An unknown name in ``allowed``.
    """
    out = None
    for c in cases:
        spec = getattr(c.base, "spec", None)
        names = {e.name for e in fx.applicable(c.base.kind, spec)}
        if spec is not None and spec.kind != "square":
            names.discard("dimension")
        out = names if out is None else out & names
    effects = [e for e in fx.EFFECTS.values() if e.name in (out or set())]
    if allowed is not None:
        unknown = set(allowed) - set(fx.EFFECTS)
        if unknown:
            raise ValueError(f"unknown effect(s) {sorted(unknown)} (known: {', '.join(fx.EFFECTS)})")
        effects = [e for e in effects if e.name in allowed]
    return effects


def common_features(cases: list[Case], effects: list[fx.Effect]) -> None:
    """Compare only the features that every run of a DEM case's response tables has (a run that stops early has
    no residual strength, say), so that every candidate is measured on the same features.

    Parameters
    ----------
    cases : list of Case
        The records and their models; ``use`` of the DEM cases is narrowed in place.
    effects : list of Effect
        The candidate effects (their tables are made here where missing).
    """
    for c in cases:
        if not isinstance(c.base, CurveBase) or c.base.kind != "dem":
            continue
        for e in effects:
            if e.name in dem_tables.DEM_GRIDS:
                table = c.base.table(e)
                for v in table.values:
                    f = features(table(v))
                    c.use = tuple(n for n in c.use if f.get(n) is not None)


def _neutral(effect: fx.Effect, fitted: dict) -> dict:
    """The effect switched off where its parameters can say so (a closed-form effect at its lower bounds), else
    its fitted values: a start from which a pair is no worse than the single effect it contains."""
    if effect.resim:
        return fitted
    return {effect.name: {p.name: p.lower if p.lower == 0 else fitted[effect.name][p.name] for p in effect.params}}


def _pairable(a: fx.Effect, b: fx.Effect, cases: list[Case]) -> bool:
    """Two re-simulation effects combine only on the FEM specimen (the DEM tables are one-dimensional)."""
    return not (a.resim and b.resim and any(c.base.kind != "fem" for c in cases))


def rank(cases: list[Case], effects: list[fx.Effect], progress: Callable[[str], None] = print) -> dict:
    """Fit the model alone, each effect, and (where needed) pairs; scores by BIC with an over-dispersion
    (docs/diagnosis.md).

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    effects : list of Effect
        The candidate effects.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    dict
        ``criterion`` (``scores``, ``bic``, ``dispersion``, ...) and ``fits`` (candidate name to ``Fit``; ``none``:
        the model alone).
    """
    base = fit(cases, Candidate(()))
    fits = {"none": base}
    for e in effects:
        t0 = time.perf_counter()
        fits[e.name] = credit(fit(cases, Candidate((e,))), base)
        progress(f"  {e.name}: misfit {base.chi2:.4g} -> {fits[e.name].chi2:.4g} ({time.perf_counter() - t0:.1f} s)")
    singles = sorted((f for k, f in fits.items() if k != "none"), key=lambda f: f.chi2)
    removed = 1 - singles[0].chi2 / base.chi2 if singles and base.chi2 > 0 else 1.0
    rest = singles[0].chi2 / max(singles[0].n, 1) if singles else 0.0
    if singles and (removed < MOST or rest > RESOLVED) and base.chi2 > THRESHOLD:  # a gap worth explaining
        top = [f.candidate.effects[0] for f in singles[:3] if f.chi2 < base.chi2]
        for a, b in combinations(top, 2):
            if _pairable(a, b, cases):
                name = Candidate((a, b)).name
                fa, fb = fits[a.name].values, fits[b.name].values
                hints = [{**fa, **fb}, {**fa, **_neutral(b, fb)}, {**_neutral(a, fa), **fb}]
                fits[name] = credit(fit(cases, Candidate((a, b)), hints=hints), base)
                progress(f"  {name}: misfit {base.chi2:.4g} -> {fits[name].chi2:.4g}")
    return {**criterion(fits), "fits": fits}


def criterion(fits: dict) -> dict:
    """Scores of the candidates ``fits`` (BIC = chi2 / c + k ln n with the over-dispersion c, docs/diagnosis.md); the
    parameters' standard errors are scaled by sqrt(c) once the fits are final (``scale_uncertainty``).

    Parameters
    ----------
    fits : dict of str to Fit
        Candidate name to fit; ``none`` is the model alone.

    Returns
    -------
    dict
        ``scores`` and ``bic`` per candidate (1), ``dispersion`` c (1), ``n`` residuals, ``dof``, ``n_nuisance`` and
        ``messages``.
    """
    base = fits["none"]
    n = base.n
    k_max = max(f.candidate.k for f in fits.values())
    chi2_min = min(f.chi2 for f in fits.values())
    dof = n - k_max - base.n_nuisance
    messages = []
    if dof > 0:
        dispersion = max(1.0, chi2_min / dof)
    else:
        dispersion = 1.0
        messages.append(f"the over-dispersion c cannot be estimated: {n} residuals against {k_max} effect and "
                        f"{base.n_nuisance} nuisance parameters leave {dof} degrees of freedom; c = 1 is used "
                        "(the declared resolutions of the features taken as the records' scatter)")
    bic = {k: f.chi2 / dispersion + f.candidate.k * math.log(max(n, 1)) for k, f in fits.items()}
    scores = {k: bic["none"] - v for k, v in bic.items()}
    return {"scores": scores, "bic": bic, "dispersion": dispersion, "n": n, "dof": dof,
            "n_nuisance": base.n_nuisance, "messages": messages}


def scale_uncertainty(fits: dict, dispersion: float) -> None:
    """The standard errors and covariances of the final fits times the over-dispersion (c (J'J)^-1).

    Parameters
    ----------
    fits : dict of str to Fit
        The fits, changed in place.
    dispersion : float
        The over-dispersion c (1).
    """
    for f in fits.values():
        if f.cov is not None:
            f.cov = f.cov * dispersion
        for e in f.sigma:
            for p in f.sigma[e]:
                if f.sigma[e][p] is not None:
                    f.sigma[e][p] *= math.sqrt(dispersion)


def dem_bases(cases: list[Case], effect: fx.Effect) -> list[CurveBase]:
    """The distinct DEM models of ``cases`` that re-simulate ``effect`` (a response table of DEM runs).

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    effect : Effect
        The effect.

    Returns
    -------
    list of CurveBase
        Empty where ``effect`` has no DEM table.
    """
    out = []
    if effect.name not in dem_tables.DEM_GRIDS:
        return out
    for c in cases:
        b = c.base
        if isinstance(b, CurveBase) and b.kind == "dem" and b.config is not None and all(b is not o for o in out):
            out.append(b)
    return out


def dem_check(cases: list[Case], f: Fit, base: Fit) -> Fit | list[str] | None:
    """The candidate ``f`` with DEM runs at its fitted values in place of its response tables' interpolation
    (``CurveBase.resimulate``; the specimens' moduli and strengths refitted): its misfit is then that of the DEM
    itself. None where the candidate has no DEM effect; the names of the compared features the run does not
    have (it stopped early, say) where it lost some. The tables are left as they were.

    The fit itself stays on the table; refitting on tables grown by such runs gave no consistent gain
    (docs/diagnosis.md).

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    f : Fit
        The candidate's fit.
    base : Fit
        The model alone on the same cases (for ``credit``).

    Returns
    -------
    Fit, list of str or None
        The refit on the DEM runs, the features lost, or None.
    """
    dem = [(e, dem_bases(cases, e)) for e in f.candidate.effects]
    dem = [(e, b) for e, b in dem if b]
    if not dem:
        return None
    kept = [(b, dict(b.tables)) for _, bases in dem for b in bases]
    try:
        lost = set()
        for e, bases in dem:
            value = f.values[e.name][e.params[0].name]
            for b in bases:
                try:
                    b.resimulate(e, value)
                except Diverged as err:  # the DEM's own instability at that value: the check cannot be made
                    return [f"any feature (the DEM run diverged: {err})"]
                got = features(b.table(e)(value))
                lost |= {n for c in cases if c.base is b for n in c.use if got.get(n) is None}
        if lost:
            return sorted(lost)
        return credit(fit(cases, f.candidate, theta=f.values), base)
    finally:  # the tables as they were: a model shared by several diagnoses (twins) answers each alike
        for b, tables in kept:
            b.tables = tables


def held_out(train: list[Case], test: list[Case], candidate: Candidate, train_fit: Fit) -> dict:
    """Misfit of the test cases before and after, the effect's parameters fixed at the training fit.

    Parameters
    ----------
    train : list of Case
        The training cases (not used: the fit is given).
    test : list of Case
        The held-out cases.
    candidate : Candidate
        The effects.
    train_fit : Fit
        The fit on ``train``; its values are fixed.

    Returns
    -------
    dict
        ``misfit_before``, ``misfit_after`` (1), ``n``, per-feature misfits (1), ``per_case_after``, and the
        nuisance moduli and strengths (Pa) before and after.
    """
    before = fit(test, Candidate(()))
    after = credit(fit(test, candidate, theta=train_fit.values), before)
    return {"misfit_before": before.chi2, "misfit_after": after.chi2, "n": before.n,
            "per_feature_before": before.per_feature(), "per_feature_after": after.per_feature(),
            "per_case_after": after.per_case, "nuisance": after.nuisance, "nuisance_before": before.nuisance}


def folds(keys: list[str], k: int) -> list[list[str]]:
    """Deterministic k folds of the sorted keys (record i in fold i mod k).

    Parameters
    ----------
    keys : list of str
        Record keys.
    k : int
        Folds.

    Returns
    -------
    list of list of str
        The keys of each fold.
    """
    keys = sorted(keys)
    return [keys[i::k] for i in range(k)]


def held_out_all(cases, train, test_cases, train_cases, fits, ordered, progress) -> dict:
    """Held-out misfits of every candidate: the --train split, or k-fold cross-validation without one.

    Parameters
    ----------
    cases : list of Case
        Every case.
    train : list of str or None
        The training keys of a ``--train`` split; None for cross-validation.
    test_cases, train_cases : list of Case
        The split (used with ``train``).
    fits : dict of str to Fit
        Candidate name to fit on the training cases.
    ordered : list of str
        The candidate names to evaluate.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    dict
        Candidate name to ``held_out``'s numbers (misfits 1, nuisance Pa) with the fitted ``values`` per held-out
        case; ``_folds`` the folds of a cross-validation. Empty with fewer than two cases or no test cases.
    """
    out = {}
    if train is not None:
        if not test_cases:
            return out
        for k in ordered:
            out[k] = held_out(train_cases, test_cases, fits[k].candidate, fits[k])
            out[k]["values"] = {c.key: fits[k].values for c in test_cases}
            out[k]["_cases"] = {c.key: c for c in test_cases}
        return out
    if len(cases) < 2:
        return out
    groups = folds([c.key for c in cases], min(len(cases), 4))
    by_key = {c.key: c for c in cases}
    out["_folds"] = groups
    fold_fits = [{} for _ in groups]  # each fold's own fits: no hint from the fit on all records
    for k in sorted(ordered, key=lambda k: len(fits[k].candidate.effects)):  # singles first: the pairs' hints
        total = {"misfit_before": 0.0, "misfit_after": 0.0, "n": 0, "per_case_after": {}, "nuisance": {},
                 "nuisance_before": {}, "values": {}, "extensometers_hidden": []}
        candidate = fits[k].candidate
        for g, own in zip(groups, fold_fits):
            tr = [c for c in cases if c.key not in g]
            te = [by_key[x].held_variant or by_key[x] for x in g]
            total["extensometers_hidden"] += [x for x in g if by_key[x].held_variant is not None]
            hints = []
            if len(candidate.effects) == 2 and all(e.name in own for e in candidate.effects):
                a, b = candidate.effects
                fa, fb = own[a.name].values, own[b.name].values
                hints = [{**fa, **fb}, {**fa, **_neutral(b, fb)}, {**_neutral(a, fa), **fb}]
            f = fit(tr, candidate, hints=hints, uncertainty=False)
            own[k] = f
            h = held_out(tr, te, f.candidate, f)
            for name in ("misfit_before", "misfit_after", "n"):
                total[name] += h[name]
            total["per_case_after"].update(h["per_case_after"])
            total["nuisance"].update(h["nuisance"])
            total["nuisance_before"].update(h["nuisance_before"])
            total["values"].update({c.key: f.values for c in te})
        total["_cases"] = {x: by_key[x].held_variant or by_key[x] for g in groups for x in g}
        out[k] = total
        progress(f"  held out ({len(groups)} folds) {k}: {total['misfit_before']:.4g} -> {total['misfit_after']:.4g}")
    return out
