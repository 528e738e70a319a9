"""The detail sections of the main report, one per study: the FEM conditions, the DEM test, the curves on common
axes, the measured lab records, the dimension and hot-spot comparisons, the sweeps and the calibration, the
limit loads, the damage study and the diagnosis. Each reads the files its study wrote and, where they are
missing, names the command that makes them."""

from __future__ import annotations

from pathlib import Path

from compare.paper import format_value
from dem.version import MODEL_VERSION
from fem.params import PAPER_CONDITIONS
from reports.html import command, escape, figure, figure_rows, missing, note, read_json, read_toml, si, table
from reports.interactive import fem_scenes

FEM_CONDITIONS = ("fixed", "top-frictionless", "both-frictionless")
FEM_FIELDS = {
    "sigma_zz": "axial stress sigma_zz (Pa)",
    "von_mises": "von Mises stress (Pa)",
    "failure_index": "Mohr-Coulomb / Rankine failure index (1)",
}
SWEEP_FIGURES = {
    "sweep-kn": ("E_vs_kn.png", "Fig. 12: E (Etan50) against kn, with the truss estimates"),
    "sweep-friction": ("peak_vs_friction.png", "Fig. 13: peak stress against the friction angle"),
    "sweep-bond": ("peak_vs_bond.png", "Fig. 14: peak stress against the bond strength"),
    "sweep-surface": ("peak_surface.png", "Fig. 15: peak stress over friction angle and bond strength"),
}


def fem_section(folder: Path) -> str:
    """The elastic cube under the three platen conditions: reactions, apparent moduli and every field's slices side by
    side.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML, or a note of the command that makes the results.
    """
    summaries = {bc: read_json(folder / "fem" / bc / "summary.json") for bc in FEM_CONDITIONS}
    if not any(summaries.values()):
        return missing("The FEM platen study (fem/)", command("cubestudy", "fem", "--out", folder / "fem"))
    first = next(s for s in summaries.values() if s)
    parts = [(f"<p>The linear-elastic cube of side {100 * first['side_m']:g} cm (E = {first['E_Pa'] / 1e9:g} GPa, "
              f"nu = {first['nu']:g}: {escape(first.get('nu_note', ''))}), top platen moved down by strain x L = "
              f"{first['strain']:g} x L, under the paper's three platen conditions (section 4.1, Figs. 5-7). Each "
              "picture shows slices from the outer face to the centre on one colour scale per picture. Fields for "
              "ParaView: <code>fem/&lt;condition&gt;/field.vtu</code>.</p>")]
    rows = []
    for bc, s in summaries.items():
        if s is None:
            rows.append([escape(bc), "not run", "", "", ""])
            continue
        rows.append([escape(bc), si(s.get("reaction_force_N"), "kN", 1e3),
                     si(s.get("apparent_modulus_Pa"), "GPa", 1e9),
                     si(s.get("points", {}).get("center", {}).get("sigma_zz_Pa"), "MPa", 1e6),
                     f"{s.get('elements', '-')}"])
    parts.append(table(["condition", "top platen reaction", "apparent modulus", "sigma_zz at the centre",
                         "elements"], rows, {1, 2, 3, 4}))
    parts.append(fem_scenes(folder, FEM_CONDITIONS))
    for key, label in FEM_FIELDS.items():
        parts.append(f"<h3>{escape(label)}</h3><div class='row'>" + "".join(
            figure(folder, f"fem/{bc}/slices-{key}.png", f"{bc}: {label}") for bc in FEM_CONDITIONS) + "</div>")
    return "".join(parts)


def dem_section(folder: Path) -> str:
    """The DEM test: its measures, the crack profile and the force chains.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML, or a note of the command that makes the results.
    """
    s = read_json(folder / "dem" / "summary.json")
    if s is None:
        return missing("The DEM test (dem/)", command("cubestudy", "dem", "--out", folder / "dem"))
    config = read_toml(folder / "dem" / "config.toml")
    regions = s.get("crack_regions", {})
    rows = [
        ["particles", f"{s.get('n_particles')}"],
        ["bonds at the start", f"{s.get('n_bonds', '-')}"],
        ["E (Etan50)", si(s.get("E_Pa"), "GPa", 1e9)],
        ["peak stress", si(s.get("peak_stress_Pa"), "MPa", 1e6)],
        ["strain at peak", si(s.get("strain_at_peak"), "(1)", 1, 3)],
        ["cracks (tensile / shear)",
         f"{s['cracks'].get('tensile', '-')} / {s['cracks'].get('shear', '-')}" if "cracks" in s else "-"],
        *[[f"crack relative density: {r}", f"{v['relative_density']:.2f}"] for r, v in regions.items()
          if isinstance(v, dict) and "relative_density" in v],
        ["time step", si(s.get("dt_s"), "s")],
        ["wall time", si(s.get("wall_time_s"), "s", 1, 3)],
    ]
    platen = config.get("platen", "?")
    return (f"<p>The 2-D bonded-particle specimen crushed between {escape(platen)} platens at constant speed "
            f"{config.get('platen_speed_m_s', float('nan')):g} m/s (section 4.2). "
            "Crack segments red (tensile) and blue (shear) where the bond broke; force chains black (compression) "
            "and red (tension), width proportional to the force. Particles for ParaView: "
            "<code>dem/particles.vtu</code>, contacts: <code>dem/contacts.vtu</code>, curve: "
            "<code>dem/curve.csv</code>.</p>"
            + table(["measure", "value"], rows, {1})
            + "<div class='row'>"
            + figure(folder, "dem/cracks.png", "Crack profile at the end of the test (paper Fig. 10b)")
            + figure(folder, "dem/force_chains.png", "Contact force chains at the peak (paper Fig. 11)")
            + figure(folder, "dem/force_chains-end.png", "Contact force chains at the end of the test")
            + "</div>")


def curves_section(folder: Path) -> str:
    """Lab, FEM and DEM on the same measures and on common axes (compare/reconciliation.json), with measured lab curves
    where drawn.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML, or a note of the command that makes the results.
    """
    rec = read_json(folder / "compare" / "reconciliation.json")
    if rec is None:
        return missing("The reconciliation (compare/reconciliation.json)", command("cubestudy", "reproduce", "--out",
                                                                                     folder))
    t = rec["table"]
    measures = {"E_Pa": ("Young's modulus: lab and DEM Etan50, FEM apparent", 1e9, "GPa"),
                "strength_Pa": ("strength: lab and DEM peak, FEM onset of failure", 1e6, "MPa"),
                "strain_at_peak": ("strain at peak (FEM: at the onset)", 1, "(1)"),
                "post_peak_slope_Pa": ("post-peak secant slope", 1e9, "GPa")}
    heads = {"lab": "lab", "fem": "FEM", "dem": "DEM 2-D, as published", "dem_calibrated": "DEM 2-D, calibrated",
             "dem3d": "DEM 3-D, benchmark parameters", "dem3d_calibrated": "DEM 3-D, calibrated"}
    sides = [side for side in heads if side in t.get("E_Pa", {})]
    rows = []
    for key, (name, k, unit) in measures.items():
        rows.append([escape(name)] + [si(t.get(key, {}).get(side), unit, k) for side in sides])
    notes = "".join(f"<li>{escape(v)}</li>" for v in rec.get("notes", {}).values())
    figures = figure_rows([figure(folder, "compare/curves.png", "Stress-strain: lab (paper record), FEM and the "
                                  "DEM runs")], 2)
    lab_png, dem_curve = folder / "compare" / "curves-lab.png", folder / "dem" / "curve.csv"
    if lab_png.exists() and dem_curve.exists() and lab_png.stat().st_mtime < dem_curve.stat().st_mtime:
        figures += note("compare/curves-lab.png is older than the DEM curve: not shown; redraw it with "
                         + command("cubestudy", "report", "--out", folder, "--lab", "LAB_FILES"))
    elif lab_png.exists():
        figures += "<div class='row'>" + figure(folder, "compare/curves-lab.png", "Measured lab curves (cubestudy "
                                                 "report --lab) beside FEM and DEM: absolute and normalised by each "
                                                 "peak") + "</div>"
    return ("<p>The same measures for the lab (the paper's record), the FEM (fixed platens) and the DEM: the "
            "paper's 2-D specimen and parameters as published, and, where they ran, the 2-D DEM calibrated to the "
            "lab's E and strength and the 3-D bonded-sphere cube with the issue's benchmark parameters and calibrated to "
            "the lab. Table: "
            "<code>compare/reconciliation.json</code>.</p>"
            + table(["measure", *(heads[side] for side in sides)], rows, set(range(1, len(sides) + 1)))
            + "<p>Failure pattern:</p><ul>" + "".join(
                f"<li><b>{side.upper()}</b>: {escape(t.get('failure_pattern', {}).get(side, '-'))}</li>"
                for side in ("lab", "fem", "dem")) + "</ul>"
            + f"<ul class='meta'>{notes}</ul>{figures}")


def lab_section(folder: Path) -> str | None:
    """The measured lab records of the folder (lab/lab_summary.json): means per mix and their curves; None where none
    were processed.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str or None
        The section's HTML.
    """
    s = read_json(folder / "lab" / "lab_summary.json")
    if s is None:
        return None
    rows, ratios = [], []
    for mix, groups in sorted(s["mixes"].items()):
        if "cube_over_cylinder_strength_28d" in groups:
            ratios.append(f"{mix} {groups['cube_over_cylinder_strength_28d']:.3f}")
        for group, g in sorted(groups.items()):
            if not isinstance(g, dict):
                continue
            rows.append([escape(mix), escape(group), f"{g.get('n_used', '-')} of {g.get('n', '-')}",
                         si(g.get("mean_strength_Pa"), "MPa", 1e6), si(g.get("mean_E_tan50_crosshead_Pa"), "GPa", 1e9),
                         si(g.get("mean_E_secant_en12390_13_extensometer_Pa"), "GPa", 1e9),
                         si(g.get("mean_E_lab_xml_Pa"), "GPa", 1e9), si(g.get("mean_toe_m"), "mm", 1e-3, 3)])
    bad = "".join(f"<li>{escape(b['error'])}</li>" for b in s.get("bad_files", []))
    plots = "".join(figure(folder, f"lab/{p}", f"All curves of {Path(p).stem.removeprefix('curves_')}")
                    for p in s.get("files", {}).get("plots", []))
    return ("<p>Measured records processed as EN 12390 / ISRM practice (<code>lab/specimens.csv</code>, one row "
            "per specimen; flagged specimens are left out of the means).</p>"
            + table(["mix", "test", "specimens used", "strength", "Etan50 crosshead",
                      "EN 12390-13 E extensometers", "E lab XML", "toe"], rows, {2, 3, 4, 5, 6, 7})
            + (f"<p>Cube / cylinder strength at 28 days: {escape(', '.join(ratios))}.</p>" if ratios else "")
            + (f"<p>Files that could not be read:</p><ul>{bad}</ul>" if bad else "")
            + f"<div class='row'>{plots}</div>")


def dimension_section(folder: Path) -> str:
    """The 2-D plane FEM beside the DEM's stresses before the first crack, and the FEM hot spots beside the DEM's first
    cracks.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML, or a note of the command that makes the results.
    """
    d = read_json(folder / "compare" / "dimension.json")
    h = read_json(folder / "compare" / "hotspots.json")
    if d is None and h is None:
        return missing("The dimension and hot-spot comparisons", command("cubestudy", "reproduce", "--out", folder))
    text = []
    if d is not None and "misfit_rms" in d:
        m = d["misfit_rms"]
        text.append(f"Shape misfit of the DEM's cell-averaged sigma_yy before the first crack against the 2-D FEM: "
                    f"plane stress {m['plane_stress']:.3f}, plane strain {m['plane_strain']:.3f}, against the DEM's "
                    f"own cell scatter {d['dem_cell_scatter_cv']:.3f} (all 1).")
    if h is not None:
        share = h.get("early_cracks_in_hot_spots")
        text.append("The DEM broke no bond before its peak, so there are no early cracks to set beside the FEM's "
                    "hot spots." if share is None else
                    f"{100 * share:.0f} % of the DEM's pre-peak cracks lie in the FEM's hottest 10 % of failure "
                    f"index.")
    return ("<p>The paper's 'dimension simplification': a 2-D specimen stands for a 3-D cube. "
            + " ".join(escape(t) for t in text) + "</p><div class='row'>"
            + figure(folder, "compare/dimension.png", "DEM cell stresses beside 2-D plane stress / plane strain FEM")
            + figure(folder, "compare/hotspots.png", "FEM failure-index hot spots beside the DEM's first cracks")
            + "</div>")


def _specimen(specimen) -> str:
    if isinstance(specimen, dict):
        return f"{100 * specimen['width_m']:g} cm specimen, about {specimen.get('n_particles_mean', 0):.0f} disks"
    return f"{specimen} specimen"


def sweeps_section(folder: Path) -> str:
    """The paper's parametric studies (Figs. 12-15) and the calibration, each where it was run.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML, or a note of the command that makes the results.
    """
    fits = {name: read_json(folder / name / "fit.json") for name in SWEEP_FIGURES}
    calibration = read_json(folder / "calibrate" / "calibration.json")
    if not any(fits.values()) and calibration is None:
        return missing("The parametric studies and the calibration",
                        command("cubestudy", "reproduce", "--out", folder) + " (without --skip-sweeps)")
    parts = [("<p>The paper's parametric studies as cached dask sweeps, error bars over seeds. Tables: "
              "<code>sweep-*/sweep.csv</code>, fits: <code>sweep-*/fit.json</code>.</p>")]
    figures, notes = [], []
    for name, (png, caption) in SWEEP_FIGURES.items():
        fit = fits[name]
        if fit is None:
            figures.append(f"<figure>{missing(caption, command('cubestudy', 'sweep', name.removeprefix('sweep-'), '--out', folder / name))}</figure>")
            continue
        figures.append(figure(folder, f"{name}/{png}", f"{caption} ({_specimen(fit.get('specimen'))}, "
                                                        f"{fit.get('runs', '?')} runs)"))
        if fit.get("model_version") != MODEL_VERSION:
            notes.append(f"{name} was computed by another version of the DEM code ({fit.get('model_version')}, "
                         f"this is {MODEL_VERSION}): rerun it to refresh")
        if name == "sweep-surface" and "verdict" in fit:
            notes.append(f"Fig. 15 dent: {fit['verdict']}")
    parts.append(figure_rows(figures, 2) + "".join(note(n) for n in notes))
    if calibration is None:
        parts.append("<h3>Calibration</h3>" + missing("The calibration (calibrate/calibration.json)",
                                                       command("cubestudy", "calibrate", "--out",
                                                                folder / "calibrate")))
        return "".join(parts)
    found, target = calibration["found"], calibration.get("targets", {})
    achieved = calibration.get("achieved", {})
    state = "converged" if calibration.get("converged") else "did NOT converge"
    parts.append(
        f"<h3>Calibration</h3><p>On the {escape(_specimen(calibration.get('specimen')))} at friction "
        f"{target.get('friction_deg', float('nan')):g} deg, kn = {found['kn_N_m']:.4g} N/m and bond strength = "
        f"{found['bond_N']:.4g} N per m of thickness give E = {si(achieved.get('E_Pa'), 'GPa', 1e9)} "
        f"(sd {si(achieved.get('E_sd_Pa'), 'GPa', 1e9)}) and strength {si(achieved.get('strength_Pa'), 'MPa', 1e6)} "
        f"(sd {si(achieved.get('strength_sd_Pa'), 'MPa', 1e6)}) against the targets "
        f"{si(target.get('E_Pa'), 'GPa', 1e9)} and {si(target.get('strength_Pa'), 'MPa', 1e6)}; the iteration "
        f"{state} ({calibration.get('model_runs', '?')} runs). The paper found kn = "
        f"{format_value(calibration.get('paper', {}).get('kn_N_m'), 'N/m')} and bond "
        f"{format_value(calibration.get('paper', {}).get('bond_N'), 'N')}.</p>"
        + figure_rows([figure(folder, "calibrate/calibration.png", "Calibration iterations")], 2))
    return "".join(parts)


def damage_section(folder: Path) -> str:
    """The FEM past the peak: the damage variants and whether the platen layers flatten.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML, or a note of the command that makes the results.
    """
    d = read_json(folder / "compare" / "damage.json")
    if d is None:
        return missing("The brittle-damage study (compare/damage.json)",
                        command("cubestudy", "reproduce", "--out", folder))
    rows = [[escape(name), f"{v['cells']}^3", escape(v["onset_class"]), si(v["onset_stress_Pa"], "MPa", 1e6),
             si(v["peak_stress_Pa"], "MPa", 1e6), f"{v['end_fraction_of_peak']:.0%} ({escape(v['stop_reason'])})",
             f"{v['flattening']['platen_layers_share_end']:.0%} (uniform {v['flattening']['uniform_share']:.0%})",
             "yes" if v["flattening"]["platen_layers_flatten"] else "no", escape(v["nonconverged_steps"] or "none"),
             escape(v.get("snap_back_steps") or "none")]
            for name, v in d["variants"].items()]
    figures = [figure(folder, "compare/damage-curves.png", "Past the peak: the damage variants beside the elastic "
                                                             "FEM and the DEM")]
    for name in d["variants"]:
        for when in ("peak", "end"):
            figures.append(figure(folder, f"fem-damage/{name}/slices-damage-{when}.png",
                                   f"{name}: damage at the {when}"))
    return (f"<p>{escape(d['paragraph'])}</p>"
            + table(["variant", "mesh", "damage starts in", "onset (nominal)", "peak (nominal)", "end",
                      "platen layers' share of the shortening at the end", "flattened", "steps not converged",
                      "snap-back steps (untraced jumps)"],
                     rows, {3, 4, 5, 6})
            + "<p class='meta'>" + "; ".join(f"<b>{escape(n)}</b>: {escape(v['description'])}" for n, v in
                                            d["variants"].items())
            + ". ParaView time series: <code>fem-damage/&lt;variant&gt;/damage.pvd</code>; curves: "
              "<code>fem-damage/&lt;variant&gt;/curve.csv</code>.</p>"
            + figure_rows(figures[:1], 2) + figure_rows(figures[1:], 2))


def plastic_section(folder: Path) -> str:
    """The FEM limit loads of a perfectly plastic concrete under the three conditions.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML, or a note of the command that makes the results.
    """
    runs = {bc: read_json(folder / "fem-plastic" / bc / "summary.json") for bc in PAPER_CONDITIONS}
    if not any(runs.values()):
        return missing("The limit loads of a perfectly plastic concrete (fem-plastic/)",
                        command("cubestudy", "fem", "--material", "plastic", "--bc", "all", "--cells", "12",
                                 "--out", folder / "fem-plastic"))
    rows, figures = [], []
    for bc, s in runs.items():
        if s is None:
            rows.append([escape(bc), "not run", "", "", "", ""])
            continue
        m = s["material"]
        largest = s["largest_stress_Pa"] / m["compressive_strength_Pa"]
        limit = (f"{s['limit_over_f_c']:.4f}" if s["reached_plateau"]
                 else f"no plateau ({escape(s['stop_reason'])}); largest {largest:.4f}")
        rows.append([escape(bc), f"{s['cells']}^3", limit, si(s["largest_stress_Pa"], "MPa", 1e6),
                     f"{100 * s['end']['strain']:.1f} %", f"{s['steps']} ({s['iterations']} Newton iterations)"])
        figures += [figure(folder, f"fem-plastic/{bc}/curve.png", f"{bc}: stress against strain to the limit"),
                    figure(folder, f"fem-plastic/{bc}/slices-plastic_strain.png",
                            f"{bc}: equivalent plastic strain at the limit")]
    m = next(s for s in runs.values() if s)["material"]
    return ("<p>The opposite extreme to the damage model: a Drucker-Prager concrete that never softens "
            f"(f_c = {m['compressive_strength_Pa'] / 1e6:g} MPa, phi = {m['friction_angle_deg']:g} deg, psi = "
            f"{m['dilation_angle_deg']:g} deg; <code>fem/plasticity.py</code>) under the paper's three platen "
            "conditions, loaded to the plateau of the platen force. Between frictionless platens the limit is f_c "
            "exactly (a uniform uniaxial stress); every held platen face raises it through the confined cone under "
            "it. The plateau's strain is a bound of the small-strain perfectly plastic material, not a strain a "
            "concrete reaches.</p>"
            + table(["platen condition", "mesh", "limit / f_c", "largest nominal stress", "strain at the end",
                      "load steps"], rows, {2, 3, 4})
            + "<p class='meta'>Fields for ParaView: <code>fem-plastic/&lt;condition&gt;/plastic.vtu</code>; curves: "
              "<code>fem-plastic/&lt;condition&gt;/curve.csv</code>.</p>"
            + figure_rows(figures, 2))


def _paper_diagnosis(folder: Path) -> str:
    p = read_json(folder / "diagnosis" / "paper" / "paper.json")
    if p is None:
        return missing("The paper's diagnosis (diagnosis/paper/paper.json)",
                        command("cubestudy", "diagnose", "--paper", "--out", folder / "diagnosis" / "paper"))
    c = p["conclusion"]
    text = (f"The paper's E = {p['paper']['E_crosshead_Pa'] / 1e9:g} GPa was measured from the crosshead of a "
            f"{100 * p['paper']['side_m']:g} cm cube without an extensometer. From that one record the specimen's "
            f"modulus and the machine's compliance cannot be told apart: E_specimen is at least "
            f"{c['E_specimen_lower_bound_Pa'] / 1e9:.3f} GPa ({c['E_specimen_lower_bound_note']}); "
            f"{c['upper_bound_note']}. A {c['typical_E_Pa'] / 1e9:g} GPa specimen would need a compliance of "
            f"{c['compliance_for_typical_E_m_N']:.3g} m/N. So the calibrated kn "
            f"({format_value(p['paper']['calibrated_kn_N_m'], 'N/m')}) is a lower bound that includes the machine.")
    ref = c.get("at_reference_compliance")
    if ref:
        text += (f" If the paper's machine were as compliant as the press fitted on the E-modulus runs "
                 f"(C = {ref['compliance_m_N']:.3g} m/N; {ref['note']}), E_specimen = "
                 f"{ref['E_specimen_frictionless_Pa'] / 1e9:.2f} GPa (frictionless) to "
                 f"{ref['E_specimen_fixed_platens_Pa'] / 1e9:.2f} GPa (fixed platens) and kn = "
                 f"{ref['kn_N_m_frictionless']:.3g} to {ref['kn_N_m_fixed_platens']:.3g} N/m.")
    return (f"<h3>The paper's lab test</h3><p>{escape(text)}</p>"
            + figure_rows([figure(folder, "diagnosis/paper/paper-modulus.png", "Specimen modulus and kn against the "
                                                                          "unknown machine compliance")], 2)
            + "<p><a href='diagnosis/paper/diagnosis.html'>The diagnosis of the paper's record</a></p>")


def _lab_checks(folder: Path) -> str:
    emod = read_json(folder / "diagnosis" / "emod" / "emod_check.json")
    ratio = read_json(folder / "diagnosis" / "ratio" / "strength_ratio_check.json")
    if emod is None and ratio is None:
        return ("<h3>Checked on real records</h3>"
                + missing("The real-data checks", command("cubestudy", "reproduce", "--out", folder, "--lab",
                                                            "../shared/data/bam-7188")))
    parts = ["<h3>Checked on real records whose answer it was not told</h3>"]
    if emod is not None:
        split, loo = emod["split"], emod["leave_one_out"]
        rows = [[escape(k), si(v.get("E_specimen_Pa"), "GPa", 1e9), si(v.get("E_lab_xml_Pa"), "GPa", 1e9),
                 f"{v['error_pct']:+.1f} %" if v.get("error_pct") is not None else "-"]
                for k, v in split.get("per_record", {}).items()]
        parts.append(
            f"<p>E-modulus runs, extensometers hidden on the held-out runs: {escape(split['verdict'])}. Fitted on "
            f"{escape(', '.join(split['train']))}; held out {escape(', '.join(split['held_out']))}: RMS error of the "
            f"recovered specimen modulus against the lab's extensometer modulus "
            f"{split.get('rms_error_pct', float('nan')):.1f} % (largest {split.get('max_abs_error_pct', float('nan')):.1f}"
            f" %); leave one out: RMS {loo['rms_error_pct']:.1f} %, largest {loo['max_abs_error_pct']:.1f} %. With "
            f"every extensometer hidden: {escape(emod['all_extensometers_hidden']['verdict'])}.</p>"
            + table(["held-out run", "E specimen (crosshead, corrected)", "E lab (extensometers, XML)", "error"],
                     rows, {1, 2, 3})
            + "<p><a href='diagnosis/emod/split/diagnosis.html'>The diagnosis of the split</a></p>")
    if ratio is not None:
        rows = [[escape(m), f"{v['fit']['params']['platen_mu']['value']:.3f}" if v.get("fit") else "-",
                 *(f"{r['measured_ratio']:.3f}", f"{r['predicted_ratio']:.3f}", f"{r['error_pct']:+.1f} %")]
                for m, v in ratio["leave_one_mix_out"].items() for r in [v["ratios"][m]]]
        parts.append(
            f"<p>Cube / cylinder strength of the same mixes, explained by platen friction on the FEM specimens "
            f"of their geometry: {escape(ratio['all_mixes']['verdict'])}. Each mix held out in turn:</p>"
            + table(["held-out mix", "mu fitted on the others", "measured ratio", "predicted", "error"], rows,
                     {1, 2, 3, 4})
            + f"<p class='meta'>{escape(ratio['method'])}</p>"
            + "<p><a href='diagnosis/ratio/all/diagnosis.html'>The diagnosis of all mixes</a></p>"
            + _plastic_ratio(folder, ratio.get("plastic_limit_loads")))
    return "".join(parts)


def _plastic_ratio(folder: Path, plastic: dict | None) -> str:
    """mu fitted again on the limit loads of a perfectly plastic concrete (compare.studies.plastic_ratio)."""
    if not plastic:
        return ""
    rows = [[escape(m), f"{v['platen_mu']:.3f}" if v["platen_mu"] is not None else "-", f"{v['measured_ratio']:.3f}",
             f"{v['predicted_ratio']:.3f}" if v["predicted_ratio"] is not None else "-",
             f"{v['error_pct']:+.1f} %" if v["error_pct"] is not None else "-"]
            for m, v in plastic["leave_one_mix_out"].items()]
    return (f"<p>mu fitted again, on real limit loads (compare.studies.plastic_ratio). {escape(plastic['summary'])}</p>"
            + (table(["held-out mix", "mu fitted on the others", "measured ratio", "predicted", "error"], rows,
                      {1, 2, 3, 4}) if rows else "<p>One mix only: no mix to hold out.</p>")
            + "".join(f"<p class='meta'>{escape(m)} held out: {escape(v['note'])}</p>"
                      for m, v in plastic["leave_one_mix_out"].items() if v.get("note"))
            + figure_rows([figure(folder, "diagnosis/ratio/plastic-ratio.png", "Plastic cube / cylinder ratio against "
                                                                          "platen friction")], 2)
            + f"<p class='meta'>{escape(plastic['method'])}</p>")


def diagnosis_section(folder: Path) -> str:
    """The sim-to-real diagnosis: the paper's record, the real-data checks and the twins, where run.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML (notes of the commands for the parts not run).
    """
    twins = read_json(folder / "diagnosis" / "twins" / "twins.json")
    twin_text = ""
    if twins is not None:
        twin_text = ("<h3>Synthetic twins</h3><p>" + "; ".join(
            f"{escape(k)}: named right {v['named_right_pct']:.0f} % of {v['n']}"
            + ("" if v["recovered_pct"] is None else f", parameter within 10 % {v['recovered_pct']:.0f} %")
            + ("" if v.get("resolvable_pct") is None else
               f" (resolvable to 10 % by the DEM itself in {v['resolvable_pct']:.0f} %)")
            for k, v in twins["per_kind"].items()) + ". <a href='diagnosis/twins/twins.html'>Confusion matrix</a></p>")
    return ("<p>Where the simulation and the lab disagree, which unmodelled effect causes it and how much of the "
            "gap it explains (compare/diagnose.py; <code>cubestudy diagnose</code>).</p>"
            + _paper_diagnosis(folder) + _lab_checks(folder) + twin_text)
