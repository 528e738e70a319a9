"""The paper's own lab test diagnosed: one crosshead record of a 5 cm cube (E and strength, no extensometer)
against the FEM of the cube; what it can and cannot say about the specimen's modulus and the DEM stiffness kn
calibrated to it, as functions of the unknown machine compliance."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from atomicfiles import atomic_path, write_json
from compare.gap.basemodels import ElasticBase
from compare.gap.cases import Case
from compare.gap.diagnose import analyse, complete, public
from compare.gap.features import Curve
from compare.gap.fem_responses import FemSpec, fem_response
from compare.paper import paper_value
from plotting import pyplot

plt = pyplot()

PAPER_CUBE = {"side_m": paper_value("cube_side"), "E_crosshead_Pa": paper_value("lab_E"),
              "strength_Pa": paper_value("lab_strength"), "calibrated_kn_N_m": paper_value("calibrated_kn"),
              "source": "Yu, Tung & Weng (2008), sections 3 and 5 (crosshead E, no extensometer; calibrated kn); "
                        "the numbers from compare.paper"}
TYPICAL_E_PA = 30e9
"""A typical modulus of a normal concrete or mortar (Pa), to show the compliance it would take."""


def diagnose_paper(out: Path, compliance_reference_m_N: float | None = None,
                   progress: Callable[[str], None] = print) -> dict:
    """The paper's lab test diagnosed: one crosshead record of a 5 cm cube (E, strength) against the FEM of
    the cube with its own modulus and strength. Writes the diagnosis into ``out`` and ``paper.json`` /
    ``paper-modulus.png``: the specimen modulus and the calibrated kn as functions of the machine compliance,
    at ``compliance_reference_m_N`` (e.g. the BAM press's, from ``emod_check``) where given.

    Parameters
    ----------
    out : Path
        The output folder.
    compliance_reference_m_N : float or None
        A machine compliance to assume (m/N); None for none.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    dict
        The content of ``paper.json``: ``paper`` (the paper's numbers, SI), ``diagnosis`` (verdict, messages,
        candidates) and ``conclusion`` (crosshead stiffness N/m, bounds of E_specimen Pa, compliances m/N, kn N/m).
    """
    start = time.perf_counter()
    out = Path(out)
    p = PAPER_CUBE
    side, E, strength = p["side_m"], p["E_crosshead_Pa"], p["strength_Pa"]
    area, height = side**2, side
    stress = np.linspace(0.0, strength, 200)
    meta = {"height_m": height, "area_m2": area}
    lab = Curve(stress / E, stress, failed=True, post_peak=False, label="paper lab cube", meta=meta)
    spec = FemSpec("prism", 1.0, 0.2)
    base = ElasticBase(spec, None, None, stress, True, meta, label="linear-elastic FEM cube 5 cm")
    case = Case("paper-cube-5cm", lab, base, ("E_tan50_Pa", "peak_stress_Pa"), "paper", free_E=True,
                free_ucs=True, E_guess=E, ucs_guess=strength)
    result = analyse([case], None, ["seating", "compliance", "friction"], progress)
    sim = {"kind": "fem-specimens", "description": "linear-elastic FEM of the 5 cm cube, frictionless platens, "
           "nu = 0.2, its modulus and strength fitted (the paper gives E and the strength only)"}
    diagnosis = complete(result, [case], sim, [], out, start)
    fixed = fem_response(FemSpec("prism", 1.0, 0.2, "fixed")).E_ratio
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
        "kn_scaling": "the DEM's E is linear in kn (Fig. 12, compare.studies.sweeps): kn for the specimen = calibrated kn "
                      f"x E_specimen / {E / 1e9:.4g} GPa",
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
    E_GPa = p["E_crosshead_Pa"] / 1e9
    ax.axhline(E_GPa, color="0.5", ls=":", label=f"paper's crosshead E = {E_GPa:.4g} GPa")
    ax.set_yscale("log")
    ax.set_xlabel("machine compliance C (mm/MN = 1e-9 m/N)")
    ax.set_ylabel("specimen modulus (GPa)")
    right = ax.secondary_yaxis("right", functions=(lambda e: e * p["calibrated_kn_N_m"] / 1e9 / E_GPa,
                                                   lambda k: k * E_GPa / (p["calibrated_kn_N_m"] / 1e9)))
    right.set_ylabel("kn for that modulus (GN/m per m)")
    ax.set_title("5 cm cube, one crosshead record: specimen modulus against the unknown compliance", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
