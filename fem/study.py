"""One FEM platen-condition run of the elastic cube and its files (Yu, Tung & Weng 2008, section 4.1, Figures 5-6).

``run_condition`` solves one configuration; ``write_condition`` writes ``config.toml``, ``field.vtu``,
``summary.json``, the slice pictures and, for Coulomb friction, the stick/slip map (docs/fem.md, "Outputs").
``SystemCache`` assembles the stiffness once per mesh and material.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import meshio
import numpy as np
from scipy.interpolate import RegularGridInterpolator
from skfem.io.meshio import to_meshio

from .elasticity import ElasticSystem, assemble, nodal_stress
from .failure import failure_index, mohr_coulomb_index, principal_stresses, rankine_index, von_mises
from atomicfiles import atomic_path, write_csv, write_json, write_toml
from plotting.offscreen import rendering_record
from .mesh import cube_mesh
from .params import NU_NOT_IN_PAPER, FemConfig
from .platens import PlatenSolution, reactions, solve_condition

SINGULAR_NOTE = (
    "singular: where a laterally held contact face meets a free side face (edges and corners of the "
    "contact faces) the elastic stress is unbounded and the nodal value grows with mesh refinement"
)

SUMMARY_POINTS = {
    "center": (0.5, 0.5, 0.5),
    "top_face_center": (0.5, 0.5, 1.0),
    "top_corner": (1.0, 1.0, 1.0),
    "vertical_edge_mid": (1.0, 1.0, 0.5),
    "vertical_face_center": (1.0, 0.5, 0.5),
}
"""Reported points as fractions of the side L."""

# field, colour-bar label, display scale; sigma_zz is drawn compression-positive so that the paper's
# "hot" colours (red first) mark the most compressed regions, as in its Figures 5a and 6a


SLICE_FIELDS = {
    "sigma_zz": ("sigma_zz_Pa", "-sigma_zz, compression positive (MPa)", -1e-6),
    "von_mises": ("von_mises_Pa", "von Mises stress (MPa)", 1e-6),
    "failure_index": ("failure_index", "failure index max(Mohr-Coulomb, Rankine) (1)", 1.0),
}


class SystemCache:
    """Assembled stiffness per (side, cells, order, E, nu), with the time each assembly took (s)."""

    def __init__(self):
        self._systems: dict[tuple, tuple[ElasticSystem, float]] = {}

    def get(self, config: FemConfig) -> tuple[ElasticSystem, float, bool]:
        """The assembled system of a configuration.

        Parameters
        ----------
        config : FemConfig
            The configuration (side, cells, order, E, nu).

        Returns
        -------
        system : ElasticSystem
            The system.
        seconds : float
            The time its assembly took (s).
        reused : bool
            Whether it came from the cache.
        """
        key = (config.side_m, config.cells, config.order, config.E_Pa, config.nu)
        reused = key in self._systems
        if not reused:
            start = time.perf_counter()
            system = assemble(cube_mesh(config.side_m, config.cells), config.E_Pa, config.nu, config.order)
            self._systems[key] = (system, time.perf_counter() - start)
        system, seconds = self._systems[key]
        return system, seconds, reused


@dataclass
class ConditionResult:
    config: FemConfig
    system: ElasticSystem
    solution: PlatenSolution
    fields: dict[str, np.ndarray]
    timings_s: dict[str, float] = field(default_factory=dict)
    assembly_reused: bool = False


def run_condition(config: FemConfig, cache: SystemCache | None = None) -> ConditionResult:
    """Solve the cube for one platen condition and compute all nodal fields.

    Parameters
    ----------
    config : FemConfig
        The configuration.
    cache : SystemCache, optional
        Assembled systems to reuse.

    Returns
    -------
    ConditionResult
        The system, the solution, the nodal fields and the timings (s).
    """
    cache = cache or SystemCache()
    system, t_assembly, reused = cache.get(config)
    start = time.perf_counter()
    solution = solve_condition(
        system, config.bc, config.platen_displacement_m, mu=config.mu, method=config.solver.method,
        tol=config.solver.tol, contact_tol=config.solver.contact_tol, contact_max_iter=config.solver.contact_max_iter,
        load_steps=config.solver.contact_load_steps,
    )
    t_solve = time.perf_counter() - start
    start = time.perf_counter()
    fields = nodal_fields(system, solution, config)
    t_post = time.perf_counter() - start
    timings = {"assembly": 0.0 if reused else t_assembly, "solve": t_solve, "post": t_post}
    return ConditionResult(config, system, solution, fields, timings, reused)


def nodal_fields(system: ElasticSystem, solution: PlatenSolution, config: FemConfig) -> dict[str, np.ndarray]:
    """All nodal output fields at the mesh vertices.

    Parameters
    ----------
    system : ElasticSystem
        The system.
    solution : PlatenSolution
        Its solution.
    config : FemConfig
        The configuration (the failure criterion).

    Returns
    -------
    dict
        Fields keyed by name with unit suffix (``displacement_m``, ``stress_Pa``, ``failure_index``, ...).
    """
    stress = nodal_stress(system, solution.u)
    principal = principal_stresses(stress)
    index, mode = failure_index(principal, config.failure)
    return {
        "displacement_m": system.nodal_displacement(solution.u).T,
        "stress_Pa": stress.transpose(2, 0, 1).reshape(-1, 9),
        "sigma_xx_Pa": stress[0, 0],
        "sigma_yy_Pa": stress[1, 1],
        "sigma_zz_Pa": stress[2, 2],
        "sigma_yz_Pa": stress[1, 2],
        "sigma_xz_Pa": stress[0, 2],
        "sigma_xy_Pa": stress[0, 1],
        "von_mises_Pa": von_mises(stress),
        "principal_1_Pa": principal[0],
        "principal_2_Pa": principal[1],
        "principal_3_Pa": principal[2],
        "mohr_coulomb_index": mohr_coulomb_index(principal, config.failure),
        "rankine_index": rankine_index(principal, config.failure),
        "failure_index": index,
        "failure_mode": mode.astype(np.int8),
        "singular_edge": singular_vertices(system, solution).astype(np.int8),
    }


def singular_vertices(system: ElasticSystem, solution: PlatenSolution) -> np.ndarray:
    """Vertices on a contact-face edge where that face is restrained laterally: the stress is singular there.

    Held faces (fixed) and frictional faces (coulomb, mu > 0: a friction traction ends abruptly at the free side
    face, stuck or slipping) count.

    Parameters
    ----------
    system : ElasticSystem
        The cube's system.
    solution : PlatenSolution
        Its solution (the condition).

    Returns
    -------
    ndarray of bool (nvertices,)
        True where singular.
    """
    cube = system.cube
    i, j, k = cube.grid_index
    n = cube.cells
    on_side = (i == 0) | (i == n) | (j == 0) | (j == n)
    restrained = {
        "fixed": (True, True),
        "top-frictionless": (True, False),
        "both-frictionless": (False, False),
        "coulomb": (solution.contact.get("mu", 0.0) > 0,) * 2,
    }[solution.bc]
    return on_side & (((k == 0) & restrained[0]) | ((k == n) & restrained[1]))


def point_values(system: ElasticSystem, fields: dict[str, np.ndarray], name: str, points_m: np.ndarray) -> np.ndarray:
    """Trilinear interpolation of a nodal field on the lattice.

    Parameters
    ----------
    system : ElasticSystem
        The cube's system.
    fields : dict
        Nodal fields.
    name : str
        The field.
    points_m : ndarray (3, m)
        Points (m).

    Returns
    -------
    ndarray (m,)
        Values, in the field's unit.
    """
    axis = np.linspace(0.0, system.cube.side_m, system.cube.cells + 1)
    values = system.cube.to_lattice(np.asarray(fields[name]))
    return RegularGridInterpolator((axis, axis, axis), values)(points_m.T)


def summary(result: ConditionResult) -> dict:
    """The condition's ``summary.json`` content (SI units; keys carry their unit).

    Parameters
    ----------
    result : ConditionResult
        The run.

    Returns
    -------
    dict
        The summary.
    """
    config, system, fields = result.config, result.system, result.fields
    L = config.side_m
    u_z = {"u_z_m": fields["displacement_m"][:, 2]}
    singular = fields["singular_edge"].astype(bool)
    points = {}
    for key, frac in SUMMARY_POINTS.items():
        xyz = np.array(frac, dtype=float)[:, None] * L
        entry = {"position_m": (xyz[:, 0]).tolist()}
        for name in ("sigma_zz_Pa", "von_mises_Pa", "failure_index"):
            entry[name] = float(point_values(system, fields, name, xyz)[0])
        entry["u_z_m"] = float(point_values(system, u_z, "u_z_m", xyz)[0])
        node = system.cube.nearest_node(xyz[:, 0])
        entry["singular"] = bool(singular[node] and np.allclose(system.cube.mesh.p[:, node], xyz[:, 0]))
        if entry["singular"]:
            entry["note"] = SINGULAR_NOTE
        points[key] = entry
    szz = fields["sigma_zz_Pa"]
    react = reactions(system, result.solution.u)
    out = {
        "bc": config.bc,
        "cells": config.cells,
        "order": config.order,
        "elements": system.cube.mesh.nelements,
        "side_m": L,
        "E_Pa": config.E_Pa,
        "nu": config.nu,
        "nu_note": NU_NOT_IN_PAPER,
        "strain": config.strain,
        "platen_displacement_m": config.platen_displacement_m,
        "reaction_force_N": react["top_z_N"],
        "bottom_reaction_force_N": react["bottom_z_N"],
        "nominal_stress_Pa": react["top_z_N"] / L**2,
        "apparent_modulus_Pa": -react["top_z_N"] / L**2 / config.strain,
        "points": points,
        "sigma_zz_min_Pa": float(szz.min()),
        "sigma_zz_max_Pa": float(szz.max()),
        "sigma_zz_min_location_m": system.cube.mesh.p[:, int(np.argmin(szz))].tolist(),
        "sigma_zz_min_singular": bool(singular[int(np.argmin(szz))]),
        "von_mises_max_Pa": float(fields["von_mises_Pa"].max()),
        "failure_index_max": float(fields["failure_index"].max()),
        "failure_index_max_singular": bool(singular[int(np.argmax(fields["failure_index"]))]),
        "failure_criterion": {
            **config.failure.model_dump(),
            "uniaxial_compressive_strength_Pa": config.failure.uniaxial_compressive_strength_Pa,
        },
        "nodal_stress": "element corner values averaged over the elements sharing each vertex (CalculiX/Abaqus convention)",
        "linear_solves": [vars(s) for s in result.solution.solves],
        "assembly_reused": result.assembly_reused,
        "timings_s": dict(result.timings_s),
    }
    if singular.any():
        out["singular_note"] = SINGULAR_NOTE
    if result.solution.contact:
        c = result.solution.contact
        out["contact"] = {
            "mu": c["mu"],
            "method": c["method"],
            "load_steps": c["load_steps"],
            "iterations": c["iterations"],
            "iterations_per_load_step": c["iterations_per_load_step"],
            "linear_iterations": c["linear_iterations"],
            "slip_fraction_bottom": c["slip_fraction_bottom"],
            "slip_fraction_top": c["slip_fraction_top"],
            "slip_fraction_note": "fraction of the contact points (nodes) that slip, not of the face area",
            "tensile_contact_points": c["tensile_contact_points"],
            "final_relative_change": c["relative_change_history"][-1],
        }
    return out


def write_condition(result: ConditionResult, out_dir: Path, render: bool = True) -> dict:
    """Write all files of one condition and return its summary.

    Parameters
    ----------
    result : ConditionResult
        The run.
    out_dir : Path
        The folder (created).
    render : bool
        Draw the PNG pictures (else stale ones are removed).

    Returns
    -------
    dict
        The summary written to ``summary.json``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_toml(out_dir / "config.toml", result.config.model_dump())
    start = time.perf_counter()
    write_vtu(result, out_dir / "field.vtu")
    if result.solution.contact:
        write_contact_csv(result.solution.contact, out_dir / "contact.csv")
    t_files = time.perf_counter() - start
    pictures = {}
    start = time.perf_counter()
    if render:
        pictures = render_condition(result, out_dir)
    else:  # pictures of an earlier run would no longer match these results
        for stale in [*out_dir.glob("slices-*.png"), out_dir / "contact-map.png"]:
            stale.unlink(missing_ok=True)
    result.timings_s["files"] = t_files
    result.timings_s["render"] = time.perf_counter() - start
    data = summary(result)
    data["pictures"] = pictures
    if render:
        data["rendering"] = rendering_record()
    write_json(out_dir / "summary.json", data)
    return data


def write_vtu(result: ConditionResult, path: Path) -> None:
    """All nodal fields on the hexahedral mesh as a VTU file (ParaView).

    Parameters
    ----------
    result : ConditionResult
        The run.
    path : Path
        The VTU file.
    """
    mesh = result.system.cube.mesh
    cells = to_meshio(mesh).cells_dict["hexahedron"]  # scikit-fem's vertex order -> VTK's
    data = {name: np.asarray(value, dtype=float) for name, value in result.fields.items()}
    out = meshio.Mesh(mesh.p.T, [("hexahedron", cells)], point_data=data)
    with atomic_path(path) as tmp:
        out.write(tmp, file_format="vtu")


def write_contact_csv(contact: dict, path: Path) -> None:
    """The stick/slip state of every platen contact point (SI units).

    Parameters
    ----------
    contact : dict
        ``PlatenSolution.contact``.
    path : Path
        The CSV file.
    """
    columns = ["face", "x_m", "y_m", "z_m", "state", "slip_x_m", "slip_y_m", "tangential_force_on_specimen_x_N",
               "tangential_force_on_specimen_y_N", "normal_force_compression_positive_N"]
    rows = [
        [contact["face"][p], *contact["points_m"][:, p], "stick" if contact["stick"][p] else "slip",
         *contact["slip_m"][p], *contact["tangential_force_N"][p], contact["normal_force_N"][p]]
        for p in range(len(contact["stick"]))
    ]
    write_csv(path, columns, rows, fmt="{:.9g}")


def render_condition(result: ConditionResult, out_dir: Path) -> dict:
    """The three slice pictures (and the stick/slip map for Coulomb friction).

    Parameters
    ----------
    result : ConditionResult
        The run.
    out_dir : Path
        The folder.

    Returns
    -------
    dict
        One record per picture.
    """
    from .slices import render_slices

    config = result.config
    singular = result.fields["singular_edge"].astype(bool).any()
    title = f"{config.bc}" + (f" (mu = {config.mu:g})" if config.bc == "coulomb" else "")
    title += f", {config.cells}^3 cells, strain {config.strain:g}, E = {config.E_Pa / 1e9:g} GPa, nu = {config.nu:g}"
    pictures = {}
    for key, (name, label, scale) in SLICE_FIELDS.items():
        path = out_dir / f"slices-{key}.png"
        info = render_slices(
            result.system.cube, result.fields[name], path, label=label, n_slices=config.slices,
            palette=config.palette, title=title, scale=scale,
            note="contact-face edges: singular, grows with refinement" if singular else None,
        )
        pictures[key] = info
    if result.solution.contact:
        from .contact_map import plot_stick_slip

        pictures["contact_map"] = plot_stick_slip(result.solution.contact, out_dir / "contact-map.png", title=title)
    return pictures
