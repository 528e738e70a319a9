"""The simulation side of a diagnosis: what a model predicts for one lab record, with effects switched on.

``ElasticBase`` is the linear-elastic FEM specimen (``compare.gap.fem_responses``) of a modulus and a strength,
replaying the record's stress history; ``CurveBase`` is a fixed curve (a DEM run, re-simulated for its effects
through ``compare.gap.dem_tables``; a curve CSV; or the specimen's strain measured by extensometers).
``load_sim`` reads a FEM or DEM result folder or a curve CSV (docs/diagnosis.md).
"""

from __future__ import annotations

import csv
import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from compare.gap import dem_tables
from compare.gap import effects as fx
from compare.gap.features import Curve
from compare.gap.fem_responses import FemSpec, Response, fem_response

RAMP_POINTS = 200


def _failing_at(history_Pa: np.ndarray, strength_Pa: float) -> np.ndarray:
    """A stress history cut where it first reaches ``strength_Pa`` and ended there; a ramp from zero to the
    strength (``RAMP_POINTS``) where that leaves fewer than three points (a strength below the record's second
    reading, as a fit's trial may set it).

    Parameters
    ----------
    history_Pa : ndarray
        The record's stress readings (Pa).
    strength_Pa : float
        The specimen's capacity (Pa), at most their largest.

    Returns
    -------
    ndarray
        The model's stress history (Pa).
    """
    j = int(np.argmax(history_Pa >= strength_Pa))
    if j < 2:
        return np.linspace(0.0, strength_Pa, RAMP_POINTS)
    return np.concatenate([history_Pa[:j], [strength_Pa]])


@dataclass
class ElasticBase:
    """Linear-elastic FEM specimen; E_Pa / ucs_Pa None where they are fitted per specimen / material."""

    spec: FemSpec
    E_Pa: float | None
    ucs_Pa: float | None
    history_Pa: np.ndarray | None
    lab_failed: bool
    meta: dict
    kind: str = "fem"
    label: str = "linear-elastic FEM"

    def spec_with(self, resim: list) -> FemSpec:
        """The FEM specimen with the re-simulation effects ``resim`` applied.

        Parameters
        ----------
        resim : list of (Effect, dict)
            Effects with their values (in the parameters' units).

        Returns
        -------
        FemSpec
            The specimen.
        """
        spec = self.spec
        for effect, values in resim:
            spec = effect.fem_spec(spec, values)
        return spec

    def curve(self, resim: list, E_Pa: float | None = None, ucs_Pa: float | None = None, exact: bool = False) -> Curve:
        """The model's curve with the re-simulation effects ``resim`` [(effect, values)] switched on.

        Parameters
        ----------
        resim : list of (Effect, dict)
            Effects with their values (in the parameters' units).
        E_Pa : float or None
            Young's modulus (Pa); None for ``self.E_Pa``.
        ucs_Pa : float or None
            Uniaxial compressive strength (Pa); None for ``self.ucs_Pa`` (None there too: the specimen does not fail).
        exact : bool
            Solve Coulomb friction instead of interpolating its table.

        Returns
        -------
        Curve
            Strain (1) and stress (Pa): the record's stress history, or a ramp to the strength without one.

        Raises
        ------
        ValueError
            No lab history and no strength.
        """
        r = fem_response(self.spec_with(resim), exact=exact)
        E = (E_Pa or self.E_Pa) * r.E_ratio
        ucs = ucs_Pa or self.ucs_Pa
        strength = ucs * r.capacity_ratio if ucs else np.inf  # a specimen of unknown strength does not fail
        s = self.history_Pa
        if s is None:
            if not np.isfinite(strength):
                raise ValueError("a model loaded without a lab history needs its strength (ucs_Pa)")
            s, failed = np.linspace(0.0, strength, RAMP_POINTS), True
        elif self.lab_failed:
            s = s[: int(np.argmax(s)) + 1]
            failed = True
            if strength <= s.max():
                s = _failing_at(s, strength)
            else:
                s = np.concatenate([s, np.linspace(s[-1], strength, 50)[1:]])
        else:
            failed = strength < s.max()
            if failed:
                s = _failing_at(s, strength)
        return Curve(s / E, s, failed=failed, post_peak=False, meta=dict(self.meta), label=self.label)

    def factors(self, resim: list) -> Response:
        """The FEM response (apparent modulus, capacity, onset over the uniaxial values) with ``resim`` applied.

        Parameters
        ----------
        resim : list of (Effect, dict)
            Effects with their values (in the parameters' units).

        Returns
        -------
        Response
            The three ratios (1).
        """
        return fem_response(self.spec_with(resim))

    def scatter(self) -> None:
        """A linear-elastic FEM solution repeats itself exactly: no realisation scatter (None)."""

    def shared_scatter(self) -> dict:
        """No scatter shared between records: {}."""
        return {}


@dataclass
class CurveBase:
    """A fixed model curve (DEM run, curve CSV, or the extensometer strain); DEM runs re-simulate their effects."""

    curve0: Curve
    kind: str
    config: object | None = None
    table_folder: Path | None = None
    backend: object | None = None
    progress: object = print
    label: str = ""
    tables: dict = field(default_factory=dict)
    own_packing: bool = False
    """The records are this DEM run's own packing with an effect (synthetic twins): the packing scatter does not
    apply to them, only the steps of the response tables."""
    _scatter: dict | None = field(default=None, init=False, repr=False)
    _shared: dict = field(default_factory=dict, init=False, repr=False)

    def scatter(self) -> dict | None:
        """The DEM's scatter per feature (computed once): the roughness of all its response tables
        (``compare.gap.dem_tables.table_scatter``) and, unless ``own_packing``, the difference between two packings of
        the specimen (``compare.gap.dem_tables.packing_scatter``; a lab record is never the model's own packing), added
        in quadrature (the packing difference already holds some of the steps, so they count partly twice: on the
        safe side); None for a fixed curve, whose repeatability is not known.

        Returns
        -------
        dict of str to float or None
            Feature name to scatter (1).
        """
        if self.kind != "dem" or self.config is None:
            return None
        if self._scatter is None:
            from compare.runs import Backend

            rough = dem_tables.table_scatter([self.table(fx.EFFECTS[name]) for name in dem_tables.DEM_GRIDS])
            packing = {} if self.own_packing else dem_tables.packing_scatter(
                self.config, self.table_folder, self.backend or Backend("serial"), self.progress)
            self._scatter = {n: math.hypot(rough.get(n, 0.0), packing.get(n, 0.0)) for n in set(rough) | set(packing)}
            self._shared = {n: math.hypot(rough.get(n, 0.0), packing.get(n, 0.0) / math.sqrt(2.0))
                            for n in self._scatter}
        return self._scatter

    def shared_scatter(self) -> dict:
        """The part of ``scatter`` common to every record compared with this model (1, per feature): the
        steps of its response tables (every record meets the same model curve) and the model packing's own
        departure from the material's mean, packing difference / sqrt(2) (a record's difference from the model
        is its own departure minus the model's, each of that spread), in quadrature. Records compared with one
        packing are correlated through it (``compare.gap.cases.residual_maps``).

        Returns
        -------
        dict of str to float
            Feature name to shared scatter (1); empty for a fixed curve.
        """
        self.scatter()
        return self._shared

    def table(self, effect: fx.Effect) -> dem_tables.CurveTable:
        """The DEM response table of ``effect`` (runs cached in ``table_folder``).

        Parameters
        ----------
        effect : Effect
            A re-simulated effect of ``dem_tables.DEM_GRIDS``.

        Returns
        -------
        CurveTable
            The table over ``DEM_GRIDS[effect.name]`` (in the parameter's unit).
        """
        if effect.name not in self.tables:
            grid = dem_tables.DEM_GRIDS[effect.name]
            curves = self.reruns(effect, grid, self.progress)
            self.tables[effect.name] = dem_tables.CurveTable(np.array(grid), curves, log=effect.params[0].log)
        return self.tables[effect.name]

    def reruns(self, effect: fx.Effect, values, progress=None) -> list[Curve]:
        """The DEM re-run with ``effect`` at each of ``values`` (cached in ``table_folder``), as the diagnosis
        runs it (``compare.gap.dem_tables.diagnosis_config``).

        Parameters
        ----------
        effect : Effect
            A re-simulated effect.
        values : sequence of float
            Values of its parameter (in its unit).
        progress : callable or None
            Receives one-line progress messages; None for none.

        Returns
        -------
        list of Curve
            Strain (1) and stress (Pa), with the ``meta`` of ``curve0``.
        """
        from compare.runs import Backend

        configs = [dem_tables.diagnosis_config(self.config).model_copy(update=effect.dem_overrides(v)) for v in values]
        runs = dem_tables.dem_runs(configs, self.table_folder, self.backend or Backend("serial"),
                           progress or (lambda _: None))
        return [replace(dem_tables.run_curve(r), meta=dict(self.curve0.meta)) for r in runs]

    def resimulate(self, effect: fx.Effect, value: float) -> None:
        """Add the DEM run at ``value`` to the response table of ``effect``: there the table gives that run
        (resampled on its shape grid, ``compare.gap.dem_tables.SHAPE_POINTS``), not an interpolation between its
        neighbours (a small specimen's response moves in steps between them).
        The scatter stays that of the table's grid (``scatter``, fixed before the table grows).

        Parameters
        ----------
        effect : Effect
            A re-simulated effect.
        value : float
            Its parameter's value (in its unit).
        """
        self.scatter()
        table = self.table(effect)
        if np.any(np.isclose(table.values, value, rtol=1e-9, atol=0.0)):
            return
        curve = self.reruns(effect, [value])[0]
        self.tables[effect.name] = dem_tables.CurveTable(np.append(table.values, value), [*table.curves, curve],
                                                 log=table.log)

    def table_runs(self, resim: list) -> list[tuple[float, list]]:
        """The response-table runs the model's features are mixed from at ``resim`` (``compare.gap.cases.
        model_features``): the two either side of its value with their weights (``dem_tables.CurveTable.bracket``),
        one where the value is a run's; ``[(1.0, resim)]`` where no table applies.

        Parameters
        ----------
        resim : list of (Effect, dict)
            At most one effect with its values (in the parameters' units).

        Returns
        -------
        list of (float, list of (Effect, dict))
            The weights (summing to 1) and ``resim`` at each run's value.
        """
        if self.kind != "dem" or len(resim) != 1 or resim[0][0].name not in dem_tables.DEM_GRIDS:
            return [(1.0, resim)]
        effect, values = resim[0]
        name = effect.params[0].name
        table = self.table(effect)
        i, w = table.bracket(values[name])
        return [(weight, [(effect, {**values, name: float(table.values[j])})])
                for weight, j in ((1.0 - w, i), (w, i + 1)) if weight > 0.0]

    def curve(self, resim: list, E_Pa: float | None = None, ucs_Pa: float | None = None, exact: bool = False) -> Curve:
        """The model's curve: ``curve0``, or with one re-simulation effect switched on (its response table, or the FEM's
        ratios for ``dimension``).

        Parameters
        ----------
        resim : list of (Effect, dict)
            At most one effect with its values (in the parameters' units).
        E_Pa, ucs_Pa : float or None
            Not used (a fixed curve has its own modulus and strength).
        exact : bool
            Not used.

        Returns
        -------
        Curve
            Strain (1) and stress (Pa).

        Raises
        ------
        ValueError
            More than one effect.
        """
        if not resim:
            return self.curve0
        if len(resim) > 1:
            raise ValueError("a DEM curve takes one re-simulation effect at a time (its tables are 1-D)")
        effect, values = resim[0]
        if effect.name == "dimension":
            return dem_dimension(self.curve0, values, self.config)
        return self.table(effect)(values[effect.params[0].name])


def dem_dimension(curve: Curve, values: dict, config) -> Curve:
    """A 2-D DEM curve scaled to another dimension by the FEM's ratios (the DEM taken as plane stress).

    Parameters
    ----------
    curve : Curve
        The DEM curve (strain 1, stress Pa).
    values : dict
        ``dimension``: the index into ``compare.gap.fem_responses.MODES``.
    config : DemConfig or None
        The DEM run (frictionless platens map to frictionless FEM platens, any other to fixed).

    Returns
    -------
    Curve
        Strain and stress scaled by the FEM's capacity and modulus ratios.
    """
    condition = "both-frictionless" if config is not None and config.platen == "frictionless" else "fixed"
    nu = 0.2
    square = FemSpec("square", 1.0, nu, condition, mode="plane-stress")
    r0 = fem_response(square)
    r1 = fem_response(fx.DIMENSION.fem_spec(square, values))
    rs, re = r1.capacity_ratio / r0.capacity_ratio, r1.E_ratio / r0.E_ratio
    return replace(curve, strain=curve.strain * rs / re, stress_Pa=curve.stress_Pa * rs)


# ---------------------------------------------------------------------------------------------- simulations


@dataclass
class Sim:
    """A simulation given by the user: its kind, a description, and how to make a base for a record."""

    kind: str
    path: Path
    description: str
    fem_spec: FemSpec | None = None
    E_Pa: float | None = None
    ucs_Pa: float | None = None
    curve: Curve | None = None
    config: object | None = None


def load_sim(path: Path) -> Sim:
    """A FEM result folder, a DEM result folder, or a curve CSV.

    Parameters
    ----------
    path : Path
        A ``cubestudy fem`` or ``cubestudy dem`` output folder, or a curve CSV (``read_curve_csv``).

    Returns
    -------
    Sim
        ``fem`` (FEM specimen, E and strength in Pa), ``dem`` (its curve: strain 1, stress Pa) or ``curve``.

    Raises
    ------
    FileNotFoundError
        A folder without ``config.toml`` and ``summary.json``.
    """
    path = Path(path)
    if path.is_dir():
        config_file, summary_file = path / "config.toml", path / "summary.json"
        if not (config_file.exists() and summary_file.exists()):
            raise FileNotFoundError(f"{path}: a result folder needs config.toml and summary.json "
                                    "(a `cubestudy fem` or `cubestudy dem` output)")
        config = tomllib.loads(config_file.read_text())
        summary = json.loads(summary_file.read_text())
        if "bc" in config:
            from fem.params import FemConfig

            c = FemConfig.model_validate(config)
            spec = FemSpec("prism", 1.0, c.nu, c.bc, c.mu if c.bc == "coulomb" else 0.0)
            return Sim("fem", path, f"FEM cube {c.side_m:g} m, {c.bc}, E = {c.E_Pa / 1e9:.4g} GPa, nu = {c.nu:g}",
                       fem_spec=spec, E_Pa=c.E_Pa, ucs_Pa=c.failure.uniaxial_compressive_strength_Pa, config=c)
        from dem.params import DemConfig

        c = DemConfig.model_validate(config)
        data = np.loadtxt(path / "curve.csv", delimiter=",", skiprows=1, ndmin=2)
        shares = {r: summary["crack_regions"][r]["share"] for r in ("cones", "skins", "core")}
        curve = Curve(*dem_tables.from_zero(data[:, 3], data[:, 4]), pattern=shares, label=path.name,
                      meta={"height_m": c.height_m, "area_m2": c.width_m * c.thickness_m})
        return Sim("dem", path, f"DEM {summary['n_particles']} disks, platens {c.platen}, kn = {c.kn_N_m:.4g} N/m",
                   curve=curve, config=c)
    return Sim("curve", path, f"curve {path.name}", curve=read_curve_csv(path))


def read_curve_csv(path: Path) -> Curve:
    """A curve CSV: a ``strain`` (or ``axial_strain``) column and ``stress_Pa`` / ``stress_MPa`` (or axial_...).

    Parameters
    ----------
    path : Path
        The CSV file.

    Returns
    -------
    Curve
        Strain (1) and stress (Pa; MPa columns converted).

    Raises
    ------
    ValueError
        No strain or no stress column.
    """
    with open(path, encoding="utf-8-sig") as f:
        rows = list(csv.reader(f))
    names = [n.strip() for n in rows[0]]
    strain_col = next((i for i, n in enumerate(names) if n in ("strain", "axial_strain")), None)
    stress_col = next((i for i, n in enumerate(names) if n in ("stress_Pa", "axial_stress_Pa", "stress_MPa",
                                                               "axial_stress_MPa")), None)
    if strain_col is None or stress_col is None:
        raise ValueError(f"{path}: a curve CSV needs a strain column (strain, axial_strain) and a stress column "
                         f"(stress_Pa, stress_MPa); found {names}")
    data = np.array([[float(r[strain_col]), float(r[stress_col])] for r in rows[1:] if r], dtype=float)
    factor = 1e6 if names[stress_col].endswith("_MPa") else 1.0
    return Curve(data[:, 0], data[:, 1] * factor, label=Path(path).name, meta={})
