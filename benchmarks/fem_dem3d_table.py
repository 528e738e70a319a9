"""The measured figures of the FEM beside the 3-D DEM (``compare.studies.fem_dem3d``), from its ``fem_dem3d.json``.

Run by hand, on the folder of a finished comparison (``cubestudy reproduce`` writes it to ``DIR/compare3d``):

    python benchmarks/fem_dem3d_table.py results/reproduce/compare3d

``BENCH {...}`` lines, each with the provenance of the comparison run (``run_commit``, ``run_date_utc``), which
``benchmarks/tables.py`` turns into docs/measured/benchmarks.md, one section per name:

- ``fem_dem3d``: one line per platen condition with the run's own figures (the cube, the first break and its
  stress over the peak, the DEM's volume and boundary averages there, the field's shape difference and its noise
  floor, the DEM's difference from a uniform field, the FEM's share of slipping contact nodes, the hot spots and
  the lower half's share of the early cracks, the cube's curve);
- ``fem_dem3d_rings``: per condition and ring of cells (0 the ring at the side faces, the last the core), the FEM's
  and the DEM's sigma_zz and the DEM's solid over their means;
- ``fem_dem3d_layers``: per condition the DEM's solid of each layer of cells (0 the bottom) over its mean;
- ``fem_dem3d_dimension``: per condition the 2-D runs of the dimension comparison beside the 3-D ones.

What the figures mean: docs/studies.md, "FEM beside DEM in 3-D".
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from record import emit


def provenance(result: dict) -> dict:
    """The comparison run's commit and date (columns of every row)."""
    run = result.get("provenance") or {}
    return {"run_commit": run.get("commit"), "run_date_utc": run.get("date_utc")}


def rows(result: dict) -> list[dict]:
    """One row per condition of a ``fem_dem3d.json`` (SI units; shares as fractions, 1)."""
    dem, run = result["dem"], provenance(result)
    out = []
    for name, c in result["conditions"].items():
        first, field, hot, curve = c["before_first_crack"], c["field"], c["hot_spots"], c["curve"]
        slip = c.get("fem_slip_share") or {}
        out.append({
            "condition": name, "fem": c["platen_fem"], "spheres": dem["n_spheres"], "bonds": dem["n_bonds"],
            "first_break_step": first["loading_step"], "first_break_strain": first["axial_strain"],
            "first_break_platen_stress_Pa": first["platen_sigma_zz_Pa"],
            "shape_difference": field["shape_difference"], "noise_floor": field["noise_floor"],
            "shape_difference_symmetrised": field["shape_difference_symmetrised"],
            "noise_floor_symmetrised": field["noise_floor_symmetrised"], "fem_spread": field["fem_spread"],
            "early_cracks": hot.get("early_cracks"),
            "early_cracks_in_hot_spots": hot.get("early_cracks_in_hot_spots"),
            "bonds_in_hot_spots": hot.get("bonds_in_hot_spots"), "E_Pa": curve["E_Pa"],
            "peak_stress_Pa": curve["peak_stress_Pa"], "poisson_ratio": curve["poisson_ratio"],
            "first_break_over_peak": -first["platen_sigma_zz_Pa"] / curve["peak_stress_Pa"],
            "volume_average_sigma_zz_Pa": first["volume_average_sigma_zz_Pa"],
            "boundary_average_sigma_zz_Pa": first["boundary_average_sigma_zz_Pa"],
            "unbalanced_sigma_zz_Pa": first["unbalanced_sigma_zz_Pa"],
            "dem_spread": field["dem_spread"], "fem_slip_share_bottom": slip.get("bottom"),
            "fem_slip_share_top": slip.get("top"), "first_cracks": hot.get("first_cracks"),
            "first_cracks_in_hot_spots": hot.get("first_cracks_in_hot_spots"),
            "binomial_std_error_at_random": hot.get("binomial_std_error_at_random"),
            "early_cracks_in_lower_half": hot.get("early_cracks_in_lower_half"),
            "wall_time_s": result.get("wall_time_s"), **run})
    return out


def ring_rows(result: dict) -> list[dict]:
    """One row per condition and ring of cells (0: the ring at the side faces), each field over its mean (1)."""
    out = []
    for name, c in result["conditions"].items():
        f = c["field"]
        for k, (fem, dem, solid) in enumerate(zip(f["fem_radial_profile"], f["dem_radial_profile"],
                                                   f["dem_radial_solid_share"], strict=True)):
            out.append({"condition": name, "ring": k, "fem_sigma_zz_over_mean": fem, "dem_sigma_zz_over_mean": dem,
                        "dem_solid_over_mean": solid, **provenance(result)})
    return out


def layer_rows(result: dict) -> list[dict]:
    """One row per condition: the DEM's solid of each layer of cells over its mean (``layer_0``: the bottom; 1)."""
    return [{"condition": name, **{f"dem_solid_over_mean_layer_{k}": v
                                   for k, v in enumerate(c["field"]["dem_vertical_solid_share"])},
             **provenance(result)} for name, c in result["conditions"].items()]


def dimension_rows(result: dict) -> list[dict]:
    """One row per condition of the dimension comparison: the 2-D run beside the 3-D one (SI units)."""
    dim, dem = result.get("dimension") or {}, result["dem"]
    out = []
    for name, d in (dim.get("conditions") or {}).items():
        out.append({"condition": name, "E_2d_Pa": d["E_2d_Pa"], "E_3d_Pa": d["E_3d_Pa"],
                    "E_2d_over_3d": d["E_2d_over_3d"], "plane_strain_factor": dim["plane_strain_factor"],
                    "E_2d_over_3d_plane_strain": d["E_2d_over_3d_plane_strain"], "peak_2d_Pa": d["peak_2d_Pa"],
                    "peak_3d_Pa": d["peak_3d_Pa"], "peak_2d_over_3d": d["peak_2d_over_3d"],
                    "strain_at_peak_2d_over_3d": d["strain_at_peak_2d"] / d["strain_at_peak_3d"],
                    "disks": d["disks"], "bonds_per_disk": 2 * d["bonds_2d"] / d["disks"],
                    "bonds_per_sphere": 2 * dem["n_bonds"] / dem["n_spheres"], **provenance(result)})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path, help="the folder of a finished comparison (its fem_dem3d.json)")
    result = json.loads((parser.parse_args().folder / "fem_dem3d.json").read_text(encoding="utf-8"))
    for name, table in (("fem_dem3d", rows), ("fem_dem3d_rings", ring_rows), ("fem_dem3d_layers", layer_rows),
                        ("fem_dem3d_dimension", dimension_rows)):
        for row in table(result):
            emit(name, **row)


if __name__ == "__main__":
    main()
