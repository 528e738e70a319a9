"""How the blind twins are made: the kinds (``TWINS``), the ranges of their random values (``RANGES``), the
measurement noise (``NOISE``), the models they come from (the FEM cube, the quick DEM run and its packings, lab
series of FEM specimens) and, for the DEM twins, whether the DEM itself resolves their value (docs/diagnosis.md)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from compare.gap import dem_tables
from compare.gap import effects as fx
from compare.gap.basemodels import CurveBase, ElasticBase
from compare.gap.cases import Case
from compare.gap.features import Curve, features, misfit
from compare.gap.fem_responses import FemSpec, fem_response
from compare.paper import paper_value

NOISE = 0.002
"""Measurement noise (1): standard deviation of stress / peak and of strain / strain at peak per point."""
RECOVERY = 0.10
"""A parameter is recovered when within this fraction of its true value."""
TWINS = ("none", "seating", "compliance", "friction", "dimension", "dem_friction", "heterogeneity", "loading_rate",
         "series_none", "series_seating", "series_compliance", "series_friction", "dem_packing")
DEM_TWINS = ("dem_friction", "heterogeneity", "loading_rate")
PACKING_SEED = 100
"""The ``dem_packing`` twin i is the quick specimen packed with seed PACKING_SEED + i (the model has seed 1)."""
ON_DEM = ("none", "seating", "compliance")
"""Twins made alternately on the quick DEM run and on the FEM cube."""
SERIES_TWINS = ("series_none", "series_seating", "series_compliance", "series_friction")
"""Twins of a lab's test series diagnosed without a simulation, as real records are: every specimen's modulus and
the material's strength unknown and fitted beside the effect (``series_cases``)."""
SERIES_E_PA = (25e9, 45e9)
"""Range of the series twins' specimen moduli (Pa), drawn per specimen."""
SERIES_UCS_PA = (30e6, 60e6)
"""Range of the series twins' material strength (Pa), drawn per series."""
SERIES_SHAPES = {"series_none": ("cube", "cylinder", "cube", "cylinder"),
                 "series_seating": ("cylinder", "cylinder", "cylinder"),
                 "series_compliance": ("cylinder", "cylinder", "cylinder"),
                 "series_friction": ("cube", "cylinder", "cube", "cylinder")}
"""The specimens of each series: what separates its effect from the unknown moduli and strength (``Effect.
separating``): one specimen with extensometers on the same machine (the first of a seating or compliance series,
``WITH_EXTENSOMETERS``), cubes and cylinders of one material (friction)."""
WITH_EXTENSOMETERS = ("series_seating", "series_compliance")
RANGES = {
    "seating": "toe g / H between 5 % and 30 % of the strain at peak; sigma_s between 0.5 % and 3 % of the peak",
    "compliance": "C between 0.1 and 1 times the specimen's own compliance H / (E A)",
    "friction": "mu between 0.05 and 0.2 (FEM cube; at 0.2 its capacity is 2.5 % and its modulus 0.3 % below fixed platens, at 0.3 both within 0.2 %)",
    "dimension": "plane strain or 3-D (the plane-stress square's twin)",
    "dem_friction": "mu between 0.05 and 0.2 (DEM frictional platens; the base has frictionless platens; the quick "
                    "specimen's response saturates: from mu = 0.5 on, Etan50, Esec50 and the peak are within 0.1 % "
                    "of their values at mu = 1)",
    "heterogeneity": "coefficient of variation of the bond strengths between 0.15 and 0.6 (the base has none)",
    "loading_rate": "platen speed between 0.1 and 0.4 m/s (the base runs at 0.05 m/s)",
    "series_none": "two 150 mm cubes and two 100 x 200 mm cylinders of one material, no effect",
    "series_seating": "three 100 x 200 mm cylinders from zero load on one machine, the first with extensometers; "
                      "toe and sigma_s of the first as for seating",
    "series_compliance": "three 100 x 200 mm cylinders on one machine, the first with extensometers; C between 0.1 "
                         "and 1 times the first specimen's own compliance H / (E A)",
    "series_friction": "two 150 mm cubes and two 100 x 200 mm cylinders of one material, mu between 0.05 and 0.2",
    "dem_packing": "another packing of the quick DEM specimen (seed 100 + i; the model has seed 1), no effect: how "
                   "often a specimen's own packing is read as an effect (the twins above share the model's packing)",
}
RESOLVABLE_CHI2 = 4.0
"""A DEM twin's parameter is resolvable within ``RECOVERY`` when the DEM re-run at (1 -+ RECOVERY) x its value
differs from the twin by at least this misfit (two resolutions) on each side: a bound on what any fit of that
model can recover, since a small specimen's response moves in steps (``resolvability``)."""
TRUE_EFFECT = {"dem_friction": "friction", "series_none": "none", "series_seating": "seating",
               "series_compliance": "compliance", "series_friction": "friction", "dem_packing": "none"}
"""The registry effect a twin's effect is (the DEM's platen friction is ``friction``)."""
FEM_CUBE = {"E_Pa": paper_value("lab_E"), "ucs_Pa": paper_value("lab_strength"), "side_m": paper_value("cube_side")}
"""The FEM twins' material and size: the paper's cube (``compare.paper``)."""
DEM_SIZES = ("quick", "paper")
"""Specimens the DEM twins can be made on (``compare.runs.base_config``): quick (3 cm, about 670 disks, the
default) or the paper's (5 cm, about 2900 disks; about 40 s a run to 5 % of the peak on this machine)."""


def dem_base_config(kind: str | None = None, size: str = "quick"):
    """The DEM specimen ``size`` of ``compare.runs.base_config`` (quick: 3 cm square, about 670 disks), seed 1, as the
    diagnosis runs it (``compare.gap.dem_tables.diagnosis_config``); for the platen-friction twins with frictionless
    platens (the model that leaves the friction out), for the others with the paper's bonded platens.

    Parameters
    ----------
    kind : str or None
        The twin's kind; ``dem_friction`` gets frictionless platens.
    size : str
        ``quick`` or ``paper`` (``DEM_SIZES``).

    Returns
    -------
    DemConfig
        The specimen.

    Raises
    ------
    ValueError
        An unknown ``size``.
    """
    from compare.runs import base_config

    if size not in DEM_SIZES:
        raise ValueError(f"dem_size = {size!r} is not one of {', '.join(DEM_SIZES)}")
    config = dem_tables.diagnosis_config(base_config(size, seed=1))
    return config.model_copy(update={"platen": "frictionless"}) if kind == "dem_friction" else config


def noisy(curve: Curve, rng: np.random.Generator) -> Curve:
    """``curve`` resampled at 0.3-3 x its points (random positions along it) with Gaussian noise.

    Parameters
    ----------
    curve : Curve
        The clean twin (strain 1, stress Pa).
    rng : numpy.random.Generator
        The twin's generator (``noise_rng``).

    Returns
    -------
    Curve
        The noisy copy from zero strain: noise ``NOISE`` x the strain at peak (1) and x the peak (Pa); crack
        shares +- 0.01.
    """
    n = len(curve.strain)
    m = max(30, int(n * rng.uniform(0.3, 3.0)))
    t = np.sort(np.concatenate([[0.0, n - 1.0], rng.uniform(0, n - 1, m - 2)]))
    idx = np.arange(n)
    strain = np.interp(t, idx, curve.strain)
    stress = np.interp(t, idx, curve.stress_Pa)
    k = int(np.argmax(stress))
    strain = strain + rng.normal(0.0, NOISE * abs(strain[k] - strain[0]), m)
    stress = stress + rng.normal(0.0, NOISE * stress[k], m)
    pattern = ({r: v + rng.normal(0.0, 0.01) for r, v in curve.pattern.items()} if curve.pattern else None)
    return replace(curve, strain=strain - strain[0], stress_Pa=stress, pattern=pattern, label="twin")


def _fem_base(spec: FemSpec) -> ElasticBase:
    side = FEM_CUBE["side_m"]
    meta = {"height_m": side, "area_m2": side * side if spec.kind != "square" else side * 1.0}
    return ElasticBase(spec, FEM_CUBE["E_Pa"], FEM_CUBE["ucs_Pa"], None, True, meta, label=f"FEM {spec.kind}")


class TwinMaker:
    """Makes twins of each kind on the FEM and DEM bases (DEM runs cached in ``folder``)."""

    def __init__(self, folder: Path | None, backend=None, progress: Callable[[str], None] = print,
                 dem_size: str = "quick"):
        self.folder, self.backend, self.progress, self.dem_size = folder, backend, progress, dem_size
        self._dem = {}

    def dem_base(self, kind: str | None = None) -> CurveBase:
        """The DEM model of a twin of ``kind``: its own packing for the twins made on it (``own_packing``: their
        scatter is only the steps of its response tables), another specimen's for ``dem_packing``.

        Parameters
        ----------
        kind : str or None
            The twin's kind.

        Returns
        -------
        CurveBase
            The model (cached per platen and packing).
        """
        config = dem_base_config(kind, self.dem_size)
        own = kind != "dem_packing"
        if (config.platen, own) not in self._dem:
            from compare.runs import Backend

            run = dem_tables.dem_runs([config], self.folder, self.backend or Backend("serial"), self.progress)[0]
            self._dem[config.platen, own] = CurveBase(
                dem_tables.run_curve(run, "DEM"), "dem", config, self.folder, self.backend, self.progress, own_packing=own,
                label=f"DEM {self.dem_size} specimen, {config.platen} platens")
        return self._dem[config.platen, own]

    def dem_rerun(self, kind: str | None, overrides: dict) -> Curve:
        """The DEM base of ``kind`` re-run with ``overrides`` (cached).

        Parameters
        ----------
        kind : str or None
            The twin's kind (``dem_base_config``).
        overrides : dict
            ``DemConfig`` fields (in their units).

        Returns
        -------
        Curve
            Strain (1) and stress (Pa), from zero load.
        """
        from compare.runs import Backend

        config = dem_base_config(kind, self.dem_size).model_copy(update=overrides)
        return dem_tables.run_curve(dem_tables.dem_runs([config], self.folder, self.backend or Backend("serial"),
                                        lambda _: None)[0])

    def make(self, kind: str, i: int, u: np.ndarray) -> tuple[CurveBase | ElasticBase, Curve, dict]:
        """(base model, clean twin curve, true values {effect: {param: value}}) of twin ``i`` of ``kind``, its
        effect at the point ``u`` (two numbers in [0, 1)) of its range (``RANGES``).

        Parameters
        ----------
        kind : str
            One of ``TWINS`` but the series.
        i : int
            The twin's index: even ones of ``ON_DEM`` are made on the DEM, odd ones on the FEM cube.
        u : ndarray
            Its point in the unit square.

        Returns
        -------
        base : CurveBase or ElasticBase
            The model it is diagnosed with.
        clean : Curve
            The twin before noise (strain 1, stress Pa).
        truth : dict
            Effect name to parameter name to value (in the parameter's unit); empty for no effect.

        Raises
        ------
        ValueError
            An unknown ``kind``.
        """
        cube = FemSpec("prism", 1.0, 0.2)
        if kind in ON_DEM:
            base = self.dem_base() if i % 2 == 0 else _fem_base(cube)
            clean = base.curve([])
            f = features(clean)
            h, area = clean.meta["height_m"], clean.meta["area_m2"]
            if kind == "none":
                return base, clean, {}
            if kind == "seating":
                v = {"seating_gap_m": _between(u[0], 0.05, 0.3) * f["strain_at_peak"] * h,
                     "seating_stress_Pa": _between(u[1], 0.005, 0.03) * f["peak_stress_Pa"]}
                return base, fx.SEATING.transform(clean, v), {"seating": v}
            v = {"machine_compliance_m_N": _between(u[0], 0.1, 1.0) * h / (f["E_tan50_Pa"] * area)}
            return base, fx.COMPLIANCE.transform(clean, v), {"compliance": v}
        if kind == "friction":
            base = _fem_base(cube)
            v = {"platen_mu": _between(u[0], 0.05, 0.2)}
            return base, base.curve([(fx.FRICTION, v)], exact=True), {"friction": v}
        if kind == "dimension":
            square = FemSpec("square", 1.0, 0.2, "fixed", mode="plane-stress")
            base = _fem_base(square)
            v = {"dimension": 1.0 if u[0] < 0.5 else 2.0}
            twin = replace(base.curve([(fx.DIMENSION, v)], exact=True), meta=dict(base.meta))
            return base, twin, {"dimension": v}
        if kind == "dem_packing":
            base = self.dem_base(kind)
            curve = self.dem_rerun(None, {"seed": PACKING_SEED + i})
            return base, replace(curve, meta=dict(base.curve0.meta)), {}
        if kind not in DEM_TWINS:
            raise ValueError(f"twin kind {kind!r} is not one of {', '.join(TWINS)}")
        base = self.dem_base(kind)
        effect, v = _dem_twin(kind, u)
        curve = self.dem_rerun(kind, effect.dem_overrides(v[effect.primary]))
        return base, replace(curve, meta=dict(base.curve0.meta)), {effect.name: v}

    def resolvability(self, kind: str, u: np.ndarray, case: Case) -> dict:
        """Whether the DEM twin's effect parameter can be resolved within ``RECOVERY`` at all: the misfits of the
        re-runs at (1 -+ RECOVERY) x its value (``bracket``) against the clean twin on the case's features (in
        the case's resolutions, its model's realisation scatter included).

        Parameters
        ----------
        kind : str
            One of ``DEM_TWINS``.
        u : ndarray
            The twin's point in the unit square.
        case : Case
            The twin's case.

        Returns
        -------
        dict
            ``bracket_chi2`` (misfits, 1) and ``resolvable``.
        """
        effect, v = _dem_twin(kind, u)
        clean = features(self.dem_rerun(kind, effect.dem_overrides(v[effect.primary])))
        chi2 = [misfit(features(self.dem_rerun(kind, effect.dem_overrides(value))), clean, case.use,
                       case.base.scatter()) for value in bracket(effect, v[effect.primary])]
        return {"bracket_chi2": chi2, "resolvable": all(c >= RESOLVABLE_CHI2 for c in chi2)}

    def prefetch(self, kinds: list[str], draws: dict, brackets: bool = False) -> None:
        """Run every DEM run the twins need at once (so that a dask backend runs them in parallel).

        Parameters
        ----------
        kinds : list of str
            The kinds of twin.
        draws : dict
            Kind to its points (``points``).
        brackets : bool
            Also the re-runs of each DEM twin at (1 -+ RECOVERY) x its value (``resolvability``).
        """
        from compare.runs import Backend

        configs, bases = [], set()
        for kind in kinds:
            if kind in DEM_TWINS:
                for u in draws[kind]:
                    effect, v = _dem_twin(kind, u)
                    for value in (v[effect.primary], *(bracket(effect, v[effect.primary]) if brackets else ())):
                        configs.append(dem_base_config(kind, self.dem_size).model_copy(
                            update=effect.dem_overrides(value)))
                bases.add(kind)
            elif kind in ON_DEM:
                bases.add(None)
            elif kind == "dem_packing":
                base = dem_base_config(None, self.dem_size)
                configs += [base.model_copy(update={"seed": PACKING_SEED + i}) for i in range(len(draws[kind]))]
                configs += dem_tables.packing_configs(base)  # its packing scatter
                bases.add(None)
        for kind in bases:  # each base and its response tables (which also give its realisation scatter)
            base = dem_base_config(kind, self.dem_size)
            configs.append(base)
            for name, grid in dem_tables.DEM_GRIDS.items():
                configs += [base.model_copy(update=fx.EFFECTS[name].dem_overrides(v)) for v in grid]
        if configs:
            dem_tables.dem_runs(configs, self.folder, self.backend or Backend("serial"), self.progress)


def bracket(effect: fx.Effect, value: float) -> tuple[float, ...]:
    """The parameter values (1 -+ RECOVERY) x ``value`` that lie within the parameter's range (beyond it no value
    competes with the twin's).

    Parameters
    ----------
    effect : Effect
        The twin's effect.
    value : float
        Its primary parameter's value (in its unit).

    Returns
    -------
    tuple of float
        Zero, one or two values (in the parameter's unit).
    """
    p = effect.param(effect.primary)
    return tuple(x for x in ((1 - RECOVERY) * value, (1 + RECOVERY) * value) if p.lower <= x <= p.upper)


def _between(u: float, lo: float, hi: float) -> float:
    return lo + float(u) * (hi - lo)


def _dem_twin(kind: str, u: np.ndarray) -> tuple[fx.Effect, dict]:
    if kind == "dem_friction":
        return fx.FRICTION, {"platen_mu": _between(u[0], 0.05, 0.2)}
    if kind == "heterogeneity":
        return fx.HETEROGENEITY, {"bond_strength_cov": _between(u[0], 0.15, 0.6)}
    return fx.LOADING_RATE, {"platen_speed_m_s": _between(u[0], 0.1, 0.4)}


def _series_specimen(shape: str) -> tuple[FemSpec, dict]:
    """The FEM specimen and geometry of a 150 mm cube or a 100 x 200 mm cylinder (nu 0.2, frictionless)."""
    if shape == "cylinder":
        return FemSpec("cylinder", 2.0, 0.2), {"height_m": 0.2, "area_m2": np.pi * 0.05**2}
    return FemSpec("prism", 1.0, 0.2), {"height_m": 0.15, "area_m2": 0.15**2}


def series_cases(kind: str, i: int, u: np.ndarray, rng: np.random.Generator) -> tuple[list[Case], dict, dict]:
    """The cases of series twin ``i`` of ``kind`` (``SERIES_SHAPES``), its effect at the point ``u`` of its range
    (``RANGES``), and the true values {effect: {param: value}} and specimen moduli {key: E (Pa)}.

    Each record is the linear-elastic FEM of its specimen with its own modulus, the series' strength and the
    effect, plus noise and resampling (``noisy``); it is modelled as a real record is (``compare.gap.records.
    lab_cases``): by the frictionless FEM of its geometry with the modulus and the strength fitted, or for the
    first specimen of a seating or compliance series by its own strain as its extensometers measure it (with
    noise).

    Parameters
    ----------
    kind : str
        One of ``SERIES_TWINS``.
    i : int
        The twin's index.
    u : ndarray
        Its point in the unit square.
    rng : numpy.random.Generator
        Its generator (``noise_rng``).

    Returns
    -------
    cases : list of Case
        One per specimen.
    truth : dict
        Effect name to parameter name to value (in the parameter's unit).
    moduli : dict of str to float
        Record key to the specimen's modulus (Pa).
    """
    from compare.gap.records import lab_modulus, usable_features

    ucs = _between(rng.uniform(), *SERIES_UCS_PA)
    moduli = {f"{kind}-{i}-{j}": _between(rng.uniform(), *SERIES_E_PA) for j in range(len(SERIES_SHAPES[kind]))}
    resim, truth, cases = [], {}, []
    for j, (shape, (key, E)) in enumerate(zip(SERIES_SHAPES[kind], moduli.items())):
        spec, meta = _series_specimen(shape)
        model = ElasticBase(spec, E, ucs, None, True, meta, label=f"FEM {shape}")
        if kind == "series_friction" and not truth:
            truth = {"friction": {"platen_mu": _between(u[0], 0.05, 0.2)}}
            resim = [(fx.FRICTION, truth["friction"])]
        own = model.curve(resim, exact=True)
        clean = own
        if kind == "series_seating":
            if not truth:
                f = features(own)
                truth = {"seating": {"seating_gap_m": _between(u[0], 0.05, 0.3) * f["strain_at_peak"] * meta["height_m"],
                                     "seating_stress_Pa": _between(u[1], 0.005, 0.03) * f["peak_stress_Pa"]}}
            clean = fx.SEATING.transform(own, truth["seating"])
        elif kind == "series_compliance":
            if not truth:
                C = _between(u[0], 0.1, 1.0) * meta["height_m"] / (E * spec_modulus_ratio(spec) * meta["area_m2"])
                truth = {"compliance": {"machine_compliance_m_N": C}}
            clean = fx.COMPLIANCE.transform(own, truth["compliance"])
        lab = replace(noisy(clean, rng), meta=dict(meta), label=key)
        lab_f = features(lab)
        if kind in WITH_EXTENSOMETERS and j == 0:
            measured = replace(noisy(own, rng), meta=dict(meta), label="extensometers")
            case = Case(key, lab, CurveBase(measured, "measured", label="the specimen's measured strain"), (),
                        "series", lab_features=lab_f)
        else:
            base = ElasticBase(spec, None, None, lab.stress_Pa, lab.failed, dict(meta),
                               label=f"linear-elastic FEM {spec.kind} H/D = {spec.aspect:g}")
            case = Case(key, lab, base, (), "series", free_E=True, free_ucs=lab.failed, E_guess=lab_modulus(lab_f),
                        ucs_guess=lab_f.get("peak_stress_Pa"), lab_features=lab_f)
        case.use = usable_features(case, None)
        cases.append(case)
    return cases, truth, moduli


def spec_modulus_ratio(spec: FemSpec) -> float:
    """Apparent modulus / E of the FEM specimen ``spec``.

    Parameters
    ----------
    spec : FemSpec
        The specimen.

    Returns
    -------
    float
        The ratio (1).
    """
    return fem_response(spec).E_ratio


def points(kinds: list[str], n: int, seed: int) -> dict:
    """The random points (n x 2 in [0, 1)) of each kind's twins: the effects' values, drawn apart from the noise.

    Parameters
    ----------
    kinds : list of str
        The kinds of twin.
    n : int
        Twins per kind.
    seed : int
        The validation's seed.

    Returns
    -------
    dict of str to ndarray
        Kind to its (n, 2) points.
    """
    return {k: np.random.default_rng([seed, TWINS.index(k)]).uniform(size=(n, 2)) for k in kinds}


def noise_rng(seed: int, kind: str, i: int) -> np.random.Generator:
    """The generator of twin i's noise and resampling.

    Parameters
    ----------
    seed : int
        The validation's seed.
    kind : str
        The twin's kind.
    i : int
        The twin's index.

    Returns
    -------
    numpy.random.Generator
        The generator.
    """
    return np.random.default_rng([seed, TWINS.index(kind), i, 1])


def twin_case(base, clean: Curve, rng: np.random.Generator, key: str) -> Case:
    """The case of a twin: ``clean`` with noise (``noisy``) against ``base``, on the features both have.

    Parameters
    ----------
    base : CurveBase or ElasticBase
        The model.
    clean : Curve
        The twin before noise (strain 1, stress Pa).
    rng : numpy.random.Generator
        Its generator (``noise_rng``).
    key : str
        The case's key.

    Returns
    -------
    Case
        The case.
    """
    lab = noisy(clean, rng)
    lab = replace(lab, meta=dict(clean.meta))
    case = Case(key, lab, base, ())
    model = features(base.curve([]))
    case.use = tuple(n for n, v in case.lab_features.items() if v is not None and model.get(n) is not None)
    return case
