"""``cubestudy dem``: the bonded-particle specimen made and crushed between platens, in 2-D (``dem``, the default)
or with ``--dim 3`` as the 3-D cube (``dem.spheres``, ``compare.cli.dem3d``); the flags of one dimension only are
refused with the other."""

from __future__ import annotations

import argparse
from pathlib import Path

from pydantic import ValidationError

from dem.errors import TimeStepError
from dem.params import DemConfig

from .dem3d import CUBE_FLAGS, add_cube_arguments, cmd_dem3d
from .inputs import BadInput, check_output_folder, config_data, describe, given_flags

DEM_FLAGS = {
    "r_min_m": "--r-min",
    "radius_ratio": "--radius-ratio",
    "density_kg_m3": "--density",
    "porosity": "--porosity",
    "kn_N_m": "--kn",
    "ks_N_m": "--ks",
    "friction_deg": "--friction-angle",
    "local_damping": "--damping",
    "bond_model": "--bond-model",
    "bond_normal_N": "--bond-normal",
    "bond_shear_N": "--bond-shear",
    "platen": "--platen",
    "platen_friction": "--platen-friction",
    "platen_speed_m_s": "--platen-speed",
    "seed": "--seed",
    "dt_s": "--dt",
    "stop_fraction": "--stop-fraction",
    "max_strain": "--max-strain",
}

CUBE_ONLY_FLAGS = {name: flag for name, flag in CUBE_FLAGS.items() if flag not in DEM_FLAGS.values()}
"""The flags of the 3-D cube that the 2-D model does not have (refused with ``--dim 2``)."""
DEFAULT_OUT = Path("results/dem")
"""The output folder of the 2-D model where ``--out`` is not given."""


def dimension(text: str) -> int:
    """The argparse ``type=`` of ``--dim``: 2 or 3.

    Parameters
    ----------
    text : str
        The flag's value.

    Returns
    -------
    int

    Raises
    ------
    argparse.ArgumentTypeError
        Another value, in the one-line form of bad input.
    """
    if text.strip() not in ("2", "3"):
        raise argparse.ArgumentTypeError(f"dim = {text} is not allowed: one of 2, 3 [unit: no unit]")
    return int(text)


def add_dem_arguments(p: argparse.ArgumentParser) -> None:
    """Add the flags of ``cubestudy dem`` (``DEM_FLAGS``, in the units of ``DemConfig``; ``--out`` and the switches).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser.
    """
    d = DemConfig()
    p.add_argument("--dim", type=dimension, default=2,
                   help="2 (default): the 2-D disk specimen; 3: the 3-D sphere cube, whose shared flags take its "
                        "units (kn, ks in N/m per contact, bond strengths in N) and the flags marked 3-D")
    p.add_argument("--config", type=Path, help="TOML file with DemConfig parameters, CubeConfig with --dim 3 "
                                                "(CLI flags override it)")
    p.add_argument("--r-min", type=float, help=f"smallest disk radius in m (default {d.r_min_m:g}: about 2900 disks)")
    p.add_argument("--radius-ratio", type=float, help=f"r_max / r_min, 1 (default {d.radius_ratio})")
    p.add_argument("--density", type=float, help=f"disk density in kg/m3 (default {d.density_kg_m3:g}: the paper's 3.5 g/cm3)")
    p.add_argument("--porosity", type=float, help=f"target porosity, 1 (default {d.porosity})")
    p.add_argument("--kn", type=float, help=f"normal contact stiffness in N/m per m of thickness (default {d.kn_N_m:g}: 1e6 kN/m)")
    p.add_argument("--ks", type=float, help=f"shear contact stiffness in N/m per m of thickness (default {d.ks_N_m:g})")
    p.add_argument("--friction-angle", type=float, help=f"inter-particle friction angle in deg (default {d.friction_deg:g})")
    p.add_argument("--damping", type=float, help=f"PFC local damping coefficient, 1 (default {d.local_damping})")
    p.add_argument("--bond-model", help="contact (default) | parallel")
    p.add_argument("--bond-normal", type=float, help=f"contact-bond normal strength in N per m of thickness (default {d.bond_normal_N:g}: the paper's '32 kPa/m' read as 32 kN/m)")
    p.add_argument("--bond-shear", type=float, help=f"contact-bond shear strength in N per m of thickness (default {d.bond_shear_N:g})")
    p.add_argument("--platen", help="bonded (default: the DEM counterpart of the FEM 'fixed') | frictional | frictionless")
    p.add_argument("--platen-friction", type=float, help="platen friction coefficient, 1 (with --platen frictional)")
    p.add_argument("--platen-speed", type=float, help=f"speed of each platen in m/s (default {d.platen_speed_m_s:g})")
    p.add_argument("--seed", type=int, help=f"packing seed (default {d.seed})")
    p.add_argument("--dt", type=float, help="time step in s (default: dt_safety x critical; above critical is refused)")
    p.add_argument("--stop-fraction", type=float, help=f"stop below this fraction of the peak, 1 (default {d.stop_fraction})")
    p.add_argument("--max-strain", type=float, help=f"stop at this axial strain at the latest, 1 (default {d.max_strain})")
    p.add_argument("--restart", action="store_true", help="ignore genesis and checkpoint files already in DIR")
    p.add_argument("--no-render", action="store_true",
                   help="skip the PNG pictures (in 2-D the VTU file too; the 3-D cube still writes its VTU files)")
    p.add_argument("--out", type=Path, help="output folder (default results/dem; results/dem3d with --dim 3)")
    add_cube_arguments(p)


def add_parser(sub) -> None:
    """The dem sub-command.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``cubestudy`` sub-parsers.
    """
    dem = sub.add_parser(
        "dem",
        help="2-D bonded-particle specimen (PFC2D-style contact or parallel bonds) crushed between platens; "
             "--dim 3: the 3-D sphere cube",
        description=(
            "Make a seeded bonded-disk specimen (paper's genesis steps 1-6) and compress it between platens "
            "at constant speed until the stress falls below stop_fraction x peak. Writes to DIR: config.toml, "
            "genesis.npz, curve.csv (strain, stress Pa, force N, cracks), cracks.csv, summary.json (E_Pa Etan50, "
            "peak_stress_Pa, crack regions, quasi-static measures), cracks.png, force_chains.png, particles.vtu. "
            "Rerunning the same command resumes from the last checkpoint. --dim 3: the 3-D bonded-sphere cube "
            "(seven genesis steps, the platen test; config.toml, genesis.json, curve.csv with the lateral strains, "
            "cracks.csv, summary.json with Poisson's ratio, genesis.npz, checkpoint.npz), default out results/dem3d."
        ),
    )
    add_dem_arguments(dem)
    dem.set_defaults(handler=cmd_dem)


def dem_config(args: argparse.Namespace) -> DemConfig:
    """The validated DEM configuration, time step checked against the critical step (raises BadInput).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    DemConfig
        The configuration (SI units).

    Raises
    ------
    BadInput
        A parameter is not allowed, ``dt_s`` exceeds the critical time step, or ``threads`` numba's threads.
    """
    from dem.run import check_time_step

    try:
        config = DemConfig(**config_data(args, DEM_FLAGS))
    except ValidationError as e:
        raise BadInput(describe(e, DemConfig, DEM_FLAGS))
    try:
        check_time_step(config)
    except TimeStepError as e:
        raise BadInput(f"dt_s (--dt): {e}")
    if config.threads > 1:  # set in the TOML config (the 2-D model has no --threads flag)
        import numba

        if config.threads > numba.config.NUMBA_NUM_THREADS:
            raise BadInput(f"threads = {config.threads} is not allowed: 1 <= threads <= "
                           f"{numba.config.NUMBA_NUM_THREADS} (numba's threads on this machine) [unit: dimensionless]")
    return config


def check_dimension_flags(args: argparse.Namespace) -> None:
    """Refuse the 3-D cube's own flags with ``--dim 2`` (every flag of the 2-D model has a meaning in 3-D).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Raises
    ------
    BadInput
        A flag given that the model of ``--dim`` does not use, named with the dimension.
    """
    if args.dim == 2:
        stray = given_flags(args, CUBE_ONLY_FLAGS)
        if stray:
            raise BadInput(f"{', '.join(stray)}: not used with --dim 2 (options of the 3-D cube: need --dim 3)")


def cmd_dem(args: argparse.Namespace) -> int:
    """``cubestudy dem``: make and crush the specimen into ``--out`` and print its measures.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (bad input raises ``BadInput``, turned into 2 by ``main``).
    """
    check_dimension_flags(args)
    if args.dim == 3:
        return cmd_dem3d(args)
    from dem.run import RunConflict, run_test

    config = dem_config(args)
    args.out = args.out or DEFAULT_OUT
    check_output_folder(args.out)
    try:
        s = run_test(config, args.out, progress=lambda m: print(m, flush=True), restart=args.restart,
                     render=not args.no_render)
    except RunConflict as e:
        raise BadInput(str(e))
    E = f"{s['E_Pa'] / 1e9:.3f} GPa" if s["E_Pa"] else "none"
    print(
        f"[dem] {s['n_particles']} disks, {s['n_bonds']} bonds: E (Etan50) {E}, peak "
        f"{s['peak_stress_Pa'] / 1e6:.2f} MPa at strain {s['strain_at_peak']:.4f} ({s['strength_over_paper']:.2f} x the "
        f"paper's 33 MPa), cracks {s['cracks']['tensile']} tensile / {s['cracks']['shear']} shear; "
        f"{s['wall_time_s']:.1f} s, {s['particle_steps_per_s']:.3g} particle-steps/s -> {args.out}",
        flush=True,
    )
    return 0


