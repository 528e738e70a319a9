"""Benchmark: DEM kernel throughput on a 4000-disk bonded specimen, and the paper-default full test.

Run by hand:  python benchmarks/dem_throughput.py [--skip-full]

Throughput specimen (issue 3): radii 0.306-0.508 mm, kn = 1e9 N/m, ks = 2.083e8 N/m,
density 2500 kg/m3, bonds 1e4 N normal and shear, friction 20 deg, damping 0.7,
each platen at 0.02 m/s; measured over 5000 loading steps on the serial path (1
thread) and, from the same state, on the parallel path (2 threads,
dem.kernels_parallel), whose end state must be the serial one bit for bit; then the
same with the disks numbered by height (``numbering = "height"``: another packing of
the same model, whose neighbours lie near in memory). The two paths take turns in
10 rounds of 500 steps; besides the whole run's figures it reports the median and
the best round of each and the median of the rounds' ratios (``speedup_median_round``).
Prints one JSON line each.
Reference figures quoted by the issue for this machine: Yade 2023.02a 1.2e6
particle-steps/s (1.7e6 with two threads); target >= 1.2e7 on one thread
(issue 3), 3e7 on two (issue 18).
"""

from __future__ import annotations

import copy
import os
import sys
import tempfile
import time

import numba
import numpy as np
from record import emit

from dem.compression import start_loading
from dem.genesis import make_specimen
from dem.params import DemConfig
from dem.run import run_test

STEPS = 5000
ROUND_STEPS = 500


def throughput(numbering: str = "fill") -> dict:
    config = DemConfig(r_min_m=0.306e-3, radius_ratio=0.508 / 0.306, kn_N_m=1e9, ks_N_m=2.083e8,
                       density_kg_m3=2500.0, bond_normal_N=1e4, bond_shear_N=1e4, friction_deg=20.0,
                       local_damping=0.7, platen_speed_m_s=0.02, numbering=numbering)
    start = time.perf_counter()
    spec, report = make_specimen(config)
    genesis_s = time.perf_counter() - start
    start_loading(spec)
    spec.run(100, 100)  # warm (compiled already by genesis)
    two = copy.deepcopy(spec)
    two.config = config.model_copy(update={"threads": 2})
    two.run(100, 100)  # compiled (or loaded from the cache) and warm
    two = copy.deepcopy(spec)
    two.config = config.model_copy(update={"threads": 2})
    one_s, two_s, contacts = timed_rounds(spec, two)
    seconds, seconds_2 = float(one_s.sum()), float(two_s.sum())
    mean_contacts = float(np.mean(contacts))
    same = all(np.array_equal(getattr(spec, name), getattr(two, name)) for name in spec.SAVED)
    per_round = spec.n * ROUND_STEPS
    return {
        "benchmark": "dem_throughput", "numbering": numbering, "n_particles": spec.n, "n_bonds": report.n_bonds,
        "mean_contacts": mean_contacts, "pairs_in_list": spec.n_pairs, "steps": STEPS, "seconds": seconds,
        "particle_steps_per_s": spec.n * STEPS / seconds, "contact_steps_per_s": mean_contacts * STEPS / seconds,
        "genesis_s": genesis_s, "threads": 1, "seconds_2_threads": seconds_2,
        "particle_steps_per_s_2_threads": spec.n * STEPS / seconds_2, "speedup": seconds / seconds_2,
        "rounds": len(one_s), "particle_steps_per_s_median_round": per_round / float(np.median(one_s)),
        "particle_steps_per_s_2_threads_median_round": per_round / float(np.median(two_s)),
        "particle_steps_per_s_best_round": per_round / float(one_s.min()),
        "particle_steps_per_s_2_threads_best_round": per_round / float(two_s.min()),
        "speedup_median_round": float(np.median(one_s / two_s)),
        "bit_identical": same, "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "threading_layer": numba.threading_layer(), "load_average_1_min": os.getloadavg()[0],
    }


def timed_rounds(one, two) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Seconds of each round of ROUND_STEPS loading steps of ``one`` (1 thread) and ``two`` (2 threads), in
    STEPS // ROUND_STEPS rounds that alternate which goes first, and ``one``'s contacts after each round.

    The two runs take turns, so that each round's pair saw the same machine: on a shared machine whose speed
    swings by 2 x from minute to minute (docs/dem.md, Throughput) the ratio within a round is the measure of
    the second thread, and the best round the measure of the code where nothing else ran."""
    one_s, two_s, contacts = [], [], []
    for r in range(STEPS // ROUND_STEPS):
        for spec, seconds in ((one, one_s), (two, two_s))[:: 1 if r % 2 == 0 else -1]:
            start = time.perf_counter()
            spec.run(ROUND_STEPS, ROUND_STEPS, rebuild_first=False)
            seconds.append(time.perf_counter() - start)
        contacts.append(len(one.contacts()))
    return np.array(one_s), np.array(two_s), contacts


def full_paper_test() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        s = run_test(DemConfig(), tmp, progress=lambda _: None, render=True)
        total = time.perf_counter() - start
    return {"benchmark": "dem_paper_default_full_test", "n_particles": s["n_particles"], "wall_s": total,
            "genesis_s": s["timings_s"]["genesis_s"], "loading_s": s["timings_s"]["loading_s"],
            "files_s": s["timings_s"]["files_s"], "steps": s["steps"], "stop_reason": s["stop_reason"],
            "particle_steps_per_s": s["particle_steps_per_s"], "peak_stress_Pa": s["peak_stress_Pa"],
            "E_Pa": s["E_Pa"]}


if __name__ == "__main__":
    emit(**throughput())
    emit(**throughput("height"))
    if "--skip-full" not in sys.argv:
        emit(**full_paper_test())
