"""The ``cubestudy`` command line: one module per sub-command.

  fem        the cube under the platen conditions: elastic, damage past the peak, plastic limit load (``fem``)
  dem        the 2-D bonded-particle specimen crushed between platens (``dem``)
  sweep      the paper's parametric studies (Figs. 12-15) as cached dask sweeps (``studies``)
  calibrate  kn and bond strength for a target E and strength (``studies``)
  lab        lab compression records processed (strength, Etan50, toe, EN 12390-13 modulus) (``lab``)
  diagnose   the sim-to-real diagnosis, its twins and real-data checks (``diagnose``)
  reproduce  the paper's study end to end with embedded defaults, and its report (``reproduce``)
  report     the self-contained HTML report of a results folder (``reproduce``)

Invalid parameters stop before any computation with one line naming the
parameter, its value, the allowed range and the unit, and exit status 2
(``inputs``), before the output folder is created; a solve that does not
converge, or a DEM run that diverges, stops with exit status 3.
"""

from __future__ import annotations

import argparse
import sys

from dem.errors import Diverged, RelaxationNotConverged, TimeStepError
from fem.linsolve import SolverError
from fem.platens import ContactNotConverged

from . import dem, diagnose, fem, lab, reproduce, studies
from .inputs import EXIT_BAD_INPUT, EXIT_NOT_CONVERGED, BadInput, NotConverged, OneLineParser, join_negative_values

SUBCOMMANDS = (fem, dem, studies, lab, reproduce, diagnose)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command's own."""
    parser = OneLineParser(
        prog="cubestudy",
        description=(
            "FEM + DEM workbench for a concrete cube crushed between two steel platens "
            "(Yu, Tung & Weng 2008). SI units inside: m, N, Pa."
        ),
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``cubestudy`` with ``argv`` (default: the process's arguments); returns the exit status.

    Parameters
    ----------
    argv : list of str or None
        The arguments after the program name.

    Returns
    -------
    int
        0; 2 for bad input (``BadInput``, a refused time step); 3 for a solve that did not converge or a
        DEM run that diverged.
    """
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser.parse_args(join_negative_values(argv))
    except SystemExit as e:  # a parse error (its one line printed) or --help: the status, as for every bad input
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    args.argv = argv  # the command as typed, recorded in the report
    try:
        return args.handler(args)
    except BadInput as e:
        print(f"cubestudy {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except TimeStepError as e:
        print(f"cubestudy {args.command}: error: dt_s (--dt): {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (ContactNotConverged, SolverError, RelaxationNotConverged, NotConverged, Diverged) as e:
        print(f"cubestudy {args.command}: error: {e}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
