"""Benchmark: the 3-D cube's loading phase in Yade beside cubestudy's, on the same specimen, 1 and 2 threads.

Run by hand (Yade is not a dependency of cubestudy; Debian/Ubuntu: ``apt install yade``):

    python benchmarks/yade_cube.py [--steps N] [--cache DIR] [--yade /usr/bin/yade]

The specimen is ``benchmarks/dem3d_throughput.py``'s (the issue's 5 cm cube of about 8000 spheres after genesis,
kept in ``--cache``). Its state when loading starts is exported to ``DIR/yade_specimen.npz`` (centres, radii, the
intact bonded pairs, the platens' positions and speeds, the contact, bond and damping parameters and the time step,
SI); ``yade -j1`` and ``yade -j2`` run ``benchmarks/yade_loading.py`` on it for ``--steps`` steps, and cubestudy
runs the same steps from the same state on 1 and 2 threads in this process, just before, so that both see the same
machine (its two runs taking turns in rounds, as ``dem3d_throughput.py``'s). Prints one ``BENCH {...}`` JSON line:
particle-steps per second of wall time of each, the single-thread ones also per CPU second (the comparison a
machine shared with other jobs does not change much), the ratios and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np
from dem3d_throughput import CACHE, ROUNDS, loading_rounds, specimen
from record import emit

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.params import CubeConfig

STEPS = 1000
SCRIPT = Path(__file__).with_name("yade_loading.py")


def export(a: Assembly, config: CubeConfig, path: Path) -> int:
    """Write the specimen of ``a`` (the genesis state: loading starts from it) for Yade; returns its bonds."""
    p, n = a.pairs, a.n_pairs
    bonded = p.state[:n] == G.BONDED
    bonds = np.column_stack([p.i[:n][bonded], p.j[:n][bonded]])
    w = a.walls
    speed = config.platen_speed_m_s
    np.savez(path, pos_m=a.spheres.pos, radius_m=a.spheres.radius, bonds=bonds, bottom_m=w.pos[G.BOTTOM],
             top_m=w.pos[G.TOP], platen_speed_m_s=speed, kn_N_m=config.kn_N_m, ks_N_m=config.ks_N_m,
             wall_kn_N_m=config.wall_kn_N_m, wall_ks_N_m=config.wall_ks_N_m, friction=config.friction,
             platen_friction=config.wall_friction, density_kg_m3=config.density_kg_m3,
             local_damping=config.local_damping, dt_s=a.dt, verlet_dist_m=a.neighbours.skin / 2,
             bond_normal_N=config.bond_normal_N, bond_shear_N=config.bond_shear_N)
    return len(bonds)


def run_yade(yade: str, threads: int, specimen_file: Path, steps: int, out: Path) -> dict:
    """``yade -jN`` on ``yade_loading.py``; its result (seconds of the timed steps) and its own wall time."""
    start = time.perf_counter()
    done = subprocess.run([yade, f"-j{threads}", "-n", "-x", str(SCRIPT), str(specimen_file), str(steps), str(out)],
                          check=False, capture_output=True, text=True)
    if done.returncode != 0 or not out.exists():
        raise RuntimeError(f"yade -j{threads} failed (exit {done.returncode}): {done.stderr.strip()[-2000:]}")
    result = json.loads(out.read_text())
    result["process_s"] = time.perf_counter() - start
    return result


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=STEPS, help=f"timed loading steps (default {STEPS})")
    parser.add_argument("--cache", type=Path, default=CACHE, help=f"folder of the genesis state (default {CACHE})")
    parser.add_argument("--yade", default="yade", help="the Yade executable (default: yade on the PATH)")
    args = parser.parse_args()
    config = CubeConfig()
    base = specimen(args.cache, config)[0]
    if args.steps < ROUNDS:
        parser.error(f"--steps {args.steps}: allowed {ROUNDS} or more (the rounds cubestudy's steps are split into)")
    runs = loading_rounds(base, config, args.steps)
    work = base.n * runs["steps_per_round"] * ROUNDS
    ours = {1: (work / runs["wall_1"].sum(), work / runs["cpu_1"].sum()), 2: (work / runs["wall_2"].sum(),)}
    specimen_file = args.cache / "yade_specimen.npz"
    n_bonds = export(base, config, specimen_file)
    yade = {threads: run_yade(args.yade, threads, specimen_file, args.steps, args.cache / f"yade_j{threads}.json")
            for threads in (1, 2)}
    rate = {t: r["n_spheres"] * r["steps"] / r["seconds"] for t, r in yade.items()}
    rate_cpu = yade[1]["n_spheres"] * yade[1]["steps"] / yade[1]["cpu_seconds"]
    version = subprocess.run([args.yade, "--version"], check=False, capture_output=True,
                             text=True).stdout.strip().splitlines()
    return emit("yade_cube", n_particles=base.n, bonds_at_start=n_bonds, steps=args.steps, dt_s=base.dt,
                yade_version=version[-1] if version else None,
                yade_particle_steps_per_s_1_thread=rate[1], yade_particle_steps_per_s_2_threads=rate[2],
                yade_speedup=rate[2] / rate[1], yade_interactions_at_end=yade[1]["interactions_at_end"],
                yade_bonds_intact_at_end=yade[1]["bonds_intact_at_end"],
                yade_omp_threads=[yade[1]["omp_threads"], yade[2]["omp_threads"]],
                yade_particle_steps_per_cpu_s_1_thread=rate_cpu,
                particle_steps_per_s_1_thread=ours[1][0], particle_steps_per_s_2_threads=ours[2][0],
                speedup=ours[2][0] / ours[1][0],
                speedup_median_round=float(np.median(runs["wall_1"] / runs["wall_2"])),
                particle_steps_per_cpu_s_1_thread=ours[1][1],
                ratio_1_thread=ours[1][0] / rate[1], ratio_2_threads=ours[2][0] / rate[2],
                ratio_1_thread_cpu=ours[1][1] / rate_cpu, load_average_1_min=os.getloadavg()[0])


if __name__ == "__main__":
    main()
