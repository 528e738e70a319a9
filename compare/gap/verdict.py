"""What the diagnosis says: each candidate's entry (parameters, misfits, scores), the verdict with what the data
cannot tell and what would, and where the gap lies (each feature and phase, per record)."""

from __future__ import annotations

import math

import numpy as np

from compare.gap import effects as fx
from compare.gap.cases import Candidate, Case, case_residual_map, predict
from compare.gap.features import BY_NAME, NAMES, PHASES, features, phase_shares, record_curve
from compare.gap.fit import Fit, at_bound
from compare.gap.records import lab_modulus
from compare.gap.specimens import corrected

TIE = 2.0
"""Two candidates whose scores differ by less than this cannot be told apart (BIC difference < 2)."""


def shrink(before: float, after: float) -> float | None:
    """Share of the misfit removed (%).

    Parameters
    ----------
    before, after : float
        Misfits (1).

    Returns
    -------
    float or None
        The share (%); None where ``before`` is not positive.
    """
    return 100.0 * (1.0 - after / before) if before > 0 else None


def candidate_entry(f: Fit, base: Fit, score: float, bic: float, cross: dict | None) -> dict:
    """A candidate's entry of ``diagnosis.json``: its parameters, misfits, shrinks and score.

    Parameters
    ----------
    f : Fit
        The candidate's fit.
    base : Fit
        The model alone.
    score : float
        BIC(model alone) - BIC(model + candidate) (1).
    bic : float
        The candidate's BIC (1).
    cross : dict or None
        Its held-out numbers (``held_out_all``); None where there are none.

    Returns
    -------
    dict
        ``params`` (value, bounds and standard errors in the parameter's unit), misfits (1), shrinks (%), scores
        and the held-out modulus check (Pa, %).
    """
    before, after, fitted = base.per_feature(), f.per_feature(), f.per_feature(fitted=True)
    outside = sorted(n for n in before if n not in f.candidate.signature
                     and fitted.get(n, 0.0) < 0.9 * before[n] - 1.0)
    params = {}
    for e in f.candidate.effects:
        for p in e.params:
            v = f.values[e.name][p.name]
            params[p.name] = {
                "value": v, "unit": p.unit, "label": p.label(v), "lower": p.lower, "upper": p.upper,
                "standard_error": f.sigma.get(e.name, {}).get(p.name),
                "bootstrap_sd": f.bootstrap_sigma.get(e.name, {}).get(p.name),
                "bootstrap_sd_note": (f.bootstrap_note if f.bootstrap_sigma.get(e.name, {}).get(p.name) is not None
                                      else None),
                "identifiable": f.identifiable.get(e.name, {}).get(p.name, p.choices is not None),
                "at_bound": at_bound(p, v),
                "relative_standard_error": (f.sigma.get(e.name, {}).get(p.name) / abs(v)
                                            if p.log and v and f.sigma.get(e.name, {}).get(p.name) is not None
                                            else None),
                "interval_90": _interval_entry(f.intervals.get(e.name, {}).get(p.name)),
            }
    return {
        "effect": f.candidate.name,
        "title": " + ".join(e.title for e in f.candidate.effects),
        "params": params,
        "k": f.candidate.k,
        "misfit_before": base.chi2, "misfit_after": f.chi2,
        "shrink_pct": shrink(base.chi2, f.chi2),
        "held_out_misfit_before": cross["misfit_before"] if cross else None,
        "held_out_misfit_after": cross["misfit_after"] if cross else None,
        "held_out_shrink_pct": shrink(cross["misfit_before"], cross["misfit_after"]) if cross else None,
        "score": score, "bic": bic,
        "per_feature_before": before, "per_feature_after": after,
        "signature": sorted(f.candidate.signature),
        "moved_outside_signature": outside,
        "misfit_after_fitted": f.fitted_chi2 if f.fitted_chi2 is not None else f.chi2,
        "credit_denied_outside_signature": dict(f.denied),
        **_held_out_stiffness(f.candidate, cross),
    }


def _interval_entry(iv: dict | None) -> dict | None:
    """The JSON entry of a parameter's 90 % interval (``compare.gap.intervals.profile_intervals``), without the
    parameter values at its ends."""
    if iv is None:
        return None
    return {k: v for k, v in iv.items() if not k.startswith("values_at")}


STIFFNESS = frozenset({"E_tan50_Pa", "E_sec50_Pa", "E_cycle_Pa"})


def reference_modulus(case: Case) -> tuple[float | None, str | None]:
    """An independent modulus of the record's specimen: its extensometers' (the same definition as the
    crosshead's, ``lab_modulus``), else the lab XML's; (None, None) without either.

    Parameters
    ----------
    case : Case
        The record and its model.

    Returns
    -------
    E : float or None
        The modulus (Pa).
    source : str or None
        ``extensometer`` or ``lab XML``.
    """
    r = case.record
    if r is not None and getattr(r, "extensometers_m", None) is not None and getattr(r, "gauge_length_m", None):
        try:
            E = lab_modulus(features(record_curve(r, "extensometers")))
        except ValueError:
            E = None
        if E:
            return E, "extensometer"
    summary = getattr(r, "lab_summary", None) if r is not None else None
    if summary and summary.get("E_Pa"):
        return summary["E_Pa"], "lab XML"
    return None, None


def _held_out_stiffness(candidate: Candidate, cross: dict | None) -> dict:
    """What the held-out shrink of a stiffness effect means when the held-out specimens refit their own modulus,
    and the independent check: the corrected modulus (the effect at the fold's / training fit) against an
    extensometer (or lab XML) modulus of each held-out record that has one."""
    if not cross or not cross.get("_cases"):
        return {"held_out_refits_E": None, "held_out_note": None, "held_out_E_specimen_check": None,
                "held_out_extensometers_hidden": []}
    held = cross["_cases"]
    refits = any(c.free_E for c in held.values())
    note = None
    if refits and candidate.signature & STIFFNESS:
        note = ("held-out shrink measured after each held-out specimen's own modulus is refitted: a stiffness "
                "effect (compliance alone, say) cannot show there, the refitted modulus absorbs it; the independent "
                "check is E_specimen against an extensometer modulus where a held-out record has one "
                "(held_out_E_specimen_check)")
    rows = {}
    for key, c in held.items():
        ref, source = reference_modulus(c)
        values = cross.get("values", {}).get(key)
        if ref is None or values is None:
            continue
        E = corrected(c, candidate, values)["E_specimen_Pa"]
        if E:
            rows[key] = {"E_specimen_Pa": E, "E_reference_Pa": ref, "reference": source,
                         "error_pct": 100 * (E / ref - 1)}
    check = None
    if rows:
        err = np.array([r["error_pct"] for r in rows.values()])
        check = {"n": len(rows), "mean_error_pct": float(err.mean()), "rms_error_pct": float(np.sqrt(np.mean(err ** 2))),
                 "references": sorted({r["reference"] for r in rows.values()}), "per_record": rows}
    return {"held_out_refits_E": refits, "held_out_note": note, "held_out_E_specimen_check": check,
            "held_out_extensometers_hidden": sorted(cross.get("extensometers_hidden", []))}


def verdict_of(candidates: list[dict], fits: dict, scores: dict, threshold: float, cases: list[Case],
               resolvable: dict | None = None) -> tuple[dict, list[str]]:
    """The verdict: the best candidate if it scores ``threshold`` or more and each of its effects is resolvable
    (its fitted change at least the smallest resolvable one, ``compare.gap.resolvability``, and its 90 % interval
    without the no-change value), with the ties, what the data cannot determine and what would tell it. A best
    candidate that scores but is not resolvable is "present but not resolvable with this record" (``status``
    ``not_resolvable``), never another effect; one whose score another effect's comes within ``TIE`` of is "cannot
    tell apart" (``status`` ``cannot_tell``): the verdict names the tied effects, none of them as the cause.

    Parameters
    ----------
    candidates : list of dict
        ``candidate_entry`` of each candidate, best first.
    fits : dict of str to Fit
        Candidate name to fit; ``none`` is the model alone.
    scores : dict of str to float
        Candidate name to score (1; not used: the entries carry them).
    threshold : float
        Smallest score of a diagnosed effect (1).
    cases : list of Case
        The records and their models.
    resolvable : dict or None
        ``compare.gap.resolvability.resolvability`` of the records; None: not judged.

    Returns
    -------
    verdict : dict
        ``diagnosed``, ``status`` (``diagnosed``, ``cannot_tell``, ``not_resolvable`` or ``none``), ``effect``,
        ``text``; where it cannot tell ``tied`` (the best candidate and those within ``TIE`` of it) and
        ``suspected`` (the best), where not resolvable ``suspected``.
    messages : list of str
        What the data cannot tell, and what would.
    """
    messages = []
    base = fits["none"]
    for c in candidates:
        for name, p in c["params"].items():
            if not p["identifiable"] and c["k"] == 1:
                effect = fx.EFFECTS[c["effect"]]
                messages.append(f"{c['effect']}: the data cannot determine {name} ("
                                + (f"at a bound of its range, {p['label']}; " if p["at_bound"] else "")
                                + "standard error "
                                f"{'unbounded' if p['standard_error'] is None else format(p['standard_error'], '.3g')}"
                                f" {p['unit']}). "
                                + _why_not(effect, cases) + f" What would tell it: {effect.separating}.")
    if not candidates or candidates[0]["score"] < threshold:
        text = (f"no effect is diagnosed: none scores {threshold:g} or more (best: "
                f"{candidates[0]['effect']} {candidates[0]['score']:.3g})" if candidates else "no candidate effect")
        if base.chi2 <= threshold:
            text += f"; the model already agrees with the records (misfit {base.chi2:.3g})"
        else:
            worst = sorted(base.per_feature().items(), key=lambda x: -x[1])[:3]
            text += (f"; the gap (misfit {base.chi2:.3g}, most in {', '.join(n for n, _ in worst)}) is not explained "
                     "by any candidate: the model itself differs from the specimens (its calibration or physics)")
        text += _smallest(resolvable)
        return {"diagnosed": False, "status": "none", "effect": None, "text": text}, messages
    best = candidates[0]
    unresolved = _unresolved(best, resolvable)
    if unresolved:
        text = (f"present but not resolvable with this record: {best['effect']} scores {best['score']:.3g}, but "
                + "; ".join(unresolved) + _smallest(resolvable))
        return {"diagnosed": False, "status": "not_resolvable", "effect": None, "suspected": best["effect"],
                "text": text}, messages
    tied = [c for c in candidates[1:] if best["score"] - c["score"] < TIE
            and not set(c["effect"].split("+")) <= set(best["effect"].split("+"))
            and not set(best["effect"].split("+")) <= set(c["effect"].split("+"))]
    for c in tied:
        a, b = best["effect"].split("+")[0], c["effect"].split("+")[0]
        messages.append(f"cannot tell apart: {best['effect']} (score {best['score']:.3g}) and {c['effect']} "
                        f"(score {c['score']:.3g}) explain the records equally well. What would separate them: "
                        f"{fx.EFFECTS[a].separating}; {fx.EFFECTS[b].separating}.")
    if tied:
        names = [best["effect"], *(c["effect"] for c in tied)]
        text = ("cannot tell apart: " + ", ".join(f"{c['effect']} (score {c['score']:.3g})" for c in [best, *tied])
                + f" explain the records equally well (scores within {TIE:g} of each other); no one of them is named "
                "as the cause (see the messages for what would separate them)" + _smallest(resolvable))
        return {"diagnosed": False, "status": "cannot_tell", "effect": None, "suspected": best["effect"],
                "tied": names, "text": text}, messages
    if best["moved_outside_signature"]:
        messages.append(f"{best['effect']} lowered the misfit of {', '.join(best['moved_outside_signature'])}, "
                        "which it is not supposed to move (through the refitted specimen modulus or strength): "
                        "that reduction is not credited to it (those residuals count at their values without the "
                        "effect in its misfit, shrink and score)")
    params = ", ".join(f"{k} = {v['label']}" + (f" +- {v['standard_error']:.2g}" if v["standard_error"] else "")
                       for k, v in best["params"].items())
    text = (f"{best['title']} ({params}) removes {best['shrink_pct']:.0f} % of the misfit"
            + (f", {best['held_out_shrink_pct']:.0f} % on the held-out records" if best["held_out_shrink_pct"]
               is not None else "") + f" (score {best['score']:.3g})")
    undetermined = [k for k, v in best["params"].items() if not v["identifiable"]]
    if undetermined:
        text += f"; but the data do not determine {', '.join(undetermined)} (see the messages)"
    return {"diagnosed": True, "status": "diagnosed", "effect": best["effect"], "text": text}, messages


def _unresolved(best: dict, resolvable: dict | None) -> list[str]:
    """Why each effect of the best candidate is not resolvable (empty: all are): its fitted change below the
    smallest resolvable one, or its 90 % interval holding the no-change value."""
    from compare.gap.resolvability import is_resolvable

    out = []
    for name in best["effect"].split("+"):
        entry = (resolvable or {}).get(name)
        if entry is None:
            continue
        p = best["params"][entry["param"]]
        v0 = entry["no_change"]
        iv = p.get("interval_90") or {}
        if not is_resolvable(entry, p["value"]):
            out.append(f"its fitted change of {entry['param']} ({p['label']} from {_fmt(v0)}) is below the "
                       "smallest change these records resolve")
        elif "set" in iv and v0 in iv["set"] or "lower" in iv and iv["lower"] <= v0 <= iv["upper"]:
            out.append(f"the 90 % interval of {entry['param']} holds its no-change value {_fmt(v0)}")
    return out


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _smallest(resolvable: dict | None) -> str:
    """The smallest resolvable change of each effect, as text."""
    if not resolvable:
        return ""
    parts = []
    for name, r in resolvable.items():
        if "resolvable_choices" in r:
            parts.append(f"{name}: {', '.join(map(_fmt, r['resolvable_choices'])) or 'no choice'} told from "
                         f"{_fmt(r['no_change'])}")
        else:
            ch = [f"{sign}{_fmt(r[side])}" for side, sign in (("up", "+"), ("down", "-")) if r[side] is not None]
            parts.append(f"{name}: {r['param']} {' / '.join(ch) if ch else 'no change in its range'} from "
                         f"{_fmt(r['no_change'])} {r['unit']}")
    return "; smallest changes these records resolve (an effect below them is not resolvable): " + "; ".join(parts)


def _why_not(effect: fx.Effect, cases: list[Case]) -> str:
    if effect.name == "compliance" and any(c.free_E for c in cases):
        return ("A specimen whose modulus is fitted from its own crosshead curve absorbs any series spring: "
                "1/k = h/(E A) + C has two unknowns per specimen (one specimen, or specimens of one shape, "
                "cannot separate specimen stiffness from machine compliance).")
    return "Its signature features are not in the records, or it moves them as other fitted parameters do."


def locate_gap(cases: list[Case], base: Fit) -> dict:
    """Per record and overall: each feature on both sides, its residual, the misfit share of each phase.

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    base : Fit
        The model alone on them.

    Returns
    -------
    dict
        ``misfit`` (1), ``per_feature_misfit`` (1), ``phase_shares`` (1), and per record each feature on both sides
        (in its unit), its residual (1) and the fitted ``E_Pa`` and ``ucs_Pa`` (Pa).
    """
    per_record = {}
    for c in cases:
        model = predict(c, Candidate(()), {}, base.nuisance[c.key]["E_Pa"], base.nuisance[c.key]["ucs_Pa"])
        sim = features(model)
        res = case_residual_map(c, model)  # the record's own residuals (not whitened with other records)
        per_record[c.key] = {
            "features": {n: {"lab": c.lab_features.get(n), "sim": sim.get(n), "residual": res.get(n),
                             "unit": BY_NAME[n].unit, "phase": BY_NAME[n].phase}
                         for n in NAMES if c.lab_features.get(n) is not None or sim.get(n) is not None},
            "misfit": float(sum(r * r for r in res.values())),
            "phase_shares": phase_shares(res),
            "fitted_E_Pa": base.nuisance[c.key]["E_Pa"], "fitted_ucs_Pa": base.nuisance[c.key]["ucs_Pa"],
        }
    total = base.per_feature()
    merged = {n: math.sqrt(v) for n, v in total.items()}
    return {"misfit": base.chi2, "per_feature_misfit": total, "phase_shares": phase_shares(merged),
            "phases": list(PHASES), "records": per_record,
            "note": "records' residuals each against the model alone; the misfit and its per-feature sums are "
                    "whitened where records share one DEM packing (compare.gap.cases.residual_maps)"}
