"""The ``cubestudy`` command line.

Subcommands:
  fem        3-D linear-elastic cube under the platen conditions (fem/)
  dem        2-D bonded-particle specimen crushed between platens (dem/)
  sweep      the paper's parametric studies (Figs. 12-15) as cached dask sweeps
  calibrate  kn and bond strength for a target E and strength
  lab        read and process lab compression records (strength, Etan50, toe, EN 12390-13 modulus)
  reproduce  the paper's study end to end with embedded defaults

Invalid parameters stop before any computation with one line naming the
parameter, its value, the allowed range and the unit, and exit status 2.
"""

from __future__ import annotations

import argparse
import functools
import json
import shlex
import sys
import time
import tomllib
from pathlib import Path

from pydantic import ValidationError

from atomicfiles import write_json
from dem.errors import RelaxationNotConverged, TimeStepError
from dem.params import DemConfig
from fem.damage import DamageConfig
from fem.linsolve import SolverError
from fem.params import PAPER_CONDITIONS, PLATEN_CONDITIONS, FemConfig
from fem.plasticity import PlasticConfig
from fem.platens import ContactNotConverged

from compare.cli.errors import describe
from compare.paper import paper_value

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


DAMAGE_FLAGS = {
    "tensile_limit_Pa": "--tensile-limit",
    "shear_limit_Pa": "--shear-limit",
    "fracture_energy_J_per_m2": "--fracture-energy",
    "shear_retention_Pa": "--shear-retention",
    "friction_angle_deg": "--damage-friction-angle",
    "reference_length_m": "--reference-length",
    "step_strain": "--step-strain",
    "max_step_strain": "--max-step-strain",
    "max_strain": "--max-strain",
    "stop_fraction": "--stop-fraction",
    "tol": "--tol",
    "max_iter": "--max-iter",
    "max_steps": "--max-steps",
    "on_nonconverged": "--on-nonconverged",
    "vtu_every": "--vtu-every",
}
"""DamageConfig fields (fem.damage) and their flags with ``cubestudy fem --material damage``."""


PLASTIC_FLAGS = {
    "compressive_strength_Pa": "--compressive-strength",
    "friction_angle_deg": "--dp-friction-angle",
    "dilation_angle_deg": "--dilation-angle",
    "tensile_strength_Pa": "--tension-cutoff",
    "plateau_fraction": "--plateau-fraction",
    "max_strain": "--max-strain",
}
"""PlasticConfig fields (fem.plasticity) and their flags with ``cubestudy fem --material plastic``."""
PLASTIC_CELLS = 12
"""Elements per edge of ``reproduce``'s limit loads (``fem.plastic_study``); 8 gives limits 0.7 % (fixed) and 0.3 %
(top-frictionless) above it (README)."""
PLASTIC_UNUSED_FEM_FLAGS = ("--strain", "--solver", "--cohesion", "--friction-angle", "--tensile-strength")
"""Flags of the elastic cube that ``--material plastic`` does not use (refused, not ignored)."""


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


class BadInput(Exception):
    """A user error found before computing; reported in one line with exit status 2."""


class NotConverged(Exception):
    """A solve that did not converge; reported in one line with exit status 3."""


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
    g.add_argument("--step-strain", type=float, help=f"first increment after the onset, nominal strain (default {dd.step_strain:g})")
    g.add_argument("--max-step-strain", type=float, help=f"largest increment, nominal strain (default {dd.max_step_strain:g})")
    g.add_argument("--max-strain", type=float, help=f"stop at this nominal strain (default {dd.max_strain:g}; "
                   f"with --material plastic {PlasticConfig().max_strain:g})")
    g.add_argument("--stop-fraction", type=float, help=f"stop below this fraction of the peak after it (default {dd.stop_fraction:g})")
    g.add_argument("--tol", type=float, help=f"secant tolerance on the out-of-balance force / reactions (default {dd.tol:g})")
    g.add_argument("--max-iter", type=int, help=f"secant iterations per step before a cutback (default {dd.max_iter})")
    g.add_argument("--max-steps", type=int, help=f"load steps at most (default {dd.max_steps})")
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
                   f"fraction of the elastic one (default {pd.plateau_fraction:g})")
    g.add_argument("--no-bbar", action="store_true", help="plain strains instead of B-bar (locks; to show the effect)")


def _add_dem_arguments(p: argparse.ArgumentParser) -> None:
    d = DemConfig()
    p.add_argument("--config", type=Path, help="TOML file with DemConfig parameters (CLI flags override it)")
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
    p.add_argument("--no-render", action="store_true", help="skip the PNG pictures and the VTU file")
    p.add_argument("--out", type=Path, default=Path("results/dem"), help="output folder (default results/dem)")


def _add_run_arguments(p: argparse.ArgumentParser, default_out: str) -> None:
    p.add_argument("--size", default="quick", help="specimen: quick (3 cm, about 670 disks, seconds per run; default) "
                   "| paper (the paper's 5 cm specimen, about 2900 disks, about 25 s per run)")
    p.add_argument("--seeds", type=int, default=3, help="seeds per point (default 3): the scatter shown as error bars")
    p.add_argument("--workers", type=int, help="worker processes of the embedded dask LocalCluster (default: cores)")
    p.add_argument("--scheduler", help="address of an existing dask scheduler (tcp://host:8786) instead of a local cluster")
    p.add_argument("--serial", action="store_true", help="run in this process, one run after another (debugging)")
    p.add_argument("--out", type=Path, default=Path(default_out), help=f"output folder (default {default_out})")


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
    dem = sub.add_parser(
        "dem",
        help="2-D bonded-particle specimen (PFC2D-style contact or parallel bonds) crushed between platens",
        description=(
            "Make a seeded bonded-disk specimen (paper's genesis steps 1-6) and compress it between platens "
            "at constant speed until the stress falls below stop_fraction x peak. Writes to DIR: config.toml, "
            "genesis.npz, curve.csv (strain, stress Pa, force N, cracks), cracks.csv, summary.json (E_Pa Etan50, "
            "peak_stress_Pa, crack regions, quasi-static measures), cracks.png, force_chains.png, particles.vtu. "
            "Rerunning the same command resumes from the last checkpoint."
        ),
    )
    _add_dem_arguments(dem)
    dem.set_defaults(handler=cmd_dem)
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
    _add_run_arguments(sw, default_out="results/sweep")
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
    cal.add_argument("--E", type=float, default=paper_value("lab_E"),
                     help=f"target Young's modulus in Pa (default {paper_value('lab_E'):g}, the paper's lab)")
    cal.add_argument("--strength", type=float, default=paper_value("lab_strength"),
                     help=f"target strength in Pa (default {paper_value('lab_strength'):g}, the paper's lab)")
    cal.add_argument("--friction-angle", type=float, default=paper_value("dem_friction"),
                     help=f"inter-particle friction in deg (default {paper_value('dem_friction'):g}, the paper's)")
    cal.add_argument("--tolerance", type=float, default=0.02, help="relative tolerance on the strength, 1 (default 0.02)")
    cal.add_argument("--max-iterations", type=int, default=8, help="secant iterations at most (default 8)")
    _add_run_arguments(cal, default_out="results/calibrate")
    cal.set_defaults(handler=cmd_calibrate)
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
    lab.add_argument("--shape", help="specimen shape where the files give none: cube | cylinder | prism")
    lab.add_argument("--side", type=float, help="cube or prism side in m where the files give none")
    lab.add_argument("--diameter", type=float, help="cylinder diameter in m where the files give none")
    lab.add_argument("--height", type=float, help="specimen height in m where the files give none")
    lab.add_argument("--age", type=float, help="age at test in days where the files give none")
    lab.add_argument("--out", type=Path, default=Path("results/lab"), help="output folder (default results/lab)")
    lab.set_defaults(handler=cmd_lab)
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
    rep.add_argument("--workers", type=int, help="dask worker processes for the sweeps (default: cores)")
    rep.set_defaults(handler=cmd_reproduce)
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
    return parser


def _config_data(args: argparse.Namespace, flags: dict[str, str]) -> dict:
    """Parameters from ``--config`` (TOML) overridden by the flags given (raises BadInput)."""
    data: dict = {}
    if args.config is not None:
        try:
            data = tomllib.loads(args.config.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise BadInput(f"--config {args.config}: file not found")
        except (OSError, UnicodeDecodeError) as e:
            raise BadInput(f"--config {args.config}: cannot be read as UTF-8 text: {e}")
        except tomllib.TOMLDecodeError as e:
            raise BadInput(f"--config {args.config}: not valid TOML: {e}")
    for key, flag in flags.items():
        value = getattr(args, flag.lstrip("-").replace("-", "_"))
        if value is None:
            continue
        if "." in key:
            table, name = key.split(".", 1)
            data.setdefault(table, {})[name] = value
        else:
            data[key] = value
    return data


def fem_configs(args: argparse.Namespace) -> list[FemConfig]:
    """Validated configurations for every requested condition (raises BadInput)."""
    data = _config_data(args, FEM_FLAGS)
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


def check_output_folder(out: Path) -> None:
    """The output folder must be a folder, or creatable (raises BadInput before any computation)."""
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadInput(f"--out {out}: cannot be created: {e}")


@functools.cache
def announce_pictures() -> None:
    """Before the first picture, once: where VTK cannot render off screen, what is drawn instead and left out."""
    from plotting.offscreen import fallback_line

    line = fallback_line()
    if line:
        print(f"[pictures] {line}", flush=True)


def run_fem(configs: list[FemConfig], out: Path, render: bool = True) -> dict:
    """Solve and write each configuration under ``out/<bc>/``; record them in ``out/study.json``."""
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


def _material_config(args: argparse.Namespace, table: str, model, flags: dict[str, str], switches: dict):
    """``model`` validated from the [``table``] table of --config, overridden by ``flags`` and the set boolean
    ``switches`` {field: value} (raises BadInput)."""
    data = _config_data(args, {}).get(table, {})
    if not isinstance(data, dict):
        raise BadInput(f"--config {args.config}: {table} must be a table ([{table}]), got {data!r}")
    data = dict(data)
    for key, flag in flags.items():
        value = getattr(args, flag.lstrip("-").replace("-", "_"))
        if value is not None:
            data[key] = value
    data.update(switches)
    try:
        return model(**data)
    except ValidationError as e:
        raise BadInput(describe(e, model, flags))


def damage_config(args: argparse.Namespace) -> DamageConfig:
    """The validated damage parameters: the [damage] table of --config, overridden by the flags (raises BadInput)."""
    return _material_config(args, "damage", DamageConfig, DAMAGE_FLAGS,
                            {"regularise": False} if args.no_regularise else {})


def plastic_config(args: argparse.Namespace) -> PlasticConfig:
    """The validated plastic parameters: the [plastic] table of --config, overridden by the flags (raises BadInput)."""
    return _material_config(args, "plastic", PlasticConfig, PLASTIC_FLAGS, {"bbar": False} if args.no_bbar else {})


def _given(args: argparse.Namespace, flags: dict[str, str]) -> list[str]:
    """The flags of ``flags`` given on the command line."""
    return [flag for flag in flags.values() if getattr(args, flag.lstrip("-").replace("-", "_")) is not None]


def cmd_fem(args: argparse.Namespace) -> int:
    configs = fem_configs(args)
    used = {"elastic": (), "damage": (*DAMAGE_FLAGS.values(), "--no-regularise"),
            "plastic": (*PLASTIC_FLAGS.values(), "--no-bbar")}
    given = _given(args, {**DAMAGE_FLAGS, **PLASTIC_FLAGS}) + ["--no-regularise"] * args.no_regularise \
        + ["--no-bbar"] * args.no_bbar
    stray = [flag for flag in given if flag not in used[args.material]]
    if stray:
        need = " or ".join(m for m in ("damage", "plastic") if any(f in used[m] for f in stray))
        raise BadInput(f"{', '.join(stray)}: not used with --material {args.material} (need --material {need})")
    if args.material == "plastic":
        elastic_only = [f for f in _given(args, FEM_FLAGS) if f in PLASTIC_UNUSED_FEM_FLAGS]
        if elastic_only:
            raise BadInput(f"{', '.join(elastic_only)}: not used with --material plastic (the elastic cube's failure "
                           "index, strain and solver; the cone's strength and angles are --compressive-strength, "
                           "--dp-friction-angle, --dilation-angle, its tension cut-off --tension-cutoff)")
        if any(c.bc == "coulomb" and c.mu == 0 for c in configs):
            raise BadInput("mu (--mu) = 0 is not allowed with --material plastic and bc = 'coulomb': mu > 0 (use "
                           "--bc both-frictionless for mu = 0) [unit: dimensionless]")
    tables = [t for t in ("damage", "plastic") if t in _config_data(args, {})]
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
    """The limit-load study of each condition into ``out/<bc>/``."""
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
    """The damage study of each condition into ``out/<bc>/``."""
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


def dem_config(args: argparse.Namespace) -> DemConfig:
    """The validated DEM configuration, time step checked against the critical step (raises BadInput)."""
    from dem.run import check_time_step

    try:
        config = DemConfig(**_config_data(args, DEM_FLAGS))
    except ValidationError as e:
        raise BadInput(describe(e, DemConfig, DEM_FLAGS))
    try:
        check_time_step(config)
    except TimeStepError as e:
        raise BadInput(f"dt_s (--dt): {e}")
    return config


def cmd_dem(args: argparse.Namespace) -> int:
    from dem.run import RunConflict, run_test

    config = dem_config(args)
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


def _floats(text: str | None, flag: str) -> list[float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise BadInput(f"{flag} = {text!r}: expected comma-separated numbers")
    if not values:
        raise BadInput(f"{flag} = {text!r}: no values")
    return values


def backend_of(args: argparse.Namespace):
    """The run backend chosen on the command line (raises BadInput)."""
    import os

    from compare.runs import Backend

    if args.size not in ("quick", "paper"):
        raise BadInput(f"size (--size) = {args.size!r} is not allowed: one of quick, paper [unit: no unit]")
    if args.seeds < 1:
        raise BadInput(f"seeds (--seeds) = {args.seeds} is not allowed: 1 <= seeds [unit: dimensionless]")
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"workers (--workers) = {args.workers} is not allowed: 1 <= workers [unit: dimensionless]")
    if args.serial and args.scheduler:
        raise BadInput("--serial and --scheduler exclude each other")
    if args.serial:
        return Backend("serial")
    if args.scheduler:
        return Backend("scheduler", address=args.scheduler)
    return Backend("local", workers=args.workers or os.cpu_count() or 1)


def cmd_sweep(args: argparse.Namespace) -> int:
    from compare.studies.sweeps import STUDIES, build_sweep, run_sweep

    if args.study not in STUDIES:
        raise BadInput(f"study = {args.study!r} is not allowed: one of {', '.join(STUDIES)} [unit: no unit]")
    backend = backend_of(args)
    surface = None
    if args.study == "surface":
        if args.values:
            raise BadInput("--values is for the 1-D studies; the surface takes --friction-values and --bond-values")
        from compare.studies.sweeps import DEFAULT_SURFACE

        surface = {"friction_deg": _floats(args.friction_values, "--friction-values") or DEFAULT_SURFACE["friction_deg"],
                   "bond_N": _floats(args.bond_values, "--bond-values") or DEFAULT_SURFACE["bond_N"]}
    try:
        sweep = build_sweep(args.study, args.size, list(range(1, args.seeds + 1)), _floats(args.values, "--values"), surface)
    except ValidationError as e:
        raise BadInput(describe(e, DemConfig, DEM_FLAGS))
    check_output_folder(args.out)
    start = time.perf_counter()
    fit = run_sweep(sweep, args.out, backend, progress=lambda m: print(m, flush=True))
    keys = {"kn": ("slope", "R2"), "friction": ("slope", "R2"), "bond": ("slope", "R2"), "surface": ("verdict",)}[args.study]
    print(f"[sweep {args.study}] {fit['runs']} runs ({fit['computed_now']} computed) in "
          f"{time.perf_counter() - start:.1f} s: " + ", ".join(f"{k} {fit[k]}" for k in keys) + f" -> {args.out}",
          flush=True)
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from compare.studies.calibration import calibrate

    backend = backend_of(args)
    for name, value, low, high, unit in (("E (--E)", args.E, 0, 1e13, "Pa"), ("strength (--strength)", args.strength, 0, 1e10, "Pa"),
                                         ("tolerance (--tolerance)", args.tolerance, 0, 0.5, "dimensionless")):
        if not low < value <= high:
            raise BadInput(f"{name} = {value} is not allowed: {low:g} < value <= {high:g} [unit: {unit}]")
    if args.max_iterations < 1:
        raise BadInput(f"max_iterations (--max-iterations) = {args.max_iterations} is not allowed: 1 <= value")
    try:
        DemConfig(friction_deg=args.friction_angle)
    except ValidationError as e:
        raise BadInput(describe(e, DemConfig, DEM_FLAGS))
    check_output_folder(args.out)
    r = calibrate(args.E, args.strength, args.friction_angle, list(range(1, args.seeds + 1)), args.size, args.out,
                  backend, tolerance=args.tolerance, max_iterations=args.max_iterations,
                  progress=lambda m: print(m, flush=True))
    f, a = r["found"], r["achieved"]
    print(f"[calibrate] kn = {f['kn_N_m']:.4g} N/m, bond = {f['bond_N']:.4g} N/m (paper: 9e8, 2.2e4): E "
          f"{a['E_Pa'] / 1e9:.3f} +- {a['E_sd_Pa'] / 1e9:.3f} GPa, strength {a['strength_Pa'] / 1e6:.2f} +- "
          f"{a['strength_sd_Pa'] / 1e6:.2f} MPa; {r['model_runs']} runs; converged {r['converged']} -> {args.out}",
          flush=True)
    return 0


def cmd_lab(args: argparse.Namespace) -> int:
    from compare.lab.processing import run_lab

    missing = [str(p) for p in args.paths if not p.exists()]
    if missing:
        raise BadInput(f"paths: not found: {', '.join(missing)}")
    overrides = {key: value for key, value in (("shape", args.shape), ("side_m", args.side),
                 ("diameter_m", args.diameter), ("height_m", args.height), ("age_days", args.age)) if value is not None}
    for key, value in overrides.items():
        if key == "shape" and value not in ("cube", "cylinder", "prism"):
            raise BadInput(f"shape (--shape) = {value!r} is not allowed: one of cube, cylinder, prism [unit: no unit]")
        if key != "shape" and not value > 0:
            unit = "d" if key == "age_days" else "m"
            raise BadInput(f"{key} (--{key.split('_')[0]}) = {value} is not allowed: 0 < {key} [unit: {unit}]")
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
    for bad in s["bad_files"]:
        print(f"[lab] bad file: {bad['error']}", flush=True)
    print(f"[lab] {s['n_specimens']} specimens, {len(s['bad_files'])} bad files -> {args.out}", flush=True)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    try:
        configs = [FemConfig(bc=bc, palette=args.palette) for bc in PAPER_CONDITIONS]
    except ValidationError as e:
        raise BadInput(describe(e, FemConfig, {"palette": "--palette"}))
    from dem.run import RunConflict, check_resumable, run_test

    check_lab_paths(args.lab)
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
    """Process lab records into out/lab and draw their curves beside FEM and DEM (out/compare/curves-lab.png)."""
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


def cmd_diagnose(args: argparse.Namespace) -> int:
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
            from compare.gap.validate.twins import TWINS, validate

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
            print(f"[diagnose] confusion matrix and recovery -> {args.out / 'twins.html'}", flush=True)
            return 0
        if args.paper:
            from compare.gap.validate.lab_checks import diagnose_paper

            r = diagnose_paper(args.out, args.compliance, say)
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
    print(f"[diagnose] {r['verdict']['text']} -> {args.out / 'diagnosis.html'}", flush=True)
    for m in r.get("messages", []):
        print(f"  note: {m}", flush=True)
    return 0


def run_lab_checks(data: list[Path], out: Path, say) -> dict:
    """The real-data checks of the diagnosis and the paper diagnosed with the compliance they fitted."""
    from compare.gap.validate.lab_checks import diagnose_paper, emod_check, strength_ratio_check

    emod = emod_check(data, out / "emod", progress=say)
    split = emod["split"]
    print(f"[diagnose] E-modulus runs: compliance fitted on {', '.join(split['train'])}; held out "
          f"{', '.join(split['held_out'])}: RMS error of E_specimen against the lab XML "
          f"{split.get('rms_error_pct', float('nan')):.1f} %; leave one out RMS "
          f"{emod['leave_one_out']['rms_error_pct']:.1f} %", flush=True)
    ratio = strength_ratio_check(data, out / "ratio", progress=say)
    print(f"[diagnose] cube / cylinder strength: {ratio['all_mixes']['verdict']}", flush=True)
    compliance = ((split.get("fit") or {}).get("params", {}).get("machine_compliance_m_N") or {}).get("value")
    paper = diagnose_paper(out / "paper", compliance, say)
    print(f"[diagnose] paper: E_specimen >= {paper['conclusion']['E_specimen_lower_bound_Pa'] / 1e9:.3f} GPa -> "
          f"{out / 'paper'}", flush=True)
    return {"emod": emod, "ratio": ratio, "paper": paper}


def check_lab_paths(paths: list[Path] | None) -> None:
    missing = [str(p) for p in paths or [] if not Path(p).exists()]
    if missing:
        raise BadInput(f"--lab: {', '.join(missing)}: no such file or folder")


def write_report(out: Path, command: str) -> Path:
    from reports.main import build_report

    path = build_report(out, command=command)
    print(f"[report] {path} (open it in a browser; the folder is self-contained)", flush=True)
    return path


def cmd_report(args: argparse.Namespace) -> int:
    if not args.out.is_dir():
        raise BadInput(f"--out {args.out}: no such results folder (run cubestudy reproduce --out {args.out})")
    if args.lab:
        draw_lab_beside(args.lab, args.out)
    write_report(args.out, shlex.join(["cubestudy", *args.argv]))
    return 0


def reproduce_diagnosis(args: argparse.Namespace) -> None:
    """The paper's lab test diagnosed (what its crosshead E says about the specimen and kn); with --lab, the
    real-data checks first, whose fitted machine compliance the paper's diagnosis then assumes."""
    from compare.gap.validate.lab_checks import diagnose_paper

    say = lambda m: print(m, flush=True) if m.startswith(("[", "emod check", "strength ratio")) else None  # noqa: E731
    start = time.perf_counter()
    if args.lab:
        run_lab_checks(args.lab, args.out / "diagnosis", lambda m: print(m, flush=True))
    else:
        r = diagnose_paper(args.out / "diagnosis" / "paper", None, say)
        print(f"[diagnose] paper: E_specimen >= {r['conclusion']['E_specimen_lower_bound_Pa'] / 1e9:.3f} GPa (no "
              f"upper bound from one crosshead record)", flush=True)
    print(f"[diagnose] {time.perf_counter() - start:.1f} s -> {args.out / 'diagnosis'}", flush=True)


def reproduce_damage(args: argparse.Namespace) -> None:
    """The paper's brittle-damage re-run and the two variants that explain its flattening (compare.studies.damage_variants)."""
    from compare.studies.damage_variants import compare_damage, run_variants

    start = time.perf_counter()
    run_variants(args.out / "fem-damage", progress=lambda m: print(m, flush=True))
    d = compare_damage(args.out / "fem-damage", args.out / "fem" / "fixed", args.out / "dem", args.out / "compare")
    flat = {name: v["flattening"]["platen_layers_flatten"] for name, v in d["variants"].items()}
    print(f"[fem damage] platen layers flatten: {', '.join(f'{k} {v}' for k, v in flat.items())}; "
          f"{time.perf_counter() - start:.1f} s -> {args.out / 'fem-damage'}", flush=True)


def reproduce_sweeps(args: argparse.Namespace) -> None:
    """The paper's four studies and its calibration (3 seeds; quick 3 cm specimen, or the paper's 5 cm with
    --full), cached."""
    import os

    from compare.studies.calibration import LAB, calibrate
    from compare.runs import Backend
    from compare.studies.sweeps import STUDIES, build_sweep, run_sweep

    if args.workers is not None and args.workers < 1:
        raise BadInput(f"workers (--workers) = {args.workers} is not allowed: 1 <= workers [unit: dimensionless]")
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
    """The paper's numbers beside the workbench's: paper_vs_workbench.csv, and a summary on the terminal."""
    from compare.paper import format_value, write_comparison_csv

    rows = write_comparison_csv(out)
    for r in rows:
        diff = f" ({100 * r['relative_difference']:+.0f} %)" if r["relative_difference"] is not None else ""
        print(f"  {r['what']}: paper {format_value(r['paper'], r['unit'])}, workbench "
              f"{format_value(r['workbench'], r['unit'])}{diff} [{r['status']}]", flush=True)
    print(f"[paper] {len(rows)} numbers -> {out / 'paper_vs_workbench.csv'}", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.argv = argv  # the command as typed, recorded in the report
    try:
        return args.handler(args)
    except BadInput as e:
        print(f"cubestudy {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except TimeStepError as e:
        print(f"cubestudy {args.command}: error: dt_s (--dt): {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (ContactNotConverged, SolverError, RelaxationNotConverged, NotConverged) as e:
        print(f"cubestudy {args.command}: error: {e}", file=sys.stderr)
        return EXIT_NOT_CONVERGED


if __name__ == "__main__":
    sys.exit(main())
