"""Benchmark: where the 3-D cube's damage sits, against the paper's failure picture, under each platen condition.

Run by hand:  python benchmarks/dem3d_failure_regions.py [--platen P ...] [--seed S ...] [--size quick|default]
                  [--stop-fraction F] [--bond-model contact|parallel]

For each seed (default 1) and platen condition (default all three) one ``CubeConfig`` run (its defaults,
docs/dem3d.md, but run on to ``--stop-fraction`` of the peak past it, default 0.2) in a temporary folder. Prints
one ``BENCH {...}`` JSON line per run: the relative crack density of the regions of ``dem.regions`` (platen
pyramids, lateral skins, core; 1 = as uniform as the region's share of the volume) of the cracks up to the peak,
up to the first point past it below half the peak, and up to the end; at the end the broken share of each
region's own bonds over the cube's; the share of the cracks up to the peak in the lower half of the box of their
step; and the bonded clusters (``dem.spheres.clusters``). ``benchmarks/tables.py`` turns it into
docs/measured/benchmarks.md. The paper's picture (intact pyramids at the platens, damaged skins, intact core)
would read below 1, above 1 and below 1.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from pathlib import Path

import meshio
import numpy as np
from record import emit

from dem.regions import REGIONS, cube_damage_distribution
from dem.spheres.params import CubeConfig
from dem.spheres.run import crack_boxes, run_cube

PLATENS = ("bonded", "frictional", "frictionless")


def stage_steps(curve: np.ndarray) -> dict:
    """Loading steps of the stages: the peak, the first row past it below half the peak, the end."""
    stress = curve[:, 4]
    k = int(np.argmax(stress))
    past = np.flatnonzero(stress[k:] < 0.5 * stress[k])
    half = curve[k + past[0], 0] if len(past) else np.nan
    return {"peak": curve[k, 0], "half": half, "end": curve[-1, 0]}


def stage_densities(folder: Path) -> dict:
    """The axial strain at the end (%), the relative crack density per region of the cracks up to each stage and
    the lower half's share of those up to the peak, from the run's files."""
    curve = np.loadtxt(folder / "curve.csv", delimiter=",", skiprows=1)
    with open(folder / "cracks.csv") as f:
        rows = list(csv.DictReader(f))
    step = np.array([float(r["step"]) for r in rows])
    xyz = np.array([[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in rows]).reshape(-1, 3)
    spheres = meshio.read(folder / "particles.vtu")
    pos0 = spheres.points - spheres.point_data["displacement_m"]
    out = {"strain_at_end_pct": 100 * float(curve[-1, 3])}
    for stage, until in stage_steps(curve).items():
        mine = step <= until
        box = crack_boxes(pos0, spheres.point_data["radius_m"], curve, step[mine])
        d = cube_damage_distribution(xyz[mine], box, np.zeros((0, 3)), (0, 1, 0, 1, 0, 1), np.zeros(0, dtype=bool))
        out[f"cracks_to_{stage}"] = d["total"]
        out |= {f"{stage}_{r}": d[r]["relative_density"] for r in REGIONS}
        if stage == "peak":  # the symmetric regions cannot show an up-down asymmetry: its own column
            out["peak_lower_half"] = float(np.mean(xyz[mine, 2] < 0.5 * (box[4] + box[5]))) if mine.any() else None
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--platen", nargs="+", default=list(PLATENS), choices=PLATENS)
    parser.add_argument("--size", default="quick", choices=("quick", "default"))
    parser.add_argument("--stop-fraction", type=float, default=0.2)
    parser.add_argument("--seed", type=int, nargs="+", default=[1], help="genesis seeds, one run each per condition")
    parser.add_argument("--bond-model", default="contact", choices=("contact", "parallel"),
                        help="the cube's bonds, with their CubeConfig defaults")
    args = parser.parse_args()
    for seed, platen in ((seed, platen) for seed in args.seed for platen in args.platen):
        config = CubeConfig(size=args.size, platen=platen, stop_fraction=args.stop_fraction, max_strain=0.3,
                            seed=seed, bond_model=args.bond_model)
        with tempfile.TemporaryDirectory() as folder:
            s = run_cube(config, Path(folder), progress=lambda _: None)
            stages = stage_densities(Path(folder))
        regions, big = s["crack_regions"], s["clusters"]["largest"][0]
        emit("dem3d_failure_regions", size=args.size, bond_model=args.bond_model, seed=seed, platen=platen,
             spheres=s["n_spheres"], bonds=s["bonds_at_loading_start"], stop_fraction=args.stop_fraction,
             strain_at_peak_pct=100 * s["strain_at_peak"], **stages,
             **{f"end_bonds_{r}": regions[r]["relative_broken_share"] for r in REGIONS},
             broken_share=regions["broken_share"], largest_cluster_volume_share=big["volume_share"],
             n_clusters=s["clusters"]["n_clusters"], n_clusters_at_start=s["clusters"]["n_clusters_at_loading_start"],
             skin_detached=s["clusters"]["skin"]["n_detached"], loading_s=s["timings_s"]["loading_s"])


if __name__ == "__main__":
    main()
