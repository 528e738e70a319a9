"""Files of a diagnosis: ``diagnosis.json``, ``diagnosis.html`` (self-contained, images by relative path) and its
PNGs: ``diagnosis-curves.png`` (lab, model before, model with the diagnosed effect), ``diagnosis-features.png``
(misfit per feature and per phase, before and after) and ``diagnosis-scores.png`` (every candidate's score)."""

from __future__ import annotations

import html
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from atomicfiles import atomic_path, write_json, write_text

from compare.gap.diagnose import Candidate, predict, public
from compare.gap.features import PHASES, phase_shares

MAX_PANELS = 12


def write_outputs(result: dict, cases: list, out: Path) -> dict:
    """Write the JSON, the PNGs and the HTML page into ``out``; returns the file names."""
    out.mkdir(parents=True, exist_ok=True)
    files = {"json": "diagnosis.json", "html": "diagnosis.html", "curves": "diagnosis-curves.png",
             "features": "diagnosis-features.png", "scores": "diagnosis-scores.png"}
    plot_curves(result, cases, out / files["curves"])
    plot_features(result, out / files["features"])
    plot_scores(result, out / files["scores"])
    data = public(result)
    data["files"] = files
    write_json(out / files["json"], data)
    write_text(out / files["html"], page(data, files))
    return files


def _model_curves(result: dict, case):
    fits, best, cross = result["_fits"], result["_best"], result["_cross"]
    n0 = fits["none"].nuisance.get(case.key)
    if n0 is None:
        n0 = next((c["nuisance_before"][case.key] for k, c in cross.items()
                   if k != "_folds" and case.key in c.get("nuisance_before", {})), None)
    before = predict(case, Candidate(()), {}, n0.get("E_Pa"), n0.get("ucs_Pa")) if n0 is not None else None
    after = None
    if best is not None:
        nb = best.nuisance.get(case.key) or cross.get(best.candidate.name, {}).get("nuisance", {}).get(case.key)
        if nb is not None:
            after = predict(case, best.candidate, best.values, nb.get("E_Pa"), nb.get("ucs_Pa"))
    return before, after


def plot_curves(result: dict, cases: list, path: Path) -> None:
    shown = cases[:MAX_PANELS]
    cols = min(4, len(shown))
    rows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False, constrained_layout=True)
    best = result["_best"]
    for ax, case in zip(axes.ravel(), shown):
        before, after = _model_curves(result, case)
        for curve, style, label in ((case.lab, {"color": "black", "lw": 1.2}, "lab (crosshead)"),
                                    (before, {"color": "0.5", "lw": 1.0, "ls": "--"}, "model"),
                                    (after, {"color": "tab:red", "lw": 1.0}, f"model + {best and best.candidate.name}")):
            if curve is not None:
                ax.plot((curve.strain - curve.strain[0]) * 1e3, curve.stress_Pa / 1e6, label=label, **style)
        held = "" if case.key in result["records"]["train"] else " (held out)"
        ax.set_title(f"{case.key}{held}", fontsize=8)
        ax.set_xlabel("strain (mm/m)", fontsize=8)
        ax.set_ylabel("stress (MPa)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    for ax in axes.ravel()[len(shown):]:
        ax.set_visible(False)
    if len(cases) > MAX_PANELS:
        fig.suptitle(f"first {MAX_PANELS} of {len(cases)} records", fontsize=9)
    _save(fig, path)


def plot_features(result: dict, path: Path) -> None:
    before = result["where"]["per_feature_misfit"]
    best = result["candidates"][0] if result["candidates"] and result["verdict"]["diagnosed"] else None
    after = best["per_feature_after"] if best else {}
    names = sorted(before, key=lambda n: -before[n])
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.4), constrained_layout=True,
                                      gridspec_kw={"width_ratios": [3, 1.2]})
    x = np.arange(len(names))
    left.bar(x - 0.2, [before[n] for n in names], 0.4, color="0.6", label="model alone")
    if best:
        left.bar(x + 0.2, [after.get(n, 0.0) for n in names], 0.4, color="tab:red", label=f"+ {best['effect']}")
    left.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    left.set_yscale("symlog", linthresh=1.0)
    left.set_ylabel("misfit: sum of squared residuals (resolutions^2)")
    left.set_title("misfit per feature (training records)", fontsize=10)
    left.legend(fontsize=8)
    shares_before = result["where"]["phase_shares"]
    shares_after = phase_shares({n: math.sqrt(v) for n, v in after.items()}) if best else None
    bottoms = np.zeros(2 if best else 1)
    colours = plt.get_cmap("tab10")
    for i, phase in enumerate(PHASES):
        values = [shares_before[phase]] + ([shares_after[phase]] if best else [])
        right.bar(range(len(values)), values, bottom=bottoms, color=colours(i), label=phase)
        bottoms += values
    right.set_xticks(range(len(bottoms)), ["model alone"] + ([f"+ {best['effect']}"] if best else []), fontsize=8)
    right.set_ylabel("share of the misfit (1)")
    right.set_title("share per phase of the curve", fontsize=10)
    right.legend(fontsize=7)
    _save(fig, path)


def plot_scores(result: dict, path: Path) -> None:
    cands = result["candidates"]
    fig, ax = plt.subplots(figsize=(7, 0.45 * max(len(cands), 2) + 1.2), constrained_layout=True)
    y = np.arange(len(cands))
    ax.barh(y, [c["score"] for c in cands], color=["tab:red" if c["score"] >= result["criterion"]["threshold"]
                                                     else "0.6" for c in cands])
    ax.axvline(result["criterion"]["threshold"], color="black", ls="--", lw=1, label="threshold")
    ax.set_yticks(y, [c["effect"] for c in cands], fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("symlog", linthresh=10.0)
    ax.set_xlabel("score = BIC(model) - BIC(model + effect)")
    ax.legend(fontsize=8)
    _save(fig, path)


def _save(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)


def _fmt(v, unit: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:.4g}{' ' + unit if unit else ''}"
    return html.escape(str(v))


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def page(data: dict, files: dict) -> str:
    """The self-contained HTML page of a diagnosis."""
    v = data["verdict"]
    cands = [[html.escape(c["effect"]),
              "<br>".join(f"{html.escape(k)} = {_fmt(p['value'], p['unit'])}"
                          + (f" &plusmn; {_fmt(p['standard_error'])}" if p["standard_error"] is not None else "")
                          + ("" if p["identifiable"] else " (not identifiable)") for k, p in c["params"].items()),
              _fmt(c["misfit_before"]), _fmt(c["misfit_after"]), _fmt(c["shrink_pct"], "%"),
              _fmt(c["held_out_shrink_pct"], "%"),
              (f"{_fmt(chk['rms_error_pct'], '%')} RMS, {_fmt(chk['mean_error_pct'], '%')} mean "
               f"({chk['n']}, {html.escape(' / '.join(chk['references']))})"
               if (chk := c.get("held_out_E_specimen_check")) else "-"),
              _fmt(c["score"]),
              html.escape(", ".join(c["moved_outside_signature"]) or "none")] for c in data["candidates"]]
    notes = sorted({c["held_out_note"] for c in data["candidates"] if c.get("held_out_note")})
    held_notes = "".join(f"<p><b>Held-out shrink:</b> {html.escape(n)}.</p>" for n in notes)
    where = data["where"]
    feats = [[html.escape(n), _fmt(m), html.escape(data["features"][n]["phase"]),
              _fmt(data["features"][n]["scale"])] for n, m in sorted(where["per_feature_misfit"].items(),
                                                                        key=lambda x: -x[1])]
    phases = [[html.escape(p), _fmt(100 * s, "%")] for p, s in where["phase_shares"].items()]
    spec_rows = [[html.escape(k), _fmt(s.get("E_crosshead_Pa"), "Pa"), _fmt(s.get("E_specimen_Pa"), "Pa"),
                  _fmt(s.get("E_specimen_standard_error_Pa"), "Pa"), _fmt(s.get("E_lab_xml_Pa"), "Pa"),
                  _fmt(s.get("E_specimen_vs_lab_xml_pct"), "%"), _fmt(s.get("strength_Pa"), "Pa"),
                  _fmt(s.get("strength_uniaxial_Pa"), "Pa"), _fmt(s.get("in_training_set"))]
                 for k, s in data["specimens"].items()]
    messages = "".join(f"<li>{html.escape(m)}</li>" for m in data["messages"]) or "<li>none</li>"
    skipped = "".join(f"<li>{html.escape(s['record'])}: {html.escape(s['reason'])}</li>"
                      for s in data["skipped_records"]) or "<li>none</li>"
    crit = data["criterion"]
    run = data["candidates"][0].get("dem_run") if data["candidates"] else None
    run = run if run and run.get("misfit_after") is not None else None
    dem_run = (f"<p><b>DEM run at the fit:</b> {html.escape(data['candidates'][0]['effect'])} re-simulated at "
               + ", ".join(f"{html.escape(p)} = {_fmt(x)}" for vals in run["at"].values() for p, x in vals.items())
               + f": misfit after {_fmt(run['misfit_after'])} (the table's interpolation: "
               f"{_fmt(data['candidates'][0]['misfit_after'])}), score {_fmt(run['score'])}.</p>") if run else ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Sim-to-real diagnosis</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:1em auto;padding:0 1em}}
table{{border-collapse:collapse;margin:0.5em 0 1em}}td,th{{border:1px solid #ccc;padding:3px 6px;font-size:13px;
vertical-align:top}}th{{background:#eee}}img{{max-width:100%}}.verdict{{font-size:1.1em;padding:0.5em;
background:#f4f4f4;border-left:4px solid {'#c33' if v['diagnosed'] else '#888'}}}</style></head><body>
<h1>Sim-to-real diagnosis</h1>
<p>Simulation: {html.escape(data['sim']['description'])}. Records: {len(data['records']['train'])} fitted,
{len(data['records']['held_out'])} held out{(' (' + html.escape(data['records']['held_out_method']) + ')')
                                            if data['records']['held_out_method'] else ''}.</p>
<p class="verdict">{html.escape(v['text'])}</p>
<h2>Messages</h2><ul>{messages}</ul>
<h2>1. Where: the misfit per feature and phase (model alone)</h2>
<p>Total misfit {_fmt(where['misfit'])} (sum of squared residuals in units of each feature's declared
resolution, see diagnosis.json: features).</p>
{_table(['feature', 'misfit', 'phase', 'resolution (1)'], feats)}
{_table(['phase', 'share of the misfit'], phases)}
<img src="{files['features']}" alt="misfit per feature and phase">
<h2>2. Which effect: candidates ranked</h2>
<p>Score = BIC(model alone) - BIC(model + effect), BIC = chi2 / c + k ln n, n = {crit['n_residuals']},
over-dispersion c = {_fmt(crit['overdispersion_c'])}; diagnosed from {_fmt(crit['threshold'])}.</p>
{_table(['effect', 'fitted parameters', 'misfit before', 'misfit after', 'shrink', 'held-out shrink',
         'held-out E specimen vs extensometer / XML', 'score',
         'features moved outside its signature (not credited)'], cands)}
{held_notes}
{dem_run}
<img src="{files['scores']}" alt="scores">
<h2>3. How far it shrinks: curves before and after</h2>
<img src="{files['curves']}" alt="curves before and after">
<h2>Specimens: corrected quantities</h2>
{_table(['record', 'E crosshead', 'E specimen', 'standard error', 'E lab XML', 'E specimen vs XML',
         'strength', 'strength without end restraint', 'fitted'], spec_rows)}
<h2>Skipped records</h2><ul>{skipped}</ul>
</body></html>
"""
