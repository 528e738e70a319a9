"""``cubestudy sweep`` and ``cubestudy calibrate``: the paper's parametric studies and the calibration of the DEM,
as cached runs on dask."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pydantic import ValidationError

from compare.paper import paper_value
from dem.params import DemConfig
from dem.spheres.params import CubeConfig

from .dem import DEM_FLAGS
from .dem3d import CUBE_FLAGS
from .inputs import BadInput, check_output_folder, check_scheduler, describe, floats, number

SWEPT_FLAGS = {
    "kn": dict.fromkeys(("kn_N_m", "ks_N_m", "wall_kn_N_m", "wall_ks_N_m"), "--values"),
    "friction": {"friction_deg": "--values"},
    "bond": dict.fromkeys(("bond_normal_N", "bond_shear_N"), "--values"),
    "surface": {"friction_deg": "--friction-values", "bond_normal_N": "--bond-values", "bond_shear_N": "--bond-values"},
}
"""Each study's swept DemConfig fields and the flag that gives them (named in a message about their values)."""


def add_run_arguments(p: argparse.ArgumentParser, default_out: str) -> None:
    """Add the flags shared by ``sweep`` and ``calibrate``: the specimen, the seeds, the backend and ``--out``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser.
    default_out : str
        The default of ``--out``.
    """
    p.add_argument("--size", default="quick", help="specimen: quick (3 cm, about 670 disks, seconds per run; default) "
                   "| paper (the paper's 5 cm specimen, about 2900 disks, about 25 s per run)")
    p.add_argument("--seeds", type=number("seeds", "count", ge=1, le=1000, integer=True), default=3,
                   help="seeds per point (default 3): the scatter shown as error bars")
    p.add_argument("--workers", type=number("workers", "count", ge=1, le=1024, integer=True),
                   help="worker processes of the embedded dask LocalCluster (default: cores)")
    p.add_argument("--scheduler", help="address of an existing dask scheduler (tcp://host:8786) instead of a local "
                   "cluster; it must accept a connection within a few seconds")
    p.add_argument("--serial", action="store_true", help="run in this process, one run after another (debugging)")
    p.add_argument("--out", type=Path, default=Path(default_out), help=f"output folder (default {default_out})")


def add_parser(sub) -> None:
    """The sweep and calibrate sub-commands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``cubestudy`` sub-parsers.
    """
    sw = sub.add_parser(
        "sweep",
        help="the paper's parametric studies: kn (Fig. 12), friction (13), bond (14), surface (15), on dask",
        description=(
            "Run one parametric study of the DEM specimen as independent cached tasks (an embedded dask "
            "LocalCluster by default) and write DIR/sweep.csv (inputs, seed, E_Pa, peak_stress_Pa, "
            "strain_at_peak, cracks, wall time), DIR/fit.json and PNG plots with error bars over seeds. "
            "Rerunning resumes: cached runs (DIR/cache) are not computed again."
        ),
    )
    sw.add_argument("study", help="kn | friction | bond | surface")
    sw.add_argument("--values", help="comma-separated values of the swept input (kn in N/m, friction in deg, "
                    "bond in N per m of thickness); default: the paper's ranges")
    sw.add_argument("--friction-values", help="surface: friction angles in deg, comma-separated")
    sw.add_argument("--bond-values", help="surface: bond strengths in N per m of thickness, comma-separated")
    add_run_arguments(sw, default_out="results/sweep")
    sw.set_defaults(handler=cmd_sweep)
    cal = sub.add_parser(
        "calibrate",
        help="find kn and bond strength for a target E and strength (default: the paper's lab values)",
        description=(
            "Inverse calibration at a fixed friction angle: kn from the model's measured E-kn line, then a "
            "secant iteration on the bond strength for the target strength. Writes DIR/calibration.json and "
            "DIR/calibration.png."
        ),
    )
    cal.add_argument("--dim", type=int, choices=(2, 3), default=2,
                     help="2: the 2-D disks (default); 3: the 3-D bonded-sphere cube (--size quick, about 2000 "
                          "spheres, or default, about 8000; kn per contact in N/m, bond in N)")
    cal.add_argument("--E", type=number("E_Pa", "Pa", gt=0, le=1e13), default=paper_value("lab_E"),
                     help=f"target Young's modulus in Pa (default {paper_value('lab_E'):g}, the paper's lab)")
    cal.add_argument("--strength", type=number("strength_Pa", "Pa", gt=0, le=1e10), default=paper_value("lab_strength"),
                     help=f"target strength in Pa (default {paper_value('lab_strength'):g}, the paper's lab)")
    cal.add_argument("--friction-angle", type=float, default=paper_value("dem_friction"),
                     help=f"inter-particle friction in deg (default {paper_value('dem_friction'):g}, the paper's)")
    cal.add_argument("--tolerance", type=number("tolerance", "dimensionless", gt=0, le=0.5), default=0.02,
                     help="relative tolerance on the strength, 1 (default 0.02)")
    cal.add_argument("--max-iterations", type=number("max_iterations", "count", ge=1, le=1000, integer=True), default=8,
                     help="secant iterations at most (default 8)")
    cal.add_argument("--start", nargs=2, metavar=("KN", "BOND"), type=number("start", "N/m, N", gt=0, le=1e13),
                     help="warm start from an earlier calibration: kn in N/m and bond strength in N (per m of "
                          "thickness in 2-D) of the first iterate, without the E-kn probes (default: the probes)")
    add_run_arguments(cal, default_out="results/calibrate")
    cal.set_defaults(handler=cmd_calibrate)


def backend_of(args: argparse.Namespace):
    """The run backend chosen on the command line (raises BadInput).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``size``, ``seeds``, ``workers``, ``scheduler``, ``serial``).

    Returns
    -------
    Backend
        Serial, an existing scheduler, or a local cluster of ``--workers`` (default: the cores).

    Raises
    ------
    BadInput
        An unknown ``--size``; ``--serial`` with ``--scheduler``, ``--workers`` with either; a scheduler that does
        not answer.
    """
    import os

    from compare.runs import Backend

    sizes = ("quick", "default") if getattr(args, "dim", 2) == 3 else ("quick", "paper")
    if args.size not in sizes:
        raise BadInput(f"size (--size) = {args.size!r} is not allowed: one of {', '.join(sizes)} [unit: no unit]")
    if args.serial and args.scheduler:
        raise BadInput("--serial and --scheduler exclude each other")
    if args.workers is not None and (args.serial or args.scheduler):
        raise BadInput(f"--workers: not used with {'--serial' if args.serial else '--scheduler'} (the local "
                       "cluster's worker processes)")
    if args.serial:
        return Backend("serial")
    if args.scheduler:
        check_scheduler(args.scheduler)
        return Backend("scheduler", address=args.scheduler)
    return Backend("local", workers=args.workers or os.cpu_count() or 1)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``cubestudy sweep``: run one parametric study into ``--out`` and print its fit.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (bad input raises ``BadInput``, turned into 2 by ``main``).
    """
    from compare.studies.sweeps import STUDIES, build_sweep, run_sweep

    if args.study not in STUDIES:
        raise BadInput(f"study = {args.study!r} is not allowed: one of {', '.join(STUDIES)} [unit: no unit]")
    if args.study != "surface":
        stray = [flag for flag in ("--friction-values", "--bond-values") if getattr(args, flag[2:].replace("-", "_"))]
        if stray:
            raise BadInput(f"{', '.join(stray)}: options of the surface study, not used by sweep {args.study} "
                           "(its values are --values)")
    backend = backend_of(args)
    surface = None
    if args.study == "surface":
        if args.values:
            raise BadInput("--values is for the 1-D studies; the surface takes --friction-values and --bond-values")
        from compare.studies.sweeps import DEFAULT_SURFACE

        surface = {"friction_deg": floats(args.friction_values, "--friction-values") or DEFAULT_SURFACE["friction_deg"],
                   "bond_N": floats(args.bond_values, "--bond-values") or DEFAULT_SURFACE["bond_N"]}
    try:
        sweep = build_sweep(args.study, args.size, list(range(1, args.seeds + 1)), floats(args.values, "--values"), surface)
    except ValidationError as e:
        raise BadInput(describe(e, DemConfig, SWEPT_FLAGS[args.study]))
    check_output_folder(args.out)
    start = time.perf_counter()
    fit = run_sweep(sweep, args.out, backend, progress=lambda m: print(m, flush=True))
    keys = {"kn": ("slope", "R2"), "friction": ("slope", "R2"), "bond": ("slope", "R2"), "surface": ("verdict",)}[args.study]
    print(f"[sweep {args.study}] {fit['runs']} runs ({fit['computed_now']} computed) in "
          f"{time.perf_counter() - start:.1f} s: " + ", ".join(f"{k} {fit[k]}" for k in keys) + f" -> {args.out}",
          flush=True)
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    """``cubestudy calibrate``: find kn and bond strength into ``--out`` and print them.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (bad input raises ``BadInput``, turned into 2 by ``main``).
    """
    from compare.studies.calibration import Model, calibrate

    backend = backend_of(args)
    kind, flags = (CubeConfig, CUBE_FLAGS) if args.dim == 3 else (DemConfig, DEM_FLAGS)
    model = Model(dim=args.dim, size=args.size)
    try:
        kind(friction_deg=args.friction_angle)
    except ValidationError as e:
        raise BadInput(describe(e, kind, flags))
    try:
        if args.start:
            model.config(*args.start, seed=1, friction_deg=args.friction_angle)
    except ValidationError as e:
        at_start = {name: f"--start {'BOND' if name.startswith('bond') else 'KN'}" for name in
                    ("kn_N_m", "ks_N_m", "wall_kn_N_m", "wall_ks_N_m", "bond_normal_N", "bond_shear_N")}
        raise BadInput(describe(e, kind, {**flags, **at_start}))
    check_output_folder(args.out)
    r = calibrate(args.E, args.strength, args.friction_angle, list(range(1, args.seeds + 1)), model, args.out,
                  backend, tolerance=args.tolerance, max_iterations=args.max_iterations,
                  progress=lambda m: print(m, flush=True), start=tuple(args.start) if args.start else None)
    f, a = r["found"], r["achieved"]
    found = (f"kn = {f['kn_N_m']:.4g} N/m, bond = {f['bond_N']:.4g} N/m (paper: 9e8, 2.2e4)" if args.dim == 2 else
             f"kn = {f['kn_N_m']:.4g} N/m per contact, bond = {f['bond_N']:.4g} N (3-D cube, {args.size})")
    print(f"[calibrate] {found}: E "
          f"{a['E_Pa'] / 1e9:.3f} +- {a['E_sd_Pa'] / 1e9:.3f} GPa, strength {a['strength_Pa'] / 1e6:.2f} +- "
          f"{a['strength_sd_Pa'] / 1e6:.2f} MPa; {r['model_runs']} runs; converged {r['converged']} -> {args.out}",
          flush=True)
    return 0


