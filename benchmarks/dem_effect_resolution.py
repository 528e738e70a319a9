"""Study by hand: how finely a DEM specimen's curve resolves an effect's parameter, on the quick (about 670
disks) and the paper's (about 2900 disks) specimen.

Run by hand:  python benchmarks/dem_effect_resolution.py [EFFECT] [SIZE ...]
              (default: friction over mu = 0.05, 0.06, ..., 0.2 on the quick and the paper specimen;
              EFFECT one of friction, heterogeneity, loading_rate)

The runs are those of the diagnosis (``compare.effects.diagnosis_config``, seed 1; the friction scan on the
frictionless-platen model, the others on bonded platens, as ``compare.twins`` makes its DEM twins), cached
in ``results/dem-resolution`` and run on a dask LocalCluster of 2 workers. Prints, per specimen:

- per value, Etan50, Esec50, the peak and the strain at peak, and the misfit (``compare.features.misfit``,
  in the declared resolutions, without the DEM's own scatter) between the runs at neighbouring values: the
  run-to-run steps of one packing;
- the best case, a response without steps: each feature's quadratic trend over the scan, and the smallest
  relative change of the parameter at which the trend's misfit reaches ``compare.twins.RESOLVABLE_CHI2`` (two
  resolutions): no fit of that specimen's curve can recover the parameter finer than this.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import compare.effects as fx
from compare.features import NAMES, features, misfit
from compare.runs import Backend
from compare.sweeps import base_config
from compare.twins import RESOLVABLE_CHI2

SCANS = {"friction": np.round(np.linspace(0.05, 0.2, 16), 4),
         "heterogeneity": np.round(np.linspace(0.15, 0.6, 16), 4),
         "loading_rate": np.round(np.geomspace(0.1, 0.4, 16), 4)}
"""Parameter values of each effect's scan: the ranges of the DEM twins (``compare.twins.RANGES``)."""
SHOWN = ("E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak")
FOLDER = Path("results/dem-resolution")


def scan(effect: str, size: str) -> tuple[np.ndarray, list[dict]]:
    """The parameter values and the features of their runs."""
    base = fx.diagnosis_config(base_config(size, seed=1))
    if effect == "friction":
        base = base.model_copy(update={"platen": "frictionless"})
    values = SCANS[effect]
    configs = [base.model_copy(update=fx.EFFECTS[effect].dem_overrides(v)) for v in values]
    runs = fx.dem_runs(configs, FOLDER, Backend("local", workers=2), lambda m: print(f"  {m}", flush=True))
    return values, [features(fx.run_curve(r)) for r in runs]


def finest_step(values: np.ndarray, feats: list[dict], at: float) -> float | None:
    """Smallest relative change d of the parameter (1) at which the quadratic trends' misfit between ``at`` and
    ``at (1 + d)`` reaches RESOLVABLE_CHI2; None if not within 100 %."""
    names = [n for n in NAMES if all(f.get(n) is not None for f in feats)]
    fits = {n: np.polyfit(values, [f[n] for f in feats], 2) for n in names}

    def trend(v: float) -> dict:
        return {n: float(np.polyval(c, v)) for n, c in fits.items()}

    for d in np.linspace(0.005, 1.0, 200):
        if misfit(trend(at * (1 + d)), trend(at), tuple(names)) >= RESOLVABLE_CHI2:
            return float(d)
    return None


def main(effect: str, sizes: list[str]) -> None:
    for size in sizes:
        print(f"{effect} on the {size} specimen:", flush=True)
        values, feats = scan(effect, size)
        print(f"{'value':>8s} " + " ".join(f"{n:>15s}" for n in SHOWN) + f" {'misfit to next':>15s}")
        for i, (v, f) in enumerate(zip(values, feats)):
            step = f"{misfit(feats[i + 1], f):15.2f}" if i + 1 < len(feats) else ""
            print(f"{v:8.4g} " + " ".join(f"{f[n]:15.5g}" for n in SHOWN) + f" {step}")
        steps = [misfit(b, a) for a, b in zip(feats, feats[1:])]
        print(f"  neighbours (relative spacing {100 * np.min(np.diff(values) / values[1:]):.0f}-"
              f"{100 * np.max(np.diff(values) / values[:-1]):.0f} %) told apart (misfit >= {RESOLVABLE_CHI2:g}): "
              f"{sum(s >= RESOLVABLE_CHI2 for s in steps)} of {len(steps)}")
        for at in np.quantile(values, (0.0, 1 / 3, 2 / 3, 1.0))[:-1]:
            d = finest_step(values, feats, float(at))
            print(f"  trend without steps, at {at:.4g}: resolved to "
                  + (f"{100 * d:.1f} %" if d is not None else "more than 100 %"))


if __name__ == "__main__":
    effect = sys.argv[1] if len(sys.argv) > 1 else "friction"
    if effect not in SCANS:
        raise SystemExit(f"effect = {effect!r} is not one of {', '.join(SCANS)}")
    main(effect, sys.argv[2:] or ["quick", "paper"])
