"""The limit load of the cube with the Drucker-Prager perfectly plastic law, and its files.

:func:`run_plastic_study` loads one platen condition to its limit with :class:`fem.plastic_solve.PlasticSolver` and
writes ``curve.csv``, ``plastic.vtu``, the plastic-strain slices, ``curve.png``, ``summary.json`` and a
``config.toml`` that reruns it (docs/plasticity.md, "Running it").
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import meshio
import numpy as np
from skfem.io.meshio import to_meshio

from atomicfiles import atomic_path, write_csv, write_json, write_toml
from plotting import pyplot
from plotting.offscreen import rendering_record

from .elasticity import assemble, deviator
from .failure import von_mises
from .mesh import cube_mesh, nodal_average
from .params import FemConfig
from .plastic_solve import PlasticRun, PlasticSolver
from .plasticity import PlasticConfig
from .tension_cutoff import APEX, CONE, CONE_TENSION, TENSION

CURVE_COLUMNS = ["step", "displacement_m", "force_N", "strain", "stress_Pa", "stress_over_f_c", "iterations",
                 "residual", "plastic_point_fraction", "sliding_fraction", "secant_over_elastic"]
"""curve.csv columns: force and stress compression positive; ``residual`` relative; ``sliding_fraction`` empty
without Coulomb platens. The first row, without a step number, is the unloaded specimen; step 0 is first yield
(the elastic solution scaled to it)."""

FILES = ("summary.json", "config.toml", "curve.csv", "plastic.vtu", "curve.png", "slices-plastic_strain.png")
"""What a run writes (removed first by the next run in the same folder)."""


def run_plastic_study(config: FemConfig, plastic: PlasticConfig, out: Path, progress: Callable[[str], None] = print,
                      render: bool = True) -> dict:
    """Load the cube of one configuration to its limit and write its folder.

    ``config.strain`` is not used: the platen travels to the plateau or to ``plastic.solver.max_strain``.

    Parameters
    ----------
    config : FemConfig
        Mesh (order 1), E, nu and platen condition.
    plastic : PlasticConfig
        The material and the solver's settings.
    out : Path
        The folder (created; an earlier run's files are removed first).
    progress : callable
        Receives the solver's lines.
    render : bool
        Draw the PNG pictures.

    Returns
    -------
    dict
        The summary written to ``summary.json``.
    """
    if config.order != 1:
        raise ValueError(f"order = {config.order}: the plastic study needs trilinear elements, order = 1")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for stale in FILES:
        (out / stale).unlink(missing_ok=True)
    start = time.perf_counter()
    system = assemble(cube_mesh(config.side_m, config.cells), config.E_Pa, config.nu)
    settings = plastic.solver
    solver = PlasticSolver(system, config.bc, plastic.material(), mu=config.mu, bbar=settings.bbar, tol=settings.tol,
                           max_iter=settings.max_iter, max_cutbacks=settings.max_cutbacks,
                           friction_penalty=settings.friction_penalty)
    write_toml(out / "config.toml", {**config.model_dump(), "plastic": plastic.model_dump()})
    t_setup = time.perf_counter() - start
    run = solver.run(max_strain=settings.max_strain, growth=settings.growth, first_increment=settings.first_increment,
                     plateau_fraction=settings.plateau_fraction, progress=progress)
    start = time.perf_counter()
    write_curve(run, config, plastic, out / "curve.csv")
    fields = element_fields(run)
    write_field(run, solver, fields, out / "plastic.vtu")
    t_files = time.perf_counter() - start
    start = time.perf_counter()
    pictures = render_plastic(run, solver, fields, config, plastic, out) if render else {}
    t_render = time.perf_counter() - start
    data = summary(run, solver, config, plastic)
    data["timings_s"] = {"setup": t_setup, "solve": run.run_time_s, "files": t_files, "render": t_render}
    data["files"] = {"curve": "curve.csv", "field": "plastic.vtu", **pictures}
    if render:
        data["rendering"] = rendering_record()
    write_json(out / "summary.json", data)
    return data


def write_curve(run: PlasticRun, config: FemConfig, plastic: PlasticConfig, path: Path) -> None:
    """``curve.csv``: the unloaded specimen and every converged step.

    Parameters
    ----------
    run : PlasticRun
        The run.
    config : FemConfig
        Its configuration (the side, m).
    plastic : PlasticConfig
        Its parameters (f_c, Pa).
    path : Path
        The CSV file.
    """
    H, A, f_c = config.side_m, config.side_m**2, plastic.compressive_strength_Pa
    rows = [["", 0.0, 0.0, 0.0, 0.0, 0.0, "", "", 0.0, "", ""]]
    rows += [[s.step, s.delta_m, s.force_N, s.delta_m / H, s.force_N / A, s.force_N / A / f_c, s.iterations,
              s.residual, s.plastic_fraction, "" if s.sliding_fraction is None else s.sliding_fraction,
              s.secant_ratio] for s in run.steps]
    write_csv(path, CURVE_COLUMNS, rows)


def element_fields(run: PlasticRun) -> dict[str, np.ndarray]:
    """Per-element fields of the last converged step.

    The Gauss-point mean stress tensor, its sigma_zz, von Mises and mean stress; the Gauss-point means of the
    equivalent plastic strain sqrt(2/3 e_p : e_p) (e_p the deviatoric plastic strain) and of the volumetric plastic
    strain tr eps_p; the shares of its Gauss points on the cone, at its apex and on the tension cut-off
    (``fem.tension_cutoff``; a point on the cone and the cut-off counts in both).

    Parameters
    ----------
    run : PlasticRun
        The run.

    Returns
    -------
    dict
        Arrays per element (Pa for stresses, 1 for strains and shares).
    """
    stress = run.stress.mean(axis=1)
    e_p = deviator(run.plastic_strain)
    return {
        "stress_Pa": stress.reshape(-1, 9),
        "sigma_zz_Pa": stress[:, 2, 2],
        "von_mises_Pa": von_mises(stress.transpose(1, 2, 0)),
        "mean_stress_Pa": np.trace(stress, axis1=1, axis2=2) / 3.0,
        "equivalent_plastic_strain": np.sqrt(2.0 / 3.0 * np.einsum("eqij,eqij->eq", e_p, e_p)).mean(axis=1),
        "volumetric_plastic_strain": np.trace(run.plastic_strain, axis1=2, axis2=3).mean(axis=1),
        "cone_point_fraction": np.isin(run.mode, (CONE, CONE_TENSION)).mean(axis=1),
        "apex_point_fraction": (run.mode == APEX).mean(axis=1),
        "tension_point_fraction": np.isin(run.mode, (TENSION, CONE_TENSION)).mean(axis=1),
    }


def contact_point_data(run: PlasticRun, solver: PlasticSolver) -> dict[str, np.ndarray]:
    """Nodal slip and sliding flag of Coulomb platens.

    Parameters
    ----------
    run : PlasticRun
        The run.
    solver : PlasticSolver
        Its solver.

    Returns
    -------
    dict
        ``platen_slip_m`` (nvertices, 3) (m, in-plane components, zero off the contact points) and
        ``platen_sliding`` (nvertices,); empty without friction.
    """
    if run.slip is None:
        return {}
    components = np.array(solver.system.basis.split_indices())  # (3, nvertices) dofs of u_x, u_y, u_z
    node_of_dof = np.empty(components.size, dtype=int)
    node_of_dof[components[0]] = np.arange(components.shape[1])
    nodes = node_of_dof[solver.sup.friction_dofs[:, 0]]
    slip = np.zeros((components.shape[1], 3))
    slip[nodes, :2] = run.slip
    sliding = np.zeros(components.shape[1])
    sliding[nodes] = run.sliding
    return {"platen_slip_m": slip, "platen_sliding": sliding}


def write_field(run: PlasticRun, solver: PlasticSolver, fields: dict[str, np.ndarray], path: Path) -> None:
    """``plastic.vtu``: the last converged step's element fields and nodal displacement (and platen slip).

    Parameters
    ----------
    run : PlasticRun
        The run.
    solver : PlasticSolver
        Its solver.
    fields : dict
        :func:`element_fields` of the run.
    path : Path
        The VTU file.
    """
    mesh = to_meshio(solver.system.cube.mesh)
    point = {"displacement_m": solver.system.nodal_displacement(run.u).T, **contact_point_data(run, solver)}
    out = meshio.Mesh(mesh.points, mesh.cells, point_data={k: v.astype(np.float32) for k, v in point.items()},
                      cell_data={k: [v.astype(np.float32)] for k, v in fields.items()})
    with atomic_path(path) as tmp:
        out.write(tmp, file_format="vtu")


def summary(run: PlasticRun, solver: PlasticSolver, config: FemConfig, plastic: PlasticConfig) -> dict:
    """The study's ``summary.json`` content (SI units; keys carry their unit).

    Parameters
    ----------
    run : PlasticRun
        The run.
    solver : PlasticSolver
        Its solver.
    config : FemConfig
        Its configuration.
    plastic : PlasticConfig
        Its parameters.

    Returns
    -------
    dict
        The summary (without timings, files and rendering, which :func:`run_plastic_study` adds).
    """
    area, f_c = config.side_m**2, plastic.compressive_strength_Pa
    material = solver.material
    limit_stress = run.limit_force_N / area
    last = run.steps[-1]
    return {
        "bc": config.bc, "mu": config.mu if config.bc == "coulomb" else None, "cells": config.cells,
        "side_m": config.side_m, "E_Pa": config.E_Pa, "nu": config.nu,
        "material": {**material.model_dump(), "cohesion_Pa": material.cohesion_Pa, "eta": material.eta,
                     "eta_bar": material.eta_bar, "xi_c_Pa": material.xi_c,
                     "cone_tensile_strength_Pa": material.cone_tensile_strength_Pa},
        "solver": plastic.solver.model_dump(),
        "limit_force_N": run.limit_force_N if run.reached_plateau else None,
        "limit_stress_Pa": limit_stress if run.reached_plateau else None,
        "limit_over_f_c": limit_stress / f_c if run.reached_plateau else None,
        "largest_force_N": run.limit_force_N,
        "largest_stress_Pa": limit_stress,
        "reached_plateau": run.reached_plateau,
        "stop_reason": run.stop_reason,
        "first_yield": {"displacement_m": run.steps[0].delta_m, "force_N": run.steps[0].force_N,
                        "stress_Pa": run.steps[0].force_N / area},
        "end": {"displacement_m": last.delta_m, "strain": last.delta_m / config.side_m,
                "secant_over_elastic": last.secant_ratio, "plastic_point_fraction": last.plastic_fraction,
                "sliding_fraction": last.sliding_fraction},
        "steps": len(run.steps) - 1,
        "iterations": sum(s.iterations for s in run.steps[1:]),
        "solver_wall_s": run.run_time_s,
        "notes": {
            "limit": "the platen force where a step's secant stiffness fell below plateau_fraction of the elastic "
                     "one (perfect plasticity has no peak); null unless reached_plateau; without it, "
                     "largest_force_N is only the largest force reached",
            "frictionless": "with bc both-frictionless the stress is uniaxial and uniform: the limit is f_c x area "
                            "exactly; end restraint raises it (confinement of the cone)",
            "plateau_strain": "where the plateau is met depends on the load steps (growth, first_increment, "
                              "plateau_fraction), the limit hardly: 4 cells, fixed, growth 1.2 / 1.5 / 2 meet it "
                              "at 20 / 32 / 47 % strain with limits 1.5894 to 1.5905 f_c",
            "stress": "nominal: force over the undeformed area; compression positive",
            "small_strain": "small-strain plasticity: a plateau far past concrete's peak strain (about 0.2-0.3 %) "
                            "is a bound of the perfectly plastic material, not a test's strain at peak",
        },
    }


def render_plastic(run: PlasticRun, solver: PlasticSolver, fields: dict[str, np.ndarray], config: FemConfig,
                   plastic: PlasticConfig, out: Path) -> dict:
    """Equivalent plastic strain on the slices at the end, and the stress-strain curve, as PNG.

    Parameters
    ----------
    run : PlasticRun
        The run.
    solver : PlasticSolver
        Its solver.
    fields : dict
        :func:`element_fields` of the run.
    config : FemConfig
        Its configuration (slices, palette).
    plastic : PlasticConfig
        Its parameters (for the titles).
    out : Path
        The folder.

    Returns
    -------
    dict
        One record per picture, paths relative to ``out``.
    """
    from .slices import render_slices

    cube = solver.system.cube
    title = (f"{config.bc}" + (f" (mu = {config.mu:g})" if config.bc == "coulomb" else "")
             + f", {config.cells}^3 cells, phi = {plastic.friction_angle_deg:g} deg, "
             f"psi = {plastic.dilation_angle_deg:g} deg"
             + ("" if plastic.tensile_strength_Pa is None else f", f_t = {plastic.tensile_strength_Pa / 1e6:.3g} MPa"))
    last = run.steps[-1]
    nodal = nodal_average(cube.mesh.t, fields["equivalent_plastic_strain"], cube.mesh.nvertices)
    pictures = {"slices_plastic_strain": render_slices(
        cube, nodal, out / "slices-plastic_strain.png", label="equivalent plastic strain (1), element mean "
        "averaged to nodes", n_slices=config.slices, palette=config.palette,
        title=f"{title}; end: {last.delta_m * 1e3:.3g} mm, {last.force_N / 1e3:.4g} kN")}
    pictures["curve"] = plot_curve(run, config, plastic, out / "curve.png", title)
    for picture in pictures.values():  # paths relative to the study folder
        picture["path"] = Path(picture["path"]).name
    return pictures


def plot_curve(run: PlasticRun, config: FemConfig, plastic: PlasticConfig, path: Path, title: str) -> dict:
    """Nominal stress against nominal strain (MPa, %) with f_c and, if reached, the limit.

    Parameters
    ----------
    run : PlasticRun
        The run.
    config : FemConfig
        Its configuration.
    plastic : PlasticConfig
        Its parameters.
    path : Path
        The PNG file.
    title : str
        The title.

    Returns
    -------
    dict
        ``path``.
    """
    plt = pyplot()
    area, H = config.side_m**2, config.side_m
    strain = np.array([0.0] + [s.delta_m / H for s in run.steps]) * 100
    stress = np.array([0.0] + [s.force_N / area for s in run.steps]) / 1e6
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.plot(strain, stress, "-o", ms=2.5, label="Drucker-Prager, perfectly plastic")
    ax.axhline(plastic.compressive_strength_Pa / 1e6, ls=":", c="0.4", label="f_c (uniaxial strength)")
    if run.reached_plateau:
        ax.axhline(run.limit_force_N / area / 1e6, ls="--", c="tab:red",
                   label=f"limit {run.limit_force_N / area / plastic.compressive_strength_Pa:.3f} f_c")
    ax.set_xlabel("nominal axial strain (%)")
    ax.set_ylabel("nominal axial stress (MPa)")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return {"path": str(path)}
