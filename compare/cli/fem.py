"""``cubestudy fem``: the cube under the platen conditions, elastic, damaged past the peak (``--material damage``)
or perfectly plastic to its limit load (``--material plastic``)."""

from __future__ import annotations

import argparse
import functools
import json
import time
from pathlib import Path

from pydantic import ValidationError

from atomicfiles import write_json
from fem.damage import DamageConfig
from fem.params import PAPER_CONDITIONS, PLATEN_CONDITIONS, FemConfig, nest_fem_solver_settings
from fem.plasticity import PlasticConfig

from .inputs import BadInput, NotConverged, check_output_folder, config_data, describe, given_flags

FEM_FLAGS = {
    "side_m": "--side",
    "cells": "--cells",
    "order": "--order",
    "E_Pa": "--E",
    "nu": "--nu",
    "strain": "--strain",
    "mu": "--mu",
    "solver.method": "--solver",
    "slices": "--slices",
    "palette": "--palette",
    "failure.cohesion_Pa": "--cohesion",
    "failure.friction_angle_deg": "--friction-angle",
    "failure.tensile_strength_Pa": "--tensile-strength",
}


DAMAGE_FLAGS = {
    "tensile_limit_Pa": "--tensile-limit",
    "shear_limit_Pa": "--shear-limit",
    "fracture_energy_J_per_m2": "--fracture-energy",
    "shear_retention_Pa": "--shear-retention",
    "friction_angle_deg": "--damage-friction-angle",
    "reference_length_m": "--reference-length",
    "solver.step_strain": "--step-strain",
    "solver.max_step_strain": "--max-step-strain",
    "solver.max_strain": "--max-strain",
    "solver.stop_fraction": "--stop-fraction",
    "solver.tol": "--tol",
    "solver.max_iter": "--max-iter",
    "solver.max_steps": "--max-steps",
    "solver.on_nonconverged": "--on-nonconverged",
    "vtu_every": "--vtu-every",
}
"""DamageConfig fields (fem.damage; ``solver.``: its DamageSolverSettings) and their flags with ``cubestudy fem
--material damage``."""


PLASTIC_FLAGS = {
    "compressive_strength_Pa": "--compressive-strength",
    "friction_angle_deg": "--dp-friction-angle",
    "dilation_angle_deg": "--dilation-angle",
    "tensile_strength_Pa": "--tension-cutoff",
    "solver.plateau_fraction": "--plateau-fraction",
    "solver.max_strain": "--max-strain",
}
"""PlasticConfig fields (fem.plasticity; ``solver.``: its PlasticSolverSettings) and their flags with ``cubestudy fem
--material plastic``."""


PLASTIC_CELLS = 12
"""Elements per edge of ``reproduce``'s limit loads (``fem.plastic_study``); 8 gives limits 0.7 % (fixed) and 0.3 %
(top-frictionless) above it (docs/plasticity.md)."""


UNUSED_FEM_FLAGS = {
    "damage": ("--strain", "--cohesion", "--friction-angle", "--tensile-strength"),
    "plastic": ("--strain", "--solver", "--cohesion", "--friction-angle", "--tensile-strength"),
}
"""Flags of the elastic cube that ``--material damage`` or ``plastic`` does not use (refused, not ignored): the
strain of the one elastic solve, the failure index's criterion, and (plastic) the linear solver."""

UNUSED_HINT = {
    "damage": "the damage onset is --tensile-limit, --shear-limit, --damage-friction-angle; the run ends at "
              "--stop-fraction or --max-strain",
    "plastic": "the cone's strength and angles are --compressive-strength, --dp-friction-angle, --dilation-angle, "
               "its tension cut-off --tension-cutoff",
}


def add_fem_arguments(p: argparse.ArgumentParser) -> None:
    """Add the flags of ``cubestudy fem`` (``FEM_FLAGS``, ``DAMAGE_FLAGS``, ``PLASTIC_FLAGS``, in their fields' units).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser.
    """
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
    g = p.add_argument_group(
        "past the peak (--material damage)",
        "the paper's brittle-damage re-run (fem.damage): incremental displacement control to --stop-fraction of the "
        "peak after it, or --max-strain; writes curve.csv, damage.pvd + damage-NNNN.vtu, slices of damage at the "
        "peak and the end, summary.json. --strain is not used. Parameters also from a [damage] table in --config")
    dd = DamageConfig()
    g.add_argument("--material", choices=("elastic", "damage", "plastic"), default="elastic",
                   help="elastic (default): one linear solve at --strain; damage: the study past the peak; "
                        "plastic: the Drucker-Prager limit load (see below)")
    g.add_argument("--tensile-limit", type=float, help=f"principal tension at damage onset, Pa (default {dd.tensile_limit_Pa:g}, paper)")
    g.add_argument("--shear-limit", type=float, help=f"shear stress at damage onset, Pa (default {dd.shear_limit_Pa:g}, paper)")
    g.add_argument("--fracture-energy", type=float, help=f"fracture energy G_f, J/m^2 (default {dd.fracture_energy_J_per_m2:g}: "
                   "the paper's 'fracture toughness 8 MPa' read as 8 N/mm)")
    g.add_argument("--shear-retention", type=float, help=f"shear strength kept when fully damaged, Pa (default {dd.shear_retention_Pa:g}, paper)")
    g.add_argument("--damage-friction-angle", type=float, help=f"friction angle of the shear onset, deg (default {dd.friction_angle_deg:g}: "
                   "pressure-insensitive; LS-DYNA's MAT_096 has no shear onset)")
    g.add_argument("--no-regularise", action="store_true", help="softening without the crack band (mesh-dependent; to show the effect)")
    g.add_argument("--reference-length", type=float, help=f"band width of the unregularised law, m (default {dd.reference_length_m:g})")
    g.add_argument("--step-strain", type=float, help=f"first increment after the onset, nominal strain (default {dd.solver.step_strain:g})")
    g.add_argument("--max-step-strain", type=float, help=f"largest increment, nominal strain (default {dd.solver.max_step_strain:g})")
    g.add_argument("--max-strain", type=float, help=f"stop at this nominal strain (default {dd.solver.max_strain:g}; "
                   f"with --material plastic {PlasticConfig().solver.max_strain:g})")
    g.add_argument("--stop-fraction", type=float, help=f"stop below this fraction of the peak after it (default {dd.solver.stop_fraction:g})")
    g.add_argument("--tol", type=float, help=f"secant tolerance on the out-of-balance force / reactions (default {dd.solver.tol:g})")
    g.add_argument("--max-iter", type=int, help=f"secant iterations per step before a cutback (default {dd.solver.max_iter})")
    g.add_argument("--max-steps", type=int, help=f"load steps at most (default {dd.solver.max_steps})")
    g.add_argument("--on-nonconverged", help="a step that does not converge after all cutbacks: stop (default: end the "
                   "run at the last converged step) | record (flag it and every later step, go on) | raise (an error)")
    g.add_argument("--vtu-every", type=int, help=f"write the damage field every N steps (default {dd.vtu_every}; peak and last always)")
    pd = PlasticConfig()
    g = p.add_argument_group(
        "limit load (--material plastic)",
        "a perfectly plastic Drucker-Prager concrete (fem.plasticity; the cone through Mohr-Coulomb's compressive "
        "meridian, no softening, a Rankine tension cut-off with --tension-cutoff) loaded by Newton steps to the "
        "plateau of the platen force, or "
        "--max-strain; writes curve.csv, plastic.vtu, slices of the plastic strain, curve.png, summary.json. "
        "--strain is not used. Parameters also from a [plastic] table in --config")
    g.add_argument("--compressive-strength", type=float, help="uniaxial compressive strength f_c, Pa "
                   f"(default {pd.compressive_strength_Pa:g}, the paper's lab cube)")
    g.add_argument("--dp-friction-angle", type=float,
                   help=f"friction angle phi of the cone, deg (default {pd.friction_angle_deg:g})")
    g.add_argument("--dilation-angle", type=float,
                   help=f"dilation angle psi, deg, 0 to phi (default {pd.dilation_angle_deg:g})")
    g.add_argument("--tension-cutoff", type=float, help="Rankine tension cut-off f_t, Pa, below the cone's own "
                   "uniaxial tensile strength (0.43 f_c at phi = 30 deg) and its apex mean stress (the lower above "
                   "phi = 36.87 deg; default: none)")
    g.add_argument("--plateau-fraction", type=float, help="the limit: a step's secant stiffness below this "
                   f"fraction of the elastic one (default {pd.solver.plateau_fraction:g})")
    g.add_argument("--no-bbar", action="store_true", help="plain strains instead of B-bar (locks; to show the effect)")


def add_parser(sub) -> None:
    """The fem sub-command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``cubestudy`` sub-parsers.
    """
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
    add_fem_arguments(fem)
    fem.set_defaults(handler=cmd_fem)


def fem_configs(args: argparse.Namespace) -> list[FemConfig]:
    """Validated configurations for every requested condition (raises BadInput).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    list of FemConfig
        One per condition: the paper's three for ``all``.

    Raises
    ------
    BadInput
        An unknown condition, ``mu`` missing with or given without ``coulomb``, or a parameter not allowed.
    """
    # a config.toml of the flat layout (solver settings at the top level) too, the flags over it
    data = with_flags(nest_fem_solver_settings(config_data(args, {})), args, FEM_FLAGS)
    data.pop("damage", None)
    data.pop("plastic", None)
    requested = args.bc or data.pop("bc", "all")
    data.pop("bc", None)
    conditions = list(PAPER_CONDITIONS) if requested == "all" else [requested]
    if requested != "all" and requested not in PLATEN_CONDITIONS:
        raise BadInput(f"bc (--bc) = {requested!r} is not allowed: one of {', '.join(PLATEN_CONDITIONS)}, all [unit: no unit]")
    if "coulomb" in conditions and "mu" not in data:
        raise BadInput("mu (--mu) is required with bc = 'coulomb': a friction coefficient >= 0 [unit: dimensionless]")
    if "coulomb" not in conditions and data.get("mu", 0.0) != 0.0:
        raise BadInput(f"mu (--mu) = {data['mu']} is only used with bc = 'coulomb' (got bc = '{requested}') [unit: dimensionless]")
    configs = []
    for condition in conditions:
        try:
            configs.append(FemConfig(**{**data, "bc": condition}))
        except ValidationError as e:
            raise BadInput(describe(e, FemConfig, FEM_FLAGS))
    return configs


@functools.cache
def announce_pictures() -> None:
    """Before the first picture, once: where VTK cannot render off screen, what is drawn instead and left out."""
    from plotting.offscreen import fallback_line

    line = fallback_line()
    if line:
        print(f"[pictures] {line}", flush=True)


def run_fem(configs: list[FemConfig], out: Path, render: bool = True) -> dict:
    """Solve and write each configuration under ``out/<bc>/``; record them in ``out/study.json``.

    Parameters
    ----------
    configs : list of FemConfig
        The conditions to solve.
    out : Path
        The output folder.
    render : bool
        Draw the PNG pictures.

    Returns
    -------
    dict
        The content of ``study.json``: per condition ``reaction_force_N`` (N), ``timings_s`` and ``wall_time_s``
        (s); ``last_wall_time_s`` (s).

    Raises
    ------
    BadInput
        ``out`` is not a folder and cannot be created.
    """
    from fem.study import SystemCache, run_condition, write_condition

    check_output_folder(out)
    if render:
        announce_pictures()
    cache = SystemCache()
    start = time.perf_counter()
    results = {}
    for n, config in enumerate(configs, 1):
        print(f"[fem {n}/{len(configs)}] {config.bc}: {config.cells}^3 cells, order {config.order} ...", flush=True)
        if config.order == 1 and config.nu > 0.45:
            print(f"    warning: nu = {config.nu} is near 0.5, where trilinear elements lock (too stiff); "
                  "--order 2 is safer", flush=True)
        result = run_condition(config, cache)
        summary = write_condition(result, out / config.bc, render=render)
        t = summary["timings_s"]
        extra = ""
        if "contact" in summary:
            c = summary["contact"]
            extra = (f", contact {c['iterations']} iterations, {100 * c['slip_fraction_top']:.1f} % of the top-face "
                     "contact points slip")
        print(
            f"    reaction {summary['reaction_force_N'] / 1e3:.4f} kN, sigma_zz centre "
            f"{summary['points']['center']['sigma_zz_Pa'] / 1e6:.4f} MPa{extra}; "
            + ", ".join(f"{k} {v:.2f} s" for k, v in t.items()),
            flush=True,
        )
        results[config.bc] = summary
    total = time.perf_counter() - start
    study_file = out / "study.json"
    study = json.loads(study_file.read_text()) if study_file.exists() else {"conditions": {}}
    for bc, s in results.items():  # earlier invocations into the same folder keep their entries
        study["conditions"][bc] = {"reaction_force_N": s["reaction_force_N"], "timings_s": s["timings_s"],
                                   "wall_time_s": sum(s["timings_s"].values())}
    study["last_wall_time_s"] = total
    write_json(study_file, study)
    print(f"[fem] {len(configs)} condition(s) in {total:.2f} s -> {out}", flush=True)
    return study


def with_flags(data: dict, args: argparse.Namespace, flags: dict[str, str], switches: dict | None = None) -> dict:
    """``data`` with the values of the ``flags`` given and the ``switches`` {field: value}; a dotted field
    (``solver.tol``) goes into its nested table.

    Parameters
    ----------
    data : dict
        The parameters so far (not changed).
    args : argparse.Namespace
        The parsed command line.
    flags : dict of str to str
        Field name to flag.
    switches : dict or None
        Field name to value, set regardless of the flags.

    Returns
    -------
    dict
        A new dict.
    """
    data = dict(data)
    given = {key: getattr(args, flag.lstrip("-").replace("-", "_")) for key, flag in flags.items()}
    for key, value in [*((k, v) for k, v in given.items() if v is not None), *(switches or {}).items()]:
        if "." in key:
            inner, name = key.split(".", 1)
            nested = data.get(inner, {})
            data[inner] = {**nested, name: value} if isinstance(nested, dict) else nested
        else:
            data[key] = value
    return data


def material_config(args: argparse.Namespace, table: str, model, flags: dict[str, str], switches: dict):
    """``model`` validated from the [``table``] table of --config, overridden by ``flags`` and the set boolean
    ``switches`` {field: value}; a dotted field (``solver.tol``) is one of a nested table (raises BadInput).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    table : str
        The table of ``--config``: ``damage`` or ``plastic``.
    model : type of pydantic.BaseModel
        ``DamageConfig`` or ``PlasticConfig``.
    flags : dict of str to str
        Field name to flag.
    switches : dict
        Field name to value.

    Returns
    -------
    pydantic.BaseModel
        An instance of ``model``.

    Raises
    ------
    BadInput
        ``table`` is not a table, or a parameter is not allowed.
    """
    data = config_data(args, {}).get(table, {})
    if not isinstance(data, dict):
        raise BadInput(f"--config {args.config}: {table} must be a table ([{table}]), got {data!r}")
    data = with_flags(data, args, flags, switches)
    try:
        return model(**data)
    except ValidationError as e:
        raise BadInput(describe(e, model, flags))


def damage_config(args: argparse.Namespace) -> DamageConfig:
    """The validated damage parameters: the [damage] table of --config, overridden by the flags (raises BadInput).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    DamageConfig
        The parameters (Pa, J/m^2, m, deg; strains 1).
    """
    return material_config(args, "damage", DamageConfig, DAMAGE_FLAGS,
                            {"regularise": False} if args.no_regularise else {})


def plastic_config(args: argparse.Namespace) -> PlasticConfig:
    """The validated plastic parameters: the [plastic] table of --config, overridden by the flags (raises BadInput).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    PlasticConfig
        The parameters (Pa, deg; strains 1).
    """
    return material_config(args, "plastic", PlasticConfig, PLASTIC_FLAGS, {"solver.bbar": False} if args.no_bbar else {})


def cmd_fem(args: argparse.Namespace) -> int:
    """``cubestudy fem``: the elastic, damage or plastic study of each condition into ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (bad input raises ``BadInput``, a solve that does not converge ``NotConverged``).
    """
    configs = fem_configs(args)
    used = {"elastic": (), "damage": (*DAMAGE_FLAGS.values(), "--no-regularise"),
            "plastic": (*PLASTIC_FLAGS.values(), "--no-bbar")}
    given = list(dict.fromkeys(given_flags(args, DAMAGE_FLAGS) + given_flags(args, PLASTIC_FLAGS))) \
        + ["--no-regularise"] * args.no_regularise + ["--no-bbar"] * args.no_bbar  # both tables: a field in each
    stray = [flag for flag in given if flag not in used[args.material]]
    if stray:
        need = " or ".join(m for m in ("damage", "plastic") if any(f in used[m] for f in stray))
        raise BadInput(f"{', '.join(stray)}: not used with --material {args.material} (need --material {need})")
    elastic_only = [f for f in given_flags(args, FEM_FLAGS) if f in UNUSED_FEM_FLAGS.get(args.material, ())]
    if elastic_only:
        raise BadInput(f"{', '.join(elastic_only)}: not used with --material {args.material} (the elastic cube's "
                       f"strain and failure index; {UNUSED_HINT[args.material]})")
    if args.material == "plastic" and any(c.bc == "coulomb" and c.mu == 0 for c in configs):
        raise BadInput("mu (--mu) = 0 is not allowed with --material plastic and bc = 'coulomb': mu > 0 (use "
                       "--bc both-frictionless for mu = 0) [unit: dimensionless]")
    tables = [t for t in ("damage", "plastic") if t in config_data(args, {})]
    for table in tables:
        if table != args.material:
            raise BadInput(f"--config {args.config}: its [{table}] table needs --material {table}")
    if args.material in ("damage", "plastic"):
        for config in configs:
            if config.order != 1:
                raise BadInput(f"order (--order) = {config.order} is not allowed with --material {args.material}: 1 "
                               "[unit: no unit]")
    if args.material == "plastic":
        run_plastic(configs, plastic_config(args), args.out, render=not args.no_render)
        return 0
    if args.material == "damage":
        run_damage(configs, damage_config(args), args.out, render=not args.no_render)
        return 0
    run_fem(configs, args.out, render=not args.no_render)
    return 0


def run_plastic(configs: list[FemConfig], plastic: PlasticConfig, out: Path, render: bool = True) -> list[dict]:
    """The limit-load study of each condition into ``out/<bc>/``.

    Parameters
    ----------
    configs : list of FemConfig
        The conditions.
    plastic : PlasticConfig
        The material and its solver.
    out : Path
        The output folder.
    render : bool
        Draw the PNG pictures.

    Returns
    -------
    list of dict
        Each condition's summary (``fem.plastic_study.run_plastic_study``: stresses in Pa, strains 1).

    Raises
    ------
    NotConverged
        The elastic probe found no equilibrium.
    BadInput
        ``out`` is not a folder and cannot be created.
    """
    from fem.plastic_study import run_plastic_study

    check_output_folder(out)
    if render:
        announce_pictures()
    summaries = []
    for n, config in enumerate(configs, 1):
        print(f"[fem plastic {n}/{len(configs)}] {config.bc}: {config.cells}^3 cells ...", flush=True)
        try:
            s = run_plastic_study(config, plastic, out / config.bc, progress=lambda m: print(f"    {m}", flush=True),
                                  render=render)
        except RuntimeError as e:  # the elastic probe found no equilibrium
            raise NotConverged(str(e))
        limit = (f"limit {s['limit_stress_Pa'] / 1e6:.2f} MPa = {s['limit_over_f_c']:.4f} f_c" if s["reached_plateau"]
                 else f"no plateau ({s['stop_reason']}): largest {s['largest_stress_Pa'] / 1e6:.2f} MPa (not a limit)")
        print(f"    {limit}; end at {s['end']['strain']:.3%} strain; {s['steps']} steps, {s['iterations']} iterations; "
              f"{s['solver_wall_s']:.1f} s -> {out / config.bc}", flush=True)
        summaries.append(s)
    return summaries


def run_damage(configs: list[FemConfig], damage: DamageConfig, out: Path, render: bool = True) -> list[dict]:
    """The damage study of each condition into ``out/<bc>/``.

    Parameters
    ----------
    configs : list of FemConfig
        The conditions.
    damage : DamageConfig
        The damage parameters and their solver.
    out : Path
        The output folder.
    render : bool
        Draw the PNG pictures.

    Returns
    -------
    list of dict
        Each condition's summary (``fem.damage_study.run_damage_study``: forces in N, stresses in Pa, displacements
        in m).

    Raises
    ------
    BadInput
        The damage parameters cannot work with the mesh or condition (``DamageInputError``), or ``out`` cannot be
        created.
    NotConverged
        A step did not converge with ``on_nonconverged = 'raise'``.
    """
    from fem.damage import DamageInputError
    from fem.damage_solve import DamageNotConverged
    from fem.damage_study import run_damage_study

    check_output_folder(out)
    if render:
        announce_pictures()
    summaries = []
    for n, config in enumerate(configs, 1):
        print(f"[fem damage {n}/{len(configs)}] {config.bc}: {config.cells}^3 cells ...", flush=True)
        try:
            s = run_damage_study(config, damage, out / config.bc, progress=lambda m: print(f"    {m}", flush=True),
                                 render=render)
        except DamageInputError as e:
            raise BadInput(str(e))
        except DamageNotConverged as e:
            raise NotConverged(str(e))
        flat = s["flattening"]
        print(f"    peak {s['peak']['force_N'] / 1e3:.2f} kN ({s['peak']['nominal_stress_Pa'] / 1e6:.1f} MPa) at "
              f"{s['peak']['displacement_m'] * 1e3:.3f} mm; damage starts at the {s['onset']['first_point_element_class']}"
              f"s; end at {s['end']['fraction_of_peak']:.0%} of the peak ({s['end']['stop_reason']}); platen layers "
              f"take {flat['platen_layers_share_end']:.0%} of the shortening at the end (uniform "
              f"{flat['uniform_share']:.0%}: {'flattened' if flat['platen_layers_flatten'] else 'not flattened'}); "
              f"{s['steps']} steps, {s['iterations']} iterations, not converged: {s['nonconverged_steps'] or 'none'}; "
              f"{s['solver_wall_s']:.1f} s -> {out / config.bc}", flush=True)
        summaries.append(s)
    return summaries


