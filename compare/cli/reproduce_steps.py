"""The steps of ``cubestudy reproduce``, each writing its own folder under DIR and printing one summary line.

Three kinds (``compare.cli.reproduce`` arranges them on one dask cluster):

- tasks, each run whole on a worker: the elastic FEM study, the 2-D DEM test, the 3-D cube, the 3-D FEM beside
  the DEM, the limit loads, the damage variants;
- chains, run in a thread of the main process, whose runs go to the cluster through a ``Backend``: the sweeps,
  the 2-D calibration and its calibrated run, the 3-D cube calibrated to the lab;
- comparisons, in the main process once what they read is there.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

from dem.params import DemConfig
from dem.spheres.params import CubeConfig
from fem.params import FemConfig

CUBE_SEEDS = [1, 2]
"""Seeds of the 3-D calibration where no calibration is recorded for the cube (``--full``): two packings, side by
side on the two cores."""


_PRINTING = threading.Lock()


def say(message: str) -> None:
    """Print one progress line whole, in one write (the steps run side by side, in threads and in processes; each
    line names its step)."""
    with _PRINTING:
        sys.stdout.write(message + "\n")
        sys.stdout.flush()


def sweep_seeds(full: bool) -> list[int]:
    """The packing seeds of the sweeps and the 2-D calibration: 3 on the paper's specimen (``--full``), 2 on the
    quick one (one run per worker on 2 cores)."""
    return [1, 2, 3] if full else [1, 2]


# --- tasks: each runs whole on a worker ---------------------------------------------------------------------------

def fem_study(configs: list[FemConfig], out: Path) -> None:
    """The elastic FEM study of section 4.1 into ``out`` (``compare.cli.fem.run_fem``)."""
    from .fem import run_fem

    run_fem(configs, out)


def dem_test(out: Path, restart: bool) -> dict:
    """The paper's 2-D DEM test (section 4.2) into ``out``, resumed where it is there; returns its summary."""
    from dem.run import run_test

    s = run_test(DemConfig(), out, progress=say, restart=restart)
    say(f"[dem] E (Etan50) {s['E_Pa'] / 1e9:.3f} GPa (lab 3.269), peak {s['peak_stress_Pa'] / 1e6:.1f} MPa "
        f"(paper 33), strain at peak {s['strain_at_peak']:.4f}; cracks {s['cracks']['total']}; "
        f"{s['wall_time_s']:.1f} s -> {out}")
    return s


def dem3d_test(config: CubeConfig, out: Path, restart: bool) -> None:
    """The 3-D bonded-sphere cube (``dem.spheres.run.run_cube``) into ``out``, resumed where it is there.

    Parameters
    ----------
    config : CubeConfig
        The quick cube, or the default one with ``--full``.
    out : Path
        ``DIR/dem3d``.
    restart : bool
        Start over instead of resuming.
    """
    from dem.spheres.run import run_cube

    from .dem3d import summary_line

    s = run_cube(config, out, progress=lambda m: say(m) if m.startswith("genesis: ") else None, restart=restart)
    say(summary_line(s, out).replace("[dem --dim 3]", "[dem3d]", 1))


def fem_dem3d(cube: CubeConfig, out: Path) -> None:
    """The 3-D DEM beside the 3-D FEM under the three platen conditions, and the 2-D DEM beside the 3-D one
    (``compare.studies.fem_dem3d``).

    Parameters
    ----------
    cube : CubeConfig
        The cube of ``dem3d_test`` (its size preset; the study makes its own genesis of it).
    out : Path
        ``DIR/compare3d``.
    """
    from compare.studies.fem_dem3d import compare_fem_dem3d

    start = time.perf_counter()
    r = compare_fem_dem3d(out, size=cube.size, progress=lambda _: None)
    parts = []
    for platen, c in r["conditions"].items():
        if "field" not in c:
            parts.append(f"{platen}: {c.get('note', 'no field')}")
            continue
        hot = (c.get("hot_spots") or {}).get("early_cracks_in_hot_spots")
        parts.append(f"{platen} shape difference {c['field']['shape_difference']:.3f} (noise "
                     f"{c['field']['noise_floor']:.3f})" + ("" if hot is None else f", {100 * hot:.0f} % of the "
                                                                                   "early cracks in the FEM's hottest 10 %"))
    say(f"[compare 3-D] {'; '.join(parts)}; {time.perf_counter() - start:.1f} s -> {out}")


def plastic_study(configs: list[FemConfig], out: Path) -> None:
    """The FEM limit loads of a perfectly plastic concrete under the three conditions into ``out``."""
    from fem.plasticity import PlasticConfig

    from .fem import run_plastic

    start = time.perf_counter()
    run_plastic(configs, PlasticConfig(), out)
    say(f"[fem plastic] {time.perf_counter() - start:.1f} s -> {out}")


def damage_variants(out: Path) -> None:
    """The paper's brittle-damage re-run and the two variants that explain its flattening into ``out``
    (``compare.studies.damage_variants.run_variants``; compared by ``damage_comparison``)."""
    from compare.studies.damage_variants import run_variants

    start = time.perf_counter()
    run_variants(out, progress=say)
    say(f"[fem damage] 3 runs in {time.perf_counter() - start:.1f} s -> {out}")


# --- chains: a thread each, their runs on the cluster -------------------------------------------------------------

def sweeps(out: Path, full: bool, backend) -> None:
    """The paper's four studies (``sweep_seeds``; quick 3 cm specimen, or the paper's 5 cm with ``full``), cached.

    Parameters
    ----------
    out : Path
        The results folder (``DIR/sweep-<study>``).
    full : bool
        The paper's specimen and 3 seeds instead of the quick one and 2.
    backend : compare.runs.Backend
        Where the runs execute.
    """
    from compare.studies.sweeps import STUDIES, build_sweep, run_sweep

    size = "paper" if full else "quick"
    for study in STUDIES:
        start = time.perf_counter()
        fit = run_sweep(build_sweep(study, size, sweep_seeds(full)), out / f"sweep-{study}", backend, quiet)
        say(f"[sweep {study}] {fit['runs']} runs in {time.perf_counter() - start:.1f} s")


def quiet(message: str) -> None:
    """The progress lines of the sweeps and calibrations worth a line on the terminal."""
    if message.startswith(("[", "calibrate")) or "runs," in message:
        say(message)


def calibration_2d(out: Path, full: bool, backend) -> None:
    """The paper's calibration of the 2-D DEM to the lab (section 5) in ``DIR/calibrate``, and the calibrated DEM
    as a run with its files in ``DIR/dem-calibrated``.

    Parameters
    ----------
    out : Path
        The results folder.
    full : bool
        The paper's specimen and 3 seeds instead of the quick one and 2.
    backend : compare.runs.Backend
        Where the runs execute.
    """
    from compare.studies.calibration import LAB, calibrate

    start = time.perf_counter()
    r = calibrate(LAB["E_Pa"], LAB["strength_Pa"], 20.0, sweep_seeds(full), "paper" if full else "quick",
                  out / "calibrate", backend, progress=quiet)
    say(f"[calibrate] kn {r['found']['kn_N_m']:.4g} N/m, bond {r['found']['bond_N']:.4g} N per m in "
        f"{time.perf_counter() - start:.1f} s")
    backend.submit(calibrated_dem, r, out / "dem-calibrated").result()


def calibrated_dem(calibration: dict, out: Path) -> None:
    """The calibrated 2-D DEM as a full run with its files (its curve drawn beside the lab; the calibration
    itself keeps only measures): ``calibrated_config`` of the calibration, resumed where it is there.

    Parameters
    ----------
    calibration : dict
        The content of ``calibration.json``.
    out : Path
        Its folder (``DIR/dem-calibrated``); a run there of another configuration (an older calibration) is
        redone, and said so.
    """
    from compare.studies.calibration import calibrated_config
    from dem.run import RunConflict, check_resumable, run_test

    config = calibrated_config(calibration)
    restart = False
    try:
        check_resumable(config, out)
    except RunConflict as e:
        say(f"[dem calibrated] {e}: redone with the calibration's kn and bond")
        restart = True
    s = run_test(config, out, progress=lambda _: None, restart=restart)
    say(f"[dem calibrated] E (Etan50) {s['E_Pa'] / 1e9:.3f} GPa (target 3.269), peak "
        f"{s['peak_stress_Pa'] / 1e6:.1f} MPa (target 33), seed {config.seed}; {s['wall_time_s']:.1f} s -> {out}")


def calibrated_cube(out: Path, full: bool, backend, tolerance: float = 0.02) -> dict:
    """The 3-D cube calibrated to the lab, as a run with its files in ``DIR/dem3d-calibrated``.

    The quick cube starts from its recorded calibration (``compare.studies.calibration.RECORDED_3D``): it is run
    and checked against the lab; where its E or strength misses by more than ``tolerance`` (the model changed
    since), it is calibrated again from there (``DIR/calibrate3d``, warm start) and run again. A cube with no
    recorded calibration (``--full``) is calibrated from the E-kn probes on ``CUBE_SEEDS``. The check is written
    to ``DIR/dem3d-calibrated/calibration_check.json``.

    Parameters
    ----------
    out : Path
        The results folder.
    full : bool
        The default cube (about 8000 spheres) instead of the quick one.
    backend : compare.runs.Backend
        Where the runs execute.
    tolerance : float
        Relative tolerance on E and strength (1), as ``calibrate``'s.

    Returns
    -------
    dict
        The content of ``calibration_check.json``.
    """
    from atomicfiles import write_json
    from compare.studies.calibration import LAB, RECORDED_3D, Model, calibrate

    size = "default" if full else "quick"
    model, target = Model(dim=3, size=size), {"E_Pa": LAB["E_Pa"], "strength_Pa": LAB["strength_Pa"]}
    recorded = RECORDED_3D.get(size)
    start = time.perf_counter()
    calibration, check = None, None
    if recorded is not None:
        config = model.config(recorded["kn_N_m"], recorded["bond_N"], recorded["seed"], recorded["friction_deg"])
        s = backend.submit(cube_run, config, out / "dem3d-calibrated", "recorded calibration").result()
        check = {"E_Pa": s["E_Pa"], "strength_Pa": s["peak_stress_Pa"]}
    within = check is not None and all(check[k] is not None and abs(check[k] - target[k]) <= tolerance * target[k]
                                       for k in target)
    if not within:
        warm = None if recorded is None else (recorded["kn_N_m"], recorded["bond_N"])
        say("[calibrate 3-D] " + ("no calibration recorded for this cube: calibrating" if recorded is None else
                                  "the recorded calibration misses the lab by more than "
                                  f"{100 * tolerance:g} %: calibrating again from it"))
        calibration = calibrate(LAB["E_Pa"], LAB["strength_Pa"], 20.0, CUBE_SEEDS if recorded is None else
                                [recorded["seed"]], model, out / "calibrate3d", backend, tolerance=tolerance,
                                progress=quiet, start=warm)
        f = calibration["found"]
        say(f"[calibrate 3-D] kn {f['kn_N_m']:.4g} N/m, bond {f['bond_N']:.4g} N per contact "
            f"({'converged' if calibration['converged'] else 'NOT converged'})")
        s = backend.submit(calibrated_cube_run, calibration, out / "dem3d-calibrated").result()
    result = {
        "recorded": recorded,
        "recorded_run": check,
        "tolerance": tolerance,
        "targets": target,
        "recorded_within_tolerance": within if recorded is not None else None,
        "calibrated_again": calibration is not None,
        "calibration": None if calibration is None else str(out / "calibrate3d" / "calibration.json"),
        "run": {"E_Pa": s["E_Pa"], "strength_Pa": s["peak_stress_Pa"]},
        "units": {"kn_N_m": "N/m per contact", "bond_N": "N per contact bond", "E_Pa": "Pa", "strength_Pa": "Pa"},
    }
    write_json(out / "dem3d-calibrated" / "calibration_check.json", result)
    E = f"{s['E_Pa'] / 1e9:.3f} GPa" if s["E_Pa"] else "none"
    say(f"[dem3d calibrated] E (Etan50) {E} (target 3.269), peak {s['peak_stress_Pa'] / 1e6:.1f} MPa (target 33); "
        + ("the recorded calibration, within " + f"{100 * tolerance:g} %" if calibration is None else
           "calibrated in this run") + f"; {time.perf_counter() - start:.1f} s -> {out / 'dem3d-calibrated'}")
    return result


def cube_run(config: CubeConfig, out: Path, what: str) -> dict:
    """One 3-D cube with its files in ``out``, resumed where it is there; a run there of another configuration
    (an older calibration) is redone, and said so. Returns its summary."""
    from dem.run import RunConflict
    from dem.spheres.run import run_cube

    restart = False
    try:
        check_cube_resumable(config, out, restart=False)
    except RunConflict as e:
        say(f"[dem3d calibrated] {e}: redone with the {what}")
        restart = True
    return run_cube(config, out, progress=lambda _: None, restart=restart)


def calibrated_cube_run(calibration: dict, out: Path) -> dict:
    """The cube of a 3-D calibration's result (``calibrated_config``) with its files in ``out``; its summary.

    Parameters
    ----------
    calibration : dict
        The content of the 3-D ``calibration.json``.
    out : Path
        Its folder (``DIR/dem3d-calibrated``).
    """
    from compare.studies.calibration import calibrated_config

    return cube_run(calibrated_config(calibration), out, "calibration's kn and bond")


def check_cube_resumable(config: CubeConfig, out: Path, restart: bool) -> None:
    """Refuse, before anything runs, a 3-D cube folder whose resume points cannot be resumed with ``config``.

    Raises
    ------
    RunConflict
        From ``dem.spheres.checkpoint.read_state``: damaged, of another format or configuration.
    """
    from dem.spheres.checkpoint import read_state

    for name in ("checkpoint.npz", "genesis.npz"):
        if not restart and (out / name).exists():
            read_state(out / name, config)


# --- comparisons, in the main process -----------------------------------------------------------------------------

def compare_2d(out: Path) -> None:
    """The 2-D FEM beside the 2-D DEM (``compare.studies.dimension``) and the DEM's first cracks against the FEM's
    hot spots (``compare.studies.hotspots``) in ``DIR/compare``."""
    from compare.studies.dimension import compare_dimensions
    from compare.studies.hotspots import compare_hotspots

    d = compare_dimensions(out / "dem", out / "compare")
    h = compare_hotspots(out / "dem", out / "compare")
    say(f"[compare] sigma_yy shape misfit, plane stress {d['misfit_rms']['plane_stress']:.3f} / plane strain "
        f"{d['misfit_rms']['plane_strain']:.3f} against DEM cell scatter {d['dem_cell_scatter_cv']:.3f}; "
        f"{100 * h['early_cracks_in_hot_spots']:.0f} % of the DEM's pre-peak cracks in the FEM's hottest "
        f"10 % -> {out / 'compare'}")


def damage_comparison(out: Path) -> None:
    """The damage variants against the elastic FEM and the DEM (``compare.studies.damage_variants``)."""
    from compare.studies.damage_variants import compare_damage

    d = compare_damage(out / "fem-damage", out / "fem" / "fixed", out / "dem", out / "compare")
    flat = {name: v["flattening"]["platen_layers_flatten"] for name, v in d["variants"].items()}
    say(f"[fem damage] platen layers flatten: {', '.join(f'{k} {v}' for k, v in flat.items())} -> "
        f"{out / 'fem-damage'}")


def reconciliation(out: Path) -> None:
    """Lab, FEM and DEM on common axes: the paper's 2-D DEM, the calibrated one and the 3-D cube where they ran.

    Parameters
    ----------
    out : Path
        The results folder.
    """
    from compare.studies.reconcile import reconcile

    r = reconcile(out / "fem" / "fixed", out / "dem", out / "compare",
                  others={"dem_calibrated": out / "dem-calibrated", "dem3d": out / "dem3d",
                          "dem3d_calibrated": out / "dem3d-calibrated"})
    t = r["table"]
    gpa = " / ".join(f"{side} {t['E_Pa'][side] / 1e9:.3f}" for side in t["E_Pa"] if t["E_Pa"][side] is not None)
    mpa = " / ".join(f"{side} {t['strength_Pa'][side] / 1e6:.1f}" for side in t["strength_Pa"]
                     if t["strength_Pa"][side] is not None)
    say(f"[compare] E (GPa): {gpa}; strength (MPa; FEM: onset): {mpa}")


def paper_table(out: Path) -> None:
    """The paper's numbers beside the workbench's: paper_vs_workbench.csv, and a summary on the terminal.

    Parameters
    ----------
    out : Path
        The results folder of ``cubestudy reproduce``.
    """
    from compare.paper import format_value, write_comparison_csv

    rows = write_comparison_csv(out)
    for r in rows:
        diff = f" ({100 * r['relative_difference']:+.0f} %)" if r["relative_difference"] is not None else ""
        say(f"  {r['what']}: paper {format_value(r['paper'], r['unit'])}, workbench "
            f"{format_value(r['workbench'], r['unit'])}{diff} [{r['status']}]")
    say(f"[paper] {len(rows)} numbers -> {out / 'paper_vs_workbench.csv'}")
