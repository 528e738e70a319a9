"""The 90 % intervals of a fitted candidate's parameters: a profile likelihood of the misfit whitened by each
record's own noise (docs/diagnosis.md#how-sure-90-intervals).

The residuals are the fit's (``compare.gap.cases.residual_maps``: features in declared resolutions with the model's
measured scatter, records of one packing whitened); each record's block gets the bias its noise gives its
features added and is whitened by the covariance of its features under that noise, plus the model's scatter
(``compare.gap.noise.feature_noise``): the noise's size estimated from the record, its effect on the features a
parametric bootstrap about the fitted model at the record's sampling (``fit_noise``; about the record's smooth for
a DEM or measured model, ``case_noise``). For parameter j the profile is P(t) = min chi2_w over every other unknown (the candidate's other parameters and
the nuisance moduli and strengths) with parameter j held at t. The 90 % set is P(t) <= chi2_min + c q with, where
the misfit is what that noise explains (chi2_min <= chi2^-1(0.95; n - k - m)),

    c = 1,      q = chi2^-1(0.90; 1) = 2.706

(the noise known: the z interval), and otherwise (a misfit the noise does not explain: the model's own error)

    c = chi2_min / (n - k - m),      q = F^-1(0.90; 1, n - k - m)

the residuals' scatter about the fit (n residuals, k effect and m nuisance parameters) and the F quantile that
makes the interval exact for a response linear in its parameters with Gaussian errors of that covariance shape and
unknown size (Seber & Wild 1989, ch. 5: the profile interval of one parameter equals the t interval); with no
degree of freedom left c = 1."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy import stats
from scipy.linalg import block_diag
from scipy.optimize import brentq, least_squares

from compare.gap import dem_tables
from compare.gap.basemodels import ElasticBase
from compare.gap.cases import Candidate, Case, predict
from compare.gap.features import BY_NAME
from compare.gap.fit import NUISANCE_SPAN, Fit, Problem
from compare.gap.noise import FeatureNoise, feature_noise, on_record_sampling, whitener

LEVEL = 0.90
"""Confidence level of the stated intervals."""
STEPS = (1 / 256, 1 / 64, 1 / 16, 1 / 4, 1.0)
"""Distances (in the parameter's [0, 1] fitting scale) stepped out from the fit until the profile leaves the set."""
BISECTIONS = 8
"""Bisections of the step that left the set (the end found to 1/340 of that step)."""
EXPLAINED = 0.95
"""The misfit is what the records' measured noise explains when below this quantile of chi2(dof); beyond it the
noise is scaled by the misfit (``noise_scale``)."""


def noise_scale(chi2_min: float, dof: int) -> tuple[float, float, str]:
    """The scatter c and the quantile q of the 90 % set chi2_w <= chi2_min + c q.

    Parameters
    ----------
    chi2_min : float
        The fit's misfit, whitened by the records' measured noise (1).
    dof : int
        Residuals less the fitted parameters.

    Returns
    -------
    c : float
        1 where the measured noise explains the misfit (or no degree of freedom is left), else chi2_min / dof (1).
    q : float
        chi2^-1(LEVEL; 1), or F^-1(LEVEL; 1, dof) with c from the misfit (1).
    basis : str
        Which (for the JSON).
    """
    if dof >= 1 and chi2_min > stats.chi2.ppf(EXPLAINED, dof):
        return (chi2_min / dof, float(stats.f.ppf(LEVEL, 1, dof)),
                f"misfit beyond the measured noise: scatter about the fit (chi2_min / {dof} dof), F(1, {dof}) quantile")
    return 1.0, float(stats.chi2.ppf(LEVEL, 1)), "the records' measured noise (c = 1), chi2(1) quantile"


def case_noise(case: Case) -> FeatureNoise:
    """What the record's noise does to a case's residuals (``case.use`` order; ``compare.gap.noise.feature_noise``,
    the model's scatter on the diagonal), the bootstrap about the record's smooth: their covariance, the bias by
    which the model is moved to be compared as the record measures it, and the noise; a model that is itself a
    measured curve adds its own noise. The intervals take it for a DEM or measured model; a FEM model's is taken
    about its fit (``fit_noise``, which also replays a replayed stress history's noise). Computed once per case.

    Parameters
    ----------
    case : Case
        The record and its model.

    Returns
    -------
    FeatureNoise
        ``cov`` (1), ``bias`` (1, added to the residuals) and ``sigma`` (1, the record's noise in its normalised
        coordinates).
    """
    if case.noise is None or case.noise[0] != case.use:
        noise = feature_noise(case.lab, case.use, case.base.scatter())  # residual = model - record
        if case.base.kind == "measured":
            own = feature_noise(case.base.curve0, case.use)
            unseen = np.diag(own.cov) == 1.0  # declared resolution, already counted once
            noise = FeatureNoise(noise.cov + own.cov - np.diag(unseen.astype(float)), noise.model,
                                 noise.bias - own.bias, noise.sigma)
        case.noise = (case.use, noise)
    return case.noise[1]


def fit_noise(case: Case, problem: Problem, u: np.ndarray) -> FeatureNoise:
    """What the record's noise does to a case's residuals about a fit: the parametric bootstrap about the model's
    curve at the fit ``u`` (its effects and nuisance), at the record's sampling (``compare.gap.noise.
    on_record_sampling``), rather than about the record's smooth (``case_noise``), for a model that is a curve of
    its parameters (``ElasticBase``: the FEM of a lab record or a twin; one that replays the record's stress
    replays each draw's). The smooth rounds the seating toe's kink and the peak's corner, and a bootstrap about
    it misstates their features' covariance and bias: on the FEM seating twins the seating stress's interval
    held the truth in 79 % of 125 re-noisings about the smooth, 89 % about the fit (docs/diagnosis.md#how-sure-90-intervals).
    A DEM or measured model, a curve with its own scatter, keeps ``case_noise``.

    Parameters
    ----------
    case : Case
        The record and its model.
    problem : Problem
        The fit's unknowns (``compare.gap.fit.Problem``).
    u : ndarray
        The fit on the fitting scale (1).

    Returns
    -------
    FeatureNoise
        As ``case_noise`` (the record's noise sigma from the record, ``compare.gap.noise.curve_noise``).
    """
    if not isinstance(case.base, ElasticBase):
        return case_noise(case)
    values = problem.values(u)
    E, ucs = problem.nuisance(u, case)
    model = predict(case, problem.candidate, values, E, ucs)
    replay = None
    if case.base.history_Pa is not None:
        def replay(stress_Pa):
            return predict(replace(case, base=replace(case.base, history_Pa=stress_Pa)), problem.candidate, values,
                           E, ucs)
    return feature_noise(case.lab, case.use, case.base.scatter(), replay=replay, centre=on_record_sampling(model, case.lab))


def case_covariance(case: Case, candidate: Candidate | None = None, values: dict | None = None,
                    noise: FeatureNoise | None = None) -> np.ndarray:
    """The covariance of a case's residuals (1, ``case.use`` order): the record's noise and the model's scatter
    (``case_noise``), and where ``candidate`` re-simulates an effect on a DEM model through its response table,
    that table's interpolation error at the candidate's ``values`` (``compare.gap.dem_tables.interpolation_cov``)
    in the residuals' units (declared resolution and model scatter in quadrature,
    ``compare.gap.features.residuals``).

    Parameters
    ----------
    case : Case
        The record and its model.
    candidate : Candidate or None
        The candidate fitted; None: the record's noise and the model's scatter only.
    values : dict or None
        Its parameters (effect name to parameter name to value, ``Fit.values``); needed for an effect with a DEM
        table.
    noise : FeatureNoise or None
        The record's noise about a fit (``fit_noise``); None: ``case_noise``.

    Returns
    -------
    ndarray
        len(case.use) x len(case.use) (1).
    """
    total = (case_noise(case) if noise is None else noise).total()
    if candidate is None or getattr(case.base, "kind", None) != "dem" or case.base.config is None:
        return total
    scatter = case.base.scatter() or {}
    h = np.array([math.hypot(BY_NAME[n].scale, scatter.get(n, 0.0)) for n in case.use])
    for e in candidate.effects:
        if e.name in dem_tables.DEM_GRIDS:
            at = values[e.name][e.params[0].name]
            total = total + dem_tables.interpolation_cov(case.base.table(e), case.use, at) / np.outer(h, h)
    return total


def whitening(cases: list[Case], model_error: float = 0.0, candidate: Candidate | None = None,
              values: dict | None = None, noise: list[FeatureNoise] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The block-diagonal matrix that whitens the residual vector of ``cases`` (``Problem.residuals``) by each
    record's noise and the model's scatter, the interpolation error of the candidate's DEM table
    (``case_covariance``) and a model error of variance ``model_error`` per residual, and the bias added to it
    first.

    Parameters
    ----------
    cases : list of Case
        The cases fitted.
    model_error : float
        The model's error beyond its measured scatter, as a variance in declared resolutions (1;
        ``model_error_variance``).
    candidate : Candidate or None
        The candidate fitted (``case_covariance``).
    values : dict or None
        Its parameters (``case_covariance``).
    noise : list of FeatureNoise or None
        Each case's noise about a fit (``fit_noise``); None: ``case_noise``.

    Returns
    -------
    W : ndarray
        W C W' = I for each case's covariance C (1).
    bias : ndarray
        The residuals' bias (1).
    """
    noise = [case_noise(c) for c in cases] if noise is None else noise
    return (block_diag(*[whitener(case_covariance(c, candidate, values, n) + model_error * np.eye(len(c.use)))
                         for c, n in zip(cases, noise)]),
            np.concatenate([n.bias for n in noise]) if noise else np.zeros(0))


def model_error_variance(cases: list[Case], r: np.ndarray, dof: int, candidate: Candidate | None = None,
                         values: dict | None = None, noise: list[FeatureNoise] | None = None) -> float:
    """The variance tau^2 (in declared resolutions, the same for every residual) of a model error beyond the
    records' noise that makes the misfit of the residuals ``r`` (bias added) its expectation:
    r' (C + tau^2 I)^-1 r = dof, C the records' noise covariance (``case_noise``).

    Parameters
    ----------
    cases : list of Case
        The cases fitted.
    r : ndarray
        The residuals at the fit, their bias added (1).
    dof : int
        Residuals less the fitted parameters (at least 1).
    candidate : Candidate or None
        The candidate fitted (``case_covariance``).
    values : dict or None
        Its parameters (``case_covariance``).
    noise : list of FeatureNoise or None
        Each case's noise about a fit (``fit_noise``); None: ``case_noise``.

    Returns
    -------
    float
        tau^2 (1); 0 where the noise alone leaves the misfit at most dof.
    """
    C = block_diag(*[case_covariance(c, candidate, values, n)
                     for c, n in zip(cases, noise or [None] * len(cases))])

    def excess(log_tau2: float) -> float:
        return float(r @ np.linalg.solve(C + math.exp(log_tau2) * np.eye(len(r)), r)) - dof

    if excess(-60.0) <= 0:
        return 0.0
    high = math.log(max(float(r @ r) / dof, 1e-300)) + 1.0
    return math.exp(brentq(excess, -60.0, high, xtol=1e-6)) if excess(high) < 0 else math.exp(high)


def initial_unit(cases: list[Case], f: Fit) -> np.ndarray:
    """The fit's solution on the fitting scale (``Fit.u``; rebuilt from its values where missing).

    Parameters
    ----------
    cases : list of Case
        The cases fitted.
    f : Fit
        The fit.

    Returns
    -------
    ndarray
        Effect parameters then nuisance, each in [0, 1].
    """
    if f.u is not None:
        return np.asarray(f.u, float)
    problem = Problem(cases, f.candidate, f.discrete, None)
    u = np.full(problem.size, 0.5)
    for j, (e, p) in enumerate(problem.theta):
        u[j] = p.to_unit(f.values[e.name][p.name])
    for c in cases:
        E, ucs = f.nuisance[c.key]["E_Pa"], f.nuisance[c.key]["ucs_Pa"]
        if c.free_E and E:
            u[problem.E_cols[c.key]] = 0.5 + math.log(E / c.E_guess) / (2 * math.log(NUISANCE_SPAN))
        if c.free_ucs and ucs:
            u[problem.ucs_cols[c.group]] = 0.5 + math.log(ucs / problem.ucs_guess[c.group]) / (2 * math.log(NUISANCE_SPAN))
    return np.clip(u, 0.0, 1.0)


class Profile:
    """The profile P(t) of the continuous parameter ``j`` of a fit: the misfit minimised over every other unknown."""

    def __init__(self, cases: list[Case], f: Fit, j: int | None, discrete: dict | None = None,
                 weights: tuple[np.ndarray, np.ndarray] | None = None, u0: np.ndarray | None = None):
        self.problem = Problem(cases, f.candidate, f.discrete if discrete is None else discrete, None)
        self.j = j
        self.weights = weights
        self.u0 = initial_unit(cases, f) if u0 is None else np.asarray(u0, float).copy()
        self.free = [i for i in range(self.problem.size) if i != j]
        self.sparsity = None
        if len(self.free) >= 8:
            self.sparsity = self.problem.sparsity().tocsc()[:, self.free]

    def full(self, t: float, v: np.ndarray) -> np.ndarray:
        """The full unknown vector with parameter j at ``t`` and the others at ``v``."""
        u = self.u0.copy()
        if self.j is not None:
            u[self.j] = t
        u[self.free] = v
        return u

    def residuals(self, u: np.ndarray) -> np.ndarray:
        """The residuals at ``u``, their bias added and whitened where ``weights`` (W, bias) are given (1)."""
        r = self.problem.residuals(u)
        return r if self.weights is None else self.weights[0] @ (r + self.weights[1])

    def __call__(self, t: float, start: np.ndarray) -> tuple[float, np.ndarray]:
        """(P(t), the other unknowns at its minimum) from the other unknowns ``start``."""
        if not self.free:
            r = self.residuals(self.full(t, start))
            return float(r @ r), start
        sol = least_squares(lambda v: self.residuals(self.full(t, v)), np.clip(start, 0, 1), bounds=(0.0, 1.0),
                            method="trf", diff_step=1e-3, jac_sparsity=self.sparsity, max_nfev=100)
        return 2 * float(sol.cost), sol.x


def profile_end(prof, u_star: float, v_star: np.ndarray, chi2_min: float, top: float,
                sign: int) -> tuple[float, bool, np.ndarray]:
    """The end of the set P(t) <= ``top`` on one side of the fit: stepped out by ``STEPS``, the step that leaves
    it bisected ``BISECTIONS`` times, the crossing interpolated linearly in that last bracket.

    Parameters
    ----------
    prof : callable
        (t, start) -> (P(t), the other unknowns at its minimum); ``Profile``.
    u_star : float
        The fit's value on the fitting scale (1).
    v_star : ndarray
        The other unknowns at the fit.
    chi2_min : float
        P(u_star) (1).
    top : float
        The bound of the set (1).
    sign : int
        -1 for the lower end, +1 for the upper.

    Returns
    -------
    end : float
        On the fitting scale (1).
    at_bound : bool
        The set reaches the range's bound (0 or 1).
    others : ndarray
        The other unknowns at the end.
    """
    inside, v_in, p_in = u_star, v_star, chi2_min
    outside = p_out = None
    for d in STEPS:
        t = min(max(u_star + sign * d, 0.0), 1.0)
        if t == inside:
            break
        p, v = prof(t, v_in)
        if p > top:
            outside, p_out = t, p
            break
        inside, v_in, p_in = t, v, p
        if t in (0.0, 1.0):
            break
    if outside is None:
        return inside, True, v_in
    for _ in range(BISECTIONS):
        mid = 0.5 * (inside + outside)
        p, v = prof(mid, v_in)
        if p > top:
            outside, p_out = mid, p
        else:
            inside, v_in, p_in = mid, v, p
    w = (top - p_in) / (p_out - p_in) if p_out > p_in else 0.0
    return inside + w * (outside - inside), False, v_in


def profile_intervals(cases: list[Case], f: Fit) -> dict:
    """The 90 % profile interval of each parameter of the fit ``f`` (a discrete one: the set of its choices whose
    profile is within the bound). Stores them in ``f.intervals`` and returns them.

    Parameters
    ----------
    cases : list of Case
        The cases fitted.
    f : Fit
        The candidate's fit (``compare.gap.fit.fit``).

    Returns
    -------
    dict
        Effect name to parameter name to ``value`` (the fit's), ``centre`` (the whitened misfit's minimum),
        ``lower``, ``upper`` (in the parameter's unit; a discrete one: ``set``), ``record_noise`` (each record's,
        1), ``lower_at_bound``, ``upper_at_bound``, ``level``, ``dispersion`` c (1), ``quantile`` q (1),
        ``dof``, ``basis``, ``unit_value``/``unit_lower``/``unit_upper`` (the fitting scale, 1) and the full
        parameter values at each end (``values_at_lower``, ``values_at_upper``).
    """
    start = initial_unit(cases, f)
    problem = Problem(cases, f.candidate, f.discrete, None)
    noise = [fit_noise(cs, problem, start) for cs in cases]  # the bootstrap about the fitted model
    W = whitening(cases, candidate=f.candidate, values=f.values, noise=noise)
    centre = Profile(cases, f, None, weights=W, u0=start)  # the whitened misfit's minimum, from the fit
    chi2_min, u = centre(0.0, start)
    dof = f.n - f.candidate.k - f.n_nuisance
    c, q, basis = noise_scale(chi2_min, dof)
    tau2 = 0.0
    if c != 1.0:  # the model is further from the records than their noise: its error, in declared resolutions
        tau2 = model_error_variance(cases, centre.problem.residuals(u) + W[1], dof, f.candidate, f.values, noise)
        W = whitening(cases, tau2, f.candidate, f.values, noise)
        chi2_min, u = Profile(cases, f, None, weights=W, u0=u)(0.0, u)
        c, q = chi2_min / dof, float(stats.f.ppf(LEVEL, 1, dof))
        basis = (f"misfit beyond the measured noise: a model error of {math.sqrt(tau2):.3g} declared resolutions "
                 f"added, its size from the misfit (chi2_min / {dof} dof), F(1, {dof}) quantile")
    top = chi2_min + c * q
    sigmas = [n.sigma for n in noise]
    common = {"level": LEVEL, "dispersion": c, "quantile": q, "dof": dof, "basis": basis,
              "method": "profile likelihood of the misfit whitened by each record's measured noise",
              "misfit_min": chi2_min, "misfit_bound": top, "record_noise": sigmas, "model_error": math.sqrt(tau2)}
    out = {e.name: {} for e in f.candidate.effects}
    for j, (e, p) in enumerate(f.candidate.continuous):
        prof = Profile(cases, f, j, weights=W, u0=u)
        ends = {}
        for sign, name in ((-1, "lower"), (1, "upper")):
            t, at_bound, v = profile_end(prof, float(u[j]), u[prof.free], chi2_min, top, sign)
            ends[name] = (t, at_bound, prof.problem.values(prof.full(t, v)))
        out[e.name][p.name] = {
            "value": f.values[e.name][p.name], "centre": p.from_unit(float(u[j])), "unit": p.unit,
            "lower": p.from_unit(ends["lower"][0]), "upper": p.from_unit(ends["upper"][0]),
            "lower_at_bound": ends["lower"][1], "upper_at_bound": ends["upper"][1],
            "unit_value": float(u[j]), "unit_lower": ends["lower"][0], "unit_upper": ends["upper"][0],
            "values_at_lower": ends["lower"][2], "values_at_upper": ends["upper"][2], **common}
    for e, p in f.candidate.discrete:
        inside = []
        for choice in p.choices:
            chosen = {**f.discrete, (e, p): choice}
            prof = Profile(cases, f, None, chosen, weights=W, u0=u)
            chi2, _ = prof(0.0, u[prof.free]) if prof.free else prof(0.0, np.zeros(0))
            if chi2 <= top or choice == f.values[e.name][p.name]:
                inside.append(choice)
        out[e.name][p.name] = {"value": f.values[e.name][p.name], "unit": p.unit, "set": inside,
                               "set_labels": [p.label(x) for x in inside], **common}
    f.intervals = out
    return out


def draws_rank(interval: dict, truth_unit: float, rng: np.random.Generator, draws: int) -> int:
    """The rank of a true value among ``draws`` draws from the stated uncertainty (simulation-based calibration,
    Talts et al. 2018): a split normal on the fitting scale with its mode at the fit and its 5 % / 95 % quantiles
    at the interval's ends, clipped to [0, 1].

    Parameters
    ----------
    interval : dict
        A continuous parameter's entry of ``profile_intervals``.
    truth_unit : float
        The true value on the fitting scale (1).
    rng : numpy.random.Generator
        The draws' generator.
    draws : int
        Draws per twin.

    Returns
    -------
    int
        How many draws lie below the truth (0 to ``draws``).
    """
    z = stats.norm.ppf(0.5 + LEVEL / 2)
    centre = interval["unit_value"]
    lo = max(centre - interval["unit_lower"], 0.0) / z
    hi = max(interval["unit_upper"] - centre, 0.0) / z
    side = rng.uniform(size=draws) < (lo / (lo + hi) if lo + hi > 0 else 0.5)
    x = np.abs(rng.standard_normal(draws))
    sample = np.clip(np.where(side, centre - lo * x, centre + hi * x), 0.0, 1.0)
    return int(np.sum(sample < truth_unit))
