"""``cubestudy diagnose``: the sim-to-real diagnosis of lab records, its blind twins (``--validate``), the paper's
lab test (``--paper``) and the real-data checks (``--lab-checks``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from compare.paper import paper_value
from reports.diagnosis import write_pages
from reports.twins import write_twins_page

from .inputs import (
    GEOMETRY_FLAGS,
    BadInput,
    add_geometry_arguments,
    check_lab_paths,
    check_output_folder,
    geometry_overrides,
    number,
)

PAPER_CROSSHEAD_COMPLIANCE_M_N = 1 / (paper_value("lab_E") * paper_value("cube_side"))
"""1 / k of the paper's crosshead record, k = E A / L of its 5 cm cube (m/N): a machine compliance this large would
take all of the record's deflection (``compare.gap.paper_record``: E_specimen -> infinity)."""

MODE_OPTIONS = {
    **dict.fromkeys(("--sim", "--train", "--effects", "--features", "--nu", "--threshold", "--hide-extensometers",
                     "--no-bootstrap", *GEOMETRY_FLAGS.values()), ("lab",)),
    **dict.fromkeys(("--cases", "--costly-cases", "--brackets", "--seed", "--twins", "--dem-size"), ("validate",)),
    "--compliance": ("paper",),
    "--workers": ("lab", "validate"),
}
"""The options that apply to some modes only (``--lab``, ``--validate``, ``--paper``, ``--lab-checks``), and those
modes: given with another mode, they are refused, not ignored."""


def add_parser(sub) -> None:
    """The diagnose sub-command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``cubestudy`` sub-parsers.
    """
    dg = sub.add_parser(
        "diagnose",
        help="where simulation and lab disagree, which unmodelled effect causes it, how far the gap shrinks",
        description=(
            "Diagnose the sim-to-real gap (compare.gap.diagnose): the same curve features on both sides and the share "
            "of the misfit per phase (where), every candidate effect of compare.gap.effects fitted and ranked by BIC "
            "(which), misfit before/after on the fitted and the held-out records (how far). Writes "
            "DIR/diagnosis.json and DIR/diagnosis.html. Without --sim the model is the linear-elastic FEM of each "
            "record's own specimen. --validate: blind synthetic twins (confusion matrix, parameter recovery); "
            "--paper: the paper's 5 cm cube; --lab-checks DATA: the real-data checks (E-modulus runs with the "
            "extensometers hidden, the cube/cylinder strength ratio) and the paper with the fitted compliance."
        ),
    )
    mode = dg.add_mutually_exclusive_group(required=True)
    mode.add_argument("--lab", nargs="+", type=Path, help="lab files or folders to diagnose")
    mode.add_argument("--validate", action="store_true", help="diagnose blind synthetic twins of every effect")
    mode.add_argument("--paper", action="store_true", help="the paper's lab test (E = 3.269 GPa from the crosshead)")
    mode.add_argument("--lab-checks", type=Path, metavar="DATA",
                      help="folder of lab records (e.g. ../shared/data/bam-7188): the real-data checks")
    dg.add_argument("--sim", type=Path, help="FEM or DEM result folder, or a curve CSV (strain,stress_Pa); default: "
                    "the FEM of each record's specimen")
    dg.add_argument("--train", nargs="+", metavar="PATTERN",
                    help="records to fit (file names or glob patterns, e.g. 'M01/*'); the rest are held out "
                         "(default: all fitted, 4-fold cross-validation for the held-out numbers)")
    dg.add_argument("--effects", nargs="+", metavar="NAME", help="candidate effects to try (default: all that apply)")
    dg.add_argument("--features", nargs="+", metavar="NAME", help="features to compare (default: all on both sides)")
    dg.add_argument("--nu", type=number("nu", "dimensionless", ge=0, lt=0.5),
                    help="Poisson's ratio of the FEM specimens, 1 (default 0.2)")
    dg.add_argument("--threshold", type=number("threshold", "dimensionless BIC difference", ge=0, le=1e6),
                    help="BIC score from which an effect is diagnosed (default 10: 'very strong')")
    dg.add_argument("--hide-extensometers", action="store_true", help="hide the extensometers of every record")
    dg.add_argument("--no-bootstrap", action="store_true", help="skip the bootstrap over specimens")
    dg.add_argument("--cases", type=number("cases", "count", ge=1, le=10000, integer=True),
                    help="--validate: twins per kind (default 50: enough to tell a coverage of 90 %% from 80 %% or 97 %%)")
    dg.add_argument("--costly-cases", type=number("costly_cases", "count", ge=1, le=10000, integer=True),
                    help="--validate: twins per kind re-run on the DEM (dem_friction, heterogeneity, loading_rate, "
                         "dem_packing; default: --cases)")
    dg.add_argument("--brackets", action="store_true",
                    help="--validate: also re-run each DEM twin at -+10 %% of its value (whether the DEM itself "
                         "resolves it within 10 %%)")
    dg.add_argument("--seed", type=number("seed", "dimensionless", ge=0, le=2**31 - 1, integer=True),
                    help="--validate: seed of the twins (default 0)")
    dg.add_argument("--twins", nargs="+", metavar="KIND", help="--validate: the kinds of twin (default all)")
    dg.add_argument("--dem-size", choices=("quick", "paper"),
                    help="--validate: the DEM specimen of the twins made on the DEM: quick (3 cm, about 670 disks; "
                         "default) or paper (5 cm, about 2900 disks, about 40 s a run)")
    dg.add_argument("--compliance", type=number("compliance_m_N", "m/N", ge=0, lt=PAPER_CROSSHEAD_COMPLIANCE_M_N),
                    metavar="M_PER_N", help="--paper: a machine compliance to assume (m/N), e.g. one fitted by "
                    f"--lab-checks; below the paper's crosshead compliance 1/k = {PAPER_CROSSHEAD_COMPLIANCE_M_N:.4g} m/N")
    dg.add_argument("--workers", type=number("workers", "count", ge=1, le=1024, integer=True),
                    help="--lab, --validate: dask worker processes for DEM re-simulations (default: cores)")
    add_geometry_arguments(dg)
    dg.add_argument("--out", type=Path, default=Path("results/diagnosis"), help="output folder (default results/diagnosis)")
    dg.set_defaults(handler=cmd_diagnose)


def cmd_diagnose(args: argparse.Namespace) -> int:
    """``cubestudy diagnose``: the diagnosis, the twins, the paper or the real-data checks into ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (bad input raises ``BadInput``, turned into 2 by ``main``).
    """
    import os

    from compare.runs import Backend

    check_diagnose_input(args)
    check_output_folder(args.out)
    backend = Backend("local", workers=args.workers or os.cpu_count() or 1)
    say = lambda m: print(m, flush=True)
    try:
        if args.validate:
            from compare.gap.validate.twins import CASES, validate

            r = validate(CASES if args.cases is None else args.cases, args.seed or 0, args.out, args.twins, backend,
                         say, dem_size=args.dem_size or "quick", costly_cases=args.costly_cases, brackets=args.brackets)
            for kind, k in r["per_kind"].items():
                cov = k["coverage"].get(k["primary"]) if k["primary"] else None
                text = ("" if cov is None else f"coverage of the 90 % interval ({k['primary']}) {cov['inside']}/"
                        f"{cov['n']} (Clopper-Pearson 90 % {cov['clopper_pearson_pct'][0]:.0f}-"
                        f"{cov['clopper_pearson_pct'][1]:.0f} %); ")
                right = k["named_right_when_resolvable_pct"]
                text += (f"right effect named in {k['named_right_when_resolvable_count']}/{k['resolvable_count']} "
                         "resolvable" + ("" if right is None else f" ({right:.0f} %)") + "; ")
                text += f"wrong effect in {k['wrong_effect_count']}/{k['n']}; cannot tell in {k['cannot_tell_count']}"
                print(f"[diagnose] twins {kind}: {text}", flush=True)
            print(f"[diagnose] confusion matrix and recovery -> {write_twins_page(args.out)}", flush=True)
            return 0
        if args.paper:
            from compare.gap.paper_record import diagnose_paper

            r = diagnose_paper(args.out, args.compliance, say)
            write_pages(args.out)
            print(f"[diagnose] paper: E_specimen >= {r['conclusion']['E_specimen_lower_bound_Pa'] / 1e9:.3f} GPa; "
                  f"{r['diagnosis']['verdict']['text']} -> {args.out / 'paper.json'}", flush=True)
            return 0
        if args.lab_checks:
            run_lab_checks([args.lab_checks], args.out, say)
            return 0
        from compare.gap.diagnose import diagnose

        given = {k: v for k, v in (("nu", args.nu), ("threshold", args.threshold)) if v is not None}
        r = diagnose(args.lab, sim=args.sim, train=args.train, out=args.out, progress=say, effects=args.effects,
                     features_used=args.features, backend=backend, extensometers=not args.hide_extensometers,
                     uncertainty=not args.no_bootstrap, overrides=geometry_overrides(args), **given)
    except ValueError as e:  # the diagnosis's own input checks (no usable record, an unknown pattern, ...)
        raise BadInput(str(e))
    write_pages(args.out)
    print(f"[diagnose] {r['verdict']['text']} -> {args.out / 'diagnosis.html'}", flush=True)
    for m in r.get("messages", []):
        print(f"  note: {m}", flush=True)
    return 0


def check_diagnose_input(args: argparse.Namespace) -> None:
    """Every option of ``cubestudy diagnose`` checked before the output folder is made (raises BadInput): the
    options of another mode, the effects, features, twin kinds and ``--train`` patterns, the paths.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Raises
    ------
    BadInput
        An option given where it has no effect, an unknown name, a pattern that matches no file, a missing path,
        or ``--lab-checks`` that is not a folder.
    """
    from compare.gap import effects as fx
    from compare.gap.features import NAMES
    from compare.gap.validate.twin_makers import TWINS

    mode = next(m for m in ("lab", "validate", "paper", "lab_checks") if getattr(args, m))
    stray: dict[tuple, list[str]] = {}
    for flag, modes in MODE_OPTIONS.items():
        value = getattr(args, flag[2:].replace("-", "_"))
        if value not in (None, False) and mode not in modes:
            stray.setdefault(modes, []).append(flag)
    if stray:
        raise BadInput("; ".join(f"{', '.join(flags)}: options of {' and '.join('--' + m for m in modes)}, not used "
                                 f"with --{mode.replace('_', '-')}" for modes, flags in stray.items()))
    for name, given, known in (("effects", args.effects, fx.EFFECTS), ("features", args.features, NAMES),
                               ("twins", args.twins, TWINS)):
        unknown = sorted(set(given or []) - set(known))
        if unknown:
            raise BadInput(f"{name} (--{name}) = {', '.join(unknown)} is not allowed: one of {', '.join(known)}")
    if args.sim is not None and not args.sim.exists():
        raise BadInput(f"--sim {args.sim}: no such result folder or curve file")
    check_lab_paths(args.lab or ([args.lab_checks] if args.lab_checks else None))
    if args.lab_checks is not None and not args.lab_checks.is_dir():
        raise BadInput(f"--lab-checks {args.lab_checks}: not a folder (a folder of lab records, e.g. "
                       "../shared/data/bam-7188)")
    if args.train:
        check_train_patterns(args.train, args.lab)


def check_train_patterns(patterns: list[str], paths: list[Path]) -> None:
    """Every ``--train`` pattern must match a file of the ``--lab`` paths (raises BadInput).

    Parameters
    ----------
    patterns : list of str
        File names or glob patterns (``compare.gap.records.select``).
    paths : list of Path
        The lab files and folders.

    Raises
    ------
    BadInput
        A pattern that matches none of the files.
    """
    from compare.gap.records import record_keys, select

    files = [f for p in paths for f in ([p] if p.is_file() else sorted(p.rglob("*"))) if f.is_file()]
    keys = {key: str(path) for path, key in record_keys(files).items()}
    for pattern in patterns:
        try:
            select(keys, [pattern])
        except ValueError:
            raise BadInput(f"train (--train) = {pattern!r} is not allowed: it matches none of the {len(files)} files "
                           "of --lab (a file name or glob pattern, e.g. 'M01/*') [unit: no unit]")


def run_lab_checks(data: list[Path], out: Path, say) -> dict:
    """The real-data checks of the diagnosis and the paper diagnosed with the compliance they fitted.

    Parameters
    ----------
    data : list of Path
        Folders or files of lab records (E-modulus runs and strength tests).
    out : Path
        The output folder: ``emod/``, ``ratio/`` and ``paper/`` below it.
    say : callable
        Receives one-line progress messages.

    Returns
    -------
    dict
        ``emod`` (``emod_check``), ``ratio`` (``strength_ratio_check``) and ``paper`` (``diagnose_paper``).
    """
    from compare.gap.paper_record import diagnose_paper
    from compare.gap.validate.emod import emod_check
    from compare.gap.validate.strength_ratio import strength_ratio_check
    from compare.studies.cube_cylinder import limit_studies

    emod = emod_check(data, out / "emod", progress=say)
    split = emod["split"]
    print(f"[diagnose] E-modulus runs: compliance fitted on {', '.join(split['train'])}; held out "
          f"{', '.join(split['held_out'])}: RMS error of E_specimen against the lab XML "
          f"{split.get('rms_error_pct', float('nan')):.1f} %; leave one out RMS "
          f"{emod['leave_one_out']['rms_error_pct']:.1f} %", flush=True)
    ratio = strength_ratio_check(data, out / "ratio", progress=say, limit_studies=limit_studies)
    print(f"[diagnose] cube / cylinder strength: {ratio['all_mixes']['verdict']}", flush=True)
    compliance = ((split.get("fit") or {}).get("params", {}).get("machine_compliance_m_N") or {}).get("value")
    paper = diagnose_paper(out / "paper", compliance, say)
    print(f"[diagnose] paper: E_specimen >= {paper['conclusion']['E_specimen_lower_bound_Pa'] / 1e9:.3f} GPa -> "
          f"{out / 'paper'}", flush=True)
    write_pages(out)
    return {"emod": emod, "ratio": ratio, "paper": paper}


