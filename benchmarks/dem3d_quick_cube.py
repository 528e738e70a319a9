"""Benchmark: the 3-D quick cube (dem.spheres, about 2000 spheres) end to end: genesis, the platen test, its figures.

Run by hand:  python benchmarks/dem3d_quick_cube.py [--platen frictional|frictionless|bonded]

One ``CubeConfig(size="quick")`` run with its defaults (docs/dem3d.md) in a temporary folder; prints one
``BENCH {...}`` JSON line with the run's own figures from its ``summary.json`` (counts, porosity, timings, E,
peak, Poisson's ratio, cracks, the largest bonded cluster and the lateral skin detached), which ``benchmarks/tables.py`` turns into docs/measured/benchmarks.md.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from record import emit

from dem.spheres.params import CubeConfig
from dem.spheres.run import run_cube


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--platen", default="frictional", choices=("frictional", "frictionless", "bonded"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        s = run_cube(CubeConfig(size="quick", platen=args.platen), Path(folder), progress=lambda _: None)
    emit("dem3d_quick_cube", platen=s["platen"], spheres=s["n_spheres"], bonds=s["n_bonds"],
         porosity=s["porosity"], genesis_s=s["timings_s"]["genesis_s"], loading_s=s["timings_s"]["loading_s"],
         loading_steps=s["steps"], particle_steps_per_s=s["timings_s"]["particle_steps_per_s"],
         E_GPa=None if s["E_Pa"] is None else s["E_Pa"] / 1e9, peak_stress_MPa=s["peak_stress_Pa"] / 1e6,
         strain_at_peak_pct=100 * s["strain_at_peak"], poisson_ratio=s["poisson_ratio"],
         cracks_tensile=s["cracks"]["tensile"], cracks_shear=s["cracks"]["shear"], stop_reason=s["stop_reason"],
         **cluster_figures(s["clusters"]))


def cluster_figures(clusters: dict) -> dict:
    """The largest bonded cluster after the test (``dem.spheres.clusters``) and the skin detached, as columns."""
    big = clusters["largest"][0]
    touches = "+".join(p for p in ("bottom", "top") if big[f"touches_{p}"]) or "none"
    return {"largest_cluster_spheres": big["n_spheres"], "largest_cluster_volume_share": big["volume_share"],
            "largest_cluster_touches": touches, "largest_half_angle_bottom_deg": big["half_angle_bottom_deg"],
            "largest_half_angle_top_deg": big["half_angle_top_deg"],
            "second_cluster_spheres": clusters["largest"][1]["n_spheres"] if len(clusters["largest"]) > 1 else 0,
            "skin_spheres": clusters["skin"]["n_skin"], "skin_detached": clusters["skin"]["n_detached"]}


if __name__ == "__main__":
    main()
