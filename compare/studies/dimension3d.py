"""The diagnosis's "dimension" effect against its reference: the 2-D DEM (disks of 1 m thickness) with the
contact parameters of the 3-D cube, beside the 3-D DEM, and whether the plane-stress / plane-strain reading
of the 2-D model explains the gap (issue 18; ``docs/studies.md``, "FEM beside DEM in 3-D").

"The same contact parameters" across the dimensions, where a 3-D contact is N/m and N and a 2-D one is N/m and
N per metre of thickness: a 2-D disk stands for a layer of spheres one mean sphere diameter D thick, so the
2-D stiffnesses and bond strengths per metre are the 3-D ones over D (per D of thickness a disk contact then
has the sphere's kn, ks and bond force). The 2-D specimen cannot have the spheres' radii (it needs 20 disks
across its width), so it runs at its quick preset's radii and its bond strength is scaled by r_2D / r_3D:
in the quasi-static limit the 2-D model's E is kn per metre times a function of the packing and ks / kn, its
strength the bond force per metre over the radius times a function of the packing and friction, so this keeps
what the 3-D radius would give. Friction, ks / kn, the radius ratio, damping, density, the platen condition
and friction, and the axial strain rate are the 3-D ones; the porosity is each genesis's own dense packing
(0.15 for disks, 0.40 for these spheres), which no mapping can make equal. This holds for contact bonds only.

For regular lattices the mapping is exact where the lattices match: a square lattice of disks and a simple
cubic one of spheres give the same E = kn / 2R; the densest ones (hexagonal and face-centred cubic) have the
same nu = (kn - ks) / (3 kn + ks) and E in the ratio sqrt(3) (kn + ks) / (sqrt(2) (kn + 3 ks)).
"""

from __future__ import annotations

import math
from pathlib import Path

from compare.runs import Backend, ResultCache, base_config, execute
from dem.params import DemConfig
from dem.spheres.params import CubeConfig

SIZE_2D = "quick"
"""The 2-D specimen of the comparison: the quick 3 cm square of ``compare.runs``."""


def mean_radius_2d(config: DemConfig) -> float:
    """Mean disk radius (m) of radii uniform in [r_min, ratio r_min]."""
    return 0.5 * config.r_min_m * (1.0 + config.radius_ratio)


def mapped_2d_config(cube: CubeConfig, r_mean_3d_m: float, size: str = SIZE_2D) -> DemConfig:
    """The 2-D DEM with the contact parameters of a 3-D cube (the mapping of the module docstring).

    Parameters
    ----------
    cube : CubeConfig
        The 3-D cube (contact bonds) and its platen condition.
    r_mean_3d_m : float
        Its spheres' mean radius (m).
    size : str
        The 2-D specimen (``compare.runs.SIZES``).

    Returns
    -------
    DemConfig

    Raises
    ------
    ValueError
        For parallel bonds (their cross-sections differ in shape between the dimensions).
    """
    if cube.bond_model != "contact":
        raise ValueError(f"bond_model = {cube.bond_model!r}: the 2-D / 3-D mapping is for contact bonds only")
    base = base_config(size, radius_ratio=float(cube.radius_ratio))
    diameter = 2.0 * r_mean_3d_m
    radius_scale = mean_radius_2d(base) / r_mean_3d_m
    strain_rate = 2.0 * cube.platen_speed_m_s / cube.cube_side_m
    extra = {"platen_friction": float(cube.platen_friction)} if cube.platen == "frictional" else {}
    return base_config(
        size, radius_ratio=float(cube.radius_ratio), density_kg_m3=float(cube.density_kg_m3),
        kn_N_m=cube.kn_N_m / diameter, ks_N_m=cube.ks_N_m / diameter, wall_kn_N_m=cube.wall_kn_N_m / diameter,
        wall_ks_N_m=cube.wall_ks_N_m / diameter, friction_deg=float(cube.friction_deg),
        local_damping=float(cube.local_damping), bond_normal_N=cube.bond_normal_N / diameter * radius_scale,
        bond_shear_N=cube.bond_shear_N / diameter * radius_scale, platen=cube.platen,
        platen_speed_m_s=0.5 * strain_rate * base.height_m, seed=int(cube.seed), **extra)


def lattice_ratios(ks_over_kn: float) -> dict:
    """The closed forms of regular lattices under the mapping (kn per metre = kn / 2R): E_2D / E_3D (1) of the
    square against the simple cubic lattice and of the hexagonal against the face-centred cubic one, their nu,
    and the hexagonal one against the face-centred cubic one read as plane strain (E / (1 - nu^2)).

    Parameters
    ----------
    ks_over_kn : float
        ks / kn (1).
    """
    k = ks_over_kn
    nu = (1.0 - k) / (3.0 + k)
    hex_over_fcc = math.sqrt(3.0) * (1.0 + k) / (math.sqrt(2.0) * (1.0 + 3.0 * k))
    return {"square_over_simple_cubic": 1.0, "hexagonal_over_fcc": hex_over_fcc, "nu_hexagonal_and_fcc": nu,
            "hexagonal_over_fcc_plane_strain": hex_over_fcc * (1.0 - nu**2)}


def ratio(a: float | None, b: float | None) -> float | None:
    """a / b, or None where either is missing or b is 0."""
    return None if a is None or b in (None, 0.0) else float(a / b)


def compare_dimensions_3d(cubes: dict, r_mean_3d_m: float, measures_3d: dict, cache_folder: Path,
                          nu_3d: float | None, progress=print) -> dict:
    """Run the mapped 2-D DEM for each condition of ``measures_3d`` and set its E and peak beside the 3-D ones.

    Parameters
    ----------
    cubes : dict
        Per platen condition, the 3-D cube's ``CubeConfig``.
    r_mean_3d_m : float
        Its spheres' mean radius (m).
    measures_3d : dict
        Per platen condition, the 3-D curve's ``E_Pa``, ``peak_stress_Pa``, ``strain_at_peak``.
    cache_folder : Path
        The 2-D runs' cache (``compare.runs.ResultCache``).
    nu_3d : float or None
        The 3-D DEM's Poisson's ratio for the plane-strain reading (1).
    progress : callable

    Returns
    -------
    dict
        The mapping, the lattice ratios, and per condition the 2-D and 3-D E (Pa), peaks (Pa), strains at peak
        (1), their ratios, the plane-strain factor 1 / (1 - nu^2) and the ratio left after it.
    """
    configs = {p: mapped_2d_config(cubes[p], r_mean_3d_m) for p in measures_3d}
    results, computed = execute(list(configs.values()), ResultCache(Path(cache_folder)), Backend(kind="serial"),
                                progress=progress)
    factor = None if nu_3d is None else 1.0 / (1.0 - nu_3d**2)
    rows = {}
    for (platen, config), two in zip(configs.items(), results):
        three = measures_3d[platen]
        e_ratio = ratio(two["E_Pa"], three["E_Pa"])
        rows[platen] = {
            "E_2d_Pa": two["E_Pa"], "E_3d_Pa": three["E_Pa"], "E_2d_over_3d": e_ratio,
            "E_2d_over_3d_plane_strain": None if e_ratio is None or factor is None else e_ratio / factor,
            "peak_2d_Pa": two["peak_stress_Pa"], "peak_3d_Pa": three["peak_stress_Pa"],
            "peak_2d_over_3d": ratio(two["peak_stress_Pa"], three["peak_stress_Pa"]),
            "strain_at_peak_2d": two["strain_at_peak"], "strain_at_peak_3d": three["strain_at_peak"],
            "disks": two["n_particles"], "bonds_2d": two["n_bonds"], "run_2d_s": two["wall_time_s"],
            "config_2d": config.model_dump(),
        }
    base = next(iter(configs.values()))
    ks_over_kn = next(iter(cubes.values())).ks_N_m / next(iter(cubes.values())).kn_N_m
    return {
        "mapping": {
            "layer_thickness_m": 2.0 * r_mean_3d_m,
            "r_mean_3d_m": r_mean_3d_m,
            "r_mean_2d_m": mean_radius_2d(base),
            "kn_2d_N_m_per_m": base.kn_N_m, "ks_2d_N_m_per_m": base.ks_N_m,
            "bond_2d_N_per_m": base.bond_normal_N,
            "rule": "2-D per metre of thickness = 3-D per contact / D (D = 2 r_mean_3d: a disk is a layer of "
                    "spheres); bond strengths also x r_mean_2d / r_mean_3d (the 2-D strength goes as bond per "
                    "metre over radius); friction, ks/kn, radius ratio, damping, density, platens and strain rate "
                    "the 3-D ones; porosity each genesis's own (2-D 0.15, 3-D 0.40)",
        },
        "lattices": lattice_ratios(ks_over_kn),
        "nu_3d": nu_3d,
        "plane_strain_factor": factor,
        "plane_strain_note": "a 2-D model read as plane strain stands for E' = E / (1 - nu^2) of the 3-D body (as "
                             "plane stress, E' = E): E_2d_over_3d_plane_strain is the ratio left after that "
                             "correction; for the peak a Mohr-Coulomb material has none (the out-of-plane stress "
                             "nu sigma_1 is the intermediate principal stress)",
        "conditions": rows,
        "runs_2d_computed": computed,
    }
