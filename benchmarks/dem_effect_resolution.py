"""Study by hand: how finely a DEM specimen's curve resolves an effect's parameter, on the quick (about 670
disks) and the paper's (about 2900 disks) specimen.

Run by hand:  python benchmarks/dem_effect_resolution.py [EFFECT] [SIZE ...]
              (default: friction over mu = 0.05, 0.06, ..., 0.2 on the quick and the paper specimen;
              EFFECT one of friction, heterogeneity, loading_rate)

The runs are those of the diagnosis (``compare.gap.effects.diagnosis_config``, seed 1; the friction scan on the
frictionless-platen model, the others on bonded platens, as ``compare.gap.validate.twins`` makes its DEM twins), cached
in ``results/dem-resolution`` (those not cached run on a dask LocalCluster of 2 workers). Prints, per specimen:

- per value, Etan50, Esec50, the peak and the strain at peak, and the misfit (``compare.gap.features.misfit``,
  in the declared resolutions, without the DEM's own scatter) between the runs at neighbouring values: the
  run-to-run steps of one packing;
- a response without steps: each feature's quadratic trend over the scan (the effect's parameter in log where
  the diagnosis interpolates it in log), and the smallest relative change of the parameter, within the scan,
  at which the trend's misfit reaches one resolution (1) and two (``compare.gap.validate.twins.RESOLVABLE_CHI2`` = 4, the
  twins' "resolvable"). It is the signal a smooth specimen of that response would carry, not a bound on the
  twins, whose steps are shared with the model and so are signal too; near the scan's ends the numbers move
  with the trend chosen.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import compare.gap.effects as fx
from compare.gap import dem_tables
from compare.gap.features import NAMES, features, misfit
from compare.gap.validate.twin_makers import RESOLVABLE_CHI2
from compare.runs import Backend, base_config

SCANS = {"friction": np.round(np.linspace(0.05, 0.2, 16), 4),
         "heterogeneity": np.round(np.linspace(0.15, 0.6, 16), 4),
         "loading_rate": np.round(np.geomspace(0.1, 0.4, 16), 4)}
"""Parameter values of each effect's scan: the ranges of the DEM twins (``compare.gap.validate.twins.RANGES``)."""
SIZES = ("quick", "paper")
SHOWN = ("E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak")
"""Features printed per run (Pa, Pa, Pa, 1)."""
FOLDER = Path("results/dem-resolution")
"""The cache of the runs (relative to the working folder)."""
THRESHOLDS = (1.0, RESOLVABLE_CHI2)
"""Misfits (1) at which the trend's change counts as resolved: one and two resolutions."""


def scan(effect: str, size: str) -> tuple[np.ndarray, list[dict]]:
    """The parameter values (mu 1, CoV 1 or platen speed m/s) and the features of their runs."""
    base = dem_tables.diagnosis_config(base_config(size, seed=1))
    if effect == "friction":
        base = base.model_copy(update={"platen": "frictionless"})
    values = SCANS[effect]
    configs = [base.model_copy(update=fx.EFFECTS[effect].dem_overrides(v)) for v in values]
    runs = dem_tables.dem_runs(configs, FOLDER, Backend("local", workers=2), lambda m: print(f"  {m}", flush=True))
    return values, [features(dem_tables.run_curve(r)) for r in runs]


def finest_step(values: np.ndarray, feats: list[dict], at: float, names: list[str], threshold: float,
                log: bool) -> float | None:
    """Smallest relative change d (1) of the parameter at which the quadratic trends' misfit between ``at`` and
    ``at (1 + d)`` reaches ``threshold``; None if not within the scan."""
    x = np.log(values) if log else values
    fits = {n: np.polyfit(x, [f[n] for f in feats], 2) for n in names}

    def trend(v: float) -> dict:
        return {n: float(np.polyval(c, np.log(v) if log else v)) for n, c in fits.items()}

    for d in np.arange(0.005, values[-1] / at - 1.0 + 1e-12, 0.005):
        if misfit(trend(at * (1 + d)), trend(at)) >= threshold:
            return float(d)
    return None


def main(effect: str, sizes: list[str]) -> None:
    """Print the scan of ``effect`` on each specimen size and what its trends resolve."""
    log = fx.EFFECTS[effect].param(fx.EFFECTS[effect].primary).log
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
        names = [n for n in NAMES if all(f.get(n) is not None for f in feats)]
        print(f"  trends of {', '.join(names)} ({'quadratic in log' if log else 'quadratic'})")
        for at in np.quantile(values, (0.0, 1 / 3, 2 / 3)):
            found = [finest_step(values, feats, float(at), names, t, log) for t in THRESHOLDS]
            print(f"  trend without steps, at {at:.4g}: "
                  + ", ".join(f"misfit {t:g} at {'beyond the scan' if d is None else f'{100 * d:.1f} %'}"
                              for t, d in zip(THRESHOLDS, found)))


if __name__ == "__main__":
    effect = sys.argv[1] if len(sys.argv) > 1 else "friction"
    if effect not in SCANS:
        raise SystemExit(f"effect = {effect!r} is not one of {', '.join(SCANS)}")
    sizes = sys.argv[2:] or list(SIZES)
    if any(size not in SIZES for size in sizes):
        raise SystemExit(f"sizes = {sizes} must be among {', '.join(SIZES)}")
    main(effect, sizes)
