"""FEM beside DEM in 3-D: the same 5 cm cube under the same platen conditions, the 3-D DEM's stress field
before its first crack (Love-Weber, averaged over cells) against the FEM's sigma_zz, and its first cracks
against the FEM failure-index hot spots (issue 18; ``docs/studies.md``, "FEM beside DEM in 3-D").

One genesis (a seed) gives the bonded cube; each platen condition is installed on a copy of it (genesis
reads the condition only in its last act, ``dem.spheres.genesis.install_platens``) and loaded at the cube's
platen speed. The state at the loading step before the first bond break is kept (the chunk in which it broke
is replayed one step at a time on a copy; the replayed break must be the run's first, or the study stops);
the test goes on to ``stop_fraction`` of the peak past it, for the early cracks, E and the peak. The FEM
runs the mapped condition (``FEM_OF_DEM``) on a coarse mesh; both fields are averaged over the same grid of
cells and compared as shapes (each over its mean), with the DEM's sampling error as the noise floor.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from atomicfiles import write_json
from compare.runs import provenance
from curves import peak
from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.compression import Loading, compress, curve_row, finished, start_loading
from dem.spheres.genesis import install_platens, make_cube
from dem.spheres.params import CubeConfig
from dem.spheres.run import modulus_or_none, poisson_ratio
from dem.spheres.stress import box_stress, cell_average, cell_index, share_volumes, specimen_box, sphere_stress
from fem.params import FemConfig
from fem.study import ConditionResult, SystemCache, point_values, run_condition

FEM_OF_DEM = {"bonded": "fixed", "frictionless": "both-frictionless", "frictional": "coulomb"}
"""The FEM platen condition of each DEM one: spheres stuck to the platens -> faces held (fixed); frictionless
-> both faces free to slide; frictional -> Coulomb friction on both faces with the DEM's platen coefficient."""
CONDITIONS = ("bonded", "frictional", "frictionless")
HOT_SHARE = 0.10
"""The hot spots: the FEM cells whose failure index is in the top 10 % (of the volume: the cells are equal)."""
FIRST_SHARE = 0.10
"""The first cracks: this share of the breaks before the peak (at least one)."""
UNIFORM_RTOL = 1e-6
"""A failure index whose spread is below this fraction of its largest value has no hot spots."""
SAMPLES = 4
"""FEM points per comparison cell and axis (the cell mean of the FEM field is their mean)."""
UNIT_BOX = np.array([[0.0, 1.0]] * 3)
"""The cube as fractions of its box."""


def fem_config(dem: CubeConfig, cells: int, nu: float) -> FemConfig:
    """The FEM run of a DEM cube's platen condition (``FEM_OF_DEM``): its side, the mapped condition, Coulomb
    mu = the DEM's platen coefficient for ``frictional``; E and the strain are the FEM's defaults (the fields are
    compared over their means, and the linear elastic FEM, Coulomb contact included, scales with the load).

    Parameters
    ----------
    dem : CubeConfig
    cells : int
        FEM elements per edge.
    nu : float
        Poisson's ratio (1).

    Returns
    -------
    FemConfig
    """
    bc = FEM_OF_DEM[dem.platen]
    mu = float(dem.platen_friction) if bc == "coulomb" else 0.0
    return FemConfig(side_m=dem.cube_side_m, cells=cells, nu=float(nu), bc=bc, mu=mu)


# ---------------------------------------------------------------------------------------------------- DEM
@dataclass
class DemTest:
    """One condition's 3-D test: the state before the first crack and the test carried on past the peak."""

    config: CubeConfig
    before_crack: Assembly | None  # the state after the last loading step without a break (None: none broke)
    before_crack_step: int  # its loading step
    end: Assembly
    loading: Loading
    stop_reason: str
    loading_s: float


def with_platens(cube: Assembly, config: CubeConfig) -> Assembly:
    """A copy of a genesis cube with the platen condition of ``config`` installed (what ``make_cube`` does last).

    Parameters
    ----------
    cube : Assembly
        A cube from genesis (not changed).
    config : CubeConfig

    Returns
    -------
    Assembly
    """
    a = copy.deepcopy(cube)
    a.walls.bonded[:, G.BOTTOM] = 0
    a.walls.bonded[:, G.TOP] = 0
    install_platens(a, config)
    return a


def replay_to_first_crack(before: Assembly, first_crack: np.ndarray, threads: int) -> Assembly:
    """Step a copy of ``before`` one step at a time until a bond breaks; the state just before that step.

    Parameters
    ----------
    before : Assembly
        The state at the start of the chunk in which the first break happened (not changed).
    first_crack : ndarray
        That break's row of the run's crack log (``groups.CRACK_*``).
    threads : int

    Returns
    -------
    Assembly

    Raises
    ------
    RuntimeError
        The replay breaks another bond, or at another step, than the run did.
    """
    state = copy.deepcopy(before)
    while True:
        trial = copy.deepcopy(state)
        trial.run(1, threads=threads)
        if trial.n_cracks:
            if not np.array_equal(trial.cracks[0], first_crack):
                raise RuntimeError(f"the replayed first break {trial.cracks[0].tolist()} is not the run's "
                                   f"{first_crack.tolist()}: the step is not reproducible")
            return state
        state = trial


def load_cube(cube: Assembly, config: CubeConfig, stop_fraction: float) -> DemTest:
    """The platen test of one condition on a copy of the genesis cube: kept before the first crack, run on until
    the stress past the peak falls below ``stop_fraction`` of it (or ``config.max_strain``).

    Parameters
    ----------
    cube : Assembly
        The genesis cube (not changed).
    config : CubeConfig
        The condition and the test's controls.
    stop_fraction : float
        Where to stop past the peak (1).

    Returns
    -------
    DemTest
    """
    start = time.perf_counter()
    a = with_platens(cube, config)
    loading = start_loading(a, config)
    before = None
    while a.n_cracks == 0 and finished(loading, config) is None:
        before = copy.deepcopy(a)
        record = a.run(config.record_every, threads=config.threads, record_every=config.record_every)[-1]
        loading.rows.append(curve_row(record, loading, a))
    kept, kept_step = None, 0
    if a.n_cracks:
        kept = replay_to_first_crack(before, a.cracks[0].copy(), config.threads)
        kept_step = kept.step - loading.start_step
    reason = compress(a, loading, config.model_copy(update={"stop_fraction": stop_fraction}))
    return DemTest(config, kept, kept_step, a, loading, reason, time.perf_counter() - start)


# ---------------------------------------------------------------------------------------------------- fields
def dem_cells(a: Assembly, grid: int) -> dict:
    """The DEM's sigma_zz over a grid of cells of the cube between the platens.

    Parameters
    ----------
    a : Assembly
        The state (its last step's forces).
    grid : int
        Cells per side.

    Returns
    -------
    dict
        ``sigma_zz_Pa`` and ``std_error_Pa`` (grid, grid, grid) indexed [x, y, z], ``count``, ``solid_share``
        (the cell's solid volume over the mean cell's, 1: its V_p over the cell's volume), the ``box_m``,
        and the box means ``volume``, ``boundary``, ``unbalanced`` of sigma_zz (Pa; ``stress.BoxStress``).
    """
    box = specimen_box(a)
    volume = share_volumes(a.spheres.radius, box)
    sigma = sphere_stress(a, volume)[:, 2, 2]
    cells = cell_average(sigma, volume, a.spheres.pos, box, (grid,) * 3)
    mean = box_stress(a, box)
    return {"sigma_zz_Pa": cells.mean, "std_error_Pa": cells.std_error, "count": cells.count, "box_m": box,
            "solid_share": cells.weight_m3 / (float(np.prod(box[:, 1] - box[:, 0])) / grid**3),
            "volume_Pa": float(mean.volume[2, 2]), "boundary_Pa": float(mean.boundary[2, 2]),
            "unbalanced_Pa": float(mean.unbalanced[2, 2])}


def fem_cells(result: ConditionResult, name: str, grid: int, samples: int = SAMPLES) -> np.ndarray:
    """The mean of an FEM nodal field over each cell of a grid of the cube: the mean of its trilinear values at
    ``samples``^3 points per cell (the centres of a sub-grid).

    Parameters
    ----------
    result : ConditionResult
    name : str
        The field (``sigma_zz_Pa``, ``failure_index``, ...).
    grid : int
        Cells per side.
    samples : int
        Points per cell and axis.

    Returns
    -------
    ndarray (grid, grid, grid)
        Indexed [x, y, z], in the field's unit.
    """
    side = result.system.cube.side_m
    axis = (np.arange(grid * samples) + 0.5) / (grid * samples) * side
    X, Y, Z = np.meshgrid(axis, axis, axis, indexing="ij")
    values = point_values(result.system, result.fields, name, np.vstack([X.ravel(), Y.ravel(), Z.ravel()]))
    return values.reshape((grid, samples) * 3).transpose(0, 2, 4, 1, 3, 5).reshape(grid, grid, grid, -1).mean(axis=3)


def shape_difference(dem: np.ndarray, fem: np.ndarray) -> float:
    """Relative RMS difference of two fields' shapes: sqrt(mean((d / mean d - f / mean f)^2)) over the cells (1).

    0 for fields that differ by a factor; for f uniform and d = mean d (1 + e) with e of mean 0, the RMS of e.
    """
    d, f = np.asarray(dem, dtype=float), np.asarray(fem, dtype=float)
    return float(np.sqrt(np.mean((d / d.mean() - f / f.mean()) ** 2)))


def noise_floor(std_error: np.ndarray, mean: float) -> float:
    """The shape difference expected from the DEM's sampling alone: sqrt(mean(se^2)) / |mean| (1), the RMS
    standard error of the cell means over the field's mean."""
    return float(np.sqrt(np.nanmean(np.asarray(std_error, dtype=float) ** 2)) / abs(mean))


def symmetry_operator(grid: int) -> np.ndarray:
    """(grid^3, grid^3) mean over the cube test's 16 symmetries (mirrors in x, y, z; x <-> y) of a cell field
    flattened [x, y, z]: the average of each cell with its images."""
    idx = np.arange(grid**3).reshape(grid, grid, grid)
    out = np.zeros((grid**3, grid**3))
    for swap in (False, True):
        base = idx.transpose(1, 0, 2) if swap else idx
        for fx in (False, True):
            for fy in (False, True):
                for fz in (False, True):
                    img = base[::-1] if fx else base
                    img = img[:, ::-1] if fy else img
                    img = img[:, :, ::-1] if fz else img
                    np.add.at(out, (idx.ravel(), img.ravel()), 1.0 / 16)
    return out


def symmetrised(field: np.ndarray, std_error: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A cell field averaged over the cube's symmetries, and its standard errors (independent cells)."""
    grid = field.shape[0]
    S = symmetry_operator(grid)
    se = np.nan_to_num(std_error.ravel(), nan=0.0)
    return (S @ field.ravel()).reshape(field.shape), np.sqrt((S**2) @ se**2).reshape(field.shape)


# ---------------------------------------------------------------------------------------------------- cracks
def normalised(points: np.ndarray, box: np.ndarray) -> np.ndarray:
    """(m, 3) points (m) as fractions of a box [[x0, x1], [y0, y1], [z0, z1]] (1)."""
    return (np.asarray(points, dtype=float).reshape(-1, 3) - box[:, 0]) / (box[:, 1] - box[:, 0])


def early_cracks(test: DemTest) -> dict:
    """The breaks before the peak stress and their positions in the cube between the platens at their step.

    Returns
    -------
    dict
        ``points`` (m, 3) as fractions of the box (1), ``steps`` (loading steps), ``peak_step``.
    """
    curve = test.loading.curve
    peak_step = curve[int(np.argmax(curve[:, 4])), 0]
    a, start = test.end, test.loading.start_step
    log = a.cracks[: min(a.n_cracks, len(a.cracks))]
    steps = log[:, G.CRACK_STEP] - start
    before = steps < peak_step
    box0 = specimen_box(test.before_crack if test.before_crack is not None else a)
    s0 = test.before_crack_step if test.before_crack is not None else a.step - start
    points = []
    for row, step in zip(log[before], steps[before]):
        box = box0.copy()
        travel = test.config.platen_speed_m_s * a.dt * (step - s0)  # each platen at constant speed
        box[2] += (travel, -travel)
        points.append(normalised(row[[G.CRACK_X, G.CRACK_Y, G.CRACK_Z]], box)[0])
    return {"points": np.array(points).reshape(-1, 3), "steps": steps[before], "peak_step": int(peak_step)}


def bond_points(test: DemTest) -> np.ndarray:
    """(m, 3) the contact points of the bonds intact when loading started, as fractions of the box then (1):
    where a crack placed at random among the bonds would be."""
    lo = test.loading
    n = test.end.n
    i, j = np.divmod(lo.bonded0, n)
    r = test.end.spheres.radius
    w = (r[i] / (r[i] + r[j]))[:, None]
    points = lo.pos0_m[i] + w * (lo.pos0_m[j] - lo.pos0_m[i])
    box = specimen_box(test.before_crack if test.before_crack is not None else test.end)
    return normalised(points, box)


def hot_cells(index: np.ndarray) -> np.ndarray | None:
    """The cells whose value is in the top ``HOT_SHARE`` (bool, the shape of ``index``); None for a uniform
    index (both-frictionless platens: no hot spots)."""
    if np.ptp(index) <= UNIFORM_RTOL * np.abs(index).max():
        return None
    return index >= np.quantile(index, 1 - HOT_SHARE)


def at_points(field: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The values of a cell field (any shape (nx, ny, nz)) in the cells holding the points (fractions of the
    box; beyond it: the nearest cell)."""
    k = cell_index(points, UNIT_BOX, field.shape)
    return field[k[:, 0], k[:, 1], k[:, 2]]


def share_in(points: np.ndarray, hot: np.ndarray) -> float | None:
    """Share of the points (fractions of the box) in the hot cells (1); None without points."""
    return float(at_points(hot, points).mean()) if len(points) else None


def hotspot_record(index: np.ndarray, cracks: dict, bonds: np.ndarray) -> dict:
    """The early cracks against the FEM hot spots: shares in the hottest 10 % of the volume, the random
    baselines (the volume share, and the share of the bonds there) and the binomial standard error."""
    hot = hot_cells(index)
    points = cracks["points"]
    first = points[: max(1, round(FIRST_SHARE * len(points)))] if len(points) else points
    record = {"hot_share_of_volume": HOT_SHARE, "early_cracks": len(points), "first_cracks": len(first),
              "peak_loading_step": cracks["peak_step"],
              "early_cracks_in_lower_half": float((points[:, 2] < 0.5).mean()) if len(points) else None}
    if hot is None:
        return {**record, "hot_spots": None, "note": "the FEM failure index is uniform: no hot spots"}
    share = share_in(points, hot)
    return {**record,
            "hot_cells_share": float(hot.mean()),
            "early_cracks_in_hot_spots": share,
            "first_cracks_in_hot_spots": share_in(first, hot),
            "bonds_in_hot_spots": share_in(bonds, hot),
            "binomial_std_error_at_random": float(np.sqrt(HOT_SHARE * (1 - HOT_SHARE) / max(len(points), 1))),
            "index_at_early_cracks_over_mean": (float(at_points(index, points).mean() / index.mean())
                                                if len(points) else None)}


# ---------------------------------------------------------------------------------------------------- the study
def condition_config(base: CubeConfig, platen: str) -> CubeConfig:
    """``base`` under another platen condition (its ``platen_friction`` kept for ``frictional`` only)."""
    data = base.model_dump()
    if platen != "frictional":
        data.pop("platen_friction", None)
    elif "platen_friction" not in data:
        data["platen_friction"] = CubeConfig.model_fields["platen_friction"].default
    return CubeConfig(**{**data, "platen": platen})


def curve_measures(test: DemTest) -> dict:
    """E (ISRM Etan50), the peak, the strain at it and Poisson's ratio of a test's curve (SI units)."""
    curve = test.loading.curve
    strain, stress = curve[:, 3], curve[:, 4]
    top, strain_top, _ = peak(strain, stress)
    return {"E_Pa": modulus_or_none(strain, stress), "peak_stress_Pa": top, "strain_at_peak": strain_top,
            "poisson_ratio": poisson_ratio(curve), "stop_reason": test.stop_reason,
            "cracks_at_stop": {"tensile": int(test.end.broken[0]), "shear": int(test.end.broken[1])},
            "loading_steps": int(curve[-1, 0])}


def compare_condition(test: DemTest, fem: ConditionResult, grid: int, fem_cells_per_edge: int) -> tuple[dict, dict]:
    """The numbers of one condition, and the arrays its picture draws.

    Returns
    -------
    record : dict
        The JSON record (SI units).
    arrays : dict
        ``fem_sigma_zz_Pa``, ``dem_sigma_zz_Pa`` (grid^3, the FEM at the DEM's mean), ``failure_index``
        (FEM cells^3, at the DEM's mean stress), ``hot`` (bool or None) and ``early_cracks`` (fractions of the
        box).
    """
    a = test.before_crack
    dem = dem_cells(a, grid)
    d = dem["sigma_zz_Pa"]
    f_raw = fem_cells(fem, "sigma_zz_Pa", grid)
    f = f_raw * (d.mean() / f_raw.mean())
    d_sym, se_sym = symmetrised(d, dem["std_error_Pa"])
    box = dem["box_m"]
    area = float(np.prod(box[:2, 1] - box[:2, 0]))
    platen_force = 0.5 * float(a.walls.force[G.TOP, 2] - a.walls.force[G.BOTTOM, 2])
    strain = 1.0 - float(box[2, 1] - box[2, 0]) / test.loading.height0_m
    # the index is homogeneous of degree 1 in the stress (Mohr-Coulomb and Rankine): at the DEM's stress too
    index = fem_cells(fem, "failure_index", fem_cells_per_edge, samples=2) * (d.mean() / f_raw.mean())
    cracks = early_cracks(test)
    hot = hot_cells(index)
    record = {
        "platen_dem": test.config.platen,
        "platen_fem": fem.config.bc,
        "mu_fem": fem.config.mu,
        "platen_friction_dem": test.config.wall_friction,
        "before_first_crack": {
            "loading_step": test.before_crack_step,
            "axial_strain": strain,
            "platen_sigma_zz_Pa": -platen_force / area,
            "volume_average_sigma_zz_Pa": dem["volume_Pa"],
            "boundary_average_sigma_zz_Pa": dem["boundary_Pa"],
            "unbalanced_sigma_zz_Pa": dem["unbalanced_Pa"],
            "spheres_per_cell_min": int(dem["count"].min()),
            "spheres_per_cell_mean": float(dem["count"].mean()),
        },
        "field": {
            "grid_cells_per_edge": grid,
            "dem_mean_sigma_zz_Pa": float(d.mean()),
            "fem_mean_sigma_zz_Pa_before_scaling": float(f_raw.mean()),
            "shape_difference": shape_difference(d, f),
            "noise_floor": noise_floor(dem["std_error_Pa"], d.mean()),
            "shape_difference_symmetrised": shape_difference(d_sym, f),
            "noise_floor_symmetrised": noise_floor(se_sym, d.mean()),
            "fem_spread": float(np.std(f / f.mean())),
            "dem_spread": float(np.std(d / d.mean())),
            "fem_radial_profile": radial_profile(f),
            "dem_radial_profile": radial_profile(d),
            "dem_radial_solid_share": radial_profile(dem["solid_share"]),
            "dem_vertical_solid_share": (dem["solid_share"].mean(axis=(0, 1)) / dem["solid_share"].mean()).tolist(),
        },
        "fem_slip_share": ({face: fem.solution.contact[f"slip_fraction_{face}"] for face in ("bottom", "top")}
                           if fem.solution.contact else None),
        "hot_spots": hotspot_record(index, cracks, bond_points(test)),
        "curve": curve_measures(test),
    }
    arrays = {"fem_sigma_zz_Pa": f, "dem_sigma_zz_Pa": d, "failure_index": index, "hot": hot,
              "early_cracks": cracks["points"]}
    return record, arrays


def radial_profile(field: np.ndarray) -> list:
    """The field over its mean, averaged over the rings of cells at the same distance (in cells, Chebyshev) from
    the vertical axis, outer ring first."""
    g = field.shape[0]
    c = np.arange(g)
    ring = np.minimum(np.minimum(c, g - 1 - c)[:, None], np.minimum(c, g - 1 - c)[None, :])
    norm = field / field.mean()
    return [float(norm[ring == k].mean()) for k in range(int(ring.max()) + 1)]


def compare_fem_dem3d(out: Path, size: str = "quick", seed: int = 1, conditions: tuple = CONDITIONS,
                      grid: int = 5, fem_cells_per_edge: int = 10, nu: float | None = None,
                      stop_fraction: float = 0.8, threads: int = 1, dimension: bool = True,
                      cube_overrides: dict | None = None, progress=print) -> dict:
    """The study: one 3-D genesis, each platen condition's DEM test and FEM run, their fields, hot spots and
    pictures, and (``dimension``) the mapped 2-D DEM beside the 3-D one; ``fem_dem3d.json`` and
    ``fem_dem3d-<condition>.png`` in ``out``.

    Parameters
    ----------
    out : Path
        The output folder (made if missing); the 2-D runs are cached in ``out/cache``.
    size : str
        The 3-D cube's preset (``quick``: about 2000 spheres).
    seed : int
        Its packing's seed.
    conditions : tuple of str
        DEM platen conditions (``CONDITIONS``).
    grid : int
        Comparison cells per edge.
    fem_cells_per_edge : int
        FEM elements per edge (the hot spots are its cells).
    nu : float or None
        The FEM's Poisson's ratio (1); None: the 3-D DEM's own, measured between frictionless platens (0.2 where
        that condition is not run or gives no value in (0, 0.5)).
    stop_fraction : float
        The DEM tests stop where the stress past the peak falls below this fraction of it (1).
    threads : int
        numba threads of the DEM.
    dimension : bool
        Also run the 2-D comparison (``compare.studies.dimension3d``).
    cube_overrides : dict, optional
        Other ``CubeConfig`` fields of the cube (in their units), e.g. ``r_min_m`` for a smaller test cube.
    progress : callable

    Returns
    -------
    dict
        As written to ``fem_dem3d.json`` (SI units): per condition ``before_first_crack``, ``field`` (the shape
        differences and noise floors), ``hot_spots``, ``curve``, ``picture`` and timings; ``dimension``.

    Raises
    ------
    ValueError
        A condition not in ``CONDITIONS``, a grid outside [2, fem_cells_per_edge], a stop fraction outside
        (0, 1), before anything runs (the cube's parameters are checked by ``CubeConfig``).
    """
    from compare.studies.dimension3d import compare_dimensions_3d
    from compare.studies.fem_dem3d_pictures import plot_condition

    for platen in conditions:
        if platen not in CONDITIONS:
            raise ValueError(f"conditions = {platen!r} must be among {CONDITIONS} [unit: -]")
    if not 2 <= grid <= fem_cells_per_edge:
        raise ValueError(f"grid = {grid} must be in [2, fem_cells_per_edge = {fem_cells_per_edge}] [unit: 1]")
    if not 0.0 < stop_fraction < 1.0:
        raise ValueError(f"stop_fraction = {stop_fraction} must be in (0, 1) [unit: 1]")
    ordered = sorted(conditions, key=lambda p: p != "frictionless")  # the Poisson's ratio comes from it
    base = CubeConfig(**{"size": size, "seed": seed, "threads": threads, **(cube_overrides or {})})
    configs = {p: condition_config(base, p) for p in ordered}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    cube, genesis = make_cube(configs[ordered[0]], progress)
    genesis_s = time.perf_counter() - start
    progress(f"fem_dem3d: genesis {genesis_s:.1f} s, {cube.n} spheres, {genesis.n_bonds} bonds")
    cache, tests, records, nu_fem, nu_source = SystemCache(), {}, {}, nu, "given"
    for platen in ordered:
        test = load_cube(cube, configs[platen], stop_fraction)
        tests[platen] = test
        measures = curve_measures(test)
        if nu_fem is None and platen == "frictionless" and measures["poisson_ratio"] is not None \
                and 0.0 < measures["poisson_ratio"] < 0.5:
            nu_fem, nu_source = measures["poisson_ratio"], "the 3-D DEM between frictionless platens"
        if test.before_crack is None:
            records[platen] = {"platen_dem": platen, "note": "no bond broke before the test stopped",
                               "curve": measures}
            continue
        used_nu = 0.2 if nu_fem is None else nu_fem
        t0 = time.perf_counter()
        fem = run_condition(fem_config(configs[platen], fem_cells_per_edge, used_nu), cache)
        fem_s = time.perf_counter() - t0
        record, arrays = compare_condition(test, fem, grid, fem_cells_per_edge)
        record["nu_fem"] = used_nu
        record["timings_s"] = {"dem_loading_s": test.loading_s, "fem_s": fem_s}
        record["picture"] = plot_condition(out / f"fem_dem3d-{platen}.png", arrays, record, configs[platen].cube_side_m,
                                           f"3-D cube, {cube.n} spheres (seed {seed}) beside the FEM "
                                           f"{fem_cells_per_edge}^3, nu = {used_nu:.3g}")
        records[platen] = record
        f = record["field"]
        progress(f"fem_dem3d: {platen}: shape difference {f['shape_difference']:.3f} (noise floor "
                 f"{f['noise_floor']:.3f}), loading {test.loading_s:.1f} s, FEM {fem_s:.1f} s")
    r_mean = float(cube.spheres.radius.mean())
    result = {
        "study": "fem_dem3d",
        "provenance": provenance(),
        "dem": {"size": size, "seed": seed, "n_spheres": cube.n, "n_bonds": genesis.n_bonds,
                "porosity": genesis.porosity, "r_mean_m": r_mean, "stop_fraction": stop_fraction,
                "genesis_s": genesis_s, "genesis_note": "one genesis; each condition's platens installed on a copy"},
        "fem": {"cells_per_edge": fem_cells_per_edge, "nu": nu_fem if nu_fem is not None else 0.2,
                "nu_source": nu_source if nu_fem is not None else "default 0.2 (no frictionless DEM value)",
                "E_note": "the FEM runs at its default E and strain; its sigma_zz is scaled to the DEM's mean"},
        "grid_cells_per_edge": grid,
        "method": "sigma_zz averaged over grid^3 equal cells of the cube between the platens (DEM: volume-weighted "
                  "Love-Weber stresses of the spheres centred in the cell; FEM: the mean of the trilinear field "
                  f"at {SAMPLES}^3 points per cell); shape difference = RMS over the cells of d / mean d - "
                  "f / mean f; noise floor = RMS of the cells' standard errors (the spheres' scatter) over the "
                  "mean; symmetrised: the DEM field averaged over the cube's 16 symmetries first",
        "conditions": records,
    }
    if dimension:
        t0 = time.perf_counter()
        measures_3d = {p: curve_measures(tests[p]) for p in ordered}
        result["dimension"] = compare_dimensions_3d(configs, r_mean, measures_3d, out / "cache", nu_fem, progress)
        result["dimension"]["run_s"] = time.perf_counter() - t0
    result["wall_time_s"] = time.perf_counter() - start
    write_json(out / "fem_dem3d.json", result)
    return result
