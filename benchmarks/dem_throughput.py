"""Benchmark: DEM kernel throughput on a 4000-disk bonded specimen, and the paper-default full test.

Run by hand:  python benchmarks/dem_throughput.py [--skip-full]

Throughput specimen (issue 3): radii 0.306-0.508 mm, kn = 1e9 N/m, ks = 2.083e8 N/m,
density 2500 kg/m3, bonds 1e4 N normal and shear, friction 20 deg, damping 0.7,
each platen at 0.02 m/s; measured over 5000 loading steps on the serial path (1
thread) and, from the same state, on the parallel path (2 threads,
dem.kernels_parallel), whose end state must be the serial one bit for bit; then the
same with the disks numbered by height (``numbering = "height"``: another packing of
the same model, whose neighbours lie near in memory). Prints one JSON line each.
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
    seconds, contacts = timed(spec)
    seconds_2, _ = timed(two)
    mean_contacts = float(np.mean(contacts))
    same = all(np.array_equal(getattr(spec, name), getattr(two, name)) for name in spec.SAVED)
    return {
        "benchmark": "dem_throughput", "numbering": numbering, "n_particles": spec.n, "n_bonds": report.n_bonds,
        "mean_contacts": mean_contacts, "pairs_in_list": spec.n_pairs, "steps": STEPS, "seconds": seconds,
        "particle_steps_per_s": spec.n * STEPS / seconds, "contact_steps_per_s": mean_contacts * STEPS / seconds,
        "genesis_s": genesis_s, "threads": 1, "seconds_2_threads": seconds_2,
        "particle_steps_per_s_2_threads": spec.n * STEPS / seconds_2, "speedup": seconds / seconds_2,
        "bit_identical": same, "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "threading_layer": numba.threading_layer(), "load_average_1_min": os.getloadavg()[0],
    }


def timed(spec) -> tuple[float, list[int]]:
    """Seconds of STEPS loading steps of ``spec`` (on its config's threads), and its contacts every 500."""
    contacts = []
    start = time.perf_counter()
    for _ in range(STEPS // 500):
        spec.run(500, 500, rebuild_first=False)
        contacts.append(len(spec.contacts()))
    return time.perf_counter() - start, contacts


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
