"""Response tables of the DEM for the re-simulated effects: cached DEM runs over an effect's parameter
(``DEM_GRIDS``), interpolated between their curves (``CurveTable``), and the DEM's own scatter: how far a run lies
from its neighbours (``table_scatter``) and how far two packings of the specimen differ (``packing_scatter``)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.gap.features import BY_NAME, Curve, features, residuals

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
    """One DEM test in memory (genesis and loading, no files): its curve, crack shares and geometry (SI).

    Parameters
    ----------
    config_json : str
        A ``DemConfig`` as JSON.

    Returns
    -------
    dict
        ``strain`` (1), ``stress_Pa`` (Pa), ``stop_reason``, ``pattern`` (crack share per region, 1), ``height_m`` (m)
        and ``area_m2`` (width x thickness, m^2).
    """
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
    """``config`` as the diagnosis runs it: the same test, continued to ``DIAGNOSIS_STOP_FRACTION`` of the peak.

    Parameters
    ----------
    config : DemConfig
        The test.

    Returns
    -------
    DemConfig
        A copy with ``stop_fraction`` at most ``DIAGNOSIS_STOP_FRACTION``.
    """
    return config.model_copy(update={"stop_fraction": min(config.stop_fraction, DIAGNOSIS_STOP_FRACTION)})


def dem_runs(configs: list, folder: Path, backend, progress: Callable[[str], None] = print) -> list[dict]:
    """``dem_curve`` of each configuration, cached in ``folder`` by ``compare.runs.run_key`` (config and DEM
    version), computed on ``backend`` (``compare.runs.Backend``: serial or dask) by ``compare.runs.execute``.

    Parameters
    ----------
    configs : list of DemConfig
        The runs.
    folder : Path
        The cache folder.
    backend : Backend
        Where missing runs execute.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    list of dict
        ``dem_curve`` results, in the order of ``configs``.
    """
    from compare.runs import ResultCache, execute

    results, _ = execute(configs, ResultCache(folder), backend, progress, task=dem_curve)
    return results


def from_zero(strain: np.ndarray, stress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A DEM curve from zero load: it starts at the seating stress its genesis leaves (0.1-0.3 MPa), so the
    point (0, 0) is put before it, as a lab record starts from zero load (a seating gap then shows).

    Parameters
    ----------
    strain : array_like
        Strain (1).
    stress : array_like
        Stress, compression positive (Pa).

    Returns
    -------
    strain, stress : ndarray
        The curve, with (0, 0) first where its first stress is positive.
    """
    strain, stress = np.asarray(strain, float), np.asarray(stress, float)
    if stress[0] <= 0:
        return strain, stress
    return np.concatenate([[0.0], strain]), np.concatenate([[0.0], stress])


def run_curve(run: dict, label: str = "") -> Curve:
    """A ``dem_curve`` result as a Curve (from zero load, ``from_zero``).

    Parameters
    ----------
    run : dict
        A ``dem_curve`` result.
    label : str
        The curve's label.

    Returns
    -------
    Curve
        Strain (1), stress (Pa), crack shares; ``meta``: ``height_m`` (m), ``area_m2`` (m^2).
    """
    strain, stress = from_zero(run["strain"], run["stress_Pa"])
    return Curve(strain, stress, pattern=run.get("pattern"), label=label,
                 meta={"height_m": run["height_m"], "area_m2": run["area_m2"]})


@dataclass
class CurveTable:
    """DEM curves at parameter values, interpolated in normalised shape (strain / strain at peak, stress / peak)
    with the peak point and the crack shares interpolated linearly in the parameter (log for log parameters);
    an interpolated curve ends where the shorter of its two neighbours does (other tables that were tried:
    docs/diagnosis.md). The fit reads the post-peak features off this curve and mixes the rising branch's
    between the two runs (``bracket``, ``compare.gap.cases.model_features``)."""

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

    def bracket(self, value: float) -> tuple[int, float]:
        """The runs either side of ``value`` (clipped to the table's range): the lower one's index i and the
        weight w of the upper one (i + 1), linear on the table's axis (log for log parameters).

        Parameters
        ----------
        value : float
            The effect's parameter (its unit).

        Returns
        -------
        int, float
            i and w in [0, 1].
        """
        t = self._axis(np.clip(value, self.values[0], self.values[-1]))
        axis = self._axis(self.values)
        weights = np.interp(t, axis, np.arange(len(axis)))
        i = min(int(weights), len(axis) - 2)
        return i, float(weights - i)

    def __call__(self, value: float) -> Curve:
        i, w = self.bracket(value)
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
    with a third, differs by 1.2-1.4 times this (not counted).

    Parameters
    ----------
    tables : list of CurveTable
        The DEM's response tables.

    Returns
    -------
    dict of str to float
        Feature name to scatter (1); features without an interior run are missing.
    """
    pseudo = {}
    for table in tables:
        for a, departure in departures(table):
            for name, d in departure.items():
                pseudo.setdefault(name, []).append(abs(d) / math.sqrt(a * a + (1.0 - a) ** 2 + 1.0))
    return {name: MAD_TO_SD * float(np.median(d)) for name, d in pseudo.items()}


def departures(table: CurveTable) -> list[tuple[float, dict[str, float]]]:
    """Each interior run's departure from the line through its two neighbours on the table's axis, per feature
    both neighbours have (1, in units of the feature's reference), with the weight a of the lower neighbour in
    that line (a = (x_j+1 - x_j) / (x_j+1 - x_j-1); the upper one's is 1 - a).

    Parameters
    ----------
    table : CurveTable
        One effect's response table.

    Returns
    -------
    list of (float, dict of str to float)
        One (a, feature name to departure) per interior run, in the table's order.
    """
    x = table._axis(table.values)
    f = [features(c) for c in table.curves]
    out = []
    for j in range(1, len(x) - 1):
        a = (x[j + 1] - x[j]) / (x[j + 1] - x[j - 1])
        before, after = residuals(f[j - 1], f[j]), residuals(f[j + 1], f[j])
        out.append((a, {n: (a * before[n] + (1.0 - a) * after[n]) * BY_NAME[n].scale for n in before if n in after}))
    return out


def interpolation_cov(table: CurveTable, names: tuple[str, ...], at: float) -> np.ndarray:
    """The covariance (1, in units of each feature's reference, ``names`` order) of the error of the table's
    interpolation at the value ``at`` against a DEM run there: the mean outer product of the departures
    (``departures``; leave-one-out, the jumps kept) of the interior runs whose two neighbours bracket ``at``
    (the runs on either side of it; the nearest interior run where none does), shrunk half-way to its diagonal
    (fewer runs than features).

    Local because the DEM's steps are neither of one size nor in one direction along a table (on the quick
    specimen two heterogeneity runs depart 5-15 times as far as the others, and the loading-rate runs above
    0.2 m/s in other features than those below): a table-wide mean understates the error where the steps are
    large (docs/diagnosis.md, "A candidate fitted through a DEM response table"). A DEM run's steps move several
    features at once (a bond that breaks early moves the strain at peak, the energy to the peak and the peak
    together; correlations up to 0.99), and a record between two runs of the table differs from their
    interpolation by its own step and theirs; ``table_scatter`` (a robust per-feature size of one run's step)
    states neither.

    Parameters
    ----------
    table : CurveTable
        One effect's response table.
    names : tuple of str
        The features, in the order of the matrix.
    at : float
        The effect's parameter (its unit), clipped to the table's range.

    Returns
    -------
    ndarray
        len(names) x len(names), positive semi-definite (1); zero where the table has no interior run.
    """
    d = np.array([[departure.get(n, 0.0) for n in names] for _, departure in departures(table)])
    if not len(d):
        return np.zeros((len(names), len(names)))
    x = table._axis(table.values)
    t = table._axis(np.clip(at, table.values[0], table.values[-1]))
    near = [j for j in range(len(d)) if x[j] < t < x[j + 2]] or [int(np.argmin(np.abs(x[1:-1] - t)))]
    outer = d[near].T @ d[near] / len(near)
    return 0.5 * outer + 0.5 * np.diag(np.diag(outer))


PACKINGS = 6
"""Other packings of a DEM specimen (seeds ``PACKING_SEED_OFFSET`` + k) whose spread gives its packing scatter."""
PACKING_SEED_OFFSET = 1000
"""Seed offset of those packings from the specimen's own."""


def packing_configs(config) -> list:
    """The DEM specimen ``config`` as the diagnosis runs it and its ``PACKINGS`` re-packings (other seeds).

    Parameters
    ----------
    config : DemConfig
        The specimen.

    Returns
    -------
    list of DemConfig
        ``diagnosis_config(config)`` first, then the re-packings.
    """
    base = diagnosis_config(config)
    return [base] + [base.model_copy(update={"seed": (base.seed + PACKING_SEED_OFFSET + k) % 2**31})
                     for k in range(PACKINGS)]


def packing_scatter(config, folder: Path, backend, progress: Callable[[str], None] = print) -> dict[str, float]:
    """The difference (1, in units of each feature's reference) between two packings of the DEM specimen
    ``config``: the root mean square, over every pair of the specimen and ``PACKINGS`` re-packings of it (the same
    material and size, other seeds), of their feature difference as the misfit measures it (``compare.gap.features.
    residuals`` times the resolution): sqrt(2) times one packing's standard deviation, the spread of a record
    about the model if a lab specimen scatters like a packing. A lab record is never the model's own packing
    (cached runs in ``folder``).

    Parameters
    ----------
    config : DemConfig
        The specimen.
    folder : Path
        The cache folder.
    backend : Backend
        Where missing runs execute.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    dict of str to float
        Feature name to packing difference (1).
    """
    f = [features(run_curve(r)) for r in dem_runs(packing_configs(config), folder, backend, progress)]
    squares = {}
    for i in range(len(f)):
        for j in range(i + 1, len(f)):
            for name, r in residuals(f[i], f[j]).items():
                squares.setdefault(name, []).append((r * BY_NAME[name].scale) ** 2)
    return {name: math.sqrt(float(np.mean(d))) for name, d in squares.items()}


MAD_TO_SD = 1.4826
"""Standard deviation of a normal distribution over its median absolute deviation."""
