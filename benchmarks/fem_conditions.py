"""Benchmark: `cubestudy fem --bc all` (the paper's three conditions, pictures included).

Run by hand:  python benchmarks/fem_conditions.py [CELLS ...]   (default: 20 40)

Each size runs in a fresh process so its peak resident memory is its own.
Targets (issue 2, 2-core machine): 20^3 under 10 s; 40^3 under 60 s and 4 GB.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from record import emit


def run_one(cells: int, out: Path) -> None:
    """Child process: run the study and print one JSON line of figures."""
    from compare.cli import build_parser
    from compare.cli.fem import fem_configs, run_fem

    args = build_parser().parse_args(["fem", "--bc", "all", "--cells", str(cells), "--out", str(out)])
    start = time.perf_counter()
    study = run_fem(fem_configs(args), out)
    wall = time.perf_counter() - start
    peak_gib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print("CHILD " + json.dumps({"cells": cells, "wall_s": wall, "peak_rss_GiB": peak_gib, "timings_s": {bc: c["timings_s"] for bc, c in study["conditions"].items()}}))


def main(sizes: list[int]) -> None:
    for cells in sizes:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, __file__, "--child", str(cells), tmp], capture_output=True, text=True, check=True
            )
            process_wall = time.perf_counter() - start
        line = next(l for l in proc.stdout.splitlines() if l.startswith("CHILD "))
        fig = json.loads(line[6:])
        print(f"--bc all at {cells}^3: {fig['wall_s']:.2f} s in the study, {process_wall:.2f} s with interpreter start "
              f"and imports, peak memory {fig['peak_rss_GiB']:.2f} GiB")
        emit("fem_conditions", cells=cells, wall_s=fig["wall_s"], process_wall_s=process_wall,
             peak_rss_GiB=fig["peak_rss_GiB"])
        for bc, t in fig["timings_s"].items():
            print(f"    {bc:18s} " + "  ".join(f"{k} {v:6.2f} s" for k, v in t.items()))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        run_one(int(sys.argv[2]), Path(sys.argv[3]))
    else:
        main([int(a) for a in sys.argv[1:]] or [20, 40])
