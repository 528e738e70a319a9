"""``cubestudy reproduce`` (the paper's study end to end with its embedded defaults) and ``cubestudy report`` (the
self-contained HTML report of a results folder)."""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path

from pydantic import ValidationError

from dem.params import DemConfig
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
            "DIR/compare, the four parametric studies and the calibration (quick 3 cm specimen; --full for the "
            "paper's 5 cm), paper_vs_workbench.csv, and the self-contained report DIR/index.html. Rerunning "
            "resumes: finished runs are reused."
        ),
    )
    rep.add_argument("--out", type=Path, default=Path("results/reproduce"), help="output folder (default results/reproduce)")
    rep.add_argument("--full", action="store_true",
                     help="sweeps and calibration on the paper's 5 cm specimen instead of the quick 3 cm one "
                          "(171 runs, about 17 s each on 2 workers: 43 min end to end on 2 cores instead of 8)")
    rep.add_argument("--lab", nargs="+", type=Path,
                     help="measured lab records (files or folders) to draw beside FEM and DEM in the report")
    rep.add_argument("--palette", default="paper", help="slice colours: paper (default) | continuous")
    rep.add_argument("--restart", action="store_true", help="redo the DEM test instead of resuming it")
    rep.add_argument("--skip-sweeps", action="store_true", help="leave out the sweeps and the calibration (about 5 min)")
    rep.add_argument("--skip-plastic", action="store_true",
                     help=f"leave out the FEM limit loads of a perfectly plastic concrete ({PLASTIC_CELLS}^3, "
                          "about 30 s)")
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

    if args.skip_sweeps:
        stray = ["--workers"] * (args.workers is not None) + ["--full"] * args.full
        if stray:
            raise BadInput(f"{', '.join(stray)}: options of the sweeps and the calibration, not used with --skip-sweeps")
    check_lab_paths(args.lab)
    check_output_folder(args.out)
    check_output_folder(args.out / "dem")
    try:
        check_resumable(DemConfig(), args.out / "dem", args.restart)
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
    from compare.studies.dimension import compare_dimensions
    from compare.studies.hotspots import compare_hotspots
    from compare.studies.reconcile import reconcile

    rec = reconcile(args.out / "fem" / "fixed", args.out / "dem", args.out / "compare")["table"]
    print(f"[compare] E lab / FEM fixed / DEM: {rec['E_Pa']['lab'] / 1e9:.3f} / {rec['E_Pa']['fem'] / 1e9:.3f} / "
          f"{rec['E_Pa']['dem'] / 1e9:.3f} GPa; strength lab / FEM onset / DEM peak: "
          f"{rec['strength_Pa']['lab'] / 1e6:.1f} / {rec['strength_Pa']['fem'] / 1e6:.1f} / "
          f"{rec['strength_Pa']['dem'] / 1e6:.1f} MPa", flush=True)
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

    say = lambda m: print(m, flush=True) if m.startswith(("[", "emod check", "strength ratio")) else None  # noqa: E731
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
    from compare.studies.calibration import LAB, calibrate
    from compare.studies.sweeps import STUDIES, build_sweep, run_sweep

    backend = Backend("local", workers=args.workers or os.cpu_count() or 1)
    seeds = [1, 2, 3]
    quiet = lambda m: print(m, flush=True) if m.startswith(("[", "calibrate")) or "runs," in m else None  # noqa: E731
    size = "paper" if args.full else "quick"
    for study in STUDIES:
        start = time.perf_counter()
        fit = run_sweep(build_sweep(study, size, seeds), args.out / f"sweep-{study}", backend, quiet)
        print(f"[sweep {study}] {fit['runs']} runs in {time.perf_counter() - start:.1f} s", flush=True)
    start = time.perf_counter()
    r = calibrate(LAB["E_Pa"], LAB["strength_Pa"], 20.0, seeds, size, args.out / "calibrate", backend, progress=quiet)
    print(f"[calibrate] kn {r['found']['kn_N_m']:.4g} N/m, bond {r['found']['bond_N']:.4g} N per m in "
          f"{time.perf_counter() - start:.1f} s", flush=True)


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


