"""Benchmark: how the crack events of finished runs depend on the linking parameters (dem.events).

Run by hand, on the folders of finished runs (2-D ``cubestudy dem``, 3-D ``cubestudy dem --dim 3``; those of
``cubestudy reproduce`` are ``DIR/dem`` and ``DIR/dem3d``):

    python benchmarks/events_linking.py results/reproduce/dem results/reproduce/dem3d

Each run's ``cracks.csv`` is clustered again (``dem.events.crack_events``) at 1 and 2 times its linking distance
and 1, 10 and 100 times its linking window (the defaults its ``summary.json`` records under ``events``), and the
sizes fitted by the discrete power law (``fit_power_law``). One ``BENCH {...}`` line per run and pair of
multiples, which ``benchmarks/tables.py`` turns into docs/measured/benchmarks.md (what the figures mean:
docs/events.md).
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
from record import emit

from dem.events import crack_events, fit_power_law

DISTANCE_MULTIPLES = (1, 2)
WINDOW_MULTIPLES = (1, 10, 100)


def read_cracks(folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The contact points (m), steps and modes of a run's ``cracks.csv`` (2-D: x, y; 3-D: x, y, z)."""
    with open(folder / "cracks.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    axes = [a for a in ("x_m", "y_m", "z_m") if rows and a in rows[0]]
    xyz = np.array([[float(r[a]) for a in axes] for r in rows]).reshape(len(rows), len(axes))
    return xyz, np.array([int(float(r["step"])) for r in rows], dtype=np.int64), np.array([r["mode"] for r in rows])


def relink(folder: Path) -> list[dict]:
    """The events of one run at every pair of multiples of its default linking distance and window."""
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    defaults = summary["events"]
    xyz, step, mode = read_cracks(folder)
    dim = xyz.shape[1]
    rows = []
    for k_d in DISTANCE_MULTIPLES:
        for k_w in WINDOW_MULTIPLES:
            distance, window = k_d * defaults["distance_m"], k_w * defaults["window_steps"]
            ev = crack_events(xyz, step, mode, distance, window)
            fit = fit_power_law(ev.size)
            rows.append({"run": f"{dim}-D {folder.name}", "run_model_version": summary.get("model_version"),
                         "particles": summary.get("n_particles", summary.get("n_spheres")),
                         "breaks": len(step), "distance_diameters": k_d * defaults["distance_diameters"],
                         "distance_m": distance, "window_steps": int(window), "window_s": window * defaults["window_s"]
                         / defaults["window_steps"], "events": len(ev),
                         "largest_event_breaks": int(ev.size.max()) if len(ev) else 0,
                         "distinct_sizes": len(np.unique(ev.size)), "alpha": fit.get("alpha"),
                         "alpha_se": fit.get("alpha_se"), "b_gr": fit.get("b_gr"),
                         "ks_distance": fit.get("ks_distance")})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="+", type=Path, help="folders of finished 2-D or 3-D DEM runs")
    for folder in parser.parse_args().folders:
        for row in relink(folder):
            emit("events_linking", **row)


if __name__ == "__main__":
    main()
