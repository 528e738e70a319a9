"""``cubestudy reproduce`` (the paper's study end to end with its embedded defaults) and ``cubestudy report`` (the
self-contained HTML report of a results folder)."""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path

from pydantic import ValidationError

from dem.params import DemConfig
from dem.spheres.params import CubeConfig
from fem.params import PAPER_CONDITIONS, FemConfig
from fem.plasticity import PlasticConfig
from reports.diagnosis import write_pages

from .diagnose import run_lab_checks
from .fem import PLASTIC_CELLS, run_fem, run_plastic
from .inputs import BadInput, check_lab_paths, check_output_folder, describe, number


def add_parser(sub) -> None:
    """The reproduce and report sub-commands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``cubestudy`` sub-parsers.
    """
    rep = sub.add_parser(
        "reproduce",
        help="the paper's study end to end with embedded defaults, and its report DIR/index.html",
        description=(
            "Run the paper's study with its defaults and write everything under --out: the FEM study of "
            "section 4.1 (fixed, top-frictionless, both-frictionless at 20^3) in DIR/fem, the DEM compression "
            "test of section 4.2 in DIR/dem, lab/FEM/DEM on common axes and the 2-D FEM beside the DEM in "
            "DIR/compare, the 3-D bonded-sphere cube in DIR/dem3d (about 2000 spheres; --full for the default "
            "8000), the four parametric studies and the calibration (quick 3 cm specimen; --full for the "
            "paper's 5 cm) with the calibrated DEM in DIR/dem-calibrated, the 3-D calibration of the cube in "
            "DIR/calibrate3d with the calibrated cube in DIR/dem3d-calibrated, paper_vs_workbench.csv, and the "
            "self-contained report DIR/index.html. Rerunning resumes: finished runs are reused."
        ),
    )
    rep.add_argument("--out", type=Path, default=Path("results/reproduce"), help="output folder (default results/reproduce)")
    rep.add_argument("--full", action="store_true",
                     help="sweeps and calibration on the paper's 5 cm specimen instead of the quick 3 cm one "
                          "(171 runs, about 17 s each on 2 workers: 43 min end to end on 2 cores instead of 8), "
                          "and the default 3-D cube (about 8000 spheres) instead of the quick one")
    rep.add_argument("--lab", nargs="+", type=Path,
                     help="measured lab records (files or folders) to draw beside FEM and DEM in the report")
    rep.add_argument("--palette", default="paper", help="slice colours: paper (default) | continuous")
    rep.add_argument("--restart", action="store_true", help="redo the DEM test instead of resuming it")
    rep.add_argument("--skip-sweeps", action="store_true", help="leave out the sweeps and the calibration (about 5 min)")
    rep.add_argument("--skip-plastic", action="store_true",
                     help=f"leave out the FEM limit loads of a perfectly plastic concrete ({PLASTIC_CELLS}^3, "
                          "about 30 s)")
    rep.add_argument("--skip-dem3d", action="store_true",
                     help="leave out the 3-D bonded-sphere cube (quick: about 30 s)")
    rep.add_argument("--skip-damage", action="store_true",
                     help="leave out the FEM brittle-damage study past the peak (about 1-2 min)")
    rep.add_argument("--workers", type=number("workers", "count", ge=1, le=1024, integer=True),
                     help="dask worker processes for the sweeps (default: cores)")
    rep.set_defaults(handler=cmd_reproduce)
    rp = sub.add_parser(
        "report",
        help="the side-by-side HTML report of a results folder (DIR/index.html, self-contained)",
        description=(
            "Arrange the results in DIR (as written by cubestudy reproduce, or by fem/dem/sweep/calibrate with "
            "--out DIR/fem, DIR/dem, DIR/sweep-<study>, DIR/calibrate) into DIR/index.html: the paper-vs-workbench "
            "table, FEM slices of the three platen conditions side by side, the DEM crack profile and force "
            "chains, the curves, the sweeps. Self-contained: inline style, pictures by relative path, no network. "
            "With --lab, measured lab records are processed into DIR/lab and drawn beside FEM and DEM."
        ),
    )
    rp.add_argument("--out", type=Path, default=Path("results/reproduce"),
                    help="results folder to report on; index.html is written into it (default results/reproduce)")
    rp.add_argument("--lab", nargs="+", type=Path, help="lab files or folders to draw beside FEM and DEM")
    rp.set_defaults(handler=cmd_report)


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``cubestudy reproduce``: the paper's study end to end into ``--out``, and its report.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (bad input raises ``BadInput``, turned into 2 by ``main``).
    """
    try:
        configs = [FemConfig(bc=bc, palette=args.palette) for bc in PAPER_CONDITIONS]
    except ValidationError as e:
        raise BadInput(describe(e, FemConfig, {"palette": "--palette"}))
    from dem.run import RunConflict, check_resumable, run_test

    if args.skip_sweeps and args.workers is not None:
        raise BadInput("--workers: an option of the sweeps and the calibration, not used with --skip-sweeps")
    if args.full and args.skip_sweeps and args.skip_dem3d:
        raise BadInput("--full: sizes the sweeps, the calibration and the 3-D cube, all left out here "
                       "(--skip-sweeps, --skip-dem3d)")
    cube = CubeConfig(size="default" if args.full else "quick")
    check_lab_paths(args.lab)
    check_output_folder(args.out)
    check_output_folder(args.out / "dem")
    try:
        check_resumable(DemConfig(), args.out / "dem", args.restart)
        if not args.skip_dem3d:
            check_output_folder(args.out / "dem3d")
            check_cube_resumable(cube, args.out / "dem3d", args.restart)
    except RunConflict as e:
        raise BadInput(str(e))
    print("cubestudy reproduce: Yu, Tung & Weng (2008) with embedded defaults", flush=True)
    run_fem(configs, args.out / "fem")
    s = run_test(DemConfig(), args.out / "dem", progress=lambda m: print(m, flush=True), restart=args.restart)
    print(
        f"[dem] E (Etan50) {s['E_Pa'] / 1e9:.3f} GPa (lab 3.269), peak {s['peak_stress_Pa'] / 1e6:.1f} MPa "
        f"(paper 33), strain at peak {s['strain_at_peak']:.4f}; cracks {s['cracks']['total']}; "
        f"{s['wall_time_s']:.1f} s -> {args.out / 'dem'}",
        flush=True,
    )
    if not args.skip_dem3d:
        reproduce_dem3d(cube, args.out / "dem3d", args.restart)
        reproduce_fem_dem3d(cube, args.out / "compare3d")
    from compare.studies.dimension import compare_dimensions
    from compare.studies.hotspots import compare_hotspots

    d = compare_dimensions(args.out / "dem", args.out / "compare")
    h = compare_hotspots(args.out / "dem", args.out / "compare")
    print(f"[compare] sigma_yy shape misfit, plane stress {d['misfit_rms']['plane_stress']:.3f} / plane strain "
          f"{d['misfit_rms']['plane_strain']:.3f} against DEM cell scatter {d['dem_cell_scatter_cv']:.3f}; "
          f"{100 * h['early_cracks_in_hot_spots']:.0f} % of the DEM's pre-peak cracks in the FEM's hottest "
          f"10 % -> {args.out / 'compare'}", flush=True)
    if not args.skip_plastic:
        start = time.perf_counter()
        run_plastic([FemConfig(bc=bc, cells=PLASTIC_CELLS, palette=args.palette) for bc in PAPER_CONDITIONS],
                    PlasticConfig(), args.out / "fem-plastic")
        print(f"[fem plastic] {time.perf_counter() - start:.1f} s -> {args.out / 'fem-plastic'}", flush=True)
    if not args.skip_damage:
        reproduce_damage(args)
    if not args.skip_sweeps:
        reproduce_sweeps(args)
    reproduce_reconciliation(args.out)
    reproduce_diagnosis(args)
    write_paper_table(args.out)
    if args.lab:
        draw_lab_beside(args.lab, args.out)
    write_report(args.out, shlex.join(["cubestudy", *args.argv]))
    return 0


def draw_lab_beside(paths: list[Path], out: Path) -> None:
    """Process lab records into out/lab and draw their curves beside FEM and DEM (out/compare/curves-lab.png).

    Parameters
    ----------
    paths : list of Path
        Lab files or folders.
    out : Path
        The results folder of ``cubestudy reproduce``.

    Raises
    ------
    BadInput
        A path is missing, or the FEM or DEM results it is drawn beside are.
    """
    from compare.lab.processing import run_lab
    from compare.studies.reconcile import fem_measures, measured_strength_curves, plot_with_measured

    check_lab_paths(paths)
    for needed in (out / "fem" / "fixed" / "summary.json", out / "dem" / "curve.csv"):
        if not needed.exists():
            raise BadInput(f"--lab: {needed} not found: run cubestudy reproduce --out {out} first")
    s, results = run_lab(paths, out / "lab", keep_results=True)
    curves = measured_strength_curves(results)
    plot_with_measured(out / "compare" / "curves-lab.png", out / "dem", fem_measures(out / "fem" / "fixed"), curves)
    print(f"[lab] {s['n_specimens']} specimens ({len(curves)} strength curves drawn), {len(s['bad_files'])} bad "
          f"files -> {out / 'lab'}", flush=True)


def write_report(out: Path, command: str) -> Path:
    """Write ``out/index.html`` (``reports.main.build_report``) and print where it is.

    Parameters
    ----------
    out : Path
        The results folder.
    command : str
        The command line, recorded in the report.

    Returns
    -------
    Path
        The report.
    """
    from reports.main import build_report

    path = build_report(out, command_line=command)
    print(f"[report] {path} (open it in a browser; the folder is self-contained)", flush=True)
    return path


def cmd_report(args: argparse.Namespace) -> int:
    """``cubestudy report``: write ``--out/index.html`` (with ``--lab``, the lab curves first).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (bad input raises ``BadInput``, turned into 2 by ``main``).
    """
    if not args.out.is_dir():
        raise BadInput(f"--out {args.out}: no such results folder (run cubestudy reproduce --out {args.out})")
    check_lab_paths(args.lab)
    check_output_folder(args.out)
    if args.lab:
        draw_lab_beside(args.lab, args.out)
    write_report(args.out, shlex.join(["cubestudy", *args.argv]))
    return 0


def reproduce_diagnosis(args: argparse.Namespace) -> None:
    """The paper's lab test diagnosed (what its crosshead E says about the specimen and kn); with --lab, the
    real-data checks first, whose fitted machine compliance the paper's diagnosis then assumes.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``lab``).
    """
    from compare.gap.paper_record import diagnose_paper

    say = lambda m: print(m, flush=True) if m.startswith(("[", "emod check", "strength ratio")) else None
    start = time.perf_counter()
    if args.lab:
        run_lab_checks(args.lab, args.out / "diagnosis", lambda m: print(m, flush=True))
    else:
        r = diagnose_paper(args.out / "diagnosis" / "paper", None, say)
        write_pages(args.out / "diagnosis")
        print(f"[diagnose] paper: E_specimen >= {r['conclusion']['E_specimen_lower_bound_Pa'] / 1e9:.3f} GPa (no "
              f"upper bound from one crosshead record)", flush=True)
    print(f"[diagnose] {time.perf_counter() - start:.1f} s -> {args.out / 'diagnosis'}", flush=True)


def reproduce_damage(args: argparse.Namespace) -> None:
    """The paper's brittle-damage re-run and the two variants that explain its flattening
    (compare.studies.damage_variants).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``).
    """
    from compare.studies.damage_variants import compare_damage, run_variants

    start = time.perf_counter()
    run_variants(args.out / "fem-damage", progress=lambda m: print(m, flush=True))
    d = compare_damage(args.out / "fem-damage", args.out / "fem" / "fixed", args.out / "dem", args.out / "compare")
    flat = {name: v["flattening"]["platen_layers_flatten"] for name, v in d["variants"].items()}
    print(f"[fem damage] platen layers flatten: {', '.join(f'{k} {v}' for k, v in flat.items())}; "
          f"{time.perf_counter() - start:.1f} s -> {args.out / 'fem-damage'}", flush=True)


CUBE_SEEDS = [1, 2]
"""Seeds of the 3-D calibration in reproduce: two packings, run side by side on the two cores."""


def reproduce_sweeps(args: argparse.Namespace) -> None:
    """The paper's four studies and its calibration (3 seeds; quick 3 cm specimen, or the paper's 5 cm with
    --full), cached.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``full``, ``workers``: at least 1, checked by the parser).
    """
    import os

    from compare.runs import Backend
    from compare.studies.calibration import LAB, Model, calibrate
    from compare.studies.sweeps import STUDIES, build_sweep, run_sweep

    backend = Backend("local", workers=args.workers or os.cpu_count() or 1)
    seeds = [1, 2, 3]
    quiet = lambda m: print(m, flush=True) if m.startswith(("[", "calibrate")) or "runs," in m else None
    size = "paper" if args.full else "quick"
    for study in STUDIES:
        start = time.perf_counter()
        fit = run_sweep(build_sweep(study, size, seeds), args.out / f"sweep-{study}", backend, quiet)
        print(f"[sweep {study}] {fit['runs']} runs in {time.perf_counter() - start:.1f} s", flush=True)
    start = time.perf_counter()
    r = calibrate(LAB["E_Pa"], LAB["strength_Pa"], 20.0, seeds, size, args.out / "calibrate", backend, progress=quiet)
    print(f"[calibrate] kn {r['found']['kn_N_m']:.4g} N/m, bond {r['found']['bond_N']:.4g} N per m in "
          f"{time.perf_counter() - start:.1f} s", flush=True)
    reproduce_calibrated(r, args.out / "dem-calibrated")
    if not args.skip_dem3d:
        start = time.perf_counter()
        model = Model(dim=3, size="default" if args.full else "quick")
        r = calibrate(LAB["E_Pa"], LAB["strength_Pa"], 20.0, CUBE_SEEDS, model, args.out / "calibrate3d", backend,
                      progress=quiet)
        print(f"[calibrate 3-D] kn {r['found']['kn_N_m']:.4g} N/m, bond {r['found']['bond_N']:.4g} N per contact "
              f"({'converged' if r['converged'] else 'NOT converged'}) in {time.perf_counter() - start:.1f} s",
              flush=True)
        reproduce_calibrated_cube(r, args.out / "dem3d-calibrated")


def reproduce_calibrated_cube(calibration: dict, out: Path) -> None:
    """The calibrated 3-D cube as a run with its files (its curve drawn beside the lab), resumed where it is
    there; a run there of another configuration (an older calibration) is redone, and said so.

    Parameters
    ----------
    calibration : dict
        The content of the 3-D ``calibration.json``.
    out : Path
        Its folder (``DIR/dem3d-calibrated``).
    """
    from compare.studies.calibration import calibrated_config
    from dem.run import RunConflict
    from dem.spheres.run import run_cube

    config = calibrated_config(calibration)
    restart = False
    try:
        check_cube_resumable(config, out, restart=False)
    except RunConflict as e:
        print(f"[dem3d calibrated] {e}: redone with the calibration's kn and bond", flush=True)
        restart = True
    start = time.perf_counter()
    s = run_cube(config, out, progress=lambda _: None, restart=restart)
    E = f"{s['E_Pa'] / 1e9:.3f} GPa" if s["E_Pa"] else "none"
    print(f"[dem3d calibrated] E (Etan50) {E} (target 3.269), peak {s['peak_stress_Pa'] / 1e6:.1f} MPa (target 33), "
          f"seed {config.seed}; {time.perf_counter() - start:.1f} s -> {out}", flush=True)


def reproduce_calibrated(calibration: dict, out: Path) -> None:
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
        print(f"[dem calibrated] {e}: redone with the calibration's kn and bond", flush=True)
        restart = True
    s = run_test(config, out, progress=lambda _: None, restart=restart)
    print(f"[dem calibrated] E (Etan50) {s['E_Pa'] / 1e9:.3f} GPa (target 3.269), peak "
          f"{s['peak_stress_Pa'] / 1e6:.1f} MPa (target 33), seed {config.seed}; {s['wall_time_s']:.1f} s -> {out}",
          flush=True)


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


def reproduce_dem3d(config: CubeConfig, out: Path, restart: bool) -> None:
    """The 3-D bonded-sphere cube (``dem.spheres.run.run_cube``), resumed where it is there; one summary line.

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

    s = run_cube(config, out, progress=lambda m: print(m, flush=True) if m.startswith("genesis: ") else None,
                 restart=restart)
    print(summary_line(s, out).replace("[dem --dim 3]", "[dem3d]", 1), flush=True)


def reproduce_fem_dem3d(cube: CubeConfig, out: Path) -> None:
    """The 3-D DEM beside the 3-D FEM under the three platen conditions, and the 2-D DEM beside the 3-D one
    (``compare.studies.fem_dem3d``); one summary line.

    Parameters
    ----------
    cube : CubeConfig
        The cube of ``reproduce_dem3d`` (its size preset; the study makes its own genesis of it).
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
    print(f"[compare 3-D] {'; '.join(parts)}; {time.perf_counter() - start:.1f} s -> {out}", flush=True)


def reproduce_reconciliation(out: Path) -> None:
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
    print(f"[compare] E (GPa): {gpa}; strength (MPa; FEM: onset): {mpa}", flush=True)


def write_paper_table(out: Path) -> None:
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
        print(f"  {r['what']}: paper {format_value(r['paper'], r['unit'])}, workbench "
              f"{format_value(r['workbench'], r['unit'])}{diff} [{r['status']}]", flush=True)
    print(f"[paper] {len(rows)} numbers -> {out / 'paper_vs_workbench.csv'}", flush=True)


