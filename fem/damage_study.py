"""The damage study of the cube past its peak (Yu, Tung & Weng 2008, section 4.1) and its files.

:func:`run_damage_study` runs :class:`fem.damage_solve.DamageSolver` on one platen condition and writes
``curve.csv``, the ParaView series ``damage.pvd``, the damage slices, ``curve.png``, ``summary.json`` and a
``config.toml`` that reruns it (docs/damage.md, "Running it").
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import meshio
import numpy as np
from skfem.io.meshio import to_meshio

from atomicfiles import atomic_path, write_csv, write_json, write_text, write_toml
from plotting import pyplot
from plotting.offscreen import rendering_record

from .damage import DamageConfig
from .damage_solve import DamageRun, DamageSolver, DamageState, StepRecord
from .elasticity import assemble
from .mesh import CubeMesh, cube_mesh, nodal_average
from .params import NU_NOT_IN_PAPER, FemConfig

CURVE_COLUMNS = ["step", "displacement_m", "force_N", "strain", "stress_Pa", "iterations", "converged", "residual",
                 "cutbacks", "iterations_all_attempts", "linear_iterations", "damaged_points", "max_damage", "work_J",
                 "stored_J", "wall_s", "snap_back", "after_nonconverged", "accepted", "material_dissipation_J",
                 "friction_work_J", "balance_residual_J", "step_balance_residual_J"]
"""curve.csv columns: force and stress compression positive; ``converged``, ``snap_back`` (a converged step reached
by an untraced jump), ``after_nonconverged`` (a step before it did not converge and was carried on) and
``accepted`` (false only for the last row of a run stopped by a step that did not converge: that attempt's
unbalanced values) are true/false; residual is relative; energies in J."""

HEAVY = 0.5
"""An element counts as heavily damaged when its mean damage is at least this."""

FLATTENING = 2.0
"""The platen layers "flatten" (the paper's words) when their share of the shortening at the end exceeds this
multiple of the share 2/cells they would take in a uniform cube."""


def element_classes(cells: int) -> tuple[np.ndarray, np.ndarray]:
    """Class and layer of each element of a cells^3 cube, in :func:`cube_mesh` order.

    Classes: ``corner`` (touches three faces), ``contact-face edge`` / ``vertical edge`` (two), ``contact face`` /
    ``side face`` (one), ``interior``.

    Parameters
    ----------
    cells : int
        Elements per edge.

    Returns
    -------
    classes : ndarray of str (nelems,)
        The class of each element.
    layer : ndarray of int (nelems,)
        Its layer index k, 0 at the bottom platen.
    """
    cube = cube_mesh(1.0, cells)
    centre = cube.mesh.p[:, cube.mesh.t].mean(axis=1)
    i, j, k = np.floor(centre * cells).astype(int)
    at = [(a == 0) | (a == cells - 1) for a in (i, j, k)]
    count = at[0].astype(int) + at[1] + at[2]
    cls = np.where(count == 3, "corner", np.where(
        count == 2, np.where(at[2], "contact-face edge", "vertical edge"), np.where(
            count == 1, np.where(at[2], "contact face", "side face"), "interior")))
    return cls, k


def _class_counts(classes: np.ndarray, mask: np.ndarray) -> dict[str, int]:
    names, counts = np.unique(classes[mask], return_counts=True)
    return {str(n): int(c) for n, c in zip(names, counts)}


def _layer_shortening(cube: CubeMesh, solver: DamageSolver, u: np.ndarray) -> np.ndarray:
    """(cells,) shortening (m) of each element layer: mean u_z of its lower plane minus that of its upper plane."""
    uz = cube.to_lattice(solver.system.nodal_displacement(u)[2]).mean(axis=(0, 1))
    return -np.diff(uz)


def zone_report(cube: CubeMesh, solver: DamageSolver, state: DamageState, classes: np.ndarray,
                layer: np.ndarray) -> dict:
    """Damage and shortening in the element layers next to the platens against the middle layer(s).

    Parameters
    ----------
    cube : CubeMesh
        The mesh.
    solver : DamageSolver
        The solver of the run.
    state : DamageState
        The state reported (the peak's or the end's).
    classes, layer : ndarray (nelems,)
        :func:`element_classes` of the mesh.

    Returns
    -------
    dict
        Damaged and heavily damaged fractions (1), mean damage (1) of the platen and middle layers and per layer,
        the layers' shares of the shortening (1), and the damaged elements by class.
    """
    n = cube.cells
    d = state.d.mean(axis=1)
    platen = (layer == 0) | (layer == n - 1)
    middle = np.isin(layer, [n // 2] if n % 2 else [n // 2 - 1, n // 2])
    shortening = _layer_shortening(cube, solver, state.u)
    total = float(shortening.sum())
    profile = [float(d[layer == k].mean()) for k in range(n)]
    return {
        "damaged_fraction_platen_layers": float((d[platen] > 0).mean()),
        "damaged_fraction_middle_layers": float((d[middle] > 0).mean()),
        "heavily_damaged_fraction_platen_layers": float((d[platen] >= HEAVY).mean()),
        "heavily_damaged_fraction_middle_layers": float((d[middle] >= HEAVY).mean()),
        "mean_damage_platen_layers": float(d[platen].mean()),
        "mean_damage_middle_layers": float(d[middle].mean()),
        "mean_damage_by_layer_bottom_to_top": profile,
        "shortening_share_platen_layers": float((shortening[0] + shortening[-1]) / total) if total else 0.0,
        "shortening_share_by_layer_bottom_to_top": (shortening / total).tolist() if total else [],
        "damaged_elements_by_class": _class_counts(classes, d > 0),
        "heavily_damaged_elements_by_class": _class_counts(classes, d >= HEAVY),
    }


class SeriesWriter:
    """Writes ``damage-NNNN.vtu`` per recorded step and keeps ``damage.pvd`` (rewritten atomically) listing them."""

    def __init__(self, out: Path, solver: DamageSolver, every: int):
        self.out, self.solver, self.every = Path(out), solver, every
        mesh = solver.system.cube.mesh
        self.points = mesh.p.T
        self.cells = [("hexahedron", to_meshio(mesh).cells_dict["hexahedron"])]  # scikit-fem order -> VTK's
        self.vertex = mesh.t
        self.written: list[tuple[int, float]] = []
        self.seconds = 0.0  # spent writing (s)
        for stale in self.out.glob("damage-*.vtu"):
            stale.unlink()

    def __call__(self, record: StepRecord, state: DamageState) -> None:
        if record.step == 1 or record.step % self.every == 0:
            self.write(record, state)

    def write(self, record: StepRecord, state: DamageState) -> None:
        """Write one step's ``damage-NNNN.vtu`` (once per step) and rewrite ``damage.pvd``.

        Parameters
        ----------
        record : StepRecord
            The step (its number and platen shortening, m, the series' time value).
        state : DamageState
            Its state.
        """
        if any(step == record.step for step, _ in self.written):
            return
        start = time.perf_counter()
        fields = self.solver.element_fields(state)
        cell = {
            "damage": fields["damage"],
            "damage_max": fields["damage_max"],
            "shear_mode_fraction": fields["shear_mode_fraction"],
            "stress_Pa": fields["stress_Pa"].reshape(-1, 9),
            "sigma_zz_Pa": fields["stress_Pa"][:, 2, 2],
            "strain": fields["strain"].reshape(-1, 9),
            "strain_zz": fields["strain"][:, 2, 2],
        }
        point = {"displacement_m": self.solver.system.nodal_displacement(state.u).T,
                 "damage": nodal_average(self.vertex, fields["damage"], self.points.shape[0])}
        mesh = meshio.Mesh(self.points, self.cells, point_data={k: v.astype(np.float32) for k, v in point.items()},
                           cell_data={k: [v.astype(np.float32)] for k, v in cell.items()})
        name = f"damage-{record.step:04d}.vtu"
        with atomic_path(self.out / name) as tmp:
            mesh.write(tmp, file_format="vtu")
        self.written.append((record.step, record.displacement_m))
        self.written.sort()
        # the time value is |shortening| (m): monotonic for compression and extension alike
        datasets = "\n".join(f'    <DataSet timestep="{abs(delta):.9g}" group="" part="0" file="damage-{step:04d}.vtu"/>'
                             for step, delta in self.written)
        write_text(self.out / "damage.pvd", '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
                   f'byte_order="LittleEndian">\n  <Collection>\n{datasets}\n  </Collection>\n</VTKFile>\n')
        self.seconds += time.perf_counter() - start


def run_damage_study(config: FemConfig, damage: DamageConfig, out: Path, progress: Callable[[str], None] = print,
                     render: bool = True) -> dict:
    """Run the damage study of one configuration and write its folder.

    ``config.strain`` is not used: the platen travels until the force falls below ``damage.solver.stop_fraction`` x
    the peak after the peak, or to ``damage.solver.max_strain``.

    Parameters
    ----------
    config : FemConfig
        Mesh (order 1), material and platen condition.
    damage : DamageConfig
        The damage law and the solver's settings.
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
        raise ValueError(f"order = {config.order}: the damage study needs trilinear elements, order = 1")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("damage.pvd", "summary.json", "config.toml", "curve.csv", "curve.png", "slices-damage-peak.png",
                  "slices-damage-end.png"):
        (out / stale).unlink(missing_ok=True)
    start = time.perf_counter()
    cube = cube_mesh(config.side_m, config.cells)
    system = assemble(cube, config.E_Pa, config.nu)
    solver = DamageSolver(system, config.bc, damage, mu=config.mu, method=config.solver.method)
    write_toml(out / "config.toml", {**config.model_dump(), "damage": damage.model_dump()})
    t_setup = time.perf_counter() - start
    writer = SeriesWriter(out, solver, damage.vtu_every)
    start = time.perf_counter()
    run = solver.run(progress=progress, on_step=writer)
    t_solve = time.perf_counter() - start
    start = time.perf_counter()
    writer.write(run.peak, run.peak_state)
    writer.write(run.records[-1], run.final_state)
    write_curve(run, config, out / "curve.csv")
    t_files = time.perf_counter() - start
    start = time.perf_counter()
    pictures = render_damage(run, solver, config, damage, out) if render else {}
    t_render = time.perf_counter() - start
    data = summary(run, solver, config, damage)
    data["timings_s"] = {"setup": t_setup, "solve": t_solve - writer.seconds, "files": t_files + writer.seconds,
                         "render": t_render}
    data["files"] = {"curve": "curve.csv", "series": "damage.pvd",
                     "steps_written": [f"damage-{s:04d}.vtu" for s, _ in writer.written], **pictures}
    if render:
        data["rendering"] = rendering_record()
    write_json(out / "summary.json", data)
    return data


def write_curve(run: DamageRun, config: FemConfig, path: Path) -> None:
    """``curve.csv``: a zero row, every recorded step, and the failed attempt of a run stopped by it (accepted false).

    Parameters
    ----------
    run : DamageRun
        The run.
    config : FemConfig
        Its configuration (the side, m, for strain and stress).
    path : Path
        The CSV file.
    """
    H, A = config.side_m, config.side_m**2

    def yes(flag: bool) -> str:
        return "true" if flag else "false"

    rows = [[0, 0.0, 0.0, 0.0, 0.0, 0, "true", 0.0, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, "false", "false", "true",
             0.0, 0.0, 0.0, 0.0]]
    attempts = [(r, True) for r in run.records] + ([(run.failed, False)] if run.failed else [])
    rows += [[r.step, r.displacement_m, r.force_N, r.displacement_m / H, r.force_N / A, r.iterations,
              yes(r.converged), r.residual, r.cutbacks, r.iterations_all_attempts,
              r.linear_iterations, r.damaged_points, r.max_damage, r.work_J, r.stored_J, r.wall_s, yes(r.snap_back),
              yes(r.after_nonconverged), yes(accepted), r.material_dissipation_J, r.friction_work_J,
              r.balance_residual_J, r.step_balance_residual_J] for r, accepted in attempts]
    write_csv(path, CURVE_COLUMNS, rows)


def summary(run: DamageRun, solver: DamageSolver, config: FemConfig, damage: DamageConfig) -> dict:
    """The study's ``summary.json`` content (SI units; keys carry their unit).

    Parameters
    ----------
    run : DamageRun
        The run.
    solver : DamageSolver
        Its solver.
    config : FemConfig
        Its configuration.
    damage : DamageConfig
        Its damage parameters.

    Returns
    -------
    dict
        The summary (without timings, files and rendering, which :func:`run_damage_study` adds).
    """
    cube = solver.system.cube
    classes, layer = element_classes(config.cells)
    H, A = config.side_m, config.side_m**2
    first = next((r for r in run.records if r.damaged_points), None)
    onset_element, onset_point = run.onset_point
    onset_xyz = np.asarray(solver.system.basis.global_coordinates())[:, onset_element, onset_point]
    elastic = run.records[0]
    end = run.records[-1]
    peak = run.peak
    records = run.records
    data = {
        "model": "isotropic continuum damage, Rankine tension + Tresca/Mohr-Coulomb shear modes, exponential "
                 "softening to the shear retention, crack-band regularised (fem.damage)",
        "bc": config.bc,
        "mu": config.mu,
        "cells": config.cells,
        "elements": int(solver.op.nelems),
        "side_m": H,
        "E_Pa": config.E_Pa,
        "nu": config.nu,
        "nu_note": NU_NOT_IN_PAPER,
        "element_size_m": solver.op.element_size_m,
        "band_width_m": solver.band_m,
        "max_band_width_m": damage.max_band_width_m(config.E_Pa),
        "regularise": damage.regularise,
        "softening_length_kappa_f": float(np.min(solver.kappa_f)),
        "parameters": damage.meanings(),
        "elastic_stiffness_N_per_m": elastic.force_N / elastic.displacement_m,
        "onset": {
            "displacement_m": run.onset_displacement_m,
            "force_N": elastic.force_N * run.onset_displacement_m / elastic.displacement_m,
            "nominal_stress_Pa": elastic.force_N * run.onset_displacement_m / elastic.displacement_m / A,
            "first_point_m": onset_xyz.tolist(),
            "first_point_element_class": str(classes[onset_element]),
            "note": "where the loading index of the elastic solution first reaches 1",
        },
        "first_damage": None if first is None else {
            "step": first.step,
            "displacement_m": first.displacement_m,
            "damaged_points": first.damaged_points,
            "note": "the elements damaged in the first step past the onset",
        },
        "peak": {"step": peak.step, "force_N": peak.force_N, "displacement_m": peak.displacement_m,
                 "nominal_stress_Pa": peak.force_N / A, "strain": peak.displacement_m / H,
                 "converged": peak.converged,
                 "zones": zone_report(cube, solver, run.peak_state, classes, layer)},
        "end": {"step": end.step, "force_N": end.force_N, "displacement_m": end.displacement_m,
                "fraction_of_peak": end.force_N / peak.force_N, "stop_reason": run.stop_reason,
                "reached_stop_fraction": run.stop_reason == "post_peak",
                "zones": zone_report(cube, solver, run.final_state, classes, layer)},
        "flattening": flattening(run, solver, cube),
        "energy": {"external_work_J": end.work_J, "stored_elastic_J": end.stored_J,
                   "penalty_stored_J": end.penalty_stored_J,
                   "dissipated_J": run.dissipated_J,
                   "dissipated_per_cross_section_J_per_m2": run.dissipated_J / A,
                   "material_dissipation_J": end.material_dissipation_J,
                   "friction_work_J": end.friction_work_J,
                   "balance_residual_J": end.balance_residual_J,
                   "balance_residual_fraction_of_work": end.balance_residual_J / end.work_J if end.work_J else 0.0,
                   "note": "dissipated_J = work - stored (continuum and stick springs) lumps everything; "
                           "material_dissipation_J = sum over steps and Gauss points of w Y dd with the damage "
                           "energy release rate Y = 1/2 eps : C : eps of the secant law (trapezoidal in the step); "
                           "friction_work_J = sum of t . d(slip) at the Coulomb contact points; balance_residual_J "
                           "= work - stored - material dissipation - friction work: the step discretisation (small) "
                           "plus what jumps (snap-backs) and unbalanced steps lose"},
        "steps": len(records),
        "iterations": int(sum(r.iterations for r in records)),
        "iterations_max_per_step": int(max(r.iterations for r in records)),
        "iterations_all_attempts": int(sum(r.iterations_all_attempts for r in records)),
        "linear_iterations": int(sum(r.linear_iterations for r in records)),
        "cutbacks": int(sum(r.cutbacks for r in records)),
        "nonconverged_steps": run.nonconverged_steps,
        "nonconverged_note": "steps that did not reach tol after all cutbacks; flagged converged = false in "
                             "curve.csv. on_nonconverged 'stop' ends the run at the first one (stop_reason "
                             "'not_converged'; the attempt is the last curve.csv row, accepted = false); 'record' "
                             "carries its unbalanced state on and flags every later step after_nonconverged",
        "on_nonconverged": damage.solver.on_nonconverged,
        "first_nonconverged_step": run.first_nonconverged_step,
        "reliable_after_step": run.reliable_after_step,
        "reliable_note": "reliable_after_step: the last step reached through converged steps only; the results of "
                         "later steps (if any) rest on a state that was not in equilibrium",
        "not_converged_attempt": None if run.failed is None else {
            "step": run.failed.step, "displacement_m": run.failed.displacement_m, "force_N": run.failed.force_N,
            "residual": run.failed.residual, "cutbacks": run.failed.cutbacks, "linear_solver_error": run.failed.error},
        "snap_back_steps": run.snap_back_steps,
        "snap_back_note": "converged steps reached by a jump that did not go away at the smallest step (force drop "
                          f"above {damage.solver.jump_force_drop:g} x peak in one step, or an energy residual of the step "
                          f"above {damage.solver.jump_energy_tol:g} x the work so far): equilibrium states reached by an "
                          "untraced jump (a snap-back displacement control cannot follow); snap_back = true in "
                          "curve.csv",
        "tolerance": {"tol": damage.solver.tol, "criterion": "|out-of-balance force on free dofs| <= tol |reactions|"},
        "solver_wall_s": end.wall_s,
        "linear_solver": solver.linear_method,
    }
    if first is not None:
        data["first_damage"]["elements_by_class"] = _class_counts(classes, run.first_damage_state.d.max(axis=1) > 0)
    if run.friction:
        data["friction"] = run.friction
    return data


def flattening(run: DamageRun, solver: DamageSolver, cube: CubeMesh) -> dict:
    """Share of the platen shortening taken by the two element layers next to the platens, elastic to end.

    Parameters
    ----------
    run : DamageRun
        The run.
    solver : DamageSolver
        Its solver.
    cube : CubeMesh
        The mesh.

    Returns
    -------
    dict
        The shares (1) in the elastic step, at the peak and at the end, the uniform share 2/cells and whether the
        platen layers flatten (``FLATTENING``).
    """
    def share(state: DamageState) -> float:
        shortening = _layer_shortening(cube, solver, state.u)
        return float((shortening[0] + shortening[-1]) / shortening.sum())

    uniform = 2 / cube.cells
    end = share(run.final_state)
    return {
        "platen_layers_share_elastic": share(run.elastic_state),
        "platen_layers_share_peak": share(run.peak_state),
        "platen_layers_share_end": end,
        "uniform_share": uniform,
        "platen_layers_flatten": end > FLATTENING * uniform,
        "rule": f"the platen layers flatten when at the end they take more than {FLATTENING:g} x their uniform "
                "share 2/cells of the platen shortening",
    }


def render_damage(run: DamageRun, solver: DamageSolver, config: FemConfig, damage: DamageConfig, out: Path) -> dict:
    """Damage slices at the peak and at the end, and the force-displacement curve, as PNG.

    Parameters
    ----------
    run : DamageRun
        The run.
    solver : DamageSolver
        Its solver.
    config : FemConfig
        Its configuration (slices, palette).
    damage : DamageConfig
        Its damage parameters (for the titles).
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
             + f", {config.cells}^3 cells, G_f = {damage.fracture_energy_J_per_m2:g} J/m^2"
             + ("" if damage.regularise else " (unregularised)"))
    pictures = {}
    for key, record, state in (("peak", run.peak, run.peak_state), ("end", run.records[-1], run.final_state)):
        nodal = nodal_average(cube.mesh.t, state.d.mean(axis=1), cube.mesh.nvertices)
        pictures[f"slices_damage_{key}"] = render_slices(
            cube, nodal, out / f"slices-damage-{key}.png", label="damage d (1), element mean averaged to nodes",
            n_slices=config.slices, palette=config.palette,
            title=f"{title}; {key}: {record.displacement_m * 1e3:.3g} mm, {record.force_N / 1e3:.3g} kN")
    pictures["curve"] = plot_curve(run, out / "curve.png", title)
    for picture in pictures.values():  # paths relative to the study folder
        picture["path"] = Path(picture["path"]).name
    return pictures


def plot_curve(run: DamageRun, path: Path, title: str) -> dict:
    """Force against platen shortening (kN, mm) with the elastic line and the non-converged steps marked.

    Parameters
    ----------
    run : DamageRun
        The run.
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
    delta = np.array([0.0] + [r.displacement_m for r in run.records]) * 1e3
    force = np.array([0.0] + [r.force_N for r in run.records]) / 1e3
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.plot(delta, force, "-o", ms=2.5, label="damage")
    k = run.records[0].force_N / run.records[0].displacement_m
    ax.plot([0, run.peak.force_N / k * 1e3], [0, run.peak.force_N / 1e3], "--", c="0.5", label="elastic")
    bad = [i + 1 for i, r in enumerate(run.records) if not r.converged]
    if bad:
        ax.plot(delta[bad], force[bad], "x", c="tab:red", ms=8, label="not converged")
    snap = [i + 1 for i, r in enumerate(run.records) if r.snap_back]
    if snap:
        ax.plot(delta[snap], force[snap], "v", c="tab:orange", ms=7, label="snap-back (untraced jump)")
    if run.failed is not None:
        ax.plot([run.failed.displacement_m * 1e3], [run.failed.force_N / 1e3], "x", c="tab:red", ms=8,
                label="not converged (run stopped)")
    ax.set_xlabel("platen shortening (mm)")
    ax.set_ylabel("platen force, compression positive (kN)")
    ax.set_title(title, fontsize=9)
    ax.legend()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return {"path": str(path)}
