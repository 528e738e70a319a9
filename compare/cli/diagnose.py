"""``cubestudy diagnose``: the sim-to-real diagnosis of lab records, its blind twins (``--validate``), the paper's
lab test (``--paper``) and the real-data checks (``--lab-checks``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from reports.diagnosis import write_pages
from reports.twins import write_twins_page

from .inputs import BadInput, check_lab_paths, check_output_folder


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
    dg.add_argument("--nu", type=float, default=0.2, help="Poisson's ratio of the FEM specimens, 1 (default 0.2)")
    dg.add_argument("--threshold", type=float, default=10.0,
                    help="BIC score from which an effect is diagnosed (default 10: 'very strong')")
    dg.add_argument("--hide-extensometers", action="store_true", help="hide the extensometers of every record")
    dg.add_argument("--no-bootstrap", action="store_true", help="skip the bootstrap over specimens")
    dg.add_argument("--cases", type=int, help="--validate: twins per effect (default 20)")
    dg.add_argument("--seed", type=int, help="--validate: seed of the twins (default 0)")
    dg.add_argument("--twins", nargs="+", metavar="KIND", help="--validate: the kinds of twin (default all)")
    dg.add_argument("--dem-size", choices=("quick", "paper"),
                    help="--validate: the DEM specimen of the twins made on the DEM: quick (3 cm, about 670 disks; "
                         "default) or paper (5 cm, about 2900 disks, about 40 s a run)")
    dg.add_argument("--compliance", type=float, metavar="M_PER_N",
                    help="--paper: a machine compliance to assume (m/N), e.g. one fitted by --lab-checks")
    dg.add_argument("--workers", type=int, help="dask worker processes for DEM re-simulations (default: cores)")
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

    from compare.gap import effects as fx
    from compare.gap.features import NAMES
    from compare.runs import Backend

    twin_options = [f"--{name.replace('_', '-')}" for name in ("cases", "seed", "twins", "dem_size")
                    if getattr(args, name) is not None]
    if twin_options and not args.validate:
        raise BadInput(f"{', '.join(twin_options)}: options of --validate (the synthetic twins), not used here")
    cases = 20 if args.cases is None else args.cases
    for name, value, allowed in (("nu (--nu)", args.nu, 0 <= args.nu < 0.5), ("cases (--cases)", cases,
                                                                            cases >= 1)):
        if not allowed:
            raise BadInput(f"{name} = {value} is not allowed: " + ("0 <= nu < 0.5 [unit: dimensionless]"
                                                                   if "nu" in name else "cases >= 1 [unit: count]"))
    unknown = sorted(set(args.effects or []) - set(fx.EFFECTS))
    if unknown:
        raise BadInput(f"effects (--effects) = {', '.join(unknown)} is not allowed: one of {', '.join(fx.EFFECTS)}")
    unknown = sorted(set(args.features or []) - set(NAMES))
    if unknown:
        raise BadInput(f"features (--features) = {', '.join(unknown)} is not allowed: one of {', '.join(NAMES)}")
    if args.sim is not None and not args.sim.exists():
        raise BadInput(f"--sim {args.sim}: no such result folder or curve file")
    check_lab_paths(args.lab or ([args.lab_checks] if args.lab_checks else None))
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"workers (--workers) = {args.workers} is not allowed: 1 <= workers [unit: dimensionless]")
    check_output_folder(args.out)
    backend = Backend("local", workers=args.workers or os.cpu_count() or 1)
    say = lambda m: print(m, flush=True)  # noqa: E731
    try:
        if args.validate:
            from compare.gap.validate.twin_makers import TWINS
            from compare.gap.validate.twins import validate

            unknown = sorted(set(args.twins or []) - set(TWINS))
            if unknown:
                raise BadInput(f"twins (--twins) = {', '.join(unknown)} is not allowed: one of {', '.join(TWINS)}")
            r = validate(cases, args.seed or 0, args.out, args.twins, backend, say, dem_size=args.dem_size or "quick")
            for kind, k in r["per_kind"].items():
                rec = "" if k["recovered_pct"] is None else f", parameter within 10 % in {k['recovered_pct']:.0f} %"
                if k.get("resolvable_pct") is not None:
                    within = k["recovered_when_resolvable_pct"]
                    rec += (f" (resolvable within 10 % by the model itself in {k['resolvable_pct']:.0f} %; of those "
                            f"recovered {'-' if within is None else format(within, '.0f') + ' %'})")
                print(f"[diagnose] twins {kind}: right effect named in {k['named_right_pct']:.0f} % of {k['n']}{rec}",
                      flush=True)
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

        r = diagnose(args.lab, sim=args.sim, train=args.train, out=args.out, progress=say, nu=args.nu,
                     effects=args.effects, features_used=args.features, backend=backend, threshold=args.threshold,
                     extensometers=not args.hide_extensometers, uncertainty=not args.no_bootstrap)
    except ValueError as e:  # the diagnosis's own input checks (no usable record, an unknown pattern, ...)
        raise BadInput(str(e))
    write_pages(args.out)
    print(f"[diagnose] {r['verdict']['text']} -> {args.out / 'diagnosis.html'}", flush=True)
    for m in r.get("messages", []):
        print(f"  note: {m}", flush=True)
    return 0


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


