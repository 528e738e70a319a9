"""A complete DEM compression test and its files, resumable: genesis, the platen test, curve, cracks, pictures.

The paper's DEM test (Yu, Tung & Weng 2008, section 4.2, Figs. 10-11); the
files it writes are listed in ``docs/dem.md``, "Outputs".
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from atomicfiles import write_csv, write_json, write_toml
from curves import peak, tangent_modulus

from . import kernels as K
from .checkpoint import KEPT, State, read_state, save_checkpoint, save_genesis
from .compression import CURVE_COLUMNS, Loading, compress, start_loading
from .errors import (
    Diverged,
    RunConflict,  # noqa: F401 - raised by resumable_states; callers catch it as dem.run.RunConflict
)
from .events import linking_wave_speed, write_events
from .genesis import GenesisReport, make_specimen
from .params import BOND_UNIT_READING, DemConfig
from .regions import damage_distribution
from .specimen import Specimen, critical_time_step, time_step_error
from .version import MODEL_VERSION

CRACK_COLUMNS = ("step", "x_m", "y_m", "mode", "normal_angle_deg")
PAPER_STRENGTH_PA = 33e6


def check_time_step(config: DemConfig) -> float:
    """Refuse, before genesis, a user step above the critical step of the smallest disk.

    Parameters
    ----------
    config : DemConfig

    Returns
    -------
    float
        The critical step (s) of a disk of radius ``r_min_m``.

    Raises
    ------
    TimeStepError
        If ``config.dt_s`` is above it.
    """
    critical = critical_time_step(config, config.r_min_m)
    if config.dt_s is not None and config.dt_s > critical:
        raise time_step_error(config.dt_s, critical)
    return critical


def resumable_states(config: DemConfig, out: Path, restart: bool = False) -> tuple[State | None, State | None]:
    """The genesis state and the checkpoint in ``out`` that a run with ``config`` resumes from, read and checked.

    Parameters
    ----------
    config : DemConfig
    out : Path
        The output folder.
    restart : bool
        The run starts over: nothing in ``out`` is resumed.

    Returns
    -------
    (State or None, State or None)
        ``genesis.npz`` and ``checkpoint.npz`` (None where missing, or with ``restart``).

    Raises
    ------
    RunConflict
        One line naming a file that cannot be resumed and why (``dem.checkpoint.read_state``).
    """
    files = (Path(out) / "genesis.npz", Path(out) / "checkpoint.npz")
    return tuple(read_state(f, config) if f.exists() and not restart else None for f in files)


def check_resumable(config: DemConfig, out: Path, restart: bool = False) -> None:
    """Refuse, before any computation, a folder holding a state that cannot be resumed with ``config``.

    Parameters
    ----------
    config : DemConfig
    out : Path
        The output folder.
    restart : bool
        The run starts over: nothing in ``out`` is resumed.

    Raises
    ------
    RunConflict
        If ``genesis.npz`` or ``checkpoint.npz`` in ``out`` is of another configuration or code, damaged or
        inconsistent.
    """
    resumable_states(config, out, restart)


def run_test(config: DemConfig, out: Path, progress: Callable[[str], None] = print, restart: bool = False,
             render: bool = True) -> dict:
    """Genesis, platen test and all files in ``out``; resumes a run stopped part-way.

    Parameters
    ----------
    config : DemConfig
    out : Path
        The output folder (made if missing).
    progress : callable
        Called with a line of text at each stage and chunk.
    restart : bool
        Start over instead of resuming from the states in ``out``.
    render : bool
        Draw the pictures and write the VTU files.

    Returns
    -------
    dict
        The summary, as written to ``summary.json`` (SI units).
    """
    out = Path(out)
    check_time_step(config)
    genesis_file, checkpoint_file = out / "genesis.npz", out / "checkpoint.npz"
    from_genesis, from_checkpoint = resumable_states(config, out, restart)
    out.mkdir(parents=True, exist_ok=True)
    write_toml(out / "config.toml", config.model_dump())
    start = time.perf_counter()
    timings = {}
    if from_checkpoint is not None:
        spec, loading, genesis = from_checkpoint.spec, from_checkpoint.loading, from_checkpoint.genesis
        progress(f"resuming from {checkpoint_file} at loading step {spec.step - loading.start_step}")
    else:
        if from_genesis is not None:
            spec, genesis = from_genesis.spec, from_genesis.genesis
            progress(f"genesis: reloaded {genesis_file}")
        else:
            spec, genesis = make_specimen(config, progress)
            save_genesis(genesis_file, spec, genesis)
        loading = start_loading(spec)
    write_json(out / "genesis.json", dataclasses.asdict(genesis))
    timings["genesis_s"] = time.perf_counter() - start
    steps_before = spec.step - loading.start_step

    kept = {name: KeptState(from_checkpoint.kept[name] if from_checkpoint else None) for name in KEPT}
    saved = {"step": None}

    def after_chunk(s: Specimen) -> None:
        if s.n_cracks == 0:
            kept["before_first_crack"].keep(s)

    def checkpoint(s: Specimen, ld: Loading) -> None:
        save_checkpoint(checkpoint_file, s, ld, genesis, {name: state.state for name, state in kept.items()})
        saved["step"] = s.step - ld.start_step

    t0 = time.perf_counter()
    try:
        reason = compress(spec, loading, checkpoint, progress, on_peak=kept["peak"].keep, after_chunk=after_chunk)
    except Diverged as e:
        last = (f"the last good checkpoint {checkpoint_file} (loading step {saved['step']}) is kept"
                if saved["step"] is not None else
                f"{checkpoint_file} is kept as it was" if from_checkpoint else "no checkpoint was written")
        raise Diverged(f"{e}; {last}") from None
    timings["loading_s"] = time.perf_counter() - t0
    steps = spec.step - loading.start_step
    timings["particle_steps_per_s"] = spec.n * (steps - steps_before) / max(timings["loading_s"], 1e-12)
    t0 = time.perf_counter()
    for name, state in kept.items():
        if state.state is not None:
            state.state.save(out / f"{name}.npz")
    summary = write_results(spec, loading, genesis, reason, out, render, kept["peak"].state or spec)
    timings["files_s"] = time.perf_counter() - t0
    summary["wall_time_s"] = time.perf_counter() - start
    summary["particle_steps_per_s"] = timings["particle_steps_per_s"]
    summary["timings_s"] = timings
    summary["model_version"] = MODEL_VERSION
    write_json(out / "summary.json", summary)
    return summary


def crack_boxes(cracks: np.ndarray, loading: Loading) -> tuple:
    """The specimen box at each crack's step: the platens close in symmetrically.

    Parameters
    ----------
    cracks : ndarray
        Crack rows (step first).
    loading : Loading
        The reference box and the curve.

    Returns
    -------
    tuple
        x0, x1 (m, floats) and y0, y1 (m, one per crack).
    """
    x0, x1, y0, y1 = loading.box_m
    curve = loading.curve
    closed = np.interp(cracks[:, 0] - loading.start_step, curve[:, 0], curve[:, 2]) if len(cracks) else np.zeros(0)
    return x0, x1, y0 + closed / 2, y1 - closed / 2


def modulus_or_none(strain: np.ndarray, stress: np.ndarray) -> float | None:
    """ISRM Etan50, or None where the curve has none.

    Parameters
    ----------
    strain, stress : ndarray
        The curve (1, Pa).

    Returns
    -------
    float or None
        The modulus (Pa); None where there is no positive slope near half the peak.
    """
    try:
        E = tangent_modulus(strain, stress)
    except ValueError:
        return None
    return E if E > 0 else None


class KeptState:
    """A copy of the specimen at a moment of the test (the peak, the last chunk before the first crack),
    stored with every checkpoint so that a resumed run still has it, and written as ``NAME.npz`` at the end."""

    def __init__(self, state: Specimen | None = None):
        self.state = state

    def keep(self, spec: Specimen) -> None:
        """Keep a copy of ``spec``."""
        self.state = copy.deepcopy(spec)


def write_results(spec: Specimen, loading: Loading, genesis: GenesisReport, reason: str, out: Path,
                  render: bool, at_peak: Specimen) -> dict:
    """Write the curve, the cracks, the crack events and (with ``render``) the pictures and VTU files; build the
    summary.

    Force chains are drawn at the peak (before failure, as the paper's Figs.
    10a and 11) and at the end; the crack profile and particles.vtu at the end
    (Fig. 10b).

    Parameters
    ----------
    spec : Specimen
        The specimen at the end of the test.
    loading : Loading
    genesis : GenesisReport
    reason : str
        Why the test stopped.
    out : Path
        The output folder.
    render : bool
        Draw pictures and write VTU files.
    at_peak : Specimen
        The state kept at the peak.

    Returns
    -------
    dict
        The summary (SI units); the caller adds timings and writes it.
    """
    c = spec.config
    curve = loading.curve
    write_csv(out / "curve.csv", CURVE_COLUMNS, curve.tolist())
    cracks = spec.cracks[: spec.n_cracks]
    mode_name = {K.TENSILE: "tensile", K.SHEAR: "shear"}
    write_csv(out / "cracks.csv", CRACK_COLUMNS,
              [[row[0] - loading.start_step, row[1], row[2], mode_name[int(row[3])], math.degrees(row[4])] for row in cracks])
    strain, stress = curve[:, 3], curve[:, 4]
    top, strain_top, _ = peak(strain, stress)
    E = modulus_or_none(strain, stress)
    bulk_density = c.density_kg_m3 * (1 - genesis.porosity)
    wave_speed = math.sqrt(E / bulk_density) if E else None
    strain_rate = 2 * c.platen_speed_m_s / loading.height0_m
    summary = {
        "n_particles": spec.n,
        "n_bonds": genesis.n_bonds,
        "porosity": genesis.porosity,
        "porosity_target": genesis.porosity_target,
        "dt_s": spec.dt,
        "dt_critical_s": spec.dt_critical,
        "steps": int(curve[-1, 0]),
        "stop_reason": reason,
        "E_Pa": E,
        "E_method": "ISRM Etan50: least-squares slope of the pre-peak points within 50 +- 10 % of the peak stress "
                    "(null where the curve has no positive slope there, e.g. an unbonded specimen)",
        "peak_stress_Pa": top,
        "strain_at_peak": strain_top,
        "final_stress_Pa": float(stress[-1]),
        "cracks": {"tensile": int(spec.broken[0]), "shear": int(spec.broken[1]), "total": spec.n_cracks},
        "debris_disks": spec.debris,
        "debris_note": "disks thrown beyond 10 specimen sizes by the failure, held still there (Specimen.hold_debris)",
        "genesis": dataclasses.asdict(genesis),
        "crack_regions": damage_distribution(cracks[:, 1], cracks[:, 2], crack_boxes(cracks, loading)),
        "quasi_static": {
            "platen_speed_over_wave_speed": c.platen_speed_m_s / wave_speed if wave_speed else None,
            "wave_speed_m_s": wave_speed,
            "inertial_number": (strain_rate * 2 * float(spec.radius.mean())
                                * math.sqrt(c.density_kg_m3 / (top / 2))) if top > 0 else None,
            "note": "wave speed sqrt(E / rho_bulk); inertial number I = strain rate x mean diameter x "
                    "sqrt(grain density / mean pressure), mean pressure = peak axial stress / 2 (2-D, free sides)",
        },
        "bond_unit_reading": BOND_UNIT_READING,
        "paper_strength_Pa": PAPER_STRENGTH_PA,
        "strength_over_paper": top / PAPER_STRENGTH_PA,
    }
    D = 2 * float(spec.radius.mean())
    summary["events"] = write_events(  # events.csv: the breaks clustered in space and time (dem/events.py)
        out / "events.csv", cracks[:, 1:3], cracks[:, 0] - loading.start_step,
        [mode_name[int(m)] for m in cracks[:, 3]], D, spec.dt,
        linking_wave_speed(E, bulk_density, c.kn_N_m * c.thickness_m, float(spec.mass.mean()), D))
    if render:
        from .particles_vtk import write_bonds_vtu, write_particles_vtu
        from .pictures import plot_cracks, plot_force_chains

        bonds = (f"contact bonds {c.bond_normal_N / 1e3:g} kN/m" if c.bond_model == "contact" else
                 f"parallel bonds {c.pb_tensile_Pa / 1e6:g} MPa")
        title = f"{spec.n} disks, {bonds}, platens {c.platen}"
        peak_strain = at_peak.step - loading.start_step
        summary["pictures"] = {
            "cracks": plot_cracks(spec, out / "cracks.png", title=f"{title}: end of test"),
            "force_chains": plot_force_chains(at_peak, out / "force_chains.png",
                                              title=f"{title}: at the peak (step {peak_strain})"),
            "force_chains_end": plot_force_chains(spec, out / "force_chains-end.png", title=f"{title}: end of test"),
        }
        write_particles_vtu(spec, out / "particles.vtu")
        write_bonds_vtu(spec, out / "contacts.vtu")
    return summary


def measure_test(config: DemConfig) -> dict:
    """Genesis and platen test in memory, no files: the numbers one sweep run reports.

    Parameters
    ----------
    config : DemConfig

    Returns
    -------
    dict
        n_particles, n_bonds, porosity, E_Pa, peak_stress_Pa, strain_at_peak, crack counts, debris_disks
        (``Specimen.hold_debris``), steps, stop_reason, wall_time_s (SI units).
    """
    check_time_step(config)
    start = time.perf_counter()
    spec, genesis = make_specimen(config)
    loading = start_loading(spec)
    reason = compress(spec, loading)
    curve = loading.curve
    top, strain_top, _ = peak(curve[:, 3], curve[:, 4])
    return {
        "n_particles": spec.n,
        "n_bonds": genesis.n_bonds,
        "porosity": genesis.porosity,
        "E_Pa": modulus_or_none(curve[:, 3], curve[:, 4]),
        "peak_stress_Pa": top,
        "strain_at_peak": strain_top,
        "cracks_tensile": int(spec.broken[0]),
        "cracks_shear": int(spec.broken[1]),
        "debris_disks": spec.debris,
        "steps": int(curve[-1, 0]),
        "stop_reason": reason,
        "wall_time_s": time.perf_counter() - start,
    }
