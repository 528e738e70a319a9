"""The 3-D cube test and its files, resumable: genesis, the platen test, ``curve.csv``, ``cracks.csv``,
``summary.json``, ``clusters.csv``, ``particles.vtu`` and ``contacts.vtu``, and one checkpoint file rewritten
every ``checkpoint_every`` steps.

The files are listed in ``docs/dem3d.md``, "Files and resume".
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from atomicfiles import write_csv, write_json, write_toml
from curves import peak, rising_end, tangent_modulus

from ..events import linking_wave_speed, write_events
from ..regions import cube_damage_distribution
from . import groups as G
from .assembly import Assembly
from .checkpoint import read_state, save_state
from .clusters import intact_bonds, measure_clusters, write_clusters_csv
from .compression import CURVE_COLUMNS, Loading, compress, pair_keys, start_loading
from .genesis import GenesisReport, make_cube
from .params import CubeConfig
from .vtu import write_contacts_vtu, write_particles_vtu

CRACK_COLUMNS = ("step", "x_m", "y_m", "z_m", "mode", "normal_x", "normal_y", "normal_z")
"""Columns of ``cracks.csv``: loading step of the break (negative: during genesis, none are kept), the contact
point (m), mode (tensile or shear), the unit normal of the contact."""
POISSON_BAND = (0.4, 0.6)
"""Poisson's ratio is fitted on the rising branch where the stress lies within this fraction of the peak (the
band of ISRM Etan50)."""


def poisson_ratio(curve: np.ndarray, band: tuple = POISSON_BAND) -> float | None:
    """Poisson's ratio (1): minus the least-squares slope of the mean lateral strain against the axial strain
    (shortening positive, so plus the slope of the lateral extension), on the rising branch within ``band``
    of the peak stress; None with fewer than three points there.

    Parameters
    ----------
    curve : ndarray
        Rows of ``CURVE_COLUMNS``.
    band : tuple of float
        Stress band as fractions of the peak (1).

    Returns
    -------
    float or None
    """
    axial, stress = curve[:, 3], curve[:, 4]
    lateral = 0.5 * (curve[:, 6] + curve[:, 7])
    n, top = rising_end(stress), stress.max()
    rows = (stress[:n] >= band[0] * top) & (stress[:n] <= band[1] * top)
    if rows.sum() < 3:
        return None
    return float(np.polyfit(axial[:n][rows], lateral[:n][rows], 1)[0])


def modulus_or_none(strain: np.ndarray, stress: np.ndarray) -> float | None:
    """ISRM Etan50 (Pa) through ``curves.tangent_modulus``, or None where the curve has no positive slope there."""
    try:
        E = tangent_modulus(strain, stress)
    except ValueError:
        return None
    return E if E > 0 else None


def run_cube(config: CubeConfig, out: Path, progress: Callable[[str], None] = print, restart: bool = False,
             render: bool = True) -> dict:
    """Genesis, the platen test and its files in ``out``; resumes from ``checkpoint.npz`` or ``genesis.npz``.

    Parameters
    ----------
    config : CubeConfig
        Validated before this is called (bad input is refused there, before anything runs).
    out : Path
        The output folder (made if missing).
    progress : callable
        Called with a line of text at each stage and checkpoint.
    restart : bool
        Start over instead of resuming.
    render : bool
        Draw the pictures (``dem.spheres.pictures``; ``docs/dem3d.md``, "Pictures").

    Returns
    -------
    dict
        The summary, as written to ``summary.json`` (SI units).

    Raises
    ------
    RunConflict
        A state in ``out`` that cannot be resumed (damaged, another configuration or format).
    """
    out = Path(out)
    genesis_file, checkpoint_file = out / "genesis.npz", out / "checkpoint.npz"
    from_checkpoint = read_state(checkpoint_file, config) if checkpoint_file.exists() and not restart else None
    from_genesis = read_state(genesis_file, config) if genesis_file.exists() and not restart else None
    out.mkdir(parents=True, exist_ok=True)
    write_toml(out / "config.toml", config.model_dump())
    start = time.perf_counter()
    if from_checkpoint is not None and from_checkpoint.loading is not None:
        a, genesis, loading = from_checkpoint.assembly, from_checkpoint.genesis, from_checkpoint.loading
        progress(f"resuming from {checkpoint_file} at loading step {a.step - loading.start_step}")
    else:
        if from_genesis is not None:
            a, genesis = from_genesis.assembly, from_genesis.genesis
            progress(f"genesis: reloaded {genesis_file}")
        else:
            a, genesis = make_cube(config, progress)
            save_state(genesis_file, a, config, genesis)
        loading = start_loading(a, config)
    write_json(out / "genesis.json", dataclasses.asdict(genesis))
    genesis_s = time.perf_counter() - start
    t0, steps_before = time.perf_counter(), a.step

    def checkpoint(assembly: Assembly, ld: Loading) -> None:
        save_state(checkpoint_file, assembly, config, genesis, ld)

    reason = compress(a, loading, config, checkpoint, progress)
    loading_s = time.perf_counter() - t0
    summary = write_results(a, loading, genesis, config, reason, out, render)
    summary["timings_s"] = {"genesis_s": genesis_s, "loading_s": loading_s,
                            "particle_steps_per_s": a.n * (a.step - steps_before) / max(loading_s, 1e-12)}
    write_json(out / "summary.json", summary)
    return summary


def crack_regions(a: Assembly, loading: Loading, cracks: np.ndarray) -> dict:
    """The cracks and the broken bonds by region of the cube (``dem.regions.cube_damage_distribution``).

    The cracks in the box of their step (:func:`crack_boxes`); the bonds intact when loading started at their
    contact point then, in the box of that moment, broken when not intact now.
    """
    r, pos0 = a.spheres.radius, loading.pos0_m
    crack_box = crack_boxes(pos0, r, loading.curve, cracks[:, G.CRACK_STEP] - loading.start_step)
    i, j = loading.bonded0 // a.n, loading.bonded0 % a.n
    w = (r[i] / (r[i] + r[j]))[:, None]
    bond_box = crack_boxes(pos0, r, loading.curve, np.zeros(1))
    broken = ~np.isin(loading.bonded0, pair_keys(*intact_bonds(a), a.n))
    return cube_damage_distribution(cracks[:, [G.CRACK_X, G.CRACK_Y, G.CRACK_Z]], crack_box,
                                    pos0[i] + w * (pos0[j] - pos0[i]), bond_box, broken)


def crack_boxes(pos0_m: np.ndarray, radius_m: np.ndarray, curve: np.ndarray, steps: np.ndarray) -> tuple:
    """The cube's box at loading steps (counted from the start of loading): the spheres' extent when loading
    started, closed in along z symmetrically by the platens' displacement at each step (``curve``,
    ``CURVE_COLUMNS``, linear between its rows).

    Returns
    -------
    tuple
        x0, x1, y0, y1 (m, floats) and z0, z1 (m, one per step).
    """
    low = (pos0_m - radius_m[:, None]).min(axis=0)
    high = (pos0_m + radius_m[:, None]).max(axis=0)
    closed = np.interp(steps, np.r_[0.0, curve[:, 0]], np.r_[0.0, curve[:, 2]])  # no closure when loading starts
    return low[0], high[0], low[1], high[1], low[2] + closed / 2, high[2] - closed / 2


def write_results(a: Assembly, loading: Loading, genesis: GenesisReport, config: CubeConfig, reason: str,
                  out: Path, render: bool = True) -> dict:
    """Write ``curve.csv``, ``cracks.csv``, ``events.csv``, ``clusters.csv``, ``particles.vtu`` and ``contacts.vtu``
    (and with ``render`` the pictures, listed under ``pictures``) and build the summary (SI units; the caller adds
    timings)."""
    curve = loading.curve
    write_csv(out / "curve.csv", CURVE_COLUMNS, curve.tolist())
    cracks = a.cracks[: min(a.n_cracks, len(a.cracks))]
    mode = {G.TENSILE: "tensile", G.SHEAR: "shear"}
    write_csv(out / "cracks.csv", CRACK_COLUMNS,
              [[row[G.CRACK_STEP] - loading.start_step, row[G.CRACK_X], row[G.CRACK_Y], row[G.CRACK_Z],
                mode[int(row[G.CRACK_MODE])], row[G.CRACK_NX], row[G.CRACK_NY], row[G.CRACK_NZ]] for row in cracks])
    labels, clusters, shapes = measure_clusters(a, loading.pos0_m, loading.bonded0)
    write_clusters_csv(out / "clusters.csv", shapes[: clusters["n_clusters_listed"]])
    write_particles_vtu(a, loading.pos0_m, labels, out / "particles.vtu")
    write_contacts_vtu(a, loading.bonded0, out / "contacts.vtu")
    strain, stress = curve[:, 3], curve[:, 4]
    top, strain_top, _ = peak(strain, stress)
    E, D = modulus_or_none(strain, stress), 2 * float(a.spheres.radius.mean())
    wave = linking_wave_speed(E, config.density_kg_m3 * (1 - genesis.porosity), config.kn_N_m,
                              float(a.spheres.mass.mean()), D)
    events = write_events(  # events.csv: the breaks clustered in space and time (dem/events.py)
        out / "events.csv", cracks[:, [G.CRACK_X, G.CRACK_Y, G.CRACK_Z]],
        cracks[:, G.CRACK_STEP] - loading.start_step, [mode[int(m)] for m in cracks[:, G.CRACK_MODE]], D, a.dt, wave)
    summary = {
        "n_spheres": a.n,
        "n_bonds": genesis.n_bonds,
        "porosity": genesis.porosity,
        "porosity_target": genesis.porosity_target,
        "dt_s": a.dt,
        "dt_critical_s": a.dt_critical,
        "steps": int(curve[-1, 0]),
        "stop_reason": reason,
        "E_Pa": E,
        "E_method": "ISRM Etan50 (curves.tangent_modulus): least-squares slope of the pre-peak points within "
                    "50 +- 10 % of the peak stress; null where there is no positive slope there",
        "peak_stress_Pa": top,
        "strain_at_peak": strain_top,
        "final_stress_Pa": float(stress[-1]),
        "poisson_ratio": poisson_ratio(curve),
        "poisson_method": "least-squares slope of the mean of the lateral strains in x and y (the side skins' "
                          "mean displacements, extension positive) against the axial strain, on the pre-peak "
                          f"points within {POISSON_BAND[0]:g}-{POISSON_BAND[1]:g} of the peak stress",
        "cracks": {"tensile": int(a.broken[0]), "shear": int(a.broken[1]), "total": int(a.n_cracks)},
        "crack_regions": crack_regions(a, loading, cracks),
        "platen": config.platen,
        "bonds_at_loading_start": len(loading.bonded0),
        "clusters": clusters,
        "genesis": dataclasses.asdict(genesis),
        "events": events,
    }
    if render:
        from .pictures import write_pictures

        summary["pictures"] = write_pictures(a, loading, labels, out, f"{a.n} spheres, platens {config.platen}")
    return summary
