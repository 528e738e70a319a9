"""``cubestudy reproduce`` (the paper's study end to end with its embedded defaults) and ``cubestudy report`` (the
self-contained HTML report of a results folder)."""

from __future__ import annotations

import argparse
import os
import shlex
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

from pydantic import ValidationError

from compare.runs import Backend
from dem.params import DemConfig
from dem.spheres.params import CubeConfig
from fem.params import PAPER_CONDITIONS, FemConfig
from reports.diagnosis import write_pages

from . import reproduce_steps as steps
from .diagnose import run_lab_checks
from .fem import PLASTIC_CELLS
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
            "8000), the four parametric studies and the calibration (quick 3 cm specimen and 2 seeds; --full for "
            "the paper's 5 cm and 3) with the calibrated DEM in DIR/dem-calibrated, the cube calibrated to the lab "
            "in DIR/dem3d-calibrated (the quick cube's recorded calibration, run and checked against the lab, and "
            "calibrated again in DIR/calibrate3d where it misses), paper_vs_workbench.csv, and the "
            "self-contained report DIR/index.html. The steps run side by side on one dask cluster of --workers "
            "processes. Rerunning resumes: finished runs are reused."
        ),
    )
    rep.add_argument("--out", type=Path, default=Path("results/reproduce"), help="output folder (default results/reproduce)")
    rep.add_argument("--full", action="store_true",
                     help="sweeps and calibration on the paper's 5 cm specimen with 3 seeds instead of the quick "
                          "3 cm one with 2 (171 runs, about 17 s each on 2 workers), and the default 3-D cube "
                          "(about 8000 spheres, calibrated from the E-kn probes) instead of the quick one")
    rep.add_argument("--lab", nargs="+", type=Path,
                     help="measured lab records (files or folders) to draw beside FEM and DEM in the report")
    rep.add_argument("--palette", default="paper", help="slice colours: paper (default) | continuous")
    rep.add_argument("--restart", action="store_true", help="redo the DEM test instead of resuming it")
    rep.add_argument("--skip-sweeps", action="store_true", help="leave out the sweeps and the calibrations, 2-D and 3-D")
    rep.add_argument("--skip-plastic", action="store_true",
                     help=f"leave out the FEM limit loads of a perfectly plastic concrete ({PLASTIC_CELLS}^3, "
                          "about 30 s)")
    rep.add_argument("--skip-dem3d", action="store_true",
                     help="leave out the 3-D bonded-sphere cube (quick: about 30 s)")
    rep.add_argument("--skip-damage", action="store_true",
                     help="leave out the FEM brittle-damage study past the peak (about 1-2 min)")
    rep.add_argument("--workers", type=number("workers", "count", ge=1, le=1024, integer=True),
                     help="dask worker processes the steps run on side by side (default: cores)")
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

    Every step that can run beside the others does, on one dask cluster of ``--workers`` processes
    (``arrange_steps``); the comparisons and the report follow in this process.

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
    from dem.run import RunConflict, check_resumable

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
            steps.check_cube_resumable(cube, args.out / "dem3d", args.restart)
    except RunConflict as e:
        raise BadInput(str(e))
    print("cubestudy reproduce: Yu, Tung & Weng (2008) with embedded defaults", flush=True)
    start = time.perf_counter()
    backend = Backend("local", workers=args.workers or os.cpu_count() or 1)
    print(f"[reproduce] the steps side by side on {backend.describe()}", flush=True)
    with ThreadPoolExecutor(max_workers=3) as chains, backend.session() as pool:
        waits = arrange_steps(args, configs, cube, pool, chains)
        for wait in waits:
            wait.result()  # the first failure stops the run (its error, as if run alone)
    print(f"[reproduce] the runs took {time.perf_counter() - start:.1f} s", flush=True)
    steps.compare_2d(args.out)
    if not args.skip_damage:
        steps.damage_comparison(args.out)
    steps.reconciliation(args.out)
    reproduce_diagnosis(args)
    steps.paper_table(args.out)
    if args.lab:
        draw_lab_beside(args.lab, args.out)
    write_report(args.out, shlex.join(["cubestudy", *args.argv]))
    print(f"[reproduce] {time.perf_counter() - start:.1f} s in all -> {args.out}", flush=True)
    return 0


PRIORITY = {"cube calibrated": 3, "tasks": 2, "calibration": 1, "sweeps": 0}
"""Dask priorities (higher first): the longest chain of dependent runs first, then the long single tasks, longest
first, so that the many short sweep runs fill the cores to the end."""


def arrange_steps(args: argparse.Namespace, configs: list[FemConfig], cube: CubeConfig, pool: Backend,
                  chains: ThreadPoolExecutor) -> list:
    """Start every step of the run on the cluster: the chains in threads (the 3-D calibrated cube, the 2-D
    calibration) and the single tasks, longest first; the sweeps in this thread, which returns when they are done.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``full``, ``restart``, ``palette``, the ``skip_*`` flags).
    configs : list of FemConfig
        The elastic FEM's three conditions.
    cube : CubeConfig
        The 3-D cube (quick, or default with ``--full``).
    pool : Backend
        The open session (``Backend.session``).
    chains : ThreadPoolExecutor
        Where the chains run.

    Returns
    -------
    list
        Futures of every step started, to wait on (``result()`` raises a step's error).
    """
    out, at = args.out, lambda step: replace(pool, priority=PRIORITY[step])
    waits = []
    if not args.skip_sweeps and not args.skip_dem3d:
        waits.append(chains.submit(steps.calibrated_cube, out, args.full, at("cube calibrated")))
    if not args.skip_sweeps:
        waits.append(chains.submit(steps.calibration_2d, out, args.full, at("calibration")))
    tasks = at("tasks")
    if not args.skip_damage:
        waits.append(tasks.submit(steps.damage_variants, out / "fem-damage"))
    waits.append(tasks.submit(steps.dem_test, out / "dem", args.restart))
    if not args.skip_dem3d:
        waits.append(tasks.submit(steps.fem_dem3d, cube, out / "compare3d"))
    if not args.skip_plastic:
        waits.append(tasks.submit(steps.plastic_study, [FemConfig(bc=bc, cells=PLASTIC_CELLS, palette=args.palette)
                                                         for bc in PAPER_CONDITIONS], out / "fem-plastic"))
    if not args.skip_dem3d:
        waits.append(tasks.submit(steps.dem3d_test, cube, out / "dem3d", args.restart))
    waits.append(tasks.submit(steps.fem_study, configs, out / "fem"))
    if not args.skip_sweeps:
        steps.sweeps(out, args.full, at("sweeps"))
    return waits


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
