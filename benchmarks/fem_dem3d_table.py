"""The measured figures of the FEM beside the 3-D DEM (``compare.studies.fem_dem3d``), from its ``fem_dem3d.json``.

Run by hand, on the folder of a finished comparison (``cubestudy reproduce`` writes it to ``DIR/compare3d``):

    python benchmarks/fem_dem3d_table.py results/reproduce/compare3d

One ``BENCH {...}`` line per platen condition with the run's own figures (the cube, the first break, the field's
shape difference and its noise floor, the hot spots, the cube's curve) and the provenance of the comparison run
(``run_commit``, ``run_date_utc``); ``benchmarks/tables.py`` turns them into docs/measured/benchmarks.md. What the
figures mean: docs/studies.md, "FEM beside DEM in 3-D".
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from record import emit


def rows(result: dict) -> list[dict]:
    """One row per condition of a ``fem_dem3d.json`` (SI units; shares as fractions, 1)."""
    dem, run = result["dem"], result.get("provenance") or {}
    out = []
    for name, c in result["conditions"].items():
        first, field, hot, curve = c["before_first_crack"], c["field"], c["hot_spots"], c["curve"]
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
            "wall_time_s": result.get("wall_time_s"), "run_commit": run.get("commit"),
            "run_date_utc": run.get("date_utc")})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path, help="the folder of a finished comparison (its fem_dem3d.json)")
    result = json.loads((parser.parse_args().folder / "fem_dem3d.json").read_text(encoding="utf-8"))
    for row in rows(result):
        emit("fem_dem3d", **row)


if __name__ == "__main__":
    main()
