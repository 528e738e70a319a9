"""``cubestudy dem --dim 3``: the 3-D bonded-sphere cube (``dem.spheres``) made and crushed between platens.

The flags of ``CubeConfig``: those the 2-D model has too keep its names (in the 3-D units: stiffnesses per
contact in N/m, bond strengths in N), the others are the cube's own and refused with ``--dim 2``
(``compare.cli.dem``). The files are listed in ``docs/cli.md``, "``--dim 3``".
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pydantic import ValidationError

from dem.spheres.params import SIZES, CubeConfig

from .inputs import BadInput, check_output_folder, config_data, describe

CUBE_FLAGS = {
    "size": "--size",
    "cube_side_m": "--side",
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
    "bond_gap_tol": "--bond-gap",
    "pb_radius_multiplier": "--pb-radius",
    "pb_kn_Pa_m": "--pb-kn",
    "pb_ks_Pa_m": "--pb-ks",
    "pb_tensile_Pa": "--pb-tensile",
    "pb_shear_Pa": "--pb-shear",
    "wall_kn_N_m": "--wall-kn",
    "wall_ks_N_m": "--wall-ks",
    "platen": "--platen",
    "platen_friction": "--platen-friction",
    "platen_speed_m_s": "--platen-speed",
    "isotropic_stress_Pa": "--isotropic-stress",
    "seating_stress_Pa": "--seating-stress",
    "unbalanced_ratio": "--unbalanced-ratio",
    "relax_max_steps": "--relax-steps",
    "seed": "--seed",
    "dt_s": "--dt",
    "dt_safety": "--dt-safety",
    "stop_fraction": "--stop-fraction",
    "max_strain": "--max-strain",
    "record_every": "--record-every",
    "checkpoint_every": "--checkpoint-every",
    "threads": "--threads",
}
"""Every ``CubeConfig`` field and its flag."""

CUBE_HELP = {
    "--size": "3-D: specimen preset quick (about {quick} spheres) | default (about {default}); sets r_min",
    "--side": "3-D: side of the cube in m (default {cube_side_m:g})",
    "--bond-gap": "3-D: bond the pairs whose gap is below this fraction of the smaller radius, 1 "
                  "(default {bond_gap_tol:g})",
    "--pb-radius": "3-D: parallel-bond radius / min(ri, rj), 1 (default {pb_radius_multiplier:g})",
    "--pb-kn": "3-D: parallel-bond normal stiffness per area in Pa/m (default {pb_kn_Pa_m:g})",
    "--pb-ks": "3-D: parallel-bond shear stiffness per area in Pa/m (default {pb_ks_Pa_m:g})",
    "--pb-tensile": "3-D: parallel-bond tensile strength in Pa (default {pb_tensile_Pa:g})",
    "--pb-shear": "3-D: parallel-bond shear strength in Pa (default {pb_shear_Pa:g})",
    "--wall-kn": "3-D: normal stiffness of walls and platens per contact in N/m (default {wall_kn_N_m:g})",
    "--wall-ks": "3-D: shear stiffness of walls and platens per contact in N/m (default {wall_ks_N_m:g})",
    "--isotropic-stress": "3-D: stress of the isotropic servo before bonding in Pa (default {isotropic_stress_Pa:g})",
    "--seating-stress": "3-D: platen stress after genesis in Pa (default {seating_stress_Pa:g})",
    "--unbalanced-ratio": "3-D: a relaxation ends below this unbalanced-force ratio, 1 (default {unbalanced_ratio:g})",
    "--relax-steps": "3-D: step limit of each relaxation stage (default {relax_max_steps})",
    "--dt-safety": "3-D: time step = this x the critical step, 1 (default {dt_safety:g})",
    "--record-every": "3-D: steps between curve rows (default {record_every})",
    "--checkpoint-every": "3-D: loading steps between checkpoints, a multiple of --record-every "
                          "(default {checkpoint_every})",
    "--threads": "3-D: numba threads of the step, the same bits on any number (default {threads})",
}
"""Help of the flags the 2-D model does not have (formatted with ``CubeConfig``'s defaults)."""

INT_FIELDS = {name for name, info in CubeConfig.model_fields.items() if info.annotation is int}
FLOAT_FIELDS = {name for name, info in CubeConfig.model_fields.items() if info.annotation in (float, float | None)}

DEFAULT_OUT = Path("results/dem3d")
"""The output folder of ``--dim 3`` where ``--out`` is not given."""


def add_cube_arguments(p: argparse.ArgumentParser) -> None:
    """Add the flags only the 3-D cube has (those of ``CUBE_HELP``; the others the 2-D parser adds).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``dem`` sub-command's parser.
    """
    defaults = {**CubeConfig().model_dump(), **SIZES}
    for name, flag in CUBE_FLAGS.items():
        if flag in CUBE_HELP:
            kind = int if name in INT_FIELDS else float if name in FLOAT_FIELDS else None
            p.add_argument(flag, type=kind, help=CUBE_HELP[flag].format(**defaults))


def cube_config(args: argparse.Namespace) -> CubeConfig:
    """The validated 3-D configuration from ``--config`` and the flags (raises BadInput).

    The time step above the critical one and the combinations ``CubeConfig`` refuses are named with their flags;
    ``--threads`` is checked against numba's threads here, before anything runs.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    CubeConfig
        The configuration (SI units).

    Raises
    ------
    BadInput
        A parameter is not allowed.
    """
    try:
        config = CubeConfig(**config_data(args, CUBE_FLAGS))
    except ValidationError as e:
        raise BadInput(describe(e, CubeConfig, CUBE_FLAGS))
    if config.threads > 1:
        import numba

        if config.threads > numba.config.NUMBA_NUM_THREADS:
            raise BadInput(f"threads (--threads) = {config.threads} is not allowed: 1 <= threads <= "
                           f"{numba.config.NUMBA_NUM_THREADS} (numba's threads on this machine) [unit: dimensionless]")
    return config


def summary_line(s: dict, out: Path) -> str:
    """The one-line summary of a finished cube: spheres, E in GPa, peak in MPa, Poisson's ratio, cracks by mode.

    Parameters
    ----------
    s : dict
        The summary (``dem.spheres.run.run_cube``, SI units).
    out : Path
        The output folder.

    Returns
    -------
    str
    """
    E = f"{s['E_Pa'] / 1e9:.3f} GPa" if s["E_Pa"] else "none"
    nu = f"{s['poisson_ratio']:.3f}" if s["poisson_ratio"] is not None else "none"
    return (f"[dem --dim 3] {s['n_spheres']} spheres, {s['n_bonds']} bonds, platen {s['platen']}: E (Etan50) {E}, "
            f"peak {s['peak_stress_Pa'] / 1e6:.2f} MPa at strain {s['strain_at_peak']:.4f}, Poisson's ratio {nu}, "
            f"cracks {s['cracks']['tensile']} tensile / {s['cracks']['shear']} shear ({s['stop_reason']}) -> {out}")


def cmd_dem3d(args: argparse.Namespace) -> int:
    """``cubestudy dem --dim 3``: make and crush the cube into ``--out``, resuming what is there; print its measures.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (its flags of the other dimension already refused).

    Returns
    -------
    int
        The exit status: 0 (bad input and a state that cannot be resumed raise ``BadInput``, exit 2).
    """
    from dem.errors import RunConflict
    from dem.spheres.checkpoint import RESTART
    from dem.spheres.run import run_cube

    config = cube_config(args)
    out = args.out or DEFAULT_OUT
    check_output_folder(out)
    try:
        s = run_cube(config, out, progress=lambda m: print(m, flush=True), restart=args.restart,
                     render=not args.no_render)
    except RunConflict as e:
        raise BadInput(str(e).replace(RESTART, "--restart starts over (or use another --out)"))
    files = ", ".join(n for n in ("config.toml", "genesis.json", "curve.csv", "cracks.csv", "events.csv",
                                  "summary.json", "clusters.csv", "particles.vtu", "contacts.vtu", "slices-broken-bonds.png",
                                  "clusters-3d.png", "force-chains-mid.png", "genesis.npz", "checkpoint.npz")
                      if (out / n).exists())
    print(f"[dem --dim 3] files in {out}: {files}", flush=True)
    print(summary_line(s, out), flush=True)
    return 0
