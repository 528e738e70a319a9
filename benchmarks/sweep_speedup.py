"""Benchmark: a 16-run sweep on 1 and on 2 dask workers, and its cached rerun.

Run by hand:  python benchmarks/sweep_speedup.py
Targets (issue 4, 2-core machine): speed-up >= 1.7x with 2 workers; cached rerun < 5 % of the first run.
The sweep: the friction study on the quick specimen, 8 angles x 2 seeds.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from record import emit

from compare.runs import Backend
from compare.studies.sweeps import build_sweep, run_sweep

ANGLES = [0.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0]


def timed(out: Path, workers: int) -> float:
    start = time.perf_counter()
    run_sweep(build_sweep("friction", "quick", [1, 2], ANGLES), out, Backend("local", workers=workers), lambda _: None)
    return time.perf_counter() - start


def main() -> None:
    with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
        one = timed(Path(a), 1)
        two = timed(Path(b), 2)
        cached = timed(Path(b), 2)
    emit("sweep_speedup", runs=2 * len(ANGLES), one_worker_s=one, two_workers_s=two, speedup=one / two,
         cached_rerun_s=cached, cached_over_first=cached / two)


if __name__ == "__main__":
    main()
