"""Benchmark: particle-steps per second of the 3-D cube's loading phase (dem.spheres), 1 and 2 threads.

Run by hand:  python benchmarks/dem3d_throughput.py [--steps N] [--cache DIR]

The specimen is the issue's (issue 18, "Speed"), which is ``CubeConfig()``'s defaults: a 5 cm cube of about 8000
spheres (radii uniform with r_max / r_min = 1.66, sized for a porosity of 0.40 in the box), 2500 kg/m3,
kn = 1e7 N/m and ks = 0.2083 kn per contact (walls too), friction 20 deg between spheres and on the platens,
local damping 0.7, contact bonds of 40 N in tension and in shear on the touching pairs after an isotropic stress
of 0.1 MPa, each platen at 0.02 m/s. Genesis runs once and is kept in ``--cache`` as the run's own resume point
(``dem.spheres.checkpoint``, ``genesis.npz``); later runs reload it and time the loading only. From that state the
loading runs ``--steps`` steps on 1 thread and again on 2 (the same bits, checked), after a few untimed steps that
load the compiled kernels; the two take turns in ROUNDS rounds, and besides the whole run's figures the line gives
the median and the best round of each and the median of the rounds' ratios (``speedup_median_round``: each round's
pair saw the same machine). Prints one ``BENCH {...}`` JSON line: particle-steps per second of wall time on 1 and 2
threads, the single-thread one also per second of CPU time (the figure a machine shared with other jobs does not
change much), and the load average. ``benchmarks/yade_cube.py`` runs the same
specimen's loading in Yade.
"""

from __future__ import annotations

import argparse
import copy
import os
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from record import emit

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.checkpoint import read_state, save_state
from dem.spheres.compression import start_loading
from dem.spheres.genesis import GenesisReport, make_cube
from dem.spheres.laws import pair_vectors
from dem.spheres.params import CubeConfig

STEPS = 2000
WARM_STEPS = 10
ROUNDS = 10
CACHE = Path(tempfile.gettempdir()) / "cubestudy-dem3d-throughput"


def specimen(cache: Path, config: CubeConfig) -> tuple[Assembly, GenesisReport, float | None]:
    """The genesis state of ``config`` from ``cache/genesis.npz``, made (and stored) if missing.

    Returns
    -------
    Assembly, GenesisReport, float or None
        The cube between its seated platens, its genesis report, and the genesis wall time (s) where it was made
        now (None where reloaded).
    """
    path = cache / "genesis.npz"
    if path.exists():
        state = read_state(path, config)
        return state.assembly, state.genesis, None
    start = time.perf_counter()
    a, report = make_cube(config, progress=print)
    seconds = time.perf_counter() - start
    cache.mkdir(parents=True, exist_ok=True)
    save_state(path, a, config, report)
    return a, report, seconds


def loading_rounds(base: Assembly, config: CubeConfig, steps: int) -> dict:
    """The loading from two copies of ``base``, one on 1 thread and one on 2, taking turns in ROUNDS rounds of
    ``steps`` / ROUNDS steps (alternating which goes first), so that each round's pair saw the same machine.

    Returns the two assemblies ("a1", "a2") and per round the wall seconds of each ("wall_1", "wall_2") and
    the CPU seconds of the 1-thread run's thread ("cpu_1": on a machine shared with other jobs the single-thread
    CPU figure is the one that does not depend on the load; the thread's own, as the other thread of numba's pool
    may still spin after a 2-thread round)."""
    runs = {}
    for threads in (1, 2):
        a = copy.deepcopy(base)
        start_loading(a, config)
        a.run(WARM_STEPS, threads=threads)
        runs[threads] = a
    per_round = steps // ROUNDS
    wall = {1: [], 2: []}
    cpu_1 = []
    for r in range(ROUNDS):
        for threads in (1, 2)[:: 1 if r % 2 == 0 else -1]:
            start, cpu = time.perf_counter(), time.thread_time()
            runs[threads].run(per_round, threads=threads)
            wall[threads].append(time.perf_counter() - start)
            if threads == 1:
                cpu_1.append(time.thread_time() - cpu)
    return {"a1": runs[1], "a2": runs[2], "wall_1": np.array(wall[1]), "wall_2": np.array(wall[2]),
            "cpu_1": np.array(cpu_1), "steps_per_round": per_round}


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=STEPS, help=f"timed loading steps (default {STEPS})")
    parser.add_argument("--cache", type=Path, default=CACHE, help=f"folder of the genesis state (default {CACHE})")
    args = parser.parse_args()
    config = CubeConfig()
    base, report, genesis_s = specimen(args.cache, config)
    if args.steps < ROUNDS:
        parser.error(f"--steps {args.steps}: allowed {ROUNDS} or more (the rounds the steps are split into)")
    runs = loading_rounds(base, config, args.steps)
    a1, a2 = runs["a1"], runs["a2"]
    steps = runs["steps_per_round"] * ROUNDS
    work, round_work = a1.n * steps, a1.n * runs["steps_per_round"]
    one, two = work / runs["wall_1"].sum(), work / runs["wall_2"].sum()
    k = slice(0, a1.n_pairs)
    shear1, shear2 = pair_vectors(a1.pairs, a1.n_pairs)[1], pair_vectors(a2.pairs, a2.n_pairs)[1]
    identical = all(np.array_equal(x, y) for x, y in ((a1.spheres.pos, a2.spheres.pos),
                                                       (a1.spheres.vel, a2.spheres.vel), (shear1, shear2)))
    return emit("dem3d_throughput", n_particles=a1.n, n_bonds=report.n_bonds,
                bonds_intact=int((base.pairs.state[: base.n_pairs] == G.BONDED).sum()), pairs_in_list=a1.n_pairs,
                contacts_at_end=int((a1.pairs.normal[k] != 0.0).sum()), steps=steps, dt_s=a1.dt,
                axial_strain_at_end=2 * config.platen_speed_m_s * (WARM_STEPS + steps) * a1.dt / config.cube_side_m,
                bonds_broken=int(a1.broken.sum()), rebuilds=a1.rebuilds - base.rebuilds,
                genesis_s=genesis_s, genesis_steps=report.steps,
                particle_steps_per_s_1_thread=one, particle_steps_per_s_2_threads=two, speedup=two / one,
                particle_steps_per_cpu_s_1_thread=work / runs["cpu_1"].sum(), rounds=ROUNDS,
                particle_steps_per_s_1_thread_median_round=round_work / float(np.median(runs["wall_1"])),
                particle_steps_per_s_2_threads_median_round=round_work / float(np.median(runs["wall_2"])),
                particle_steps_per_s_1_thread_best_round=round_work / float(runs["wall_1"].min()),
                particle_steps_per_s_2_threads_best_round=round_work / float(runs["wall_2"].min()),
                speedup_median_round=float(np.median(runs["wall_1"] / runs["wall_2"])),
                load_average_1_min=os.getloadavg()[0], bit_identical=bool(identical),
                numba_threads=numba.config.NUMBA_NUM_THREADS, threading_layer=numba.threading_layer())


if __name__ == "__main__":
    main()
