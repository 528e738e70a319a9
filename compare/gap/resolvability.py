"""What the records at hand can resolve, before any effect is fitted: for each candidate effect, the smallest
change of its parameter from "no change" that the model itself tells from no change, at the declared resolutions
and the model's measured scatter (docs/diagnosis.md#resolvability).

The model alone (the no-effect fit, its nuisance moduli and strengths) stands in for the records: m(v) is the
misfit between the model with the effect at v and the model alone, the nuisance refitted (a change the specimens'
own moduli can absorb is no change), in the records' resolutions (``compare.gap.cases.residual_maps``). The
no-change value v0 is where m is least (the lowest such value where m is flat there: a valley the nuisance absorbs
is all no change); a change is
resolvable where m reaches what the diagnosis needs to name an effect, a BIC score of ``THRESHOLD`` at c = 1:

    m(v) >= THRESHOLD + k ln n

(k the effect's parameters, n the residuals)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares

from compare.gap import effects as fx
from compare.gap.cases import Candidate, Case, predict
from compare.gap.features import features
from compare.gap.fit import SPARSE_FROM, Fit, Problem

GRID = 11
"""Points of the scan of the primary parameter over its [0, 1] fitting scale."""
BISECTIONS = 6
"""Bisections of the scan step where m first reaches the bound."""
OTHERS = (0.5, 0.75, 1.0)
"""Points of the fitting scale at which an effect's other parameters are set (the largest misfit of them counts)."""
FLAT = 1e-6
"""Scan points within this share of the bound of the least misfit are all "no change"; the lowest of them is the
no-change value (an effect the nuisance absorbs is no change over a whole valley, from its switched-off value)."""


def reference_cases(cases: list[Case], base: Fit) -> list[Case]:
    """The cases with the model alone (at the no-effect fit) in place of their records' features.

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    base : Fit
        The model alone on them.

    Returns
    -------
    list of Case
        Copies whose ``lab_features`` are the model's own.
    """
    out = []
    for c in cases:
        n = base.nuisance[c.key]
        own = features(predict(c, Candidate(()), {}, n["E_Pa"], n["ucs_Pa"]))
        out.append(replace(c, lab_features={k: own.get(k) for k in c.lab_features}, held_variant=None))
    return out


def _misfit(cases: list[Case], candidate: Candidate, values: dict, start: np.ndarray | None) -> tuple[float, np.ndarray]:
    """(misfit of ``candidate`` at ``values`` on ``cases``, the nuisance there), the nuisance refitted from
    ``start`` (None: from its guesses)."""
    problem = Problem(cases, candidate, {}, values)
    if problem.size == 0:
        r = problem.residuals(np.zeros(0))
        return float(r @ r), np.zeros(0)
    u0 = np.full(problem.size, 0.5) if start is None else start
    sparse = problem.sparsity() if problem.size >= SPARSE_FROM else None
    sol = least_squares(problem.residuals, u0, bounds=(0.0, 1.0), method="trf", diff_step=1e-3, jac_sparsity=sparse,
                        max_nfev=100)
    return 2 * float(sol.cost), sol.x


def _values(effect: fx.Effect, v: float, at: float = 0.5) -> dict:
    """The effect at ``v`` of its primary parameter, its others at ``at`` of their fitting scale."""
    return {effect.name: {p.name: (v if p.name == effect.primary else p.from_unit(at)) for p in effect.params}}


def _settings(effect: fx.Effect, v: float) -> list[dict]:
    """The effect at ``v`` with its other parameters at each of ``OTHERS`` (one setting for a one-parameter
    effect): a change is resolvable where any of them shows it (a seating layer that closes below the record's
    first stress shows only where its closing stress lies inside the record's range)."""
    if len(effect.params) == 1:
        return [_values(effect, v)]
    return [_values(effect, v, at) for at in OTHERS]


def resolvability(cases: list[Case], effects: list[fx.Effect], base: Fit, threshold: float) -> dict:
    """The smallest resolvable change of each effect's primary parameter, on either side of its no-change value.

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    effects : list of Effect
        The candidate effects.
    base : Fit
        The model alone on the cases (its nuisance).
    threshold : float
        The score from which an effect is diagnosed (1).

    Returns
    -------
    dict
        Effect name to ``param``, ``unit``, ``no_change`` (the value v0), ``bound_misfit`` (1), ``up`` and ``down``
        (the smallest resolvable change above / below v0, in the parameter's unit; None where no value of the range
        on that side is resolvable), ``resolvable_from`` / ``resolvable_to`` (v0 -+ those), and for a discrete
        parameter ``resolvable_choices``; ``scan`` the (value, misfit) pairs.
    """
    ref = reference_cases(cases, base)
    n = sum(len(c.use) for c in cases)
    out = {}
    for e in effects:
        p = e.param(e.primary)
        bound = threshold + len(e.params) * math.log(max(n, 1))
        candidate = Candidate((e,))

        def m(v, start=None, e=e, candidate=candidate):  # the largest over the other parameters' values
            got = [_misfit(ref, candidate, x, start) for x in _settings(e, v)]
            return max(got, key=lambda g: g[0])

        entry = {"param": p.name, "unit": p.unit, "bound_misfit": bound,
                 "criterion": "misfit of the model with the effect against the model alone, nuisance refitted, "
                              "at the declared resolutions and the model's scatter, >= THRESHOLD + k ln n"}
        if p.choices is not None:
            scan = [(c, m(c)[0]) for c in p.choices]
            v0 = min(scan, key=lambda x: x[1])[0]
            entry.update({"no_change": v0, "scan": scan,
                          "resolvable_choices": [c for c, x in scan if x >= bound and c != v0]})
            out[e.name] = entry
            continue
        grid = np.linspace(0.0, 1.0, GRID)
        costs, starts, last = [], [], None
        for t in grid:  # each point's nuisance refitted from the last one's
            cost, last = m(p.from_unit(t), last)
            costs.append(cost)
            starts.append(last)
        costs = np.array(costs)
        i0 = int(np.flatnonzero(costs <= costs.min() + FLAT * bound)[0])  # a flat valley: from its lowest value
        v0 = p.from_unit(grid[i0])
        ends = {}
        for side, step in (("up", 1), ("down", -1)):
            i = i0
            while 0 <= i + step < GRID and costs[i + step] < bound:
                i += step
            if not 0 <= i + step < GRID:
                ends[side] = None
                continue
            inside, outside, start = grid[i], grid[i + step], starts[i]
            for _ in range(BISECTIONS):  # from the solution inside: beyond, a nuisance may sit at its bound
                mid = 0.5 * (inside + outside)
                cost, u = m(p.from_unit(mid), start)
                if cost >= bound:
                    outside = mid
                else:
                    inside, start = mid, u
            ends[side] = p.from_unit(outside)
        entry.update({"no_change": v0, "scan": [(p.from_unit(t), float(x)) for t, x in zip(grid, costs)],
                      "up": None if ends["up"] is None else ends["up"] - v0,
                      "down": None if ends["down"] is None else v0 - ends["down"],
                      "resolvable_from": ends["down"], "resolvable_to": ends["up"]})
        out[e.name] = entry
    return out


def is_resolvable(entry: dict, value: float) -> bool:
    """Whether ``value`` of an effect's primary parameter is a change its records resolve (``resolvability``).

    Parameters
    ----------
    entry : dict
        The effect's entry of ``resolvability``.
    value : float
        The parameter's value (in its unit).

    Returns
    -------
    bool
        At or beyond the smallest resolvable change on its side of the no-change value.
    """
    if "resolvable_choices" in entry:
        return value in entry["resolvable_choices"]
    v0 = entry["no_change"]
    if value >= v0:
        return entry["up"] is not None and value - v0 >= entry["up"]
    return entry["down"] is not None and v0 - value >= entry["down"]
