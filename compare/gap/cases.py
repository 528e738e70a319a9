"""A record and its model (``Case``), a set of effects added to the model (``Candidate``), the model's curve with
the effects at given values (``predict``) and its features (``model_features``), and the residuals of its
features, whitened where records share one DEM packing (``residual_maps``; docs/diagnosis.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from compare.gap import effects as fx
from compare.gap.basemodels import CurveBase, ElasticBase
from compare.gap.features import BY_NAME, Curve, features, residuals

MIXED_PHASES = ("toe", "linear", "pre-peak")
"""Phases of the features mixed between a DEM table's runs (``model_features``); the post-peak ones and the crack
shares are read off the table's interpolated curve (whose crack shares are mixed alike)."""
PENALTY = 30.0
"""Residual of a feature the model loses during a fit (e.g. its peak is no longer reached)."""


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
    held_variant: Case | None = None
    """The case as modelled when held out in cross-validation (a record with extensometers: by its crosshead,
    its extensometers hidden), where it differs."""
    noise: tuple | None = None
    """(use, covariance of its residuals from its record's noise, the noise), once computed
    (``compare.gap.intervals.case_noise``)."""

    def __post_init__(self):
        if not self.lab_features:
            self.lab_features = features(self.lab)


@dataclass(frozen=True)
class Candidate:
    effects: tuple[fx.Effect, ...]

    @property
    def name(self) -> str:
        """The effects' names joined by '+'; ``none`` for the model alone."""
        return "+".join(e.name for e in self.effects) or "none"

    @property
    def signature(self) -> frozenset:
        """The features any of the effects can move."""
        return frozenset().union(*(e.signature for e in self.effects)) if self.effects else frozenset()

    @property
    def continuous(self) -> list[tuple[fx.Effect, fx.Param]]:
        """The (effect, parameter) pairs fitted continuously."""
        return [(e, p) for e in self.effects for p in e.params if p.choices is None]

    @property
    def discrete(self) -> list[tuple[fx.Effect, fx.Param]]:
        """The (effect, parameter) pairs with ``choices``, tried one by one."""
        return [(e, p) for e in self.effects for p in e.params if p.choices is not None]

    @property
    def k(self) -> int:
        """The number of parameters (the BIC's k)."""
        return sum(len(e.params) for e in self.effects)


def predict(case: Case, candidate: Candidate, values: dict, E: float | None = None, ucs: float | None = None,
            exact: bool = False) -> Curve:
    """The model's curve for ``case`` with the candidate's effects at ``values`` {effect: {param: value}}.

    Parameters
    ----------
    case : Case
        The record and its model.
    candidate : Candidate
        The effects switched on.
    values : dict
        Effect name to parameter name to value (in the parameter's unit).
    E : float or None
        Young's modulus of an ``ElasticBase`` fitted per specimen (Pa).
    ucs : float or None
        Its uniaxial compressive strength (Pa).
    exact : bool
        Solve Coulomb friction instead of interpolating.

    Returns
    -------
    Curve
        Strain (1) and stress (Pa), with the record's ``meta``.
    """
    resim = [(e, values[e.name]) for e in candidate.effects if e.resim]
    curve = case.base.curve(resim, E, ucs, exact=exact)
    curve = replace(curve, meta={**curve.meta, **case.lab.meta})
    for e in candidate.effects:
        if not e.resim:
            curve = e.transform(curve, values[e.name])
    return curve


def model_features(case: Case, candidate: Candidate, values: dict, E: float | None = None, ucs: float | None = None,
                   of_run=None) -> dict[str, float | None]:
    """The features of the model's curve for ``case`` (``predict``); through a DEM response table, its rising-branch
    features (``MIXED_PHASES``) are those of the table's two runs either side of the value, each with the
    candidate's other effects applied, mixed linearly with their weights (``CurveBase.table_runs``). A feature
    either run lacks is lacking.

    The strain at peak is where the curve first reaches 0.98 of its peak (``compare.gap.features``), and a run
    with a near-equal early maximum reaches it there: the table's interpolated curve then steps between its runs
    (on the quick specimen's bond-strength table the strain at peak by 8 % between a CoV of 0.35 and 0.36 and
    back between 0.38 and 0.39, and the energy to the peak with it), the mixed features do not, and their error
    is what the table's departures measure (``compare.gap.dem_tables.departures``). The post-peak features stay
    the curve's: mixed, the friction table's run at 0.2 (twice its neighbours' residual strength) misled every
    twin between 0.15 and 0.2 (docs/diagnosis.md).

    Parameters
    ----------
    case, candidate, values, E, ucs
        As for ``predict``.
    of_run : callable or None
        ``of_run(values)`` gives the features at a run's ``values`` (a memo); None for ``features(predict(...))``.

    Returns
    -------
    dict of str to float or None
        Feature name to value (``compare.gap.features.features``).
    """
    def at(v: dict) -> dict:
        return of_run(v) if of_run is not None else features(predict(case, candidate, v, E, ucs))

    resim = [(e, values[e.name]) for e in candidate.effects if e.resim]
    runs = case.base.table_runs(resim) if isinstance(case.base, CurveBase) else [(1.0, resim)]
    if len(runs) == 1:
        return at(values)
    mixed = [(w, at({**values, **{e.name: v for e, v in r}})) for w, r in runs]
    out = at(values)
    for n in out:
        if BY_NAME[n].phase in MIXED_PHASES:
            out[n] = None if any(f[n] is None for _, f in mixed) else sum(w * f[n] for w, f in mixed)
    return out


def case_residual_map(case: Case, model: Curve | dict, scatter: dict | None = None) -> dict[str, float]:
    """Residual of each of the case's compared features (``PENALTY`` for one the model does not have), in the
    features' resolutions with the model's own scatter (``residuals``; ``scatter``: in place of its own).

    Parameters
    ----------
    case : Case
        The record and its model.
    model : Curve or dict
        The model's curve (``predict``) or its features (``compare.gap.features.features``).
    scatter : dict or None
        Feature name to the model's scatter (1); None for ``case.base.scatter()``.

    Returns
    -------
    dict of str to float
        Feature name to residual (1).
    """
    got = residuals(model if isinstance(model, dict) else features(model), case.lab_features, case.use,
                    case.base.scatter() if scatter is None else scatter)
    return {name: got.get(name, PENALTY) for name in case.use}


def residual_maps(cases: list[Case], models: list[Curve | dict]) -> list[dict[str, float]]:
    """``case_residual_map`` of each case against its model curve, whitened where several records are compared
    with one DEM packing: their residuals share the model's own error (``CurveBase.shared_scatter``, b per
    feature: its table's steps and its packing's departure), so they are correlated, covariance a I + b 11'
    with a the rest of each residual's variance (resolution, the specimen's own departure). For the n records
    of one packing with residuals z_i (normalised by sqrt(a)) the whitened ones are z_i - k mean(z),
    k = 1 - sqrt(a / (a + n b)): their sum of squares is the generalised least-squares misfit
    z' (I + (b/a) 11')^-1 z, so n records are not counted as n independent looks at the model's own error.
    One record gets z / sqrt(1 + b/a), the independent residual. A lost feature (``PENALTY``) is left out.

    Parameters
    ----------
    cases : list of Case
        The records and their models.
    models : list of Curve or dict
        The model's curve (or its features) for each case.

    Returns
    -------
    list of dict of str to float
        Feature name to residual (1), one dict per case.
    """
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
