"""The paper's brittle-damage re-run, and why its platen layers flatten (paper section 4.1).

The damage model of ``fem.damage`` in three variants on the fixed-platen cube (the paper's numbers, a brittle
concrete, the same with a pressure-dependent shear onset) beside the elastic FEM and the DEM; the flattening is
measured by ``fem.damage_study``'s rule. Writes ``damage.json`` and ``damage-curves.png`` (docs/damage.md).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np

from atomicfiles import atomic_path, write_json
from fem.damage import DamageConfig
from fem.damage_study import run_damage_study
from fem.params import FemConfig
from plotting import pyplot

plt = pyplot()

BRITTLE = {"fracture_energy_J_per_m2": 100.0, "shear_retention_Pa": 0.03 * 10.5e6, "max_iter": 300}
"""Concrete-like fracture energy, small retention; up to 300 secant iterations per step (the confined variant needs
about 200 at its peak, measured on 12^3), so that its steps converge instead of stopping the run."""
VARIANTS = {
    "paper": ({}, 20, "the paper's four numbers (as read in fem.damage)"),
    "brittle": (BRITTLE, 12, "brittle: G_f = 100 J/m^2, shear onset independent of pressure"),
    "brittle-confined": ({**BRITTLE, "friction_angle_deg": 30.0}, 12,
                         "brittle, shear onset with a 30 deg friction angle (confinement strengthens)"),
}
"""Variant: (DamageConfig overrides, cells per edge, description). The brittle variants run on 12^3, where the
crack band of 100 J/m^2 still softens without snap-back and a run takes seconds."""


def run_variants(out: Path, progress: Callable[[str], None] = print, render: bool = True,
                 cells: dict[str, int] | None = None) -> dict[str, dict]:
    """Run every variant into ``out/<variant>/`` (fixed platens); returns their summaries.

    Parameters
    ----------
    out : Path
        The output folder (``fem-damage`` in ``reproduce``).
    progress : callable
        Receives one-line progress messages.
    render : bool
        Draw the slice pictures.
    cells : dict of str to int or None
        Elements per edge by variant, over the defaults of ``VARIANTS``.

    Returns
    -------
    dict of str to dict
        Variant to its ``fem.damage_study.run_damage_study`` summary (N, Pa, m; strains 1).
    """
    summaries = {}
    for name, (overrides, default_cells, what) in VARIANTS.items():
        n = (cells or {}).get(name, default_cells)
        progress(f"[fem damage] {name} ({what}) at {n}^3 ...")
        s = run_damage_study(FemConfig(bc="fixed", cells=n), DamageConfig(**overrides), Path(out) / name,
                             progress=lambda _: None, render=render)
        progress(f"    peak {s['peak']['nominal_stress_Pa'] / 1e6:.1f} MPa, end at {s['end']['fraction_of_peak']:.0%} "
                 f"of the peak, platen layers' share of the shortening {s['flattening']['platen_layers_share_end']:.0%}"
                 f" (uniform {s['flattening']['uniform_share']:.0%}); {s['steps']} steps, not converged: "
                 f"{s['nonconverged_steps'] or 'none'}; {s['solver_wall_s']:.1f} s")
        summaries[name] = s
    return summaries


def _curve(folder: Path) -> dict[str, np.ndarray]:
    with open(Path(folder) / "curve.csv") as fh:
        names = fh.readline().strip().split(",")
    data = np.genfromtxt(Path(folder) / "curve.csv", delimiter=",", skip_header=1, dtype=None, encoding="utf-8",
                         names=names)
    return {n: np.atleast_1d(data[n]) for n in ("strain", "stress_Pa", "converged")}


def _spread(zones: dict) -> str:
    return (f"mean damage {zones['mean_damage_platen_layers']:.2f} in the two platen layers against "
            f"{zones['mean_damage_middle_layers']:.2f} in the middle layers")


def _where(zones: dict) -> str:
    platen, middle = zones["mean_damage_platen_layers"], zones["mean_damage_middle_layers"]
    if middle > 2 * platen:
        return "a damaged mid-height band between nearly intact layers at the platens"
    if platen > 2 * middle:
        return "damage concentrated in the layers next to the platens"
    return "damage spread over the height"


def _jumps(s: dict) -> list[int]:
    return sorted(set(s.get("snap_back_steps", [])) | set(s.get("nonconverged_steps", [])))


def _path_note(name: str, s: dict) -> str:
    """How the end state was reached: traced, or through steps that were not (snap-back, not converged)."""
    snap, bad = s.get("snap_back_steps", []), s.get("nonconverged_steps", [])
    if not snap and not bad:
        return ""
    parts = ([f"a snap-back at step(s) {snap} that displacement control cannot trace"] if snap else []) + \
            ([f"step(s) {bad} not converged"] if bad else [])
    return (f" ({name} passes through {' and '.join(parts)}: its end state is reached by an untraced jump, so "
            f"the path, not the end state, is uncertain)")


def paragraph(summaries: dict[str, dict]) -> str:
    """The report's paragraph, assembled from the measures: where damage starts, how it spreads, whether the
    platen layers flatten in each variant, and what the contrast of the variants says about why.

    Parameters
    ----------
    summaries : dict of str to dict
        Variant to its damage-study summary; ``paper`` is required.

    Returns
    -------
    str
        The paragraph (stresses in MPa, shares in %).
    """
    paper = summaries["paper"]
    onset = paper["onset"]
    cut = [name for name, s in summaries.items() if s["end"]["stop_reason"] == "not_converged"]
    if cut:
        return (f"Not determined: the run(s) {', '.join(cut)} stopped at a step that did not converge (see "
                f"not_converged_attempt in their summary.json), so where their damage ends is not known.")
    flat = {name: s["flattening"]["platen_layers_flatten"] for name, s in summaries.items()}
    share = {name: s["flattening"]["platen_layers_share_end"] for name, s in summaries.items()}
    text = [
        f"With the paper's numbers damage starts in the {onset['first_point_element_class']} elements at "
        f"{onset['nominal_stress_Pa'] / 1e6:.1f} MPa nominal"
        + (", as the paper found at its eight corners (the laterally held contact faces make those edges stress "
           "singularities)." if onset["first_point_element_class"] == "corner" else
           ", not at the corners the paper names."),
        f"At the peak ({paper['peak']['nominal_stress_Pa'] / 1e6:.1f} MPa) it has spread with "
        f"{_spread(paper['peak']['zones'])}; at the end ({paper['end']['fraction_of_peak']:.0%} of the peak, "
        f"{paper['end']['stop_reason']}) with {_spread(paper['end']['zones'])}: {_where(paper['end']['zones'])}"
        f"{_path_note('this run', paper)}."]
    uniform = paper["flattening"]["uniform_share"]
    if flat["paper"]:
        text.append(f"The platen layers flatten: they take {share['paper']:.0%} of the shortening at the end "
                    f"(uniform {uniform:.0%}), as the paper reports.")
    else:
        text.append(f"The workbench does not reproduce the paper's flattening with these numbers: the platen layers "
                    f"take {share['paper']:.0%} of the shortening at the end (uniform {uniform:.0%}).")
    if "brittle" in summaries and "brittle-confined" in summaries:
        b, c = summaries["brittle"], summaries["brittle-confined"]
        text.append(
            f"With a brittle, concrete-like fracture energy and a pressure-insensitive shear onset the platen layers "
            f"{'flatten' if flat['brittle'] else 'do not flatten'} ({share['brittle']:.0%} of the shortening at the "
            f"end, {_where(b['end']['zones'])}, peak {b['peak']['nominal_stress_Pa'] / 1e6:.1f} MPa"
            f"{_path_note('it', b)}); with a shear onset that grows with confinement (30 deg friction angle) they "
            f"{'still flatten' if flat['brittle-confined'] else 'do not'} ({share['brittle-confined']:.0%}, "
            f"{_where(c['end']['zones'])}, peak {c['peak']['nominal_stress_Pa'] / 1e6:.1f} MPa"
            f"{_path_note('it', c)}).")
        if flat["brittle"] and not flat["brittle-confined"]:
            text.append(
                "The contrast points to the cause: near the fully held contact faces the platen restraint "
                "concentrates shear in the first layers, and a shear strength that ignores the confinement there "
                "lets damage run along them; where confinement strengthens the material, the zones under the "
                "platens stay intact, as the lab's cones do. So the paper's flattening would be a property of its "
                "model (brittle, confinement-insensitive) with held contact faces, not of concrete"
                + ("; the brittle end states are reached through untraced jumps, so this rests on where they end, "
                   "not on the path." if _jumps(b) or _jumps(c) else "."))
    return " ".join(text)


def verdict(summaries: dict[str, dict]) -> str:
    """One line per variant: flattened or not, by the measured share of the shortening.

    Parameters
    ----------
    summaries : dict of str to dict
        Variant to its damage-study summary.

    Returns
    -------
    str
        The lines joined by '; '.
    """
    return "; ".join(
        f"{name}: {'flattened' if s['flattening']['platen_layers_flatten'] else 'not flattened'} (platen layers "
        f"{s['flattening']['platen_layers_share_end']:.0%} of the shortening, uniform {s['flattening']['uniform_share']:.0%})"
        for name, s in summaries.items())


def compare_damage(damage_folder: Path, fem_fixed: Path | None, dem_folder: Path | None, out: Path) -> dict:
    """damage.json (variants' measures and the paragraph) and damage-curves.png beside the elastic FEM and DEM.

    Parameters
    ----------
    damage_folder : Path
        The folder of ``run_variants``.
    fem_fixed : Path or None
        The elastic fixed-platen FEM folder, drawn beside (None: not drawn).
    dem_folder : Path or None
        The DEM run's folder, drawn beside (None: not drawn).
    out : Path
        The output folder.

    Returns
    -------
    dict
        The content of ``damage.json``: per variant the onset and peak stress (Pa), strain at peak (1), end
        fraction of the peak (1), flattening, problem steps and solver time (s); ``paragraph`` and ``verdict``.

    Raises
    ------
    FileNotFoundError
        The ``paper`` variant has not been run.
    """
    damage_folder = Path(damage_folder)
    summaries = {name: json.loads((damage_folder / name / "summary.json").read_text())
                 for name in VARIANTS if (damage_folder / name / "summary.json").exists()}
    if "paper" not in summaries:
        raise FileNotFoundError(f"{damage_folder / 'paper' / 'summary.json'}: run the damage variants first")
    result = {
        "variants": {name: {
            "description": VARIANTS[name][2], "cells": s["cells"], "onset_class": s["onset"]["first_point_element_class"],
            "onset_stress_Pa": s["onset"]["nominal_stress_Pa"], "peak_stress_Pa": s["peak"]["nominal_stress_Pa"],
            "strain_at_peak": s["peak"]["strain"], "end_fraction_of_peak": s["end"]["fraction_of_peak"],
            "stop_reason": s["end"]["stop_reason"], "flattening": s["flattening"],
            "nonconverged_steps": s["nonconverged_steps"], "snap_back_steps": s.get("snap_back_steps", []),
            "solver_wall_s": s["solver_wall_s"]}
            for name, s in summaries.items()},
        "paragraph": paragraph(summaries),
        "verdict": verdict(summaries),
    }
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / "damage.json", result)
    _plot(Path(out) / "damage-curves.png", damage_folder, summaries, fem_fixed, dem_folder)
    return result


def _plot(path: Path, damage_folder: Path, summaries: dict, fem_fixed: Path | None, dem_folder: Path | None) -> None:
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    colours = {"paper": "tab:red", "brittle": "tab:orange", "brittle-confined": "tab:purple"}
    top = 0.0
    for name in summaries:
        c = _curve(damage_folder / name)
        ok = np.char.lower(c["converged"].astype(str)) == "true"
        label = f"FEM damage: {VARIANTS[name][2]}"
        left.plot(c["strain"] * 1e3, c["stress_Pa"] / 1e6, "-", color=colours[name], lw=1.4, label=label)
        left.plot(c["strain"][~ok] * 1e3, c["stress_Pa"][~ok] / 1e6, "x", color=colours[name], ms=7)
        k = int(np.argmax(np.where(ok, c["stress_Pa"], -np.inf)))
        right.plot(c["strain"] / c["strain"][k], c["stress_Pa"] / c["stress_Pa"][k], color=colours[name], lw=1.4,
                   label=f"FEM damage: {name}")
        top = max(top, c["strain"].max())
    if fem_fixed is not None and (Path(fem_fixed) / "summary.json").exists():
        E = json.loads((Path(fem_fixed) / "summary.json").read_text())["apparent_modulus_Pa"]
        left.plot([0, top * 1e3], [0, E * top / 1e6], "--", color="0.4", lw=1, label="FEM elastic (fixed platens)")
    if dem_folder is not None and (Path(dem_folder) / "curve.csv").exists():
        d = np.loadtxt(Path(dem_folder) / "curve.csv", delimiter=",", skiprows=1, ndmin=2)
        keep = d[:, 3] <= top
        left.plot(d[keep, 3] * 1e3, d[keep, 4] / 1e6, color="tab:blue", lw=1.2, label="DEM (2-D), same strain range")
        k = int(np.argmax(d[:, 4]))
        right.plot(d[:, 3] / d[k, 3], d[:, 4] / d[k, 4], color="tab:blue", lw=1.2, label="DEM (2-D)")
    left.set_ylim(bottom=0, top=max(s["peak"]["nominal_stress_Pa"] for s in summaries.values()) / 1e6 * 1.6)
    left.set_xlabel("nominal axial strain (mm/m)")
    left.set_ylabel("nominal axial stress = force / L^2 (MPa)")
    left.set_title("past the peak: damage variants, elastic FEM and DEM (x: step not converged)", fontsize=10)
    right.set_xlabel("strain / strain at peak (1)")
    right.set_ylabel("stress / peak stress (1)")
    right.set_title("shapes, normalised by each peak", fontsize=10)
    right.set_xlim(0, 4)
    for ax in (left, right):
        ax.grid(alpha=0.3)
    left.legend(fontsize=7)
    right.legend(fontsize=7)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
