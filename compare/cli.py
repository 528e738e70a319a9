"""The ``cubestudy`` command line.

Subcommands:
  fem        3-D linear-elastic cube under the platen conditions (fem/)
  reproduce  the paper's study end to end with embedded defaults

Invalid parameters stop before any computation with one line naming the
parameter, its value, the allowed range and the unit, and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

from pydantic import ValidationError

from atomicfiles import write_json
from fem.params import PAPER_CONDITIONS, PLATEN_CONDITIONS, FemConfig
from fem.platens import ContactNotConverged

from .config_errors import describe

EXIT_BAD_INPUT = 2
EXIT_NOT_CONVERGED = 3

FEM_FLAGS = {
    "side_m": "--side",
    "cells": "--cells",
    "order": "--order",
    "E_Pa": "--E",
    "nu": "--nu",
    "strain": "--strain",
    "mu": "--mu",
    "solver": "--solver",
    "slices": "--slices",
    "palette": "--palette",
    "failure.cohesion_Pa": "--cohesion",
    "failure.friction_angle_deg": "--friction-angle",
    "failure.tensile_strength_Pa": "--tensile-strength",
}


class BadInput(Exception):
    """A user error found before computing; reported in one line with exit status 2."""


def _add_fem_arguments(p: argparse.ArgumentParser) -> None:
    d = FemConfig()
    p.add_argument("--config", type=Path, help="TOML file with FemConfig parameters (CLI flags override it)")
    p.add_argument("--bc", help=(
        "platen condition: fixed | top-frictionless | both-frictionless | coulomb | all "
        "(all = the paper's three; default all)"))
    p.add_argument("--mu", type=float, help="Coulomb friction coefficient of both platens, 1 (bc coulomb; >= 0)")
    p.add_argument("--cells", type=int, help=f"elements per edge, cells^3 hexahedra (default {d.cells}: the paper's 8000)")
    p.add_argument("--order", type=int, help="element order: 1 trilinear Hex8 (default), 2 triquadratic Hex27")
    p.add_argument("--side", type=float, help=f"cube side L in m (default {d.side_m})")
    p.add_argument("--E", type=float, help=f"Young's modulus in Pa (default {d.E_Pa:g}, the paper's lab value)")
    p.add_argument("--nu", type=float, help=f"Poisson's ratio, 1 (default {d.nu}; the paper gives none)")
    p.add_argument("--strain", type=float, help=f"nominal axial strain, 1: top platen moves down strain*L (default {d.strain:g})")
    p.add_argument("--cohesion", type=float, help=f"Mohr-Coulomb cohesion in Pa (default {d.failure.cohesion_Pa:g})")
    p.add_argument("--friction-angle", type=float, help=f"Mohr-Coulomb friction angle in deg (default {d.failure.friction_angle_deg:g})")
    p.add_argument("--tensile-strength", type=float, help=f"Rankine tension cut-off in Pa (default {d.failure.tensile_strength_Pa:g})")
    p.add_argument("--solver", help="linear solver: auto (default) | direct (SuperLU) | cg (Jacobi-CG) | amg (pyamg-CG)")
    p.add_argument("--slices", type=int, help=f"slices from the outer face to the centre (default {d.slices})")
    p.add_argument("--palette", help="slice colours: continuous (default) | paper (red, pink, orange, yellow, green, blue, black)")
    p.add_argument("--no-render", action="store_true", help="skip the PNG pictures (VTU, JSON and CSV still written)")
    p.add_argument("--out", type=Path, default=Path("results/fem"), help="output folder; one sub-folder per condition (default results/fem)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cubestudy",
        description=(
            "FEM + DEM workbench for a concrete cube crushed between two steel platens "
            "(Yu, Tung & Weng 2008). SI units inside: m, N, Pa."
        ),
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    fem = sub.add_parser(
        "fem",
        help="3-D linear-elastic cube under platen conditions: fields (VTU), summary (JSON), slice pictures (PNG)",
        description=(
            "Solve the 5 cm linear-elastic cube under displacement control (top platen down by strain*L, "
            "bottom held in z) for one or all platen conditions, and write per condition DIR/<bc>/: "
            "config.toml, field.vtu (displacement m, stress Pa, von Mises Pa, principal stresses Pa, "
            "failure index 1), summary.json and slices-{sigma_zz,von_mises,failure_index}.png."
        ),
    )
    _add_fem_arguments(fem)
    fem.set_defaults(handler=cmd_fem)
    rep = sub.add_parser(
        "reproduce",
        help="the paper's study end to end with embedded defaults (so far: the FEM platen study)",
        description=(
            "Run the paper's study with its defaults and write everything under --out. "
            "Built so far: the FEM study of section 4.1 (fixed, top-frictionless, both-frictionless at 20^3)."
        ),
    )
    rep.add_argument("--out", type=Path, default=Path("results/reproduce"), help="output folder (default results/reproduce)")
    rep.add_argument("--palette", default="paper", help="slice colours: paper (default) | continuous")
    rep.set_defaults(handler=cmd_reproduce)
    return parser


def fem_configs(args: argparse.Namespace) -> list[FemConfig]:
    """Validated configurations for every requested condition (raises BadInput)."""
    data: dict = {}
    if args.config is not None:
        try:
            data = tomllib.loads(args.config.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise BadInput(f"--config {args.config}: file not found")
        except tomllib.TOMLDecodeError as e:
            raise BadInput(f"--config {args.config}: not valid TOML: {e}")
    overrides = {key: getattr(args, flag.lstrip("-").replace("-", "_")) for key, flag in FEM_FLAGS.items()}
    for key, value in overrides.items():
        if value is None:
            continue
        if key.startswith("failure."):
            data.setdefault("failure", {})[key.split(".", 1)[1]] = value
        else:
            data[key] = value
    requested = args.bc or data.pop("bc", "all")
    data.pop("bc", None)
    conditions = list(PAPER_CONDITIONS) if requested == "all" else [requested]
    if requested != "all" and requested not in PLATEN_CONDITIONS:
        raise BadInput(f"bc (--bc) = {requested!r} is not allowed: one of {', '.join(PLATEN_CONDITIONS)}, all [unit: no unit]")
    if "coulomb" in conditions and "mu" not in data:
        raise BadInput("mu (--mu) is required with bc = 'coulomb': a friction coefficient >= 0 [unit: dimensionless]")
    configs = []
    for condition in conditions:
        try:
            configs.append(FemConfig(**{**data, "bc": condition}))
        except ValidationError as e:
            raise BadInput(describe(e, FemConfig, FEM_FLAGS))
    return configs


def run_fem(configs: list[FemConfig], out: Path, render: bool = True) -> dict:
    """Solve and write each configuration under ``out/<bc>/``; write ``out/study.json``."""
    from fem.study import SystemCache, run_condition, write_condition

    cache = SystemCache()
    start = time.perf_counter()
    results = {}
    for n, config in enumerate(configs, 1):
        print(f"[fem {n}/{len(configs)}] {config.bc}: {config.cells}^3 cells, order {config.order} ...", flush=True)
        result = run_condition(config, cache)
        summary = write_condition(result, out / config.bc, render=render)
        t = summary["timings_s"]
        extra = ""
        if "contact" in summary:
            c = summary["contact"]
            extra = f", contact {c['iterations']} iterations, slip {100 * c['slip_fraction_top']:.1f} % of the top face"
        print(
            f"    reaction {summary['reaction_force_N'] / 1e3:.4f} kN, sigma_zz centre "
            f"{summary['points']['center']['sigma_zz_Pa'] / 1e6:.4f} MPa{extra}; "
            + ", ".join(f"{k} {v:.2f} s" for k, v in t.items()),
            flush=True,
        )
        results[config.bc] = summary
    total = time.perf_counter() - start
    study = {
        "conditions": list(results),
        "reaction_force_N": {bc: s["reaction_force_N"] for bc, s in results.items()},
        "wall_time_s": total,
        "timings_s": {bc: s["timings_s"] for bc, s in results.items()},
    }
    write_json(out / "study.json", study)
    print(f"[fem] {len(configs)} condition(s) in {total:.2f} s -> {out}", flush=True)
    return study


def cmd_fem(args: argparse.Namespace) -> int:
    configs = fem_configs(args)
    run_fem(configs, args.out, render=not args.no_render)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    try:
        configs = [FemConfig(bc=bc, palette=args.palette) for bc in PAPER_CONDITIONS]
    except ValidationError as e:
        raise BadInput(describe(e, FemConfig, {"palette": "--palette"}))
    print("cubestudy reproduce: Yu, Tung & Weng (2008) with embedded defaults", flush=True)
    run_fem(configs, args.out / "fem")
    print(
        "Not yet reproduced (not built yet): the DEM specimen and its crack profile, the parametric sweeps "
        "and calibration, the lab reconciliation and the HTML report.",
        flush=True,
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except BadInput as e:
        print(f"cubestudy {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ContactNotConverged as e:
        print(f"cubestudy {args.command}: error: {e}", file=sys.stderr)
        return EXIT_NOT_CONVERGED


if __name__ == "__main__":
    sys.exit(main())
