"""The diagnosis checked on real records whose answer it is not told, and applied to the paper's own lab test.

- ``emod_check``: E-modulus runs carry crosshead and extensometers. The
  extensometers of the held-out runs are hidden; the machine compliance
  (and seating) is fitted on the training runs (whose extensometers give
  the specimen's own strain), and each held-out run's specimen modulus is
  recovered from its crosshead curve alone and compared with the lab's own
  extensometer modulus (its XML). Run for a given split and leave-one-out;
  and once with every extensometer hidden, where the compliance cannot be
  told from the specimens' moduli.
- ``strength_ratio_check``: the cube / cylinder strength ratio of mixes
  tested as both, explained by platen friction (end restraint, slenderness)
  on the FEM specimens of their geometry: mu fitted on some mixes and the
  ratio predicted for the others (leave one mix out).
- ``diagnose_paper``: the paper's 5 cm cube, E = 3.269 GPa from crosshead
  displacement without an extensometer: what a diagnosis can and cannot say
  about the specimen's modulus and the DEM stiffness kn calibrated to it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from atomicfiles import atomic_path, write_json

from . import effects as fx
from .basemodels import ElasticBase
from .diagnose import (
    EXCLUDED_FLAGS,
    Case,
    analyse,
    complete,
    diagnose,
    public,
    read_lab,
    record_keys,
)
from .features import Curve
from .lab_processing import lab_files, process


def _emod_files(paths: list[Path]) -> list[Path]:
    return [p for p in lab_files(paths) if p.name.startswith("emod-") or p.suffix.lower() == ".xml"]


def _errors(result: dict, keys: list[str]) -> dict:
    rows = {k: result["specimens"][k] for k in keys if result["specimens"][k].get("E_specimen_vs_lab_xml_pct")
            is not None}
    err = np.array([r["E_specimen_vs_lab_xml_pct"] for r in rows.values()])
    return {
        "per_record": {k: {"E_specimen_Pa": r["E_specimen_Pa"], "standard_error_Pa": r["E_specimen_standard_error_Pa"],
                           "E_lab_xml_Pa": r["E_lab_xml_Pa"], "error_pct": r["E_specimen_vs_lab_xml_pct"],
                           "E_crosshead_Pa": r["E_crosshead_Pa"]} for k, r in rows.items()},
        "mean_error_pct": float(err.mean()) if len(err) else None,
        "rms_error_pct": float(np.sqrt(np.mean(err**2))) if len(err) else None,
        "max_abs_error_pct": float(np.abs(err).max()) if len(err) else None,
    }


def _params(result: dict) -> dict | None:
    best = result["candidates"][0] if result["verdict"]["diagnosed"] else None
    return {"effect": best["effect"], "params": best["params"]} if best else None


def emod_check(paths: list[Path], out: Path, train: list[str] | None = None,
               progress: Callable[[str], None] = print) -> dict:
    """E_specimen from the crosshead curve (extensometers hidden) against the lab XML (see the module docstring).

    ``train``: patterns of the training runs (default: the first run of each
    mix folder, by name). Writes ``emod_check.json`` and the diagnosis of the
    split into ``out/split``.
    """
    start = time.perf_counter()
    out = Path(out)
    files = _emod_files(paths)
    records, _ = read_lab(files)
    runs = [r for r in records if r.kind == "emod"]
    keys = record_keys([r.source for r in runs])
    if train is None:  # the first usable run of each folder (mix)
        usable = [r for r, res in zip(runs, process(runs)) if not set(res.flags) & set(EXCLUDED_FLAGS)]
        first = {}
        for r in sorted(usable, key=lambda r: keys[r.source]):
            first.setdefault(r.source.parent, keys[r.source])
        train = sorted(first.values())
    progress(f"emod check: {len(runs)} runs, training on {', '.join(train)}")
    split = diagnose(files, train=train, out=out / "split", progress=progress)
    held = split["records"]["held_out"]
    loo = {}
    usable = split["records"]["train"] + held
    for k in usable:
        progress(f"emod check, leave one out: {k}")
        r = diagnose(files, train=[x for x in usable if x != k], progress=lambda _: None, uncertainty=False)
        loo[k] = {"fit": _params(r), **_errors(r, [k])["per_record"].get(k, {})}
    errs = np.array([v["error_pct"] for v in loo.values() if "error_pct" in v])
    hidden = diagnose(files, train=None, progress=lambda _: None, extensometers=False)
    result = {
        "split": {"train": split["records"]["train"], "held_out": held, "fit": _params(split),
                  "verdict": split["verdict"]["text"], **_errors(split, held),
                  "held_out_shrink_pct": split["candidates"][0]["held_out_shrink_pct"] if split["candidates"] else None},
        "leave_one_out": {"per_record": loo, "mean_error_pct": float(errs.mean()) if len(errs) else None,
                          "rms_error_pct": float(np.sqrt(np.mean(errs**2))) if len(errs) else None,
                          "max_abs_error_pct": float(np.abs(errs).max()) if len(errs) else None},
        "all_extensometers_hidden": {"verdict": hidden["verdict"]["text"], "messages": hidden["messages"]},
        "skipped_records": split["skipped_records"],
        "method": "crosshead curve of each held-out run (extensometers hidden) corrected for the machine compliance "
                  "and seating fitted on the training runs; E_specimen = EN 12390-13 secant of the corrected curve; "
                  "compared with the lab XML's extensometer modulus",
        "run_time_s": time.perf_counter() - start,
    }
    result = public(result)
    write_json(out / "emod_check.json", result)
    return result


def strength_ratio_check(paths: list[Path], out: Path, progress: Callable[[str], None] = print) -> dict:
    """Platen friction fitted to the cube and cylinder strengths of all mixes but one, the held-out mix's ratio
    predicted; for every mix in turn. Uses the 28-day strength tests of each mix folder. Writes
    ``strength_ratio_check.json`` and the diagnosis of all mixes together into ``out/all``."""
    start = time.perf_counter()
    out = Path(out)
    files = [p for p in lab_files(paths) if p.suffix.lower() == ".dat" and "-28d-" in p.name]
    mixes = sorted({p.parent.name for p in files})
    options = {"effects": ["friction"], "features_used": ["peak_stress_Pa"]}
    together = diagnose(files, out=out / "all", progress=progress, **options)
    per_mix = {}
    for m in mixes:
        progress(f"strength ratio check: {m} held out")
        r = diagnose(files, train=[f"{x}/*" for x in mixes if x != m], progress=lambda _: None, uncertainty=False,
                     **options)
        per_mix[m] = {"fit_on": [x for x in mixes if x != m], "fit": _params(r),
                      **_ratios(r, m)}
    result = public({
        "mixes": mixes, "all_mixes": {"fit": _params(together), "verdict": together["verdict"]["text"],
                                      **_ratios(together, None)},
        "leave_one_mix_out": per_mix,
        "method": "FEM cube (H/D = 1) and cylinder (H/D of the record) with Coulomb platens; strength = platen "
                  "stress at which the volume-mean failure index reaches 1 (compare.effects); the material strength "
                  "of each mix fitted on its records, mu shared",
        "local_onset_ratio": _onset_ratio(together),
        "run_time_s": time.perf_counter() - start,
    })
    write_json(out / "strength_ratio_check.json", result)
    return result


def _ratios(result: dict, mix: str | None) -> dict:
    """Measured cube / cylinder strength ratio of each mix, and the FEM's at the fitted mu."""
    spec = result["specimens"]
    mu = result["candidates"][0]["params"]["platen_mu"]["value"] if result["candidates"] else 0.0
    out = {}
    for m in sorted({k.split("/")[0] for k in spec}):
        if mix is not None and m != mix:
            continue
        cube = [s["strength_Pa"] for k, s in spec.items() if k.startswith(m + "/") and "cube" in k and s["strength_Pa"]]
        cyl = [s["strength_Pa"] for k, s in spec.items() if k.startswith(m + "/") and "cylinder" in k
               and s["strength_Pa"]]
        if cube and cyl:
            out[m] = {"measured_ratio": float(np.mean(cube) / np.mean(cyl)), "n_cubes": len(cube),
                      "n_cylinders": len(cyl)}
    aspect = _cylinder_aspect(result)
    predicted = _model_ratio(mu, aspect, "capacity_ratio")
    for row in out.values():
        row["predicted_ratio"] = predicted
        row["error_pct"] = 100 * (predicted / row["measured_ratio"] - 1)
    return {"platen_mu": mu, "cylinder_aspect": aspect, "ratios": out}


def _cylinder_aspect(result: dict) -> float:
    """Mean slenderness H / D of the cylinders' FEM specimens."""
    return float(np.mean([s["model_spec"]["aspect"] for s in result["specimens"].values()
                          if (s.get("model_spec") or {}).get("kind") == "cylinder"]))


def _model_ratio(mu: float, aspect: float, measure: str) -> float:
    cond = "coulomb" if mu > 0 else "both-frictionless"
    cube = fx.fem_response(fx.FemSpec("prism", 1.0, 0.2, cond, mu))
    cyl = fx.fem_response(fx.FemSpec("cylinder", aspect, 0.2, cond, mu))
    return getattr(cube, measure) / getattr(cyl, measure)


def _onset_ratio(result: dict) -> dict:
    aspect = _cylinder_aspect(result)
    return {f"mu_{m:g}": _model_ratio(m, aspect, "onset_ratio") for m in (0.0, 0.1, 0.2, 0.3, 0.5)}


PAPER_CUBE = {"side_m": 0.05, "E_crosshead_Pa": 3.269e9, "strength_Pa": 33e6, "calibrated_kn_N_m": 9e8,
              "source": "Yu, Tung & Weng (2008), sections 3 and 5 (crosshead E, no extensometer; calibrated kn)"}
TYPICAL_E_PA = 30e9
"""A typical modulus of a normal concrete or mortar (Pa), to show the compliance it would take."""


def diagnose_paper(out: Path, compliance_reference_m_N: float | None = None,
                   progress: Callable[[str], None] = print) -> dict:
    """The paper's lab test diagnosed: one crosshead record of a 5 cm cube (E, strength) against the FEM of
    the cube with its own modulus and strength. Writes the diagnosis into ``out`` and ``paper.json`` /
    ``paper-modulus.png``: the specimen modulus and the calibrated kn as functions of the machine compliance,
    at ``compliance_reference_m_N`` (e.g. the BAM press's, from ``emod_check``) where given."""
    start = time.perf_counter()
    out = Path(out)
    p = PAPER_CUBE
    side, E, strength = p["side_m"], p["E_crosshead_Pa"], p["strength_Pa"]
    area, height = side**2, side
    stress = np.linspace(0.0, strength, 200)
    meta = {"height_m": height, "area_m2": area}
    lab = Curve(stress / E, stress, failed=True, post_peak=False, label="paper lab cube", meta=meta)
    spec = fx.FemSpec("prism", 1.0, 0.2)
    base = ElasticBase(spec, None, None, stress, True, meta, label="linear-elastic FEM cube 5 cm")
    case = Case("paper-cube-5cm", lab, base, ("E_tan50_Pa", "peak_stress_Pa"), "paper", free_E=True,
                free_ucs=True, E_guess=E, ucs_guess=strength)
    result = analyse([case], None, ["seating", "compliance", "friction"], progress)
    sim = {"kind": "fem-specimens", "description": "linear-elastic FEM of the 5 cm cube, frictionless platens, "
           "nu = 0.2, its modulus and strength fitted (the paper gives E and the strength only)"}
    diagnosis = complete(result, [case], sim, [], out, start)
    fixed = fx.fem_response(fx.FemSpec("prism", 1.0, 0.2, "fixed")).E_ratio
    k_app = E * area / height

    def specimen_E(C: float, ratio: float) -> float:
        return height / (area * (1 / k_app - C)) / ratio

    C_typical = 1 / k_app - height / (area * TYPICAL_E_PA)
    conclusion = {
        "crosshead_stiffness_N_m": k_app,
        "E_specimen_lower_bound_Pa": specimen_E(0.0, fixed),
        "E_specimen_lower_bound_note": "no machine compliance and fully restrained platens (FEM E_app / E = "
                                       f"{fixed:.4f} for the cube, nu = 0.2); any compliance raises it",
        "E_specimen_upper_bound_Pa": None,
        "upper_bound_note": "none from this record: E_specimen -> infinity as C -> 1 / k = "
                            f"{1 / k_app:.4g} m/N",
        "compliance_for_typical_E_m_N": C_typical,
        "typical_E_Pa": TYPICAL_E_PA,
        "kn_scaling": "the DEM's E is linear in kn (Fig. 12, compare.sweeps): kn for the specimen = calibrated kn "
                      "x E_specimen / 3.269 GPa",
    }
    if compliance_reference_m_N is not None:
        C = compliance_reference_m_N
        conclusion["at_reference_compliance"] = {
            "compliance_m_N": C, "note": "the compliance fitted on the BAM press's E-modulus runs: another "
                                         "machine, an assumption, not a measurement of the paper's",
            "E_specimen_frictionless_Pa": specimen_E(C, 1.0), "E_specimen_fixed_platens_Pa": specimen_E(C, fixed),
            "kn_N_m_frictionless": p["calibrated_kn_N_m"] * specimen_E(C, 1.0) / E,
            "kn_N_m_fixed_platens": p["calibrated_kn_N_m"] * specimen_E(C, fixed) / E,
        }
    _paper_plot(out / "paper-modulus.png", specimen_E, k_app, fixed, compliance_reference_m_N, p)
    result = public({"paper": p, "diagnosis": {"verdict": diagnosis["verdict"], "messages": diagnosis["messages"],
                                               "candidates": diagnosis["candidates"]},
                     "conclusion": conclusion, "files": {"plot": "paper-modulus.png",
                                                         "diagnosis": "diagnosis.html"}})
    write_json(out / "paper.json", result)
    return result


def _paper_plot(path: Path, specimen_E, k_app: float, fixed: float, C_ref: float | None, p: dict) -> None:
    C = np.linspace(0.0, 0.9 / k_app, 200)
    fig, ax = plt.subplots(figsize=(7, 4.4), constrained_layout=True)
    for ratio, label in ((1.0, "frictionless platens"), (fixed, "fixed platens")):
        ax.plot(C * 1e9, [specimen_E(c, ratio) / 1e9 for c in C], label=f"E specimen, {label}")
    if C_ref is not None:
        ax.axvline(C_ref * 1e9, color="black", ls="--", lw=1, label=f"BAM press C = {C_ref * 1e9:.3g} mm/MN")
    ax.axhline(p["E_crosshead_Pa"] / 1e9, color="0.5", ls=":", label="paper's crosshead E = 3.269 GPa")
    ax.set_yscale("log")
    ax.set_xlabel("machine compliance C (mm/MN = 1e-9 m/N)")
    ax.set_ylabel("specimen modulus (GPa)")
    right = ax.secondary_yaxis("right", functions=(lambda e: e * p["calibrated_kn_N_m"] / 1e9 / 3.269,
                                                   lambda k: k * 3.269 / (p["calibrated_kn_N_m"] / 1e9)))
    right.set_ylabel("kn for that modulus (GN/m per m)")
    ax.set_title("5 cm cube, one crosshead record: specimen modulus against the unknown compliance", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
