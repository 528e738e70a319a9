"""Benchmark: the 3-D quick cube (dem.spheres, about 2000 spheres) end to end: genesis, the platen test, its figures.

Run by hand:  python benchmarks/dem3d_quick_cube.py [--platen frictional|frictionless|bonded]
                  [--bond-model contact|parallel] [--stop-fraction F] [--seed S]

One ``CubeConfig(size="quick")`` run with its defaults (docs/dem3d.md; the bond model, the stop fraction and the
seed as given) in a temporary folder; prints one ``BENCH {...}`` JSON line with the run's own figures from its
``summary.json`` (counts, porosity, timings, E, peak, Poisson's ratio, cracks, the two largest bonded clusters
and the lateral skin detached), which ``benchmarks/tables.py`` turns into docs/measured/benchmarks.md.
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
    parser.add_argument("--bond-model", default="contact", choices=("contact", "parallel"))
    parser.add_argument("--stop-fraction", type=float, default=CubeConfig.model_fields["stop_fraction"].default)
    parser.add_argument("--seed", type=int, default=CubeConfig.model_fields["seed"].default)
    args = parser.parse_args()
    config = CubeConfig(size="quick", platen=args.platen, bond_model=args.bond_model, stop_fraction=args.stop_fraction,
                        seed=args.seed)
    with tempfile.TemporaryDirectory() as folder:
        s = run_cube(config, Path(folder), progress=lambda _: None)
    emit("dem3d_quick_cube", platen=s["platen"], bond_model=args.bond_model, stop_fraction=args.stop_fraction,
         seed=args.seed,
         spheres=s["n_spheres"], bonds=s["n_bonds"],
         porosity=s["porosity"], genesis_s=s["timings_s"]["genesis_s"], loading_s=s["timings_s"]["loading_s"],
         loading_steps=s["steps"], particle_steps_per_s=s["timings_s"]["particle_steps_per_s"],
         E_GPa=None if s["E_Pa"] is None else s["E_Pa"] / 1e9, peak_stress_MPa=s["peak_stress_Pa"] / 1e6,
         strain_at_peak_pct=100 * s["strain_at_peak"], poisson_ratio=s["poisson_ratio"],
         cracks_tensile=s["cracks"]["tensile"], cracks_shear=s["cracks"]["shear"], stop_reason=s["stop_reason"],
         **cluster_figures(s["clusters"]))


def cluster_figures(clusters: dict) -> dict:
    """The two largest bonded clusters after the test (``dem.spheres.clusters``) and the skin detached, as
    columns."""
    out = {}
    for rank, name in enumerate(("largest", "second")):
        c = clusters["largest"][rank] if len(clusters["largest"]) > rank else None
        touches = "+".join(p for p in ("bottom", "top") if c and c[f"touches_{p}"]) or "none"
        out |= {f"{name}_cluster_spheres": c["n_spheres"] if c else 0,
                f"{name}_cluster_volume_share": c["volume_share"] if c else 0.0,
                f"{name}_cluster_touches": touches,
                f"{name}_half_angle_bottom_deg": c["half_angle_bottom_deg"] if c else None,
                f"{name}_half_angle_top_deg": c["half_angle_top_deg"] if c else None}
    return out | {"clusters": clusters["n_clusters"],
                  "clusters_at_loading_start": clusters["n_clusters_at_loading_start"],
                  "skin_spheres": clusters["skin"]["n_skin"], "skin_detached": clusters["skin"]["n_detached"]}


if __name__ == "__main__":
    main()
