"""Each record's specimen once the diagnosed effect is taken out: its corrected modulus and strength, with the
standard error that the effect's parameters give and its 90 % interval (for a record outside the fit, a
prediction interval with the parameters' record-to-record spread)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from compare.gap.basemodels import ElasticBase
from compare.gap.cases import Candidate, Case
from compare.gap.features import features
from compare.gap.fit import Fit, at_bound, fit
from compare.gap.records import lab_modulus


def corrected(case: Case, candidate: Candidate, values: dict) -> dict:
    """The record with the candidate's machine effects removed from its curve and its end restraint from its
    modulus and strength: E_specimen_Pa (EN 12390-13 secant where there are cycles, else Etan50), strength.

    Parameters
    ----------
    case : Case
        The record and its model.
    candidate : Candidate
        The diagnosed effects.
    values : dict
        Effect name to parameter name to value (in the parameter's unit).

    Returns
    -------
    dict
        ``E_specimen_Pa`` and ``strength_uniaxial_Pa`` (Pa; None where the record has no such measure).
    """
    lab = case.lab
    for e in reversed(candidate.effects):  # the closed-form effects taken out of the curve (``Effect.remove``)
        if not e.resim and e.invertible:
            lab = e.remove(lab, values[e.name])
    f = features(lab)
    E, strength = lab_modulus(f), f.get("peak_stress_Pa")
    resim = [(e, values[e.name]) for e in candidate.effects if e.resim]
    if resim and isinstance(case.base, ElasticBase):
        r0, r = case.base.factors([]), case.base.factors(resim)
        E = E / r.E_ratio * r0.E_ratio if E else None
        strength = strength / r.capacity_ratio * r0.capacity_ratio if strength else None
    return {"E_specimen_Pa": E, "strength_uniaxial_Pa": strength}


def E_specimen_error(case: Case, best: Fit, E0: float | None) -> tuple[float | None, str | None]:
    """Standard error of the corrected modulus: sqrt(g' Sigma g), g its gradient in the candidate's continuous
    parameters (central differences inside the bounds, one-sided away from a bound near one), Sigma their
    covariance (the Jacobian's, its variances raised to the bootstrap's where those are larger). None, with the
    reason, for a parameter at a bound or without a standard error.

    Parameters
    ----------
    case : Case
        The record and its model.
    best : Fit
        The diagnosed candidate's fit.
    E0 : float or None
        The corrected modulus (Pa).

    Returns
    -------
    standard_error : float or None
        Of the corrected modulus (Pa).
    reason : str or None
        Why there is none.
    """
    if E0 is None:
        return None, "no corrected modulus"
    params = best.candidate.continuous
    if not params:
        return 0.0, None
    sd, grad = [], []
    for e, p in params:
        v = best.values[e.name][p.name]
        if at_bound(p, v):
            return None, f"{p.name} lies at a bound of its range: no standard error there"
        s = best.sigma.get(e.name, {}).get(p.name)
        b = best.bootstrap_sigma.get(e.name, {}).get(p.name)
        known = [x for x in (s, b) if x is not None]
        if not known:
            return None, f"{p.name} has no standard error (not identifiable)"
        sd.append(max(known))
        h = 0.1 * sd[-1] if sd[-1] > 0 else 1e-6 * (p.upper - p.lower)
        up, down = p.upper - v, v - p.lower
        if up >= h and down >= h:
            lo, hi = v - h, v + h
        elif up >= h:
            lo, hi = v, v + h
        elif down >= h:
            lo, hi = v - h, v
        else:
            lo, hi = (v, p.upper) if up >= down else (p.lower, v)
        shifted = [{k: dict(x) for k, x in best.values.items()} for _ in range(2)]
        shifted[0][e.name][p.name], shifted[1][e.name][p.name] = lo, hi
        E_lo, E_hi = (corrected(case, best.candidate, x)["E_specimen_Pa"] for x in shifted)
        if E_lo is None or E_hi is None:
            return None, f"the corrected modulus is undefined near {p.name} = {p.label(v)}"
        grad.append((E_hi - E_lo) / (hi - lo))
    sd, grad = np.array(sd), np.array(grad)
    if best.cov is not None and best.cov.shape == (len(sd), len(sd)):
        jac_sd = np.sqrt(np.maximum(np.diag(best.cov), 1e-300))
        scale = sd / jac_sd
        sigma = best.cov * np.outer(scale, scale)
    else:
        sigma = np.diag(sd ** 2)
    return float(math.sqrt(max(float(grad @ sigma @ grad), 0.0))), None


def E_specimen_interval(case: Case, best: Fit) -> tuple[float | None, float | None]:
    """The 90 % interval of the corrected modulus: its range over the fit and the ends of each parameter's profile
    interval (``compare.gap.intervals``; each end with the other parameters at their profiled values). For one
    parameter on which the modulus is monotone (the compliance, say) this is the profile interval of the modulus.

    Parameters
    ----------
    case : Case
        The record and its model.
    best : Fit
        The diagnosed candidate's fit, with its ``intervals``.

    Returns
    -------
    lower, upper : float or None
        Pa; None where the fit has no intervals or the modulus is undefined at an end.
    """
    points = [best.values]
    for params in best.intervals.values():
        for iv in params.values():
            points += [iv[k] for k in ("values_at_lower", "values_at_upper") if k in iv]
    if len(points) == 1 and best.candidate.continuous:
        return None, None
    E = [corrected(case, best.candidate, v)["E_specimen_Pa"] for v in points]
    if any(x is None for x in E):
        return None, None
    return float(min(E)), float(max(E))


def record_spread(cases: list[Case], best: Fit) -> dict:
    """How much the diagnosed effect's continuous parameters differ from record to record: each training record
    fitted alone (``compare.gap.fit.fit``, from the joint fit), and the sample standard deviation of each
    parameter over them. A held-out record's own value (its machine's compliance on its day, its seating) is one
    more draw from that spread, not the training records' common value.

    Parameters
    ----------
    cases : list of Case
        The training records and their models.
    best : Fit
        The diagnosed candidate's joint fit on them.

    Returns
    -------
    dict
        ``n`` (records) and ``sd``: effect name to parameter name to standard deviation (in the parameter's unit);
        ``sd`` empty with fewer than two records.
    """
    if len(cases) < 2 or not best.candidate.continuous:
        return {"n": len(cases), "sd": {}}
    alone = [fit([c], best.candidate, hints=[best.values], uncertainty=False) for c in cases]
    sd = {}
    for e, p in best.candidate.continuous:
        values = np.array([f.values[e.name][p.name] for f in alone])
        sd.setdefault(e.name, {})[p.name] = float(values.std(ddof=1))
    return {"n": len(cases), "sd": sd}


def E_specimen_prediction(case: Case, best: Fit, spread: dict,
                          interval: tuple[float | None, float | None]) -> tuple[float | None, float | None]:
    """The 90 % prediction interval of a held-out record's corrected modulus: each continuous parameter at the
    joint fit +- t(0.95; n - 1) s sqrt(1 + 1/n) (s its record-to-record spread over the n training records,
    ``record_spread``; the normal prediction interval of one more record), the modulus's changes from these
    added in quadrature over the parameters, and never narrower than the confidence interval ``interval``.

    Parameters
    ----------
    case : Case
        The held-out record and its model.
    best : Fit
        The diagnosed candidate's fit on the training records.
    spread : dict
        ``record_spread`` of the training records.
    interval : tuple of float or None
        The confidence interval of the modulus (Pa; ``E_specimen_interval``).

    Returns
    -------
    lower, upper : float or None
        Pa; ``interval`` where the spread is not known, None where the modulus is undefined.
    """
    n = spread["n"]
    if not spread["sd"] or n < 2:
        return interval
    E0 = corrected(case, best.candidate, best.values)["E_specimen_Pa"]
    if E0 is None:
        return None, None
    t = float(stats.t.ppf(0.95, n - 1)) * math.sqrt(1.0 + 1.0 / n)
    down = up = 0.0
    for e, p in best.candidate.continuous:
        v, w = best.values[e.name][p.name], t * spread["sd"][e.name][p.name]
        for end in (max(v - w, p.lower), min(v + w, p.upper)):
            shifted = {k: dict(x) for k, x in best.values.items()}
            shifted[e.name][p.name] = end
            E = corrected(case, best.candidate, shifted)["E_specimen_Pa"]
            if E is None:
                return None, None
            down, up = (down + (E0 - E) ** 2, up) if E < E0 else (down, up + (E - E0) ** 2)
    lo, hi = E0 - math.sqrt(down), E0 + math.sqrt(up)
    if interval[0] is not None:
        lo, hi = min(lo, interval[0]), max(hi, interval[1])
    return float(lo), float(hi)


def specimen_entries(cases: list[Case], result: dict) -> dict:
    """One entry per record: measured and corrected quantities, with uncertainty from the effect parameters.

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    result : dict
        ``analyse`` with its ``_best``, ``_fits`` and ``_cross``.

    Returns
    -------
    dict
        Record key to ``E_crosshead_Pa``, ``E_specimen_Pa``, its standard error and 90 % interval
        (``E_specimen_interval_90_Pa``, ``E_specimen_interval``), ``strength_Pa``,
        ``strength_uniaxial_Pa``, the fitted model's ``E_fitted_model_Pa`` and ``ucs_fitted_model_Pa`` (Pa),
        ``toe_m`` (m) and, with a lab XML, ``E_lab_xml_Pa`` (Pa) and ``E_specimen_vs_lab_xml_pct`` (%).
    """
    best = result["_best"]
    fits, cross = result["_fits"], result["_cross"]
    train = [c for c in cases if c.key in result["records"]["train"]]
    spread = record_spread(train, best) if best is not None and len(train) < len(cases) else None
    out = {}
    for c in cases:
        f = c.lab_features
        entry = {
            "E_crosshead_Pa": lab_modulus(f), "E_crosshead_definition": "EN 12390-13 secant" if f.get("E_cycle_Pa")
            else "Etan50", "toe_m": f["toe_strain"] * c.lab.meta["height_m"] if f.get("toe_strain") else None,
            "strength_Pa": f.get("peak_stress_Pa"), "model": c.base.label,
            "model_spec": ({"kind": c.base.spec.kind, "aspect": c.base.spec.aspect, "nu": c.base.spec.nu}
                           if isinstance(c.base, ElasticBase) else None),
            "in_training_set": c.key in result["records"]["train"],
        }
        nuisance = (fits["none"].nuisance.get(c.key) or {})
        if best is not None:
            name = best.candidate.name
            held = cross.get(name, {}).get("nuisance", {}) if c.key not in best.nuisance else {}
            nuisance = best.nuisance.get(c.key) or held.get(c.key) or nuisance
            fixed = corrected(c, best.candidate, best.values)
            entry.update(fixed)
            se, why = E_specimen_error(c, best, fixed["E_specimen_Pa"])
            entry["E_specimen_standard_error_Pa"] = se
            lo, hi = E_specimen_interval(c, best) if fixed["E_specimen_Pa"] else (None, None)
            entry["E_specimen_interval_basis"] = "confidence: the profile intervals of the fitted parameters"
            if spread is not None and not entry["in_training_set"] and fixed["E_specimen_Pa"]:
                lo, hi = E_specimen_prediction(c, best, spread, (lo, hi))
                entry["E_specimen_interval_basis"] = (
                    f"prediction for a record outside the fit: the parameters' record-to-record spread over the "
                    f"{spread['n']} training records (t quantile), with the confidence interval")
                entry["record_spread"] = spread["sd"]
            entry["E_specimen_interval_90_Pa"] = [lo, hi] if lo is not None else None
            if why:
                entry["E_specimen_standard_error_note"] = why
            entry["corrected_for"] = name
        else:
            entry.update({"E_specimen_Pa": entry["E_crosshead_Pa"], "E_specimen_standard_error_Pa": None,
                          "E_specimen_interval_90_Pa": None,
                          "strength_uniaxial_Pa": entry["strength_Pa"], "corrected_for": None})
        if best is None or "compliance" not in best.candidate.name:
            entry["E_note"] = ("machine compliance not separated: E_specimen_Pa is the crosshead modulus, a lower "
                               "bound of the specimen's modulus")
        entry["E_fitted_model_Pa"] = nuisance.get("E_Pa")
        entry["ucs_fitted_model_Pa"] = nuisance.get("ucs_Pa")
        summary = getattr(c.record, "lab_summary", None) if c.record is not None else None
        if summary and summary.get("E_Pa"):
            entry["E_lab_xml_Pa"] = summary["E_Pa"]
            if entry["E_specimen_Pa"]:
                entry["E_specimen_vs_lab_xml_pct"] = 100 * (entry["E_specimen_Pa"] / summary["E_Pa"] - 1)
        out[c.key] = entry
    return out
