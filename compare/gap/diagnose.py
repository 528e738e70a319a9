"""Diagnose the sim-to-real gap: where a simulation and lab records disagree, which effect causes it, how far
the gap shrinks once that effect is added, on the records fitted and on records held out.

1. Where: the features of ``compare.gap.features`` on both sides, each difference
   and the share of the misfit per phase of the curve.
2. Which effect: every applicable effect of ``compare.gap.effects`` (and pairs of
   them when no single one removes ``MOST`` of the misfit) is added to the
   model, its parameters fitted by bounded least squares on the normalised
   feature residuals of the training records (``scipy.optimize.least_squares``,
   trf, started from the best minima of a scan of the effect's parameters,
   ``_Problem.starts``; a discrete parameter is tried at each value), and
   ranked (pairs also when the best single effect leaves more than ``RESOLVED``
   per residual) by the Bayesian information criterion on those residuals:
   score = BIC(model alone) - BIC(model + effect), BIC = chi2 / c + k ln n,
   n the number of residuals, k the effect's parameters, chi2 the misfit and
   c = max(1, chi2_min / (n - k_max - m)) the over-dispersion of the best fit,
   m the nuisance parameters (free specimen moduli and material strengths)
   fitted beside the effects (the declared resolutions of the features are a
   floor; where the records scatter more, c rescales them, as quasi-likelihood
   criteria do; with no degree of freedom left c cannot be estimated: c = 1,
   with a message). The residuals are not independent: E_tan50, E_sec50,
   strain_at_peak and energy_to_peak all move with 1/E (a modulus error shows
   in all four), so an effect acting through the stiffness is counted up to
   four times; c absorbs part of this, the criterion is not down-weighted for
   it. No credit outside the signature: a feature that an effect is not
   supposed to move must not be "fixed" by it (through the refitted modulus or
   strength, or a side effect of its model), so in the misfit after, the
   shrink and the score of a candidate every residual outside its signature
   counts at its value with the model alone (the no-effect fit) where the
   candidate's fit made it smaller (``credit``); a candidate that could lower
   the misfit only there scores nothing. An effect
   with score >= ``THRESHOLD`` (10: "very strong" on Kass & Raftery's 1995
   scale) is diagnosed. Parameter uncertainty: c (J'J)^-1 from the Jacobian
   at the fit (the nuisance parameters profiled out), and a bootstrap over
   the training specimens where there are at least ``BOOTSTRAP_MIN`` of them
   (records of one DEM packing share its error, which resampling them cannot
   see: ``SHARED_ERROR_NOTE``).
3. How far it shrinks: misfit before and after, per feature and in total, on
   the training records and on the held-out ones (the effect's parameters
   fixed at the training fit; a specimen's own modulus and a material's
   strength are refitted on it, as they would be for any new specimen).

Without a simulation the model of each record is the linear-elastic FEM of
its own specimen with frictionless platens (``compare.gap.basemodels.ElasticBase``)
whose modulus (per specimen) and strength (per material: mix and age) are
unknown and fitted beside the effects; a training record with extensometers
is modelled by its own measured strain instead, which is what lets machine
effects be told from the specimen's modulus. A parameter that the data
cannot determine is reported as not identifiable, with the data that would:
the normal matrix is singular, the nuisance parameters absorb its effect, it
lies at a bound of its range (``at_bound``: the fit wants it further, so no
standard error is defined there), or its standard error is too large: for a
parameter fitted on a log scale more than 100 % of its value, otherwise half
its range.
"""

from __future__ import annotations

import fnmatch
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from itertools import combinations
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from compare.gap import effects as fx
from compare.gap.basemodels import CurveBase, ElasticBase, Sim, load_sim
from compare.gap.features import (
    BY_NAME,
    NAMES,
    PHASES,
    Curve,
    features,
    phase_shares,
    record_curve,
    residuals,
)

THRESHOLD = 10.0
"""Smallest score (BIC difference) of a diagnosed effect."""
MOST = 0.8
"""Pairs of effects are tried when no single effect removes this share of the misfit ..."""
RESOLVED = 4.0
"""... or when the best single effect leaves more than this misfit per residual (2 resolutions RMS)."""
TIE = 2.0
"""Two candidates whose scores differ by less than this cannot be told apart (BIC difference < 2)."""
PENALTY = 30.0
"""Residual of a feature the model loses during a fit (e.g. its peak is no longer reached)."""
BOOTSTRAP_MIN = 3
BOOTSTRAP_SAMPLES = 30
NU_DEFAULT = 0.2
"""Poisson's ratio of the FEM specimens (the records do not give it)."""
EXCLUDED_FLAGS = ("aborted", "duplicate", "geometry_missing", "cycles_not_found", "extensometer_unstable",
                  "header_inconsistent")
"""Lab records with any of these flags (``compare.lab.processing``) are left out, with the reason."""
SPARSE_FROM = 8
"""Fits with at least this many unknowns use a sparse finite-difference Jacobian."""
ABSORBED = 0.01
"""An effect parameter whose Jacobian column keeps less than this share of its norm once projected off the
nuisance columns is not identifiable (the specimens' own modulus or strength would do the same)."""
SCAN_POINTS = {1: 21, 2: 9}
"""Points per parameter of the scan that seeds the local fits of a candidate with one or two continuous
parameters (more parameters: three starts along the diagonal)."""
SCAN_STARTS = 3
"""Local fits started from the best minima of that scan."""
NUISANCE_SPAN = 20.0
"""Fitted specimen moduli and material strengths lie within this factor of their starting guess."""


# ---------------------------------------------------------------------------------------------- cases


@dataclass
class Case:
    """One lab record (or synthetic twin) and the model of it."""

    key: str
    lab: Curve
    base: ElasticBase | CurveBase
    use: tuple[str, ...]
    group: str | None = None
    free_E: bool = False
    free_ucs: bool = False
    E_guess: float | None = None
    ucs_guess: float | None = None
    record: object | None = None
    lab_features: dict = field(default_factory=dict)
    held_variant: "Case | None" = None
    """The case as modelled when held out in cross-validation (a record with extensometers: by its crosshead,
    its extensometers hidden), where it differs."""

    def __post_init__(self):
        if not self.lab_features:
            self.lab_features = features(self.lab)


@dataclass(frozen=True)
class Candidate:
    effects: tuple[fx.Effect, ...]

    @property
    def name(self) -> str:
        return "+".join(e.name for e in self.effects) or "none"

    @property
    def signature(self) -> frozenset:
        return frozenset().union(*(e.signature for e in self.effects)) if self.effects else frozenset()

    @property
    def continuous(self) -> list[tuple[fx.Effect, fx.Param]]:
        return [(e, p) for e in self.effects for p in e.params if p.choices is None]

    @property
    def discrete(self) -> list[tuple[fx.Effect, fx.Param]]:
        return [(e, p) for e in self.effects for p in e.params if p.choices is not None]

    @property
    def k(self) -> int:
        return sum(len(e.params) for e in self.effects)


def predict(case: Case, candidate: Candidate, values: dict, E: float | None = None, ucs: float | None = None,
            exact: bool = False) -> Curve:
    """The model's curve for ``case`` with the candidate's effects at ``values`` {effect: {param: value}}."""
    resim = [(e, values[e.name]) for e in candidate.effects if e.resim]
    curve = case.base.curve(resim, E, ucs, exact=exact)
    curve = replace(curve, meta={**curve.meta, **case.lab.meta})
    for e in candidate.effects:
        if not e.resim:
            curve = e.transform(curve, values[e.name])
    return curve


def case_residual_map(case: Case, model: Curve, scatter: dict | None = None) -> dict[str, float]:
    """Residual of each of the case's compared features (``PENALTY`` for one the model does not have), in the
    features' resolutions with the model's own scatter (``residuals``; ``scatter``: in place of its own)."""
    got = residuals(features(model), case.lab_features, case.use,
                    case.base.scatter() if scatter is None else scatter)
    return {name: got.get(name, PENALTY) for name in case.use}


def residual_maps(cases: list[Case], models: list[Curve]) -> list[dict[str, float]]:
    """``case_residual_map`` of each case against its model curve, whitened where several records are compared
    with one DEM packing: their residuals share the model's own error (``CurveBase.shared_scatter``, b per
    feature: its table's steps and its packing's departure), so they are correlated, covariance a I + b 11'
    with a the rest of each residual's variance (resolution, the specimen's own departure). For the n records
    of one packing with residuals z_i (normalised by sqrt(a)) the whitened ones are z_i - k mean(z),
    k = 1 - sqrt(a / (a + n b)): their sum of squares is the generalised least-squares misfit
    z' (I + (b/a) 11')^-1 z, so n records are not counted as n independent looks at the model's own error.
    One record gets z / sqrt(1 + b/a), the independent residual. A lost feature (``PENALTY``) is left out."""
    maps = [None] * len(cases)
    groups: dict[str, list[int]] = {}
    for i, c in enumerate(cases):
        shared = c.base.shared_scatter()
        if shared:
            groups.setdefault(c.base.config.model_dump_json(), []).append(i)
        else:
            maps[i] = case_residual_map(c, models[i])
    for members in groups.values():
        shared = cases[members[0]].base.shared_scatter()
        total = cases[members[0]].base.scatter()
        own = {n: math.sqrt(max(total.get(n, 0.0) ** 2 - shared.get(n, 0.0) ** 2, 0.0)) for n in total}
        for i in members:
            maps[i] = case_residual_map(cases[i], models[i], own)
        for name in {n for i in members for n in maps[i]}:
            real = [i for i in members if name in maps[i] and maps[i][name] != PENALTY]
            if name not in shared or not real:
                continue
            a = BY_NAME[name].scale ** 2 + own.get(name, 0.0) ** 2
            k = 1.0 - math.sqrt(a / (a + len(real) * shared[name] ** 2))
            mean = sum(maps[i][name] for i in real) / len(real)
            for i in real:
                maps[i][name] -= k * mean
    return maps


# ---------------------------------------------------------------------------------------------- fitting


@dataclass
class Fit:
    """A fitted candidate on a set of cases."""

    candidate: Candidate
    values: dict
    chi2: float
    n: int
    per_case: dict  # key -> {feature: residual}
    nuisance: dict  # key -> {"E_Pa": ..., "ucs_Pa": ...}
    sigma: dict = field(default_factory=dict)  # effect -> param -> standard error (SI) or None
    identifiable: dict = field(default_factory=dict)  # effect -> param -> bool
    bootstrap_sigma: dict = field(default_factory=dict)
    bootstrap_note: str | None = None  # what the bootstrap cannot see (``SHARED_ERROR_NOTE``)
    fitted_chi2: float | None = None  # the misfit of the fit itself, before ``credit`` (None: not credited)
    fitted_per_case: dict | None = None
    denied: dict = field(default_factory=dict)  # feature -> misfit reduction outside the signature, not credited
    n_nuisance: int = 0  # free specimen moduli and material strengths of the fit
    cov: np.ndarray | None = None  # covariance (SI) of the continuous parameters (``Candidate.continuous`` order)

    def per_feature(self, fitted: bool = False) -> dict[str, float]:
        out = {}
        per_case = self.fitted_per_case if fitted and self.fitted_per_case is not None else self.per_case
        for res in per_case.values():
            for name, r in res.items():
                out[name] = out.get(name, 0.0) + r * r
        return out


class _Problem:
    """The vector of unknowns of one fit (effect parameters in [0, 1], nuisance on a log scale) and its residuals."""

    def __init__(self, cases: list[Case], candidate: Candidate, discrete: dict, theta: dict | None):
        self.cases, self.candidate, self.discrete, self.fixed = cases, candidate, discrete, theta
        self.theta = [] if theta is not None else candidate.continuous
        self.E_cols = {c.key: None for c in cases if c.free_E}
        self.ucs_cols = {}
        for c in cases:
            if c.free_ucs and c.group not in self.ucs_cols:
                self.ucs_cols[c.group] = None
        j = len(self.theta)
        for key in self.E_cols:
            self.E_cols[key], j = j, j + 1
        for g in self.ucs_cols:
            self.ucs_cols[g], j = j, j + 1
        self.size = j
        self.ucs_guess = {}
        for c in cases:
            if c.free_ucs:
                self.ucs_guess.setdefault(c.group, []).append(c.ucs_guess)
        self.ucs_guess = {g: float(np.exp(np.mean(np.log(v)))) for g, v in self.ucs_guess.items()}
        self.rows = [len(c.use) for c in cases]

    def values(self, u: np.ndarray) -> dict:
        out = {e.name: {} for e in self.candidate.effects}
        if self.fixed is not None:
            out = {k: dict(v) for k, v in self.fixed.items()}
        for (e, p), x in zip(self.theta, u):
            out[e.name][p.name] = p.from_unit(x)
        for (e, p), v in self.discrete.items():
            out[e.name][p.name] = v
        return out

    def nuisance(self, u: np.ndarray, case: Case) -> tuple[float | None, float | None]:
        E = case.E_guess * NUISANCE_SPAN ** (2 * u[self.E_cols[case.key]] - 1) if case.free_E else None
        ucs = (self.ucs_guess[case.group] * NUISANCE_SPAN ** (2 * u[self.ucs_cols[case.group]] - 1)
               if case.free_ucs else None)
        return E, ucs

    def residuals(self, u: np.ndarray) -> np.ndarray:
        values = self.values(u)
        models = [predict(c, self.candidate, values, *self.nuisance(u, c)) for c in self.cases]
        out = [list(m.values()) for m in residual_maps(self.cases, models)]
        return np.concatenate(out) if out else np.zeros(0)

    def sparsity(self):
        S = lil_matrix((sum(self.rows), max(self.size, 1)), dtype=int)
        start = 0
        for c, n in zip(self.cases, self.rows):
            rows = slice(start, start + n)
            for j in range(len(self.theta)):
                S[rows, j] = 1
            if c.free_E:
                S[rows, self.E_cols[c.key]] = 1
            if c.free_ucs:
                S[rows, self.ucs_cols[c.group]] = 1
            start += n
        return S

    def starts(self, hints: list[np.ndarray]) -> list[np.ndarray]:
        """Starting points of the local fits: the ``SCAN_STARTS`` best minima of a scan of the effect parameters
        (``SCAN_POINTS`` per parameter over their unit range, nuisance at its guess; points along the diagonal
        where it finds fewer, or for more parameters) and the ``hints``. A
        response table of a chaotic model (DEM) is rough, and a local fit started in a plateau, where a feature
        the model loses costs a constant ``PENALTY``, does not leave it."""
        nuisance = np.full(self.size - len(self.theta), 0.5)
        d = len(self.theta)
        if not d:
            return [nuisance]
        if d in SCAN_POINTS:
            axis = np.linspace(0.0, 1.0, SCAN_POINTS[d])
            grid = np.array(np.meshgrid(*[axis] * d, indexing="ij")).reshape(d, -1).T
            cost = np.array([np.sum(self.residuals(np.concatenate([t, nuisance])) ** 2) for t in grid])
            cost = cost.reshape((SCAN_POINTS[d],) * d)
            thetas = [grid[i] for i in _grid_minima(cost)[:SCAN_STARTS]]
        else:
            thetas = []
        spread = [np.full(d, x) for x in (0.2, 0.5, 0.8)]  # where the scan finds fewer minima (a plateau)
        thetas += spread[: max(0, SCAN_STARTS - len(thetas))]
        thetas += [h for h in hints if len(h) == d]
        return [np.concatenate([t, nuisance]) for t in thetas]


def _grid_minima(cost: np.ndarray) -> list[int]:
    """Flat indices of the local minima of ``cost`` on its grid (no neighbour along an axis lower; a non-finite
    cost counts as infinite), lowest first; a flat run of equal minima (a plateau) counts once, at its point
    nearest its centre."""
    from scipy import ndimage

    cost = np.where(np.isfinite(cost), cost, np.inf)
    is_min = np.ones(cost.shape, bool)
    for axis in range(cost.ndim):
        for shift in (1, -1):
            neighbour = np.roll(cost, shift, axis)
            edge = [slice(None)] * cost.ndim
            edge[axis] = 0 if shift == 1 else -1
            neighbour[tuple(edge)] = np.inf
            is_min &= cost <= neighbour
    labels, n = ndimage.label(is_min)
    picks = []
    for k in range(1, n + 1):
        members = np.argwhere(labels == k)
        centre = members[np.argmin(np.sum((members - members.mean(axis=0)) ** 2, axis=1))]
        picks.append(int(np.ravel_multi_index(tuple(centre), cost.shape)))
    return sorted(picks, key=lambda i: (cost.ravel()[i], i))


def _unit_start(candidate: Candidate, values: dict) -> np.ndarray:
    return np.array([p.to_unit(values[e.name][p.name]) for e, p in candidate.continuous])


def fit(cases: list[Case], candidate: Candidate, theta: dict | None = None, hints: list[dict] | None = None,
        uncertainty: bool = True) -> Fit:
    """Fit ``candidate`` on ``cases``: its parameters (unless ``theta`` fixes them) and the cases' nuisance."""
    best = None
    choices = [dict(zip(candidate.discrete, combo))
               for combo in _product([p.choices for _, p in candidate.discrete])] if theta is None else [{}]
    for discrete in choices:
        problem = _Problem(cases, candidate, discrete, theta)
        hint_u = [_unit_start(candidate, h) for h in (hints or []) if all(e.name in h for e in candidate.effects)]
        for u0 in problem.starts(hint_u):
            if problem.size == 0:
                u, cost = u0, float(np.sum(problem.residuals(u0) ** 2))
                sol = None
            else:
                sparse = problem.size >= SPARSE_FROM  # many specimens: perturb independent columns together
                sol = least_squares(problem.residuals, u0, bounds=(0.0, 1.0), method="trf", diff_step=1e-3,
                                    jac_sparsity=problem.sparsity() if sparse else None, max_nfev=300)
                u, cost = sol.x, 2 * float(sol.cost)
            if best is None or cost < best[0] - 1e-12:
                best = (cost, u, problem, sol)
    cost, u, problem, sol = best
    values = problem.values(u)
    nuisance = {c.key: dict(zip(("E_Pa", "ucs_Pa"), problem.nuisance(u, c))) for c in cases}
    models = [predict(c, candidate, values, nuisance[c.key]["E_Pa"], nuisance[c.key]["ucs_Pa"]) for c in cases]
    per_case = {c.key: m for c, m in zip(cases, residual_maps(cases, models))}
    out = Fit(candidate, values, cost, int(sum(problem.rows)), per_case, nuisance,
              n_nuisance=problem.size - len(problem.theta))
    if uncertainty and theta is None and problem.theta and sol is not None:
        _jacobian_sigma(out, problem, sol)
    return out


def _product(lists):
    if not lists:
        return [()]
    return [(a, *rest) for a in lists[0] for rest in _product(lists[1:])]


def credit(f: Fit, base: Fit) -> Fit:
    """Deny ``f`` the credit of features outside its candidate's signature: a residual there counts at its
    no-effect value (``base``, the model alone on the same cases) where the candidate's fit made it smaller (a
    larger one counts as it is: a worse fit is a worse fit). The fit's own numbers stay in ``fitted_chi2`` and
    ``fitted_per_case``, what was denied per feature in ``denied``. Returns ``f`` (changed in place)."""
    if f.fitted_per_case is None:
        f.fitted_chi2, f.fitted_per_case = f.chi2, f.per_case
    signature = f.candidate.signature
    scored, denied = {}, {}
    for key, res in f.fitted_per_case.items():
        ref = base.per_case.get(key, {})
        scored[key] = {}
        for name, r in res.items():
            b = ref.get(name)
            if name not in signature and b is not None and abs(r) < abs(b):
                denied[name] = denied.get(name, 0.0) + b * b - r * r
                r = b
            scored[key][name] = r
    f.per_case, f.denied = scored, denied
    f.chi2 = float(sum(r * r for res in scored.values() for r in res.values()))
    return f


def _jacobian_sigma(result: Fit, problem: _Problem, sol) -> None:
    """Standard errors (SI) of the effect parameters from the Jacobian at the fit, the nuisance parameters
    profiled out (the effect columns projected off the nuisance columns); not identifiable where the projected
    normal matrix is singular, a standard error spans half the parameter's [0, 1] range, or the nuisance
    parameters absorb all but ``ABSORBED`` of the parameter's effect on the residuals."""
    J = sol.jac.toarray() if hasattr(sol.jac, "toarray") else np.asarray(sol.jac)
    k = len(problem.theta)
    Jt, Jn = J[:, :k], J[:, k:]
    if Jn.shape[1]:
        Jt = Jt - Jn @ np.linalg.lstsq(Jn, Jt, rcond=None)[0]
    kept = np.linalg.norm(Jt, axis=0) / np.maximum(np.linalg.norm(J[:, :k], axis=0), 1e-300)
    normal = Jt.T @ Jt
    scale = max(float(np.abs(J[:, :k]).max()) ** 2, 1e-300)
    eig = np.linalg.eigvalsh(normal) if k else np.zeros(0)
    singular = k and eig.min() <= 1e-10 * scale * J.shape[0]
    cov = np.linalg.pinv(normal) if k and not singular else None
    result.sigma = {e.name: {} for e in result.candidate.effects}
    result.identifiable = {e.name: {} for e in result.candidate.effects}
    dvs = []
    for j, (e, p) in enumerate(problem.theta):
        su = math.sqrt(max(cov[j, j], 0.0)) if cov is not None else math.inf
        lo, hi = max(sol.x[j] - 1e-4, 0.0), min(sol.x[j] + 1e-4, 1.0)
        dv = (p.from_unit(hi) - p.from_unit(lo)) / (hi - lo)
        dvs.append(dv)
        sigma = su * abs(dv) if math.isfinite(su) else None
        result.sigma[e.name][p.name] = sigma
        v = p.from_unit(sol.x[j])
        if not math.isfinite(su) or kept[j] <= ABSORBED or at_bound(p, v):
            ok = False
        elif p.log:  # judged against the value: a log scale spans decades, its range says nothing
            ok = v > 0 and sigma is not None and sigma < v
        else:
            ok = su < 0.5
        result.identifiable[e.name][p.name] = bool(ok)
    if cov is not None:
        D = np.diag(dvs)
        result.cov = D @ cov @ D


AT_BOUND = 1e-6
"""A parameter within this share of its [0, 1] fitting range from a bound lies at the bound."""


def at_bound(p: fx.Param, v: float) -> bool:
    """Whether the continuous parameter ``p`` at ``v`` lies at a bound of its range (on its fitting scale)."""
    if p.choices is not None:
        return False
    u = p.to_unit(min(max(v, p.lower), p.upper))
    return u <= AT_BOUND or u >= 1 - AT_BOUND


SHARED_ERROR_NOTE = ("the bootstrap resamples the records, not the DEM packing they are all compared with: it leaves "
                     "out the error they share (CurveBase.shared_scatter: the model's table steps and, unless they "
                     "are its own packing, its packing's own departure), which standard_error (the generalised "
                     "least-squares fit) includes")


def shares_model_error(cases: list[Case]) -> bool:
    """Whether two or more of ``cases`` are compared with one DEM packing, whose own error they share
    (``residual_maps``)."""
    seen = set()
    for c in cases:
        if any(v > 0 for v in c.base.shared_scatter().values()):
            key = c.base.config.model_dump_json()
            if key in seen:
                return True
            seen.add(key)
    return False


def bootstrap(cases: list[Case], candidate: Candidate, start: Fit, seed: int = 0,
              samples: int = BOOTSTRAP_SAMPLES) -> dict:
    """Standard deviation of each effect parameter over refits on specimens drawn with replacement (SI)."""
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(samples):
        pick = rng.integers(0, len(cases), len(cases))
        sample = [replace(cases[i], key=f"{cases[i].key}#{n}") for n, i in enumerate(pick)]
        draws.append(fit(sample, candidate, hints=[start.values], uncertainty=False).values)
    return {e.name: {p.name: float(np.std([d[e.name][p.name] for d in draws], ddof=1)) for p in e.params
                     if p.choices is None} for e in candidate.effects}


# ---------------------------------------------------------------------------------------------- ranking


def candidates_for(cases: list[Case], allowed: list[str] | None = None) -> list[fx.Effect]:
    """Effects that act on every case's model (those named in ``allowed``, if given)."""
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
    no residual strength, say), so that every candidate is measured on the same features."""
    for c in cases:
        if not isinstance(c.base, CurveBase) or c.base.kind != "dem":
            continue
        for e in effects:
            if e.name in fx.DEM_GRIDS:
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
    """Fit the model alone, each effect, and (where needed) pairs; scores by BIC (see the module docstring)."""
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
    """Scores of the candidates ``fits`` (the BIC of the module docstring, with its over-dispersion c); the
    parameters' standard errors are scaled by sqrt(c) once the fits are final (``scale_uncertainty``)."""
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
    """The standard errors and covariances of the final fits times the over-dispersion (c (J'J)^-1)."""
    for f in fits.values():
        if f.cov is not None:
            f.cov = f.cov * dispersion
        for e in f.sigma:
            for p in f.sigma[e]:
                if f.sigma[e][p] is not None:
                    f.sigma[e][p] *= math.sqrt(dispersion)


# ---------------------------------------------------------------------------------------------- DEM check


def dem_bases(cases: list[Case], effect: fx.Effect) -> list[CurveBase]:
    """The distinct DEM models of ``cases`` that re-simulate ``effect`` (a response table of DEM runs)."""
    out = []
    if effect.name not in fx.DEM_GRIDS:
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

    Between its runs a DEM table is an interpolation, and a small specimen's response moves in steps there, so
    the run can fit worse than the table promised. The fit itself stays on the table: refitting on tables grown
    by such runs at the fitted values (a secant search on the DEM itself, up to 4 runs) was tried on the 20
    twins per DEM effect and gave no consistent gain for three times the runs: heterogeneity recovered within
    10 % in 75 % against 85 %, platen friction 50 % against 45 %, loading rate 65 % against 60 % (one packing's
    rugged response traps such a search where the interpolation smooths it)."""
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
                b.resimulate(e, value)
                got = features(b.table(e)(value))
                lost |= {n for c in cases if c.base is b for n in c.use if got.get(n) is None}
        if lost:
            return sorted(lost)
        return credit(fit(cases, f.candidate, theta=f.values), base)
    finally:  # the tables as they were: a model shared by several diagnoses (twins) answers each alike
        for b, tables in kept:
            b.tables = tables


# ---------------------------------------------------------------------------------------------- held out


def held_out(train: list[Case], test: list[Case], candidate: Candidate, train_fit: Fit) -> dict:
    """Misfit of the test cases before and after, the effect's parameters fixed at the training fit."""
    before = fit(test, Candidate(()))
    after = credit(fit(test, candidate, theta=train_fit.values), before)
    return {"misfit_before": before.chi2, "misfit_after": after.chi2, "n": before.n,
            "per_feature_before": before.per_feature(), "per_feature_after": after.per_feature(),
            "per_case_after": after.per_case, "nuisance": after.nuisance, "nuisance_before": before.nuisance}


def folds(keys: list[str], k: int) -> list[list[str]]:
    """Deterministic k folds of the sorted keys (record i in fold i mod k)."""
    keys = sorted(keys)
    return [keys[i::k] for i in range(k)]


def select(paths: dict[str, str], patterns: list[str]) -> list[str]:
    """Keys of the records {key: path} whose key, file name or path (its end) matches any of ``patterns``
    (fnmatch)."""
    def hit(key: str, path: str, p: str) -> bool:
        return (fnmatch.fnmatch(key, p) or fnmatch.fnmatch(key.split("/")[-1], p)
                or fnmatch.fnmatch(path, p) or fnmatch.fnmatch(path, f"*/{p}"))

    chosen = [k for k, path in paths.items() if any(hit(k, path, p) for p in patterns)]
    if not chosen:
        raise ValueError(f"--train {patterns} matches none of the records ({', '.join(sorted(paths))})")
    return chosen


# ---------------------------------------------------------------------------------------------- analysis


def shrink(before: float, after: float) -> float | None:
    """Share of the misfit removed (%)."""
    return 100.0 * (1.0 - after / before) if before > 0 else None


def analyse(cases: list[Case], train: list[str] | None = None, allowed: list[str] | None = None,
            progress: Callable[[str], None] = print, threshold: float = THRESHOLD, held: bool = True,
            uncertainty: bool = True) -> dict:
    """Where, which effect, how far it shrinks (train and held out); the verdict. Returns a JSON-ready dict
    (``Fit`` objects under ``_fits`` for the report)."""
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
    ordered = sorted((k for k in fits if k != "none"), key=lambda k: -scores[k])
    if uncertainty and len(train_cases) >= BOOTSTRAP_MIN and ordered and scores[ordered[0]] >= threshold:
        top = fits[ordered[0]]
        top.bootstrap_sigma = bootstrap(train_cases, top.candidate, top)
        top.bootstrap_note = SHARED_ERROR_NOTE if shares_model_error(train_cases) else None
    cross = {}
    if held:
        cross = _held_out_all(cases, train, test_cases, train_cases, fits, ordered, progress)
    candidates = []
    for k in ordered:
        f = fits[k]
        candidates.append(_candidate_entry(f, base, scores[k], ranking["bic"][k], cross.get(k)))
    verdict, messages = _verdict(candidates, fits, scores, threshold, train_cases)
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
            "at": {e.name: checked.values[e.name] for e in checked.candidate.effects if e.name in fx.DEM_GRIDS},
            "misfit_after": checked.chi2, "score": score,
            "note": "the DEM run at the fitted values in place of its table's interpolation (dem_check)"}
        if scores[k] >= threshold > score:
            messages.append(f"a DEM run at the fitted values of {k} fits worse than its response table promised "
                            f"(misfit {checked.chi2:.4g} against {fits[k].chi2:.4g}, score {score:.3g} below "
                            f"{threshold:g}): the DEM's own steps between the table's runs are as large as the "
                            "effect; more specimens (records and packings) would tell")
    best = fits[candidates[0]["effect"]] if candidates and verdict["diagnosed"] else None
    where = _where(train_cases, base)
    return {
        "where": where,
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


def _held_out_all(cases, train, test_cases, train_cases, fits, ordered, progress) -> dict:
    """Held-out misfits of every candidate: the --train split, or k-fold cross-validation without one."""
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


def _candidate_entry(f: Fit, base: Fit, score: float, bic: float, cross: dict | None) -> dict:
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


STIFFNESS = frozenset({"E_tan50_Pa", "E_sec50_Pa", "E_cycle_Pa"})


def reference_modulus(case: Case) -> tuple[float | None, str | None]:
    """An independent modulus of the record's specimen: its extensometers' (the same definition as the
    crosshead's, ``_lab_modulus``), else the lab XML's; (None, None) without either."""
    r = case.record
    if r is not None and getattr(r, "extensometers_m", None) is not None and getattr(r, "gauge_length_m", None):
        try:
            E = _lab_modulus(features(record_curve(r, "extensometers")))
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


def _verdict(candidates: list[dict], fits: dict, scores: dict, threshold: float, cases: list[Case]) -> tuple[dict, list[str]]:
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
        return {"diagnosed": False, "effect": None, "text": text}, messages
    best = candidates[0]
    tied = [c for c in candidates[1:] if best["score"] - c["score"] < TIE
            and not set(c["effect"].split("+")) <= set(best["effect"].split("+"))
            and not set(best["effect"].split("+")) <= set(c["effect"].split("+"))]
    for c in tied:
        a, b = best["effect"].split("+")[0], c["effect"].split("+")[0]
        messages.append(f"cannot tell apart: {best['effect']} (score {best['score']:.3g}) and {c['effect']} "
                        f"(score {c['score']:.3g}) explain the records equally well. What would separate them: "
                        f"{fx.EFFECTS[a].separating}; {fx.EFFECTS[b].separating}.")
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
    if tied:
        text += (f"; {', '.join(c['effect'] for c in tied)} explain the records equally well: the data cannot tell "
                 "them apart (see the messages for what would)")
    return {"diagnosed": True, "effect": best["effect"], "text": text, "tied_with": [c["effect"] for c in tied]}, messages


def _why_not(effect: fx.Effect, cases: list[Case]) -> str:
    if effect.name == "compliance" and any(c.free_E for c in cases):
        return ("A specimen whose modulus is fitted from its own crosshead curve absorbs any series spring: "
                "1/k = h/(E A) + C has two unknowns per specimen (one specimen, or specimens of one shape, "
                "cannot separate specimen stiffness from machine compliance).")
    return "Its signature features are not in the records, or it moves them as other fitted parameters do."


def _where(cases: list[Case], base: Fit) -> dict:
    """Per record and overall: each feature on both sides, its residual, the misfit share of each phase."""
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
                    "whitened where records share one DEM packing (compare.gap.diagnose.residual_maps)"}


# ---------------------------------------------------------------------------------------------- lab records


def record_keys(paths: list[Path]) -> dict[Path, str]:
    """Each record's key: its file name, or as many parent folders as make it unique ('M01/cube-28d-W04.dat')."""
    paths = [Path(p) for p in paths]
    depth = 1
    while depth < 8:
        keys = ["/".join(p.parts[-depth:]) for p in paths]
        if len(set(keys)) == len(keys):
            break
        depth += 1
    return {p: "/".join(p.parts[-depth:]) for p in paths}


def fem_spec_of(record, nu: float) -> fx.FemSpec:
    """The frictionless FEM specimen of a record's geometry (cube/prism: square section; cylinder)."""
    if record.shape in ("cube", "prism") and record.side_m and record.height_m:
        return fx.FemSpec("prism", record.height_m / record.side_m, nu)
    if record.shape == "cylinder" and record.diameter_m and record.height_m:
        return fx.FemSpec("cylinder", record.height_m / record.diameter_m, nu)
    raise ValueError(f"{record.source}: shape {record.shape!r} without its dimensions: no FEM specimen")


def _lab_modulus(f: dict) -> float | None:
    return f.get("E_cycle_Pa") or f.get("E_tan50_Pa")


def _usable(case: Case, only: tuple[str, ...] | None) -> tuple[str, ...]:
    model = features(case.base.curve([], case.E_guess, case.ucs_guess))
    return tuple(n for n in NAMES if case.lab_features.get(n) is not None and model.get(n) is not None
                 and (only is None or n in only))


def lab_cases(records: list, sim: Sim | None, train: list[str] | None, nu: float = NU_DEFAULT,
              only: tuple[str, ...] | None = None, table_folder: Path | None = None, backend=None,
              progress: Callable[[str], None] = print, extensometers: bool = True,
              ) -> tuple[list[Case], list[dict], list[str] | None]:
    """Cases of the usable records, the skipped ones with their reason, and the keys of the training records.

    Without ``sim``: a training record with extensometers is modelled by its
    measured strain; every other record by the frictionless FEM specimen of its
    geometry with its own modulus and its material's strength fitted.
    ``extensometers`` False hides them on every record.
    """
    from compare.lab.processing import process

    keys = record_keys([r.source for r in records])
    results = process(records)
    train_keys = None if train is None else set(select({k: str(p) for p, k in keys.items()}, train))
    cases, skipped = [], []
    for r, res in zip(records, results):
        key = keys[r.source]
        bad = [f for f in res.flags if f in EXCLUDED_FLAGS]
        if bad:
            skipped.append({"record": key, "reason": "; ".join(x for x in res.remarks if x.split(":")[0] in bad)
                            or ", ".join(bad)})
            continue
        try:
            lab = record_curve(r)
        except ValueError as e:
            skipped.append({"record": key, "reason": str(e)})
            continue
        lab_f = features(lab)
        group = f"{r.mix} {r.age_days:g}d" if r.mix and r.age_days is not None else key
        in_train = train_keys is None or key in train_keys
        def crosshead_case() -> Case:
            spec = fem_spec_of(r, nu)
            base = ElasticBase(spec, None, None, lab.stress_Pa, lab.failed, dict(lab.meta),
                               label=f"linear-elastic FEM {spec.kind} H/D = {spec.aspect:g}")
            return Case(key, lab, base, (), group, free_E=True, free_ucs=lab.failed, E_guess=_lab_modulus(lab_f),
                        ucs_guess=lab_f.get("peak_stress_Pa"), record=r, lab_features=lab_f)

        if sim is None and extensometers and in_train and r.extensometers_m is not None and r.gauge_length_m:
            ext = replace(record_curve(r, "extensometers"), meta=dict(lab.meta), label="extensometers")
            base = CurveBase(ext, "measured", label="the specimen's measured strain (extensometers)")
            case = Case(key, lab, base, (), group, record=r, lab_features=lab_f)
            if train_keys is None:  # cross-validation: held out, its extensometers are hidden
                try:
                    variant = crosshead_case()
                except ValueError:
                    variant = None
                if variant is not None:
                    variant.use = _usable(variant, only)
                    case.held_variant = variant if variant.use else None
        elif sim is None:
            case = crosshead_case()
        elif sim.kind == "fem":
            base = ElasticBase(sim.fem_spec, sim.E_Pa, sim.ucs_Pa, lab.stress_Pa, lab.failed, dict(lab.meta),
                               label=sim.description)
            case = Case(key, lab, base, (), group, record=r, lab_features=lab_f)
        else:
            curve0 = replace(sim.curve, meta=dict(lab.meta))
            base = CurveBase(curve0, sim.kind, sim.config, table_folder, backend, progress, label=sim.description)
            case = Case(key, lab, base, (), group, record=r, lab_features=lab_f)
        case.use = _usable(case, only)
        if not case.use:
            skipped.append({"record": key, "reason": "no feature in common with the model"})
            continue
        cases.append(case)
    if train_keys is not None:
        train_keys = sorted(k for k in train_keys if any(c.key == k for c in cases))
        if not train_keys:
            raise ValueError(f"--train {train}: every record it selects was skipped")
    return cases, skipped, train_keys


def read_lab(paths: list[Path]) -> tuple[list, list[dict]]:
    """Records (with their lab XML attached) of the files and folders given, and the unreadable files."""
    from compare.lab.processing import attach_lab_summaries, fill_missing, read_all

    records, summaries, bad = read_all([Path(p) for p in paths])
    records, _ = attach_lab_summaries(records, summaries)
    return [fill_missing(r, {}) for r in records], bad


# ---------------------------------------------------------------------------------------------- specimens


def corrected(case: Case, candidate: Candidate, values: dict) -> dict:
    """The record with the candidate's machine effects removed from its curve and its end restraint from its
    modulus and strength: E_specimen_Pa (EN 12390-13 secant where there are cycles, else Etan50), strength."""
    lab = case.lab
    for e in reversed(candidate.effects):  # the closed-form effects taken out of the curve (``Effect.remove``)
        if not e.resim and e.invertible:
            lab = e.remove(lab, values[e.name])
    f = features(lab)
    E, strength = _lab_modulus(f), f.get("peak_stress_Pa")
    resim = [(e, values[e.name]) for e in candidate.effects if e.resim]
    if resim and isinstance(case.base, ElasticBase):
        r0, r = case.base.factors([]), case.base.factors(resim)
        E = E / r.E_ratio * r0.E_ratio if E else None
        strength = strength / r.capacity_ratio * r0.capacity_ratio if strength else None
    return {"E_specimen_Pa": E, "strength_uniaxial_Pa": strength}


def _E_specimen_error(case: Case, best: Fit, E0: float | None) -> tuple[float | None, str | None]:
    """Standard error of the corrected modulus: sqrt(g' Sigma g), g its gradient in the candidate's continuous
    parameters (central differences inside the bounds, one-sided away from a bound near one), Sigma their
    covariance (the Jacobian's, its variances raised to the bootstrap's where those are larger). None, with the
    reason, for a parameter at a bound or without a standard error."""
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


def specimen_entries(cases: list[Case], result: dict) -> dict:
    """One entry per record: measured and corrected quantities, with uncertainty from the effect parameters."""
    best = result["_best"]
    fits, cross = result["_fits"], result["_cross"]
    out = {}
    for c in cases:
        f = c.lab_features
        entry = {
            "E_crosshead_Pa": _lab_modulus(f), "E_crosshead_definition": "EN 12390-13 secant" if f.get("E_cycle_Pa")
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
            se, why = _E_specimen_error(c, best, fixed["E_specimen_Pa"])
            entry["E_specimen_standard_error_Pa"] = se
            if why:
                entry["E_specimen_standard_error_note"] = why
            entry["corrected_for"] = name
        else:
            entry.update({"E_specimen_Pa": entry["E_crosshead_Pa"], "E_specimen_standard_error_Pa": None,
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


# ---------------------------------------------------------------------------------------------- entry points


def diagnose(lab_paths: list[Path], sim: Path | None = None, train: list[str] | None = None, out: Path | None = None,
             progress: Callable[[str], None] = print, nu: float = NU_DEFAULT, effects: list[str] | None = None,
             features_used: list[str] | None = None, backend=None, threshold: float = THRESHOLD,
             extensometers: bool = True, uncertainty: bool = True) -> dict:
    """Diagnose the gap between a simulation (FEM/DEM result folder or curve CSV; None: the FEM of each record's
    specimen) and lab records; write diagnosis.json and diagnosis.html (with PNGs) into ``out``.

    ``train``: patterns of the records to fit (the rest held out; default:
    all fitted, 4-fold cross-validation for the held-out numbers);
    ``effects``: candidates to try (default: all that apply);
    ``features_used``: features compared (default: all both sides have);
    ``extensometers``: False hides them on the training records too;
    ``uncertainty``: False skips the bootstrap (the Jacobian's errors remain).
    """
    start = time.perf_counter()
    only = tuple(features_used) if features_used else None
    if only:
        unknown = set(only) - set(NAMES)
        if unknown:
            raise ValueError(f"unknown feature(s) {sorted(unknown)} (known: {', '.join(NAMES)})")
    records, bad = read_lab(lab_paths)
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
    (if given); return the JSON-ready result."""
    result["specimens"] = specimen_entries(cases, result)
    result["skipped_records"] = skipped
    result["sim"] = sim_info
    result["features"] = {f.name: {"unit": f.unit, "phase": f.phase, "scale": f.scale, "reference": f.reference,
                                   "description": f.description} for f in BY_NAME.values()}
    result["run_time_s"] = time.perf_counter() - start
    if out is not None:
        from compare.gap.diagnose_report import write_outputs

        write_outputs(result, cases, Path(out))
    return public(result)


def public(result: dict) -> dict:
    """The JSON-ready part of a result (without the fit objects)."""
    from compare.lab.processing import _json_safe

    return _json_safe({k: v for k, v in result.items() if not k.startswith("_")})
