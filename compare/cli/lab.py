"""``cubestudy lab``: lab records read and processed as ISRM / EN 12390 practice."""

from __future__ import annotations

import argparse
from pathlib import Path

from .inputs import BadInput, add_geometry_arguments, check_output_folder, geometry_overrides


def add_parser(sub) -> None:
    """The lab sub-command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``cubestudy`` sub-parsers.
    """
    lab = sub.add_parser(
        "lab",
        help="read lab records (MTS793 .dat, E-modulus .csv + .xml, plain CSV + sidecar): strength, E, toe",
        description=(
            "Read lab compression records (files or folders) and process them as ISRM / EN 12390 practice: "
            "strength = peak load / area (Pa), Etan50 from crosshead and extensometers (Pa), toe length by the "
            "tangent-line construction (m), the EN 12390-13 stabilised secant modulus of E-modulus runs checked "
            "against the lab's XML. Writes DIR/specimens.csv, DIR/lab_summary.json and one curve plot per mix. "
            "Bad files are listed with file and line; the batch goes on."
        ),
    )
    lab.add_argument("paths", nargs="+", type=Path, help="lab files or folders")
    add_geometry_arguments(lab)
    lab.add_argument("--out", type=Path, default=Path("results/lab"), help="output folder (default results/lab)")
    lab.set_defaults(handler=cmd_lab)


def cmd_lab(args: argparse.Namespace) -> int:
    """``cubestudy lab``: process the records into ``--out`` and print one line per mix and test.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (bad input raises ``BadInput``, turned into 2 by ``main``).
    """
    from compare.lab.processing import flagged_lines, run_lab

    missing = [str(p) for p in args.paths if not p.exists()]
    if missing:
        raise BadInput(f"paths: not found: {', '.join(missing)}")
    overrides = geometry_overrides(args)
    check_output_folder(args.out)
    try:
        s = run_lab(args.paths, args.out, overrides)
    except ValueError as e:  # a bad override value, found before any file is processed
        raise BadInput(str(e))
    for mix, groups in s["mixes"].items():
        for group, g in groups.items():
            if not isinstance(g, dict):
                continue
            parts = [f"{g['n_used']}/{g['n']} used"]
            for key, label, scale, unit in (("mean_strength_Pa", "strength", 1e-6, "MPa"),
                                            ("mean_E_tan50_crosshead_Pa", "Etan50 crosshead", 1e-9, "GPa"),
                                            ("mean_E_secant_en12390_13_extensometer_Pa", "E EN 12390-13", 1e-9, "GPa"),
                                            ("mean_toe_m", "toe", 1e6, "um")):
                if g.get(key) is not None:
                    parts.append(f"{label} {g[key] * scale:.4g} {unit}")
            print(f"[lab] {mix} {group}: " + ", ".join(parts), flush=True)
    for line in flagged_lines(s):
        print(f"[lab] {line}", flush=True)
    for bad in s["bad_files"]:
        print(f"[lab] bad file: {bad['error']}", flush=True)
    print(f"[lab] {s['n_specimens']} specimens, {len(s['bad_files'])} bad files -> {args.out}", flush=True)
    return 0


