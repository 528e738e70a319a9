"""Candidate effects of the sim-to-real gap: physical models with named, bounded parameters and a signature.

Each effect (``EFFECTS``) says which features it can move (``signature``),
on which models it acts (``bases``: ``fem`` the linear-elastic specimen,
``dem`` a DEM run, ``curve`` a bare curve, ``measured`` a specimen strain
measured by extensometers) and what data tell it apart from the others
(``separating``). Two kinds:

- transforms of a curve, in closed form (cheap): ``seating`` and
  ``compliance`` add a displacement to the specimen's shortening;
- re-simulations (expensive), evaluated on small response tables:
  ``friction`` and ``dimension`` on the FEM specimen (``fem.specimens``,
  ``fem.plane``; dimensionless responses, so one table serves every
  specimen of the same shape and slenderness), ``friction``,
  ``heterogeneity`` and ``loading_rate`` on the DEM (a table of cached DEM
  runs, interpolated between its curves; the runs go on to 5 % of the peak,
  ``diagnosis_config``; how far a run departs from its neighbours,
  ``table_scatter``, and how far two packings of the specimen differ,
  ``packing_scatter``, are the DEM's own scatter, which the misfit adds to
  the features' resolutions).

Models:

- seating: a soft layer / gap at the platens that closes irreversibly with
  the largest stress so far, delta = g (1 - exp(-sigma_max / sigma_s)); for
  sigma_s -> 0 a gap g that closes before any load (the toe of ISRM);
- compliance: a linear spring in series with the specimen, delta = C F: the
  crosshead sees 1 / k = h / (E A) + C;
- friction: Coulomb mu of both platens (FEM: ``coulomb`` stick/slip, mu = 0
  frictionless, mu -> inf fixed; DEM: ``frictional`` platens);
- dimension: the 2-D plane-stress model against plane strain or the 3-D
  specimen (FEM of the same square / cube and platen condition);
- heterogeneity: Weibull scatter of the DEM's bond strengths, coefficient of
  variation c (``dem.genesis.bond_multipliers``);
- loading_rate: the DEM's platen speed (inertial rate dependence).

The FEM strength of a specimen (``Response.capacity_ratio``) is the platen
stress at which the volume-averaged Mohr-Coulomb/Rankine index
(``fem.failure``) reaches 1, over the material's uniaxial strength: a crude
global capacity in which the confined platen zones carry more, so that end
restraint raises it. The local onset off the singular edges
(``Response.onset_ratio``, as ``compare.studies.reconcile``) falls with friction
instead (stress concentrations at the platen edges) and is reported beside it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator

from compare.gap.features import BY_NAME, Curve, features, residuals

# ---------------------------------------------------------------------------------------------- parameters

SOFT_LOG_SPAN = 1e4
"""Decades resolved above a lower bound of 0 by a ``log`` parameter (see ``Param.to_unit``)."""


@dataclass(frozen=True)
class Param:
    """A named, bounded parameter of an effect (SI unit); ``choices`` makes it discrete."""

    name: str
    unit: str
    lower: float
    upper: float
    description: str
    log: bool = False
    choices: tuple[float, ...] | None = None
    labels: tuple[str, ...] | None = None

    def check(self, value) -> float:
        """``value`` as a float, or ValueError naming the parameter, the value, the range and the unit."""
        if self.choices is not None:
            if value not in self.choices:
                allowed = ", ".join(f"{c:g} ({lab})" for c, lab in zip(self.choices, self.labels or self.choices))
                raise ValueError(f"{self.name} = {value!r} is not one of {allowed} [unit: {self.unit}]")
            return float(value)
        if not (isinstance(value, (int, float)) and self.lower <= value <= self.upper):
            raise ValueError(f"{self.name} = {value!r} is outside [{self.lower:g}, {self.upper:g}] [unit: {self.unit}]")
        return float(value)

    def to_unit(self, value: float) -> float:
        """The value mapped to [0, 1]: linearly, logarithmically (``log``), or for ``log`` with a lower bound of
        0 on the curve v = lower + (upper - lower) (e^(u L) - 1) / (e^L - 1), L = ln(SOFT_LOG_SPAN), which
        resolves four decades above 0."""
        if self.log and self.lower > 0:
            return math.log(value / self.lower) / math.log(self.upper / self.lower)
        if self.log:
            L = math.log(SOFT_LOG_SPAN)
            return math.log1p((value - self.lower) / (self.upper - self.lower) * math.expm1(L)) / L
        return (value - self.lower) / (self.upper - self.lower)

    def from_unit(self, u: float) -> float:
        u = min(max(float(u), 0.0), 1.0)
        if self.log and self.lower > 0:
            return self.lower * (self.upper / self.lower) ** u
        if self.log:
            L = math.log(SOFT_LOG_SPAN)
            return self.lower + (self.upper - self.lower) * math.expm1(u * L) / math.expm1(L)
        return self.lower + u * (self.upper - self.lower)

    def label(self, value: float) -> str:
        if self.choices is not None and self.labels:
            return self.labels[self.choices.index(value)]
        return f"{value:.4g}" if self.unit == "1" else f"{value:.4g} {self.unit}"


# ---------------------------------------------------------------------------------------------- FEM responses

FEM_CELLS = 8
"""Elements across the smallest lateral dimension of the 3-D FEM specimens of the response tables."""
PLANE_CELLS = 24
"""Elements along a side of the 2-D plane model."""
MU_GRID = (0.0, 0.025, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0)
"""Platen friction coefficients of the FEM response table (1); interpolated monotonically (PCHIP) between."""
MODES = ("plane-stress", "plane-strain", "3d")


@dataclass(frozen=True)
class FemSpec:
    """A linear-elastic FEM specimen up to its size: shape, slenderness, nu, platens and dimension.

    ``kind``: prism (square section), cylinder, or square (the 2-D plane
    model of ``fem.plane``, whose ``mode`` is plane-stress or plane-strain).
    ``aspect`` = height / smallest lateral dimension (1).
    """

    kind: str
    aspect: float
    nu: float
    condition: str = "both-frictionless"
    mu: float = 0.0
    mode: str = "3d"

    def __post_init__(self):
        object.__setattr__(self, "aspect", round(float(self.aspect), 3))
        object.__setattr__(self, "nu", round(float(self.nu), 4))
        if self.kind not in ("prism", "cylinder", "square"):
            raise ValueError(f"kind = {self.kind!r} is not one of prism, cylinder, square")
        if (self.kind == "square") == (self.mode == "3d") or self.mode not in MODES:
            raise ValueError(f"mode = {self.mode!r} does not fit kind = {self.kind!r}: the square is 2-D "
                             "(plane-stress, plane-strain), prisms and cylinders are 3d")
        if self.condition != "coulomb" and self.mu != 0.0:
            raise ValueError(f"mu = {self.mu} [unit: dimensionless] is only used with condition = 'coulomb'")


@dataclass(frozen=True)
class Response:
    """Dimensionless response of a FEM specimen: apparent modulus / E, strengths / the material's UCS."""

    E_ratio: float
    capacity_ratio: float
    onset_ratio: float


def _element_mean(values: np.ndarray, cells: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Volume-weighted mean over elements of the mean of each element's vertex values."""
    per_element = values[cells].mean(axis=0)
    return float(np.average(per_element, weights=weights))


@lru_cache(maxsize=256)
def _solve(spec: FemSpec) -> Response:
    from fem.failure import failure_index, principal_stresses
    from fem.params import FailureCriterion

    criterion = FailureCriterion()
    ucs = criterion.uniaxial_compressive_strength_Pa
    if spec.kind == "square":
        return _solve_plane(spec, criterion)
    from fem.specimens import SpecimenShape, element_jacobians, solve_specimen

    lateral = 0.1
    shape = (SpecimenShape.cylinder(lateral, spec.aspect * lateral) if spec.kind == "cylinder"
             else SpecimenShape.prism(lateral, lateral, spec.aspect * lateral))
    mu = spec.mu if spec.condition == "coulomb" else None
    s = solve_specimen(shape, 1e9, spec.nu, spec.condition, mu, cells_across=FEM_CELLS, method="direct")
    mesh = s.system.cube.mesh
    index, _ = failure_index(principal_stresses(s.stress_Pa), criterion)
    mean = _element_mean(index, mesh.t, element_jacobians(mesh)[:, 8:].mean(axis=1))
    return Response(s.apparent_modulus_Pa / 1e9, s.platen_stress_Pa / mean / ucs, s.onset_stress_Pa / ucs)


def _solve_plane(spec: FemSpec, criterion) -> Response:
    from fem.failure import failure_index, principal_stresses
    from fem.plane import solve_plane

    if spec.condition not in ("fixed", "both-frictionless"):
        raise ValueError(f"condition = {spec.condition!r}: the 2-D plane model has fixed or frictionless platens only")
    if spec.aspect != 1.0:
        raise ValueError(f"aspect = {spec.aspect:g}: the 2-D plane model is a square")
    side = 0.1
    platen = "fixed" if spec.condition == "fixed" else "frictionless"
    r = solve_plane(side, PLANE_CELLS, 1e9, spec.nu, spec.mode.removeprefix("plane-"), platen)
    index, _ = failure_index(principal_stresses(r.stress_Pa), criterion)
    from skfem import MeshQuad

    x = np.linspace(0.0, side, PLANE_CELLS + 1)
    cells = MeshQuad.init_tensor(x, x).t
    stress = -r.reaction_force_N / side
    p = r.points_m
    corner = np.isclose(p[1], 0.0) | np.isclose(p[1], side)
    corner &= np.isclose(p[0], 0.0) | np.isclose(p[0], side)
    regular = ~corner if platen == "fixed" else np.ones(len(index), bool)
    ucs = criterion.uniaxial_compressive_strength_Pa
    return Response(r.apparent_modulus_Pa / 1e9, stress / _element_mean(index, cells) / ucs,
                    stress / float(index[regular].max()) / ucs)


@lru_cache(maxsize=64)
def _mu_table(base: FemSpec) -> tuple[PchipInterpolator, ...]:
    """Monotone interpolants of the three responses over ``MU_GRID`` for the specimen of ``base``."""
    rows = [_solve(replace(base, condition="both-frictionless" if m == 0 else "coulomb", mu=m)) for m in MU_GRID]
    return tuple(PchipInterpolator(MU_GRID, [getattr(r, f) for r in rows])
                 for f in ("E_ratio", "capacity_ratio", "onset_ratio"))


def fem_response(spec: FemSpec, exact: bool = False) -> Response:
    """Response of ``spec``: solved (cached), or for Coulomb friction interpolated in the mu table unless ``exact``."""
    if spec.condition == "coulomb" and not exact and spec.mu <= MU_GRID[-1]:
        table = _mu_table(replace(spec, condition="both-frictionless", mu=0.0))
        return Response(*(float(t(spec.mu)) for t in table))
    return _solve(spec)


# ---------------------------------------------------------------------------------------------- effects


@dataclass(frozen=True)
class Effect:
    """A candidate effect: parameters, the features it can move, the models it applies to."""

    name: str
    title: str
    params: tuple[Param, ...]
    signature: frozenset
    bases: frozenset
    primary: str
    separating: str
    physics: str
    resim: bool = False

    def param(self, name: str) -> Param:
        return next(p for p in self.params if p.name == name)

    @property
    def invertible(self) -> bool:
        """Whether the effect can be removed from a measured curve in closed form (``remove``)."""
        return type(self).remove is not Effect.remove

    def remove(self, curve: Curve, values: dict) -> Curve:
        """The measured ``curve`` with the effect at ``values`` taken out (the inverse of ``transform``, up to
        the crosshead's monotone post-peak); only closed-form effects have one."""
        raise NotImplementedError(f"effect {self.name} has no closed-form inverse: it is re-simulated")

    def checked(self, values: dict) -> dict:
        """``values`` checked against the parameters (all of them needed, no others)."""
        names = {p.name for p in self.params}
        if set(values) != names:
            raise ValueError(f"effect {self.name} takes {sorted(names)}, got {sorted(values)}")
        return {p.name: p.check(values[p.name]) for p in self.params}


class Seating(Effect):
    """Platen seating: a soft layer of closure g that closes with the largest stress so far."""

    def closure_m(self, values: dict, stress_max_Pa: np.ndarray) -> np.ndarray:
        """Closure (m) of the layer at the largest stress so far: g (1 - exp(-sigma_max / sigma_s))."""
        return values["seating_gap_m"] * -np.expm1(-np.asarray(stress_max_Pa) / values["seating_stress_Pa"])

    def transform(self, curve: Curve, values: dict) -> Curve:
        h = curve.meta["height_m"]
        strain = curve.strain + self.closure_m(values, np.maximum.accumulate(curve.stress_Pa)) / h
        return curve.with_strain(_crosshead_monotone(curve, strain))

    def remove(self, curve: Curve, values: dict) -> Curve:
        h = curve.meta["height_m"]
        return curve.with_strain(curve.strain - self.closure_m(values, np.maximum.accumulate(curve.stress_Pa)) / h)


class Compliance(Effect):
    """Testing-machine compliance: a linear spring C (m/N) in series with the specimen."""

    def transform(self, curve: Curve, values: dict) -> Curve:
        h, area = curve.meta["height_m"], curve.meta["area_m2"]
        strain = curve.strain + values["machine_compliance_m_N"] * curve.stress_Pa * area / h
        return curve.with_strain(_crosshead_monotone(curve, strain))

    def remove(self, curve: Curve, values: dict) -> Curve:
        h, area = curve.meta["height_m"], curve.meta["area_m2"]
        return curve.with_strain(curve.strain - values["machine_compliance_m_N"] * curve.stress_Pa * area / h)


def _crosshead_monotone(curve: Curve, strain: np.ndarray) -> np.ndarray:
    """A test to failure under crosshead control cannot shorten less after its peak: a snap-back of the specimen
    with the added displacement is recorded as a drop at constant crosshead."""
    if not curve.failed:
        return strain
    k = curve.peak_index
    out = strain.copy()
    out[k:] = np.maximum.accumulate(strain[k:])
    return out


class Friction(Effect):
    """Platen friction (end restraint): Coulomb mu on both platens, re-simulated."""

    def fem_spec(self, spec: FemSpec, values: dict) -> FemSpec:
        mu = values["platen_mu"]
        if spec.kind == "square":
            raise ValueError("the 2-D plane model has no Coulomb platens: friction applies to 3-D FEM specimens")
        return replace(spec, condition="coulomb" if mu > 0 else "both-frictionless", mu=mu)

    def dem_overrides(self, value: float) -> dict:
        return {"platen": "frictional", "platen_friction": value}


class Dimension(Effect):
    """2-D plane stress against plane strain and the 3-D specimen (FEM of the same square / cube and platens)."""

    def fem_spec(self, spec: FemSpec, values: dict) -> FemSpec:
        mode = MODES[int(values["dimension"])]
        if spec.kind == "cylinder":
            raise ValueError("dimension applies to the square / cube: a cylinder has no 2-D model here")
        if mode == "3d":
            return replace(spec, kind="prism", mode="3d")
        return replace(spec, kind="square", mode=mode)


class Heterogeneity(Effect):
    """Material heterogeneity: Weibull scatter of the DEM's bond strengths, re-simulated."""

    def dem_overrides(self, value: float) -> dict:
        return {"bond_strength_cov": value}


class LoadingRate(Effect):
    """Loading rate: the DEM's platen speed (inertial rate dependence), re-simulated."""

    def dem_overrides(self, value: float) -> dict:
        return {"platen_speed_m_s": value}


STRAIN = frozenset({"E_tan50_Pa", "E_sec50_Pa", "E_cycle_Pa", "strain_at_peak", "energy_to_peak_J_m3",
                    "post_peak_slope_Pa", "residual_strength_Pa"})
STRENGTH = frozenset({"peak_stress_Pa", "energy_to_peak_J_m3", "residual_strength_Pa", "post_peak_slope_Pa"})
PATTERN = frozenset({"damage_cones", "damage_skins", "damage_core"})

SEATING = Seating(
    "seating", "platen seating (closing gap / soft layer)",
    (Param("seating_gap_m", "m", 0.0, 2e-3, "closure of the layer at full load", log=True),
     Param("seating_stress_Pa", "Pa", 1e4, 3e7, "stress at which 63 % of the layer has closed", log=True)),
    frozenset({"toe_strain", "E_sec50_Pa", "E_tan50_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "residual_strength_Pa"}),
    frozenset({"fem", "dem", "curve", "measured"}), "seating_gap_m",
    "the toe: a record that starts from zero load (not preloaded), or an extensometer beside the crosshead",
    "delta = g (1 - exp(-sigma_max / sigma_s)) added to the shortening, sigma_max the largest stress so far "
    "(irreversible closure; ISRM's toe for sigma_s -> 0)",
)
COMPLIANCE = Compliance(
    "compliance", "testing-machine compliance (spring in series)",
    (Param("machine_compliance_m_N", "m/N", 0.0, 1e-7, "machine compliance C between crosshead and specimen",
           log=True),),
    STRAIN, frozenset({"fem", "dem", "curve", "measured"}), "machine_compliance_m_N",
    "an extensometer (or strain gauges) on at least one specimen tested on the same machine (use it for --train), "
    "specimens of another height / area on the same machine (1/k = h/(E A) + C is linear in h/A), or a "
    "compliance calibration of the machine with a steel dummy",
    "delta = C F added to the shortening: 1/k_crosshead = h/(E A) + C (springs in series)",
)
FRICTION = Friction(
    "friction", "platen friction / end restraint (Coulomb mu)",
    (Param("platen_mu", "1", 0.0, 1.0, "Coulomb friction coefficient of both platens (FEM cube, nu = 0.2: at mu = 0.3 the apparent modulus and capacity are within 0.2 % of fixed platens, at 0.5 every response equals fixed)"),),
    frozenset({"E_tan50_Pa", "E_sec50_Pa", "E_cycle_Pa", "peak_stress_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "post_peak_slope_Pa", "residual_strength_Pa"}) | PATTERN,
    frozenset({"fem", "dem"}), "platen_mu",
    "specimens of another slenderness (cube and cylinder of one mix), or tests with lubricated / brush platens",
    "Coulomb stick/slip on both platens, re-simulated (FEM: fem.platens coulomb; DEM: frictional platens)",
    resim=True,
)
DIMENSION = Dimension(
    "dimension", "2-D plane stress vs plane strain vs 3-D (FEM)",
    (Param("dimension", "-", 0.0, 2.0, "the model the specimen behaves as", choices=(0.0, 1.0, 2.0),
           labels=MODES),),
    frozenset({"E_tan50_Pa", "E_sec50_Pa", "E_cycle_Pa", "peak_stress_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "post_peak_slope_Pa", "residual_strength_Pa"}),
    frozenset({"fem", "dem"}), "dimension",
    "the lateral strain or a specimen of another depth",
    "the FEM of the same square (plane stress, plane strain) or cube (3-D) and platens; the DEM is taken as plane "
    "stress and scaled by the FEM's ratios",
    resim=True,
)
HETEROGENEITY = Heterogeneity(
    "heterogeneity", "material heterogeneity (Weibull scatter of bond strength)",
    (Param("bond_strength_cov", "1", 0.0, 0.6, "coefficient of variation of the bond strengths (Weibull)"),),
    frozenset({"E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "post_peak_slope_Pa", "residual_strength_Pa", "toe_strain"}) | PATTERN,
    frozenset({"dem"}), "bond_strength_cov",
    "the scatter of strength between specimens, cracking (acoustic emission) before the peak",
    "per-disk Weibull bond-strength multipliers, a bond the weaker of its two (dem.genesis.bond_multipliers), "
    "re-simulated",
    resim=True,
)
LOADING_RATE = LoadingRate(
    "loading_rate", "loading rate (DEM platen speed)",
    (Param("platen_speed_m_s", "m/s", 0.025, 0.4, "speed of each platen", log=True),),
    frozenset({"E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "post_peak_slope_Pa", "residual_strength_Pa", "toe_strain"}) | PATTERN,
    frozenset({"dem"}), "platen_speed_m_s",
    "tests at two loading rates",
    "DEM platen speed, re-simulated (inertial rate dependence of the bonded packing)",
    resim=True,
)
EFFECTS = {e.name: e for e in (SEATING, COMPLIANCE, FRICTION, DIMENSION, HETEROGENEITY, LOADING_RATE)}


def applicable(base_kind: str, spec: FemSpec | None = None) -> list[Effect]:
    """The effects that act on a model of ``base_kind`` (and, for the FEM, its specimen)."""
    out = []
    for e in EFFECTS.values():
        if base_kind not in e.bases:
            continue
        if spec is not None and e is FRICTION and spec.kind == "square":
            continue
        if spec is not None and e is DIMENSION and spec.kind == "cylinder":
            continue
        out.append(e)
    return out


# ---------------------------------------------------------------------------------------------- DEM tables

DEM_GRIDS = {
    "friction": (0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2, 0.25, 0.35, 0.5, 1.0),
    "heterogeneity": (0.0, 0.075, 0.15, 0.225, 0.3, 0.375, 0.45, 0.525, 0.6),
    "loading_rate": (0.025, 0.035, 0.05, 0.07, 0.1, 0.14, 0.2, 0.28, 0.4),
}
"""Parameter values of the DEM response tables (the base run itself is the effect switched off)."""
DIAGNOSIS_STOP_FRACTION = 0.05
"""The DEM runs of a diagnosis (response tables and twins) go on until the stress falls below this fraction of the
peak (``DemConfig.stop_fraction``), as a lab record's curve ends where its load has fallen to 5 % of the peak
(``compare.gap.features.record_curve``): a run stopped at half the peak often ends before the residual strength's
strain (``compare.gap.features.RESIDUAL_AT`` x the strain at peak)."""
SHAPE_POINTS = 1000
"""Points of the normalised curve shape interpolated between the runs of a DEM table."""


def dem_curve(config_json: str) -> dict:
    """One DEM test in memory (genesis and loading, no files): its curve, crack shares and geometry (SI)."""
    from dem.compression import compress, start_loading
    from dem.genesis import make_specimen
    from dem.params import DemConfig
    from dem.regions import REGIONS, damage_distribution
    from dem.run import crack_boxes

    config = DemConfig.model_validate_json(config_json)
    spec, _ = make_specimen(config)
    loading = start_loading(spec)
    reason = compress(spec, loading)
    curve = loading.curve
    cracks = spec.cracks[: spec.n_cracks]
    regions = damage_distribution(cracks[:, 1], cracks[:, 2], crack_boxes(cracks, loading))
    return {"strain": curve[:, 3].tolist(), "stress_Pa": curve[:, 4].tolist(), "stop_reason": reason,
            "pattern": {r: regions[r]["share"] for r in REGIONS}, "height_m": loading.height0_m,
            "area_m2": loading.width0_m * config.thickness_m}


def diagnosis_config(config):
    """``config`` as the diagnosis runs it: the same test, continued to ``DIAGNOSIS_STOP_FRACTION`` of the peak."""
    return config.model_copy(update={"stop_fraction": min(config.stop_fraction, DIAGNOSIS_STOP_FRACTION)})


def dem_runs(configs: list, folder: Path, backend, progress: Callable[[str], None] = print) -> list[dict]:
    """``dem_curve`` of each configuration, cached in ``folder`` by ``compare.runs.run_key`` (config and DEM
    version), computed on ``backend`` (``compare.runs.Backend``: serial or dask) by ``compare.runs.execute``."""
    from compare.runs import ResultCache, execute

    results, _ = execute(configs, ResultCache(folder), backend, progress, task=dem_curve)
    return results


def from_zero(strain: np.ndarray, stress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A DEM curve from zero load: it starts at the seating stress its genesis leaves (0.1-0.3 MPa), so the
    point (0, 0) is put before it, as a lab record starts from zero load (a seating gap then shows)."""
    strain, stress = np.asarray(strain, float), np.asarray(stress, float)
    if stress[0] <= 0:
        return strain, stress
    return np.concatenate([[0.0], strain]), np.concatenate([[0.0], stress])


def run_curve(run: dict, label: str = "") -> Curve:
    """A ``dem_curve`` result as a Curve (from zero load, ``from_zero``)."""
    strain, stress = from_zero(run["strain"], run["stress_Pa"])
    return Curve(strain, stress, pattern=run.get("pattern"), label=label,
                 meta={"height_m": run["height_m"], "area_m2": run["area_m2"]})


@dataclass
class CurveTable:
    """DEM curves at parameter values, interpolated in normalised shape (strain / strain at peak, stress / peak)
    with the peak point and the crack shares interpolated linearly in the parameter (log for log parameters);
    an interpolated curve ends where the shorter of its two neighbours does.

    Two other tables were measured on the 20 DEM twins per effect (within 10 % / right effect named, against
    this table's 85 / 90 % heterogeneity, 45 / 90 % friction, 60 / 65 % loading rate) and not kept: a local-linear
    smoothing over the 5 nearest runs (tricube weights, through the effect-off run), 80 / 90, 15 / 95, 50 / 65 %
    (a twin shares the steps of the runs next to it, which smoothing removes); and a grid twice as dense
    (``DEM_GRIDS`` with midpoints, 57 runs per specimen against 30), 85 / 95, 45 / 90, 65 / 80 %, part of whose
    gain comes from ``table_scatter``, which sees smaller steps between closer runs."""

    values: np.ndarray
    curves: list[Curve]
    log: bool = False

    def __post_init__(self):
        order = np.argsort(self.values)
        self.values = np.asarray(self.values, float)[order]
        self.curves = [self.curves[i] for i in order]
        peaks = [c.peak_index for c in self.curves]
        self.peak = np.array([[c.strain[k], c.stress_Pa[k]] for c, k in zip(self.curves, peaks)])
        self.x = np.linspace(0.0, max(c.strain[-1] / c.strain[k] for c, k in zip(self.curves, peaks)), SHAPE_POINTS)
        self.y = np.array([np.interp(self.x * c.strain[k], c.strain, c.stress_Pa, right=np.nan) / c.stress_Pa[k]
                           for c, k in zip(self.curves, peaks)])

    def _axis(self, v):
        return np.log(v) if self.log else v

    def __call__(self, value: float) -> Curve:
        t = self._axis(np.clip(value, self.values[0], self.values[-1]))
        axis = self._axis(self.values)
        weights = np.interp(t, axis, np.arange(len(axis)))
        i = min(int(weights), len(axis) - 2)
        w = weights - i
        mix = lambda a: (1 - w) * a[i] + w * a[i + 1]
        strain_peak, stress_peak = mix(self.peak)
        pattern = None
        if all(c.pattern for c in self.curves):
            pattern = {r: mix(np.array([c.pattern[r] for c in self.curves])) for r in self.curves[0].pattern}
        base = self.curves[i]
        y = self.y[i] if w == 0 else self.y[i + 1] if w == 1 else mix(self.y)
        keep = np.isfinite(y)  # up to the end of the shorter of the two curves
        return Curve(self.x[keep] * strain_peak, y[keep] * stress_peak, pattern=pattern, meta=dict(base.meta),
                     label=base.label)


def table_scatter(tables: list[CurveTable]) -> dict[str, float]:
    """The scatter (1, a standard deviation in units of each feature's reference) of one DEM run about a locally
    linear trend of its response ``tables``: each interior run's pseudo-residual, its departure from the line
    through its two neighbours on the table's axis, normalised to unit variance for independent scatter (Gasser,
    Sroka & Jennen-Steinmetz 1986, Biometrika 73: 625), pooled over the tables and estimated robustly,
    ``MAD_TO_SD`` x the median absolute pseudo-residual.

    A small DEM specimen's response moves in small steps as single bonds and platen contacts change state; this
    is their typical size. The median leaves out the few large jumps (where cracking before the peak sets in,
    say): a record beside such a jump still shows as misfit. A table interpolated between two runs, compared
    with a third, differs by 1.2-1.4 times this (not counted)."""
    pseudo = {}
    for table in tables:
        x = table._axis(table.values)
        f = [features(c) for c in table.curves]
        for j in range(1, len(x) - 1):
            a = (x[j + 1] - x[j]) / (x[j + 1] - x[j - 1])
            b = 1.0 - a
            after = residuals(f[j + 1], f[j])
            for name, r_before in residuals(f[j - 1], f[j]).items():
                if name in after:
                    d = (a * r_before + b * after[name]) * BY_NAME[name].scale / math.sqrt(a * a + b * b + 1.0)
                    pseudo.setdefault(name, []).append(abs(d))
    return {name: MAD_TO_SD * float(np.median(d)) for name, d in pseudo.items()}


PACKINGS = 6
"""Other packings of a DEM specimen (seeds ``PACKING_SEED_OFFSET`` + k) whose spread gives its packing scatter."""
PACKING_SEED_OFFSET = 1000
"""Seed offset of those packings from the specimen's own."""


def packing_configs(config) -> list:
    """The DEM specimen ``config`` as the diagnosis runs it and its ``PACKINGS`` re-packings (other seeds)."""
    base = diagnosis_config(config)
    return [base] + [base.model_copy(update={"seed": (base.seed + PACKING_SEED_OFFSET + k) % 2**31})
                     for k in range(PACKINGS)]


def packing_scatter(config, folder: Path, backend, progress: Callable[[str], None] = print) -> dict[str, float]:
    """The difference (1, in units of each feature's reference) between two packings of the DEM specimen
    ``config``: the root mean square, over every pair of the specimen and ``PACKINGS`` re-packings of it (the same
    material and size, other seeds), of their feature difference as the misfit measures it (``compare.gap.features.
    residuals`` times the resolution): sqrt(2) times one packing's standard deviation, the spread of a record
    about the model if a lab specimen scatters like a packing. A lab record is never the model's own packing
    (cached runs in ``folder``)."""
    f = [features(run_curve(r)) for r in dem_runs(packing_configs(config), folder, backend, progress)]
    squares = {}
    for i in range(len(f)):
        for j in range(i + 1, len(f)):
            for name, r in residuals(f[i], f[j]).items():
                squares.setdefault(name, []).append((r * BY_NAME[name].scale) ** 2)
    return {name: math.sqrt(float(np.mean(d))) for name, d in squares.items()}


MAD_TO_SD = 1.4826
"""Standard deviation of a normal distribution over its median absolute deviation."""
