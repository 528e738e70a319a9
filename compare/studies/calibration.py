"""Inverse calibration of kn and the bond strength to a target E and strength (paper section 5), of the 2-D disks
or of the 3-D cube.

kn from the model's measured E-kn line, then a fixed-point iteration on the means over the seeds until E and
strength are within the tolerance; every run through ``compare.runs`` (docs/studies.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

from atomicfiles import atomic_path, write_json
from compare.paper import paper_value
from compare.runs import Backend, ResultCache, base_config, execute, run_cube, run_dem
from compare.studies.sweeps import KS_OVER_KN, PAPER, stiffness
from dem.params import DemConfig
from dem.spheres.params import CubeConfig
from plotting import pyplot

plt = pyplot()

LAB = {"E_Pa": paper_value("lab_E"), "strength_Pa": paper_value("lab_strength")}
"""The paper's lab values (section 3)."""

START = {2: ((1e9, 2e9), 3.2e4), 3: ((1e7, 2e7), 40.0)}
"""Per dimension: the two kn of the E-kn line (N/m; per m of thickness in 2-D) and the bond strength of the probes
and the first iterate (N; per m in 2-D): the paper's values in 2-D, the issue's benchmark cube's in 3-D."""
RECORDED_3D = {
    "quick": {"kn_N_m": 34435007.608525895, "bond_N": 425.8861963409488, "seed": 1, "friction_deg": 20.0,
              "E_Pa": 3263690577.9918604, "strength_Pa": 33249363.26429967,
              "source": "cubestudy reproduce at 7b6f053 (the code of the cube as at 0317ae4): calibrated again from "
                        "the record of 7097b6a (kn 37274653.82661614 N/m, bond 469.6749010991293 N, which gave "
                        "3.539 GPa and 36.39 MPa there), converged in 2 iterates"},
}
"""The 3-D cube calibrated to the lab (``LAB``, friction 20 deg) earlier, by specimen: kn (N/m per contact), bond
strength (N), the seed it was found on, the E (Pa) and strength (Pa) it gave, and the command. ``cubestudy reproduce``
runs it and checks it against the lab, and calibrates again from it where it misses (the model changed since)."""
SIZES = {2: ("quick", "paper"), 3: ("quick", "default")}
"""The specimens each dimension calibrates on (``compare.runs.SIZES``; ``dem.spheres.params.SIZES``)."""


@dataclass(frozen=True)
class Model:
    """The DEM a calibration runs: the 2-D disks (``dim`` 2, ``size`` quick or paper) or the 3-D cube (``dim`` 3,
    ``size`` quick or default), with more fields of its configuration in ``overrides`` (SI units)."""

    dim: int = 2
    size: str = "quick"
    overrides: tuple = ()

    def __post_init__(self):
        if self.dim not in SIZES:
            raise ValueError(f"dim = {self.dim} is not allowed: 2 or 3 [unit: no unit]")
        if self.size not in SIZES[self.dim]:
            raise ValueError(f"size = {self.size!r} is not allowed with dim = {self.dim}: one of "
                             f"{', '.join(SIZES[self.dim])} [unit: no unit]")

    def config(self, kn: float, bond: float, seed: int, friction_deg: float) -> DemConfig | CubeConfig:
        """One run: kn (ks and the walls in proportion, ``sweeps.stiffness``) and the bond strength in tension and
        in shear (N; per m of thickness in 2-D), the packing ``seed``, the friction angle (deg)."""
        fields = dict(seed=seed, **stiffness(kn), friction_deg=friction_deg, bond_normal_N=bond, bond_shear_N=bond,
                      **dict(self.overrides))
        return base_config(self.size, **fields) if self.dim == 2 else CubeConfig(size=self.size, **fields)

    @property
    def task(self) -> Callable[[str], dict]:
        """The run of ``compare.runs`` that measures one configuration."""
        return run_dem if self.dim == 2 else run_cube


def calibrate(E_target: float, strength_target: float, friction_deg: float, seeds: list[int], model: Model | str,
              out: Path, backend: Backend, tolerance: float = 0.02, max_iterations: int = 8,
              progress: Callable[[str], None] = print, kn_probe: tuple[float, float] | None = None,
              bond_start: float | None = None, start: tuple[float, float] | None = None) -> dict:
    """Find kn (N/m) and bond strength (N); write calibration.json and a convergence plot.

    Parameters
    ----------
    E_target : float
        Target Young's modulus, Etan50 (Pa).
    strength_target : float
        Target peak stress (Pa).
    friction_deg : float
        Inter-particle friction angle, held fixed (deg).
    seeds : list of int
        Packing seeds; the measures are their means.
    model : Model or str
        The DEM calibrated; a string is the 2-D specimen (``quick`` or ``paper``, ``compare.runs.SIZES``).
    out : Path
        The output folder (the cache in ``out/cache``).
    backend : Backend
        Where the runs execute.
    tolerance : float
        Relative tolerance on E and on the strength (1).
    max_iterations : int
        Fixed-point iterations at most.
    progress : callable
        Receives one-line progress messages.
    kn_probe : (float, float), optional
        The two kn of the E-kn line (N/m; per m of thickness in 2-D); default ``START``.
    bond_start : float, optional
        Bond strength of the probes and the first iterate (N; per m of thickness in 2-D); default ``START``.
    start : (float, float), optional
        A warm start: kn (N/m) and bond strength (N; per m of thickness in 2-D) of the first iterate, from an
        earlier calibration; no probes are run and ``E_kn_line`` is None.

    Returns
    -------
    dict
        The content of ``calibration.json``: ``found`` (``kn_N_m``, ``ks_N_m``, ``bond_N``), ``achieved`` (Pa, mean
        and sd over the seeds), ``E_kn_line`` (None from a warm start), ``warm_start``, ``history``, ``converged``, the run counts, ``dim`` and the
        specimen.
    """
    model = Model(size=model) if isinstance(model, str) else model
    kn_probe = START[model.dim][0] if kn_probe is None else kn_probe
    bond_start = START[model.dim][1] if bond_start is None else bond_start
    out = Path(out)
    cache = ResultCache(out / "cache")
    runs = {"requested": 0, "computed": 0}

    def measure(kn: float, bond: float) -> list[dict]:
        configs = [model.config(kn, bond, s, friction_deg) for s in seeds]
        results, computed = execute(configs, cache, backend, progress, task=model.task)
        runs["requested"] += len(configs)
        runs["computed"] += computed
        return results

    if start is None:
        # (1) E is linear in kn: two probes give the line, the target gives kn
        probes = [measure(kn, bond_start) for kn in kn_probe]
        E_probe = [float(np.mean([r["E_Pa"] for r in p])) for p in probes]
        slope = (E_probe[1] - E_probe[0]) / (kn_probe[1] - kn_probe[0])
        intercept = E_probe[0] - slope * kn_probe[0]
        kn, bond = (E_target - intercept) / slope, bond_start
        line = {"slope": slope, "intercept_Pa": intercept, "probes_kn_N_m": list(kn_probe), "E_Pa": E_probe}
        progress(f"calibrate: E = {slope:.4f} kn + {intercept / 1e9:.4f} GPa -> kn = {kn:.4g} N/m for E = "
                 f"{E_target:.4g} Pa")
    else:
        (kn, bond), line = start, None
        progress(f"calibrate: warm start at kn {kn:.4g} N/m, bond {bond:.4g} N")
    # (2) fixed point on both: strength is nearly proportional to the bond strength and E to kn (E at 50 %
    # of the peak also moves a little with the bond strength, so kn is corrected along the way)
    history = []
    for _ in range(max_iterations):
        results = measure(kn, bond)
        E = float(np.mean([r["E_Pa"] for r in results]))
        strength = float(np.mean([r["peak_stress_Pa"] for r in results]))
        history.append({"kn_N_m": kn, "bond_N": bond, "strength_Pa": strength, "E_Pa": E})
        progress(f"calibrate: kn {kn:.4g} N/m, bond {bond:.4g} N -> E {E / 1e9:.4f} GPa, strength "
                 f"{strength / 1e6:.3f} MPa (targets {E_target / 1e9:.4f}, {strength_target / 1e6:.3f})")
        if abs(strength - strength_target) <= tolerance * strength_target and abs(E - E_target) <= tolerance * E_target:
            break
        kn *= E_target / E
        bond *= strength_target / strength
    last = history[-1]
    converged = (abs(last["strength_Pa"] - strength_target) <= tolerance * strength_target
                 and abs(last["E_Pa"] - E_target) <= tolerance * E_target)
    E_final = np.array([r["E_Pa"] for r in results])  # the runs of the last iterate
    s_final = np.array([r["peak_stress_Pa"] for r in results])
    scatter = lambda a: float(a.std(ddof=1)) if len(a) > 1 else 0.0
    report = {
        "targets": {"E_Pa": E_target, "strength_Pa": strength_target, "friction_deg": friction_deg},
        "found": {"kn_N_m": last["kn_N_m"], "ks_N_m": last["kn_N_m"] * KS_OVER_KN, "bond_N": last["bond_N"]},
        "achieved": {"E_Pa": float(E_final.mean()), "E_sd_Pa": scatter(E_final),
                     "strength_Pa": float(s_final.mean()), "strength_sd_Pa": scatter(s_final)},
        "E_kn_line": line,
        "warm_start": None if start is None else {"kn_N_m": start[0], "bond_N": start[1]},
        "history": history,
        "converged": converged,
        "tolerance": tolerance,
        "model_runs": runs["requested"],
        "model_runs_computed_now": runs["computed"],
        "seeds": seeds,
        "dim": model.dim,
        "specimen": model.size,
        "overrides": dict(model.overrides),
        "paper": PAPER["calibration"],
        "found_over_paper": {"kn": last["kn_N_m"] / PAPER["calibration"]["kn_N_m"],
                             "bond": last["bond_N"] / PAPER["calibration"]["bond_N"]} if model.dim == 2 else None,
        "units": {"kn_N_m": "N/m per m of thickness" if model.dim == 2 else "N/m per contact",
                  "bond_N": "N per m of thickness" if model.dim == 2 else "N per contact bond"},
    }
    if model.dim == 3:
        report["paper_note"] = ("the paper's kn and bond are of 2-D disks per metre of thickness: no 3-D value to "
                                "compare with")
    write_json(out / "calibration.json", report)
    _convergence_plot(out / "calibration.png", history, strength_target, model.dim)
    return report


def calibrated_config(report: dict) -> DemConfig | CubeConfig:
    """The DEM of a calibration's result: its model and specimen, its first seed, the found kn (ks, walls in
    proportion) and bond strength, the friction it held fixed.

    Parameters
    ----------
    report : dict
        The content of ``calibration.json`` (``calibrate``).

    Returns
    -------
    DemConfig or CubeConfig
        The calibrated run (2-D: kn in N/m per m of thickness, bond in N per m; 3-D: per contact).
    """
    model = Model(dim=report.get("dim", 2), size=report["specimen"],
                  overrides=tuple(sorted(report.get("overrides", {}).items())))
    found = report["found"]
    return model.config(found["kn_N_m"], found["bond_N"], report["seeds"][0], report["targets"]["friction_deg"])


def _convergence_plot(path: Path, history: list[dict], target: float, dim: int) -> None:
    fig, (a, b) = plt.subplots(1, 2, figsize=(9.5, 3.8), constrained_layout=True)
    it = np.arange(1, len(history) + 1)
    a.plot(it, [h["strength_Pa"] / 1e6 for h in history], "o-", color="black", label="mean strength over seeds")
    a.axhline(target / 1e6, color="tab:red", linestyle="--", label="target")
    a.set_xlabel("iteration")
    a.set_ylabel("peak stress (MPa)")
    a.legend(fontsize=8)
    if dim == 2:
        b.plot(it, [h["bond_N"] / 1e3 for h in history], "s-", color="tab:blue")
        b.set_ylabel("bond strength (kN per m of thickness)")
    else:
        b.plot(it, [h["bond_N"] for h in history], "s-", color="tab:blue")
        b.set_ylabel("contact-bond strength (N)")
    b.set_xlabel("iteration")
    for axis in (a, b):
        axis.xaxis.set_major_locator(MaxNLocator(integer=True))  # iterations are whole numbers
    fig.suptitle(f"Calibration of the {dim}-D DEM: strength and bond strength per iteration", fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
