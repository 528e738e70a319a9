"""The fit of a candidate on cases: bounded least squares on the normalised feature residuals from the best
minima of a scan (``scipy.optimize.least_squares``), the nuisance moduli and strengths fitted beside, no credit
outside the candidate's signature (``credit``), and the parameters' uncertainty from the Jacobian and a bootstrap
over the specimens (docs/diagnosis.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from compare.gap import effects as fx
from compare.gap.cases import Candidate, Case, model_features, predict, residual_maps
from compare.gap.features import features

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
FEATURE_MEMO = 20000
"""Model features a ``Problem`` remembers before it starts afresh (``Problem.model_features``)."""
BOOTSTRAP_MIN = 3
BOOTSTRAP_SAMPLES = 30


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
    u: np.ndarray | None = None  # the solution on the fitting scale (``Problem``: effect parameters, then nuisance)
    discrete: dict = field(default_factory=dict)  # (effect, param) -> the choice of the fit
    intervals: dict = field(default_factory=dict)  # effect -> param -> ``compare.gap.intervals.profile_interval``

    def per_feature(self, fitted: bool = False) -> dict[str, float]:
        """The misfit per feature, summed over the cases (1).

        Parameters
        ----------
        fitted : bool
            The fit's own residuals (before ``credit``) instead of the credited ones.

        Returns
        -------
        dict of str to float
            Feature name to sum of squared residuals (1).
        """
        out = {}
        per_case = self.fitted_per_case if fitted and self.fitted_per_case is not None else self.per_case
        for res in per_case.values():
            for name, r in res.items():
                out[name] = out.get(name, 0.0) + r * r
        return out


class Problem:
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
        self._features = {}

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
        models = [self.model_features(i, values, *self.nuisance(u, c)) for i, c in enumerate(self.cases)]
        out = [list(m.values()) for m in residual_maps(self.cases, models)]
        return np.concatenate(out) if out else np.zeros(0)

    def model_features(self, i: int, values: dict, E: float | None, ucs: float | None) -> dict:
        """The features of case ``i``'s model at ``values`` and its nuisance (``compare.gap.cases.model_features``),
        those at each value (a DEM table's runs among them) remembered for this problem: a finite-difference step
        in one specimen's modulus leaves every other specimen's model as it was, and the profile of an interval
        revisits its points (its models do not change while it lives)."""
        case = self.cases[i]

        def of_run(v: dict) -> dict:
            run_key = (i, tuple((e, tuple(sorted(p.items()))) for e, p in sorted(v.items())), E, ucs)
            if run_key not in self._features:
                if len(self._features) >= FEATURE_MEMO:
                    self._features.clear()
                self._features[run_key] = features(predict(case, self.candidate, v, E, ucs))
            return self._features[run_key]

        return model_features(case, self.candidate, values, E, ucs, of_run)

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
            thetas = [grid[i] for i in grid_minima(cost)[:SCAN_STARTS]]
        else:
            thetas = []
        spread = [np.full(d, x) for x in (0.2, 0.5, 0.8)]  # where the scan finds fewer minima (a plateau)
        thetas += spread[: max(0, SCAN_STARTS - len(thetas))]
        thetas += [h for h in hints if len(h) == d]
        return [np.concatenate([t, nuisance]) for t in thetas]


def grid_minima(cost: np.ndarray) -> list[int]:
    """Flat indices of the local minima of ``cost`` on its grid (no neighbour along an axis lower; a non-finite
    cost counts as infinite), lowest first; a flat run of equal minima (a plateau) counts once, at its point
    nearest its centre.

    Parameters
    ----------
    cost : ndarray
        The misfit on the scan's grid (1).

    Returns
    -------
    list of int
        Flat indices into ``cost``.
    """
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
    """Fit ``candidate`` on ``cases``: its parameters (unless ``theta`` fixes them) and the cases' nuisance.

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    candidate : Candidate
        The effects.
    theta : dict or None
        Effect name to parameter name to a fixed value (in its unit); None to fit them.
    hints : list of dict or None
        Further starting values, as ``Fit.values``.
    uncertainty : bool
        Compute the standard errors from the Jacobian.

    Returns
    -------
    Fit
        Values in the parameters' units, misfit (1), per-case residuals (1), nuisance ``E_Pa`` and ``ucs_Pa`` (Pa).
    """
    best = None
    choices = [dict(zip(candidate.discrete, combo))
               for combo in _product([p.choices for _, p in candidate.discrete])] if theta is None else [{}]
    for discrete in choices:
        problem = Problem(cases, candidate, discrete, theta)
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
    models = [model_features(c, candidate, values, nuisance[c.key]["E_Pa"], nuisance[c.key]["ucs_Pa"]) for c in cases]
    per_case = {c.key: m for c, m in zip(cases, residual_maps(cases, models))}
    out = Fit(candidate, values, cost, int(sum(problem.rows)), per_case, nuisance,
              n_nuisance=problem.size - len(problem.theta), u=np.asarray(u, float), discrete=dict(problem.discrete))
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
    ``fitted_per_case``, what was denied per feature in ``denied``. Returns ``f`` (changed in place).

    Parameters
    ----------
    f : Fit
        The candidate's fit.
    base : Fit
        The model alone on the same cases.

    Returns
    -------
    Fit
        ``f``.
    """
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


def _jacobian_sigma(result: Fit, problem: Problem, sol) -> None:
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
    """Whether the continuous parameter ``p`` at ``v`` lies at a bound of its range (on its fitting scale).

    Parameters
    ----------
    p : Param
        The parameter.
    v : float
        Its value (in its unit).

    Returns
    -------
    bool
        False for a discrete parameter.
    """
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
    (``residual_maps``).

    Parameters
    ----------
    cases : list of Case
        The records and their models.

    Returns
    -------
    bool
        True where a bootstrap over them would miss the shared error (``SHARED_ERROR_NOTE``).
    """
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
    """Standard deviation of each effect parameter over refits on specimens drawn with replacement (SI).

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    candidate : Candidate
        The effects.
    start : Fit
        The fit on all cases, the refits' starting point.
    seed : int
        Seed of the resampling.
    samples : int
        Refits.

    Returns
    -------
    dict
        Effect name to continuous parameter name to standard deviation (in the parameter's unit).
    """
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(samples):
        pick = rng.integers(0, len(cases), len(cases))
        sample = [replace(cases[i], key=f"{cases[i].key}#{n}") for n, i in enumerate(pick)]
        draws.append(fit(sample, candidate, hints=[start.values], uncertainty=False).values)
    return {e.name: {p.name: float(np.std([d[e.name][p.name] for d in draws], ddof=1)) for p in e.params
                     if p.choices is None} for e in candidate.effects}
