"""The cube / cylinder strength ratio from the FEM of the records' specimens: its ceiling under fixed platens on
finer meshes and other nu (``mesh_sensitivity``), real limit loads of the damage model (``damage_ceiling``, with a
Model Code 2010 concrete, ``concrete_like``) and of a perfectly plastic concrete (``compare.studies.plastic_ratio``),
together ``limit_studies``."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from compare.studies.plastic_ratio import E_PA, NU, plastic_ratio_check
from compare.studies.plastic_ratio import FRICTION_ANGLE_DEG as PLASTIC_FRICTION_ANGLE_DEG
from compare.studies.plastic_ratio import plot as plastic_plot
from fem.damage import DamageConfig

SENSITIVITY_CELLS = (8, 12, 16)
"""Elements across the smallest lateral dimension of the FEM specimens of the sensitivity block."""
SENSITIVITY_NU = (0.15, 0.2, 0.25)
"""Poisson's ratios of the sensitivity block."""


def capacity(kind: str, aspect: float, nu: float, condition: str, mu: float | None, cells: int) -> float:
    """``Response.capacity_ratio`` of compare.gap.effects (the same measure, ``MEASURE``) on a mesh of ``cells``
    elements across: compare.gap.effects fixes its mesh (FEM_CELLS), so the sensitivity solves here.

    Parameters
    ----------
    kind : str
        ``prism`` (square section) or ``cylinder``.
    aspect : float
        Height / lateral dimension (1).
    nu : float
        Poisson's ratio (1).
    condition : str
        The platen condition (``fixed``, ``both-frictionless``, ``coulomb``, ...).
    mu : float or None
        Coulomb friction coefficient of the platens (1); None unless ``coulomb``.
    cells : int
        Elements across the lateral dimension.

    Returns
    -------
    float
        Platen stress over the mean failure index, over the uniaxial compressive strength (1).
    """
    from fem.failure import failure_index, principal_stresses
    from fem.params import FailureCriterion
    from fem.specimens import SpecimenShape, element_jacobians, solve_specimen

    criterion = FailureCriterion()
    lateral = 0.1
    shape = (SpecimenShape.cylinder(lateral, round(aspect, 3) * lateral) if kind == "cylinder"
             else SpecimenShape.prism(lateral, lateral, round(aspect, 3) * lateral))
    s = solve_specimen(shape, 1e9, nu, condition, mu, cells_across=cells, method="direct")
    mesh = s.system.cube.mesh
    index, _ = failure_index(principal_stresses(s.stress_Pa), criterion)
    weights = element_jacobians(mesh)[:, 8:].mean(axis=1)
    mean = float(np.average(index[mesh.t].mean(axis=0), weights=weights))
    return s.platen_stress_Pa / mean / criterion.uniaxial_compressive_strength_Pa


def mesh_sensitivity(aspect: float, mu: float, measured: dict[str, float], progress: Callable[[str], None],
                     fitted_at: dict) -> dict:
    """The ceiling of the cube / cylinder ratio (both fixed platens: the ratio rises monotonically with mu from 1
    at mu = 0 to it) on each mesh and nu, the FEM ratio at the fitted ``mu`` (one parameter varied at a time about
    the diagnosis' mesh and nu, ``fitted_at`` {cells, nu, measure}) and the mixes whose measured ratio lies above the
    ceiling.

    Parameters
    ----------
    aspect : float
        The cylinders' height / diameter (1).
    mu : float
        The platen friction coefficient fitted by the diagnosis (1).
    measured : dict of str to float
        Mix to its measured cube / cylinder strength ratio (1).
    progress : callable
        Receives one-line progress messages.
    fitted_at : dict
        ``cells``, ``nu`` (1) and ``measure`` of the diagnosis' fit.

    Returns
    -------
    dict
        ``ceiling_ratio``, ``cube_capacity_fixed``, ``cylinder_capacity_fixed`` and ``ratio_at_fitted_mu`` by mesh and
        nu (1), ``above_ceiling`` (mixes), ``summary`` and ``run_time_s`` (s).
    """
    start = time.perf_counter()
    progress(f"strength ratio check: sensitivity to the mesh ({SENSITIVITY_CELLS}) and nu ({SENSITIVITY_NU})")
    cube, cyl, ceiling, unreachable = {}, {}, {}, {}
    for cells in SENSITIVITY_CELLS:
        c = f"cells_{cells}"
        cube[c], cyl[c], ceiling[c], unreachable[c] = {}, {}, {}, {}
        for nu in SENSITIVITY_NU:
            n = f"nu_{nu:g}"
            a = capacity("prism", 1.0, nu, "fixed", None, cells)
            b = capacity("cylinder", aspect, nu, "fixed", None, cells)
            cube[c][n], cyl[c][n], ceiling[c][n] = a, b, a / b
            unreachable[c][n] = sorted(m for m, r in measured.items() if r > a / b)
    at_mu = {}
    for cells, nu in [(x, fitted_at["nu"]) for x in SENSITIVITY_CELLS] + [(fitted_at["cells"], x) for x in SENSITIVITY_NU
                                                                            if x != fitted_at["nu"]]:
        ratio = (capacity("prism", 1.0, nu, "coulomb", mu, cells) / capacity("cylinder", aspect, nu, "coulomb", mu,
                                                                              cells) if mu > 0 else 1.0)
        at_mu[f"cells_{cells}"] = at_mu.get(f"cells_{cells}", {})
        at_mu[f"cells_{cells}"][f"nu_{nu:g}"] = ratio
    finest = f"cells_{max(SENSITIVITY_CELLS)}"
    lines = []
    for n in ceiling[finest]:
        above = unreachable[finest][n]
        lines.append(f"nu = {n[3:]}: ceiling {ceiling[finest][n]:.3f}, "
                     + (f"{', '.join(above)} above it (cannot be reached by any mu)" if above else
                        "every measured ratio below it"))
    summary = (f"On the finest mesh ({max(SENSITIVITY_CELLS)} elements across) the fixed-platen ceiling of the ratio "
               f"is, at " + "; ".join(lines) + " (measured " +
               ", ".join(f"{m} {r:.3f}" for m, r in sorted(measured.items())) + ").")
    return {
        "measure": fitted_at["measure"], "cylinder_aspect": aspect, "cells": list(SENSITIVITY_CELLS), "nu": list(SENSITIVITY_NU),
        "ceiling_ratio": ceiling, "cube_capacity_fixed": cube, "cylinder_capacity_fixed": cyl,
        "measured_ratio": measured, "above_ceiling": unreachable,
        "fitted_mu": mu, "fitted_mu_at": {"cells": fitted_at["cells"], "nu": fitted_at["nu"]},
        "ratio_at_fitted_mu": at_mu,
        "ratio_at_fitted_mu_note": "the FEM ratio at the mu fitted on the diagnosis' mesh and nu, on the other "
                                   "meshes (nu = 0.2) and nu (the diagnosis' mesh): the prediction that mu would "
                                   "give there; mu itself is refitted only on the diagnosis' mesh and nu",
        "summary": summary, "run_time_s": time.perf_counter() - start,
    }


DAMAGE_CELLS = (4, 8, 12)
"""Elements across the specimens of the damage-model limit loads (``damage_ceiling``)."""
DAMAGE_MATERIALS = {"paper": (0.0, 30.0), "mix": (30.0,)}
"""Materials of those limit loads and their shear-onset friction angles (deg): the paper's strengths and fracture
energy (``DamageConfig`` defaults), Tresca (the paper's reading) and Mohr-Coulomb; and a normal concrete of the
mixes' mean cylinder strength (``concrete_like``), Mohr-Coulomb (Tresca there: docs/diagnosis.md)."""
DAMAGE_STRENGTHS = ("tensile_limit_Pa", "shear_limit_Pa", "shear_retention_Pa", "fracture_energy_J_per_m2")
"""The material fields of a damage run reported with each limit load."""


def concrete_like(f_cm_Pa: float, friction_angle_deg: float) -> dict:
    """Damage-model strengths (``fem.damage.DamageConfig`` fields, SI) of a normal concrete of mean cylinder
    strength ``f_cm_Pa``, after the fib Model Code 2010 (section 5.1.5): tensile strength
    f_ctm = 0.30 (f_cm - 8 MPa)^(2/3) up to C50, 2.12 ln(1 + f_cm / 10 MPa) above (eq. 5.1-3a, b, MPa);
    fracture energy G_F = 73 f_cm^0.18 J/m^2 (eq. 5.1-9, f_cm in MPa); the shear-onset cohesion that gives f_cm in
    uniaxial compression, f_s = f_cm (1 - sin phi) / (2 cos phi) (``fem.damage``: Tresca f_cm / 2); and the paper's
    shear retention ratio beta = tau_r / f_s (4.5 / 10.5).

    Parameters
    ----------
    f_cm_Pa : float
        Mean cylinder strength (Pa), 2e7 to 1.28e8.
    friction_angle_deg : float
        Friction angle of the shear onset (deg).

    Returns
    -------
    dict
        ``tensile_limit_Pa``, ``shear_limit_Pa``, ``shear_retention_Pa`` (Pa), ``fracture_energy_J_per_m2`` (J/m^2)
        and ``friction_angle_deg`` (deg).

    Raises
    ------
    ValueError
        ``f_cm_Pa`` outside C12 to C120.
    """
    f_cm = f_cm_Pa / 1e6
    if not 20.0 <= f_cm <= 128.0:
        raise ValueError(f"f_cm_Pa = {f_cm_Pa:g} is not allowed: the mean cylinder strength of a Model Code 2010 "
                         "concrete, C12 to C120, lies between 2e7 and 1.28e8 [unit: Pa]")
    f_ctm = 0.30 * (f_cm - 8.0) ** (2.0 / 3.0) if f_cm <= 58.0 else 2.12 * math.log(1.0 + f_cm / 10.0)
    phi = math.radians(friction_angle_deg)
    f_s = f_cm_Pa * (1.0 - math.sin(phi)) / (2.0 * math.cos(phi))
    defaults = DamageConfig.model_fields
    beta = defaults["shear_retention_Pa"].default / defaults["shear_limit_Pa"].default
    return {"tensile_limit_Pa": f_ctm * 1e6, "shear_limit_Pa": f_s, "shear_retention_Pa": beta * f_s,
            "fracture_energy_J_per_m2": 73.0 * f_cm**0.18, "friction_angle_deg": friction_angle_deg}


def specimen_sizes(records: list) -> dict[str, float]:
    """Mean cube side and cylinder diameter and height (m) of the strength ``records`` (``LabRecord``).

    Parameters
    ----------
    records : list of LabRecord
        Strength records with their geometry.

    Returns
    -------
    dict of str to float
        ``cube_side_m``, ``cylinder_diameter_m``, ``cylinder_height_m`` (m).

    Raises
    ------
    ValueError
        No cube or cylinder record gives the size.
    """
    def mean(shape: str, name: str) -> float:
        values = [getattr(r, name) for r in records if r.shape == shape and getattr(r, name)]
        if not values:
            raise ValueError(f"no {shape} record gives its {name} [unit: m]: the damage limit loads need the "
                             "specimens' size")
        return float(np.mean(values))

    return {"cube_side_m": mean("cube", "side_m"), "cylinder_diameter_m": mean("cylinder", "diameter_m"),
            "cylinder_height_m": mean("cylinder", "height_m")}


def damage_ceiling(sizes: dict[str, float], f_cm_Pa: float, measured: dict[str, float],
                   progress: Callable[[str], None] = print) -> dict:
    """The cube / cylinder strength ratio from real limit loads: the peak platen stress of the damage model
    (``fem.damage``) on the records' cube and cylinder (``sizes``, ``specimen_sizes``) under fixed platens (full
    end restraint: the ceiling that friction can reach) and frictionless ones (the floor), for each material and
    shear onset of ``DAMAGE_MATERIALS`` (the paper's strengths; a concrete of mean cylinder strength ``f_cm_Pa``,
    ``concrete_like``) and mesh of ``DAMAGE_CELLS``. The peak is
    that of a converged step; a run that failed to converge before its peak is marked.

    Parameters
    ----------
    sizes : dict of str to float
        ``specimen_sizes`` (m).
    f_cm_Pa : float
        The mixes' mean cylinder strength (Pa).
    measured : dict of str to float
        Mix to its measured cube / cylinder strength ratio (1).
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    dict
        ``rows`` (per material, friction angle and mesh: the peak platen stresses (Pa), ``ceiling_ratio`` and
        ``floor_ratio`` (1), ``above_ceiling``), ``sizes_m``, ``f_cm_Pa``, ``summary``, ``method`` and
        ``run_time_s`` (s).

    Raises
    ------
    ValueError
        ``f_cm_Pa`` is not finite, or outside what ``concrete_like`` allows.
    """
    from fem.damage_solve import DamageSolver
    from fem.elasticity import assemble
    from fem.specimens import SpecimenShape, specimen_mesh

    start = time.perf_counter()
    if not math.isfinite(f_cm_Pa):
        raise ValueError(f"f_cm_Pa = {f_cm_Pa} is not allowed: the mixes' mean cylinder strength, a finite "
                         "number of Pa (no cylinder record has a strength?)")
    concrete_like(f_cm_Pa, DAMAGE_MATERIALS["mix"][0])  # a strength it refuses stops here, before any run
    side = sizes["cube_side_m"]
    shapes = {"cube": SpecimenShape.prism(side, side, side),
              "cylinder": SpecimenShape.cylinder(sizes["cylinder_diameter_m"], sizes["cylinder_height_m"])}
    materials = {"paper": lambda phi: {"friction_angle_deg": phi}, "mix": lambda phi: concrete_like(f_cm_Pa, phi)}
    systems = {}  # (shape, cells) -> (stiffness system, section area): the same for every material

    def system_of(name: str, cells: int):
        if (name, cells) not in systems:
            mesh = specimen_mesh(shapes[name], cells)
            systems[name, cells] = (assemble(mesh, E_PA, NU), mesh.volume_m3 / shapes[name].height_m)
        return systems[name, cells]

    rows = []
    for material, angles in DAMAGE_MATERIALS.items():
        for phi in angles:
            strengths = materials[material](phi)
            config = DamageConfig(**strengths, stop_fraction=0.9, max_iter=150)
            for cells in DAMAGE_CELLS:
                row = {"material": material, "friction_angle_deg": phi, "cells": cells,
                       "strengths": {k: v for k, v in config.model_dump().items() if k in DAMAGE_STRENGTHS}}
                for name in shapes:
                    system, area = system_of(name, cells)
                    for bc in ("fixed", "both-frictionless"):
                        run = DamageSolver(system, bc, config).run(progress=lambda _: None)
                        key = f"{name}_{'fixed' if bc == 'fixed' else 'frictionless'}"
                        row[f"{key}_peak_Pa"] = run.peak.force_N / area
                        first = run.first_nonconverged_step
                        row[f"{key}_converged_to_peak"] = first is None or first > run.peak.step
                row["ceiling_ratio"] = row["cube_fixed_peak_Pa"] / row["cylinder_fixed_peak_Pa"]
                row["floor_ratio"] = row["cube_frictionless_peak_Pa"] / row["cylinder_frictionless_peak_Pa"]
                row["above_ceiling"] = sorted(m for m, r in measured.items() if r > row["ceiling_ratio"])
                rows.append(row)
                progress(f"strength ratio check: damage limit loads, {material} strengths, phi = {phi:g} deg, "
                         f"{cells} cells: ratio {row['floor_ratio']:.3f} (frictionless) to {row['ceiling_ratio']:.3f} "
                         "(fixed)")
    finest = [r for r in rows if r["cells"] == max(DAMAGE_CELLS)]

    def ceilings(material: str, phi: float) -> str:
        return ", ".join(format(r["ceiling_ratio"], ".3f") for r in rows
                         if r["material"] == material and r["friction_angle_deg"] == phi)

    cells = ", ".join(str(c) for c in DAMAGE_CELLS)
    named = {"paper": "the paper's strengths", "mix": f"a concrete of the mixes' f_cm = {f_cm_Pa / 1e6:.1f} MPa"}
    summary = ("Real limit loads (the damage model's peak on the records' "
               f"{side * 1e3:.0f} mm cube and {sizes['cylinder_diameter_m'] * 1e3:.0f} x "
               f"{sizes['cylinder_height_m'] * 1e3:.0f} mm cylinder): the cube / cylinder ratio under fixed platens "
               "is " + "; ".join(f"{ceilings(m, phi)} at {cells} elements across with {named[m]} and a shear onset "
                                 f"of phi = {phi:g} deg" for m, angles in DAMAGE_MATERIALS.items() for phi in angles)
               + " (frictionless: " + ", ".join(sorted({format(r["floor_ratio"], ".3f") for r in rows})) + ")"
               + mesh_trend(rows)
               + (", and on the finest mesh the measured ratios lie above it for "
                  + "; ".join(f"{r['material']} strengths, phi = {r['friction_angle_deg']:g} deg ("
                              + ", ".join(r["above_ceiling"]) + ")" for r in finest if r["above_ceiling"])
                  if any(r["above_ceiling"] for r in finest) else "")
               + ". End restraint alone explains the measured ratios only as far as the damage model's ceiling "
                 "reaches them.")
    return {"method": "fem.damage on the records' cube and cylinder (mean sizes; the same number of elements "
                      "across each, so the cylinder's are smaller by its diameter / the cube's side), E = "
                      f"{E_PA:g} Pa (a typical concrete; the Model Code's E_ci of the mix would be "
                      "21.5 GPa (f_cm / 10 MPa)^(1/3)), nu = "
                      f"{NU:g}; materials: the paper's tensile limit, shear limit, fracture energy and shear "
                      "retention (DamageConfig defaults), and a Model Code 2010 concrete of the mixes' mean "
                      "cylinder strength (concrete_like; the Model Code's f_cm is that of 150 x 300 mm cylinders, "
                      "the records' are as measured); peak platen stress over the section's area",
            "sizes_m": sizes, "f_cm_Pa": f_cm_Pa, "rows": rows, "measured_ratio": measured,
            "summary": summary, "run_time_s": time.perf_counter() - start}


def limit_studies(aspect: float, mu: float, measured: dict[str, float], records: list, f_cm_Pa: float, out: Path,
                  progress: Callable[[str], None], fitted_at: dict) -> tuple[dict, dict, dict]:
    """The FEM studies that check a platen friction ``mu`` fitted to measured cube / cylinder ratios (``measured``
    {mix: ratio}): the ratio's ceiling on finer meshes and other nu (``mesh_sensitivity``), the damage model's
    limit loads on the ``records``' specimens (``damage_ceiling``) and mu fitted again on a perfectly plastic
    concrete's (``compare.studies.plastic_ratio``, with a tension cut-off at the Model Code f_ctm of
    ``concrete_like``; its plot ``out/plastic-ratio.png``). ``f_cm_Pa``: the mixes' mean cylinder strength.

    Parameters
    ----------
    aspect : float
        The cylinders' height / diameter (1).
    mu : float
        The fitted platen friction coefficient (1).
    measured : dict of str to float
        Mix to its measured cube / cylinder strength ratio (1).
    records : list of LabRecord
        The strength records (their sizes, m).
    f_cm_Pa : float
        The mixes' mean cylinder strength (Pa).
    out : Path
        The folder of the plot.
    progress : callable
        Receives one-line progress messages.
    fitted_at : dict
        ``cells``, ``nu`` and ``measure`` of the diagnosis' fit.

    Returns
    -------
    block, limit, plastic : dict
        ``mesh_sensitivity``, ``damage_ceiling`` and ``plastic_ratio_check``.
    """
    block = mesh_sensitivity(aspect, mu, measured, progress, fitted_at)
    sizes = specimen_sizes(records)
    limit = damage_ceiling(sizes, f_cm_Pa, measured, progress)
    f_ctm = concrete_like(f_cm_Pa, PLASTIC_FRICTION_ANGLE_DEG)["tensile_limit_Pa"]
    plastic = plastic_ratio_check(sizes, f_cm_Pa, measured, progress, tensile_strength_Pa=f_ctm)
    plastic_plot(plastic, Path(out) / "plastic-ratio.png")
    return block, limit, plastic


def mesh_trend(rows: list[dict]) -> str:
    """How the fixed-platen ceiling moves with the mesh, per material and friction angle, as measured in ``rows``.

    Parameters
    ----------
    rows : list of dict
        ``damage_ceiling`` rows.

    Returns
    -------
    str
        ': ' and the clauses; '' where no case has two meshes.
    """
    parts = []
    for material, angles in DAMAGE_MATERIALS.items():
        for phi in angles:
            c = [r["ceiling_ratio"] for r in sorted(rows, key=lambda r: r["cells"])
                 if r["material"] == material and r["friction_angle_deg"] == phi]
            if len(c) < 2:
                continue
            steps = np.diff(c)
            how = "falls" if np.all(steps < 0) else "rises" if np.all(steps > 0) else "is not monotone"
            parts.append(f"with {material} strengths at phi = {phi:g} deg it {how} as the mesh is refined")
    return (": " + "; ".join(parts)) if parts else ""
