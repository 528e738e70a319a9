"""The page of a sim-to-real diagnosis (``diagnosis.html``), made from the ``diagnosis.json`` beside it."""

from __future__ import annotations

import json
from pathlib import Path

from atomicfiles import write_text

from .html import escape, number, page, table


def _interval(iv: dict | None, unit: str) -> str:
    """A parameter's 90 % interval as text (a discrete one: its set of choices)."""
    if not iv:
        return ""
    if "set" in iv:
        return f" (90 %: {escape(', '.join(iv['set_labels']))})"
    return f" (90 %: {number(iv['lower'], unit)} to {number(iv['upper'], unit)})"


def diagnosis_page(data: dict) -> str:
    """The HTML page of a diagnosis from its JSON ``data`` (pictures named by ``data['files']``).

    Parameters
    ----------
    data : dict
        The content of ``diagnosis.json`` (written by ``compare.gap.diagnose.write_diagnosis``).

    Returns
    -------
    str
        The HTML document.
    """
    files = data["files"]
    v = data["verdict"]
    cands = [[escape(c["effect"]),
              "<br>".join(f"{escape(k)} = {number(p['value'], p['unit'])}"
                          + (f" &plusmn; {number(p['standard_error'])}" if p["standard_error"] is not None else "")
                          + _interval(p.get("interval_90"), p["unit"])
                          + ("" if p["identifiable"] else " (not identifiable)") for k, p in c["params"].items()),
              number(c["misfit_before"]), number(c["misfit_after"]), number(c["shrink_pct"], "%"),
              number(c["held_out_shrink_pct"], "%"),
              (f"{number(chk['rms_error_pct'], '%')} RMS, {number(chk['mean_error_pct'], '%')} mean "
               f"({chk['n']}, {escape(' / '.join(chk['references']))})"
               if (chk := c.get("held_out_E_specimen_check")) else "-"),
              number(c["score"]),
              escape(", ".join(c["moved_outside_signature"]) or "none")] for c in data["candidates"]]
    notes = sorted({c["held_out_note"] for c in data["candidates"] if c.get("held_out_note")})
    held_notes = "".join(f"<p><b>Held-out shrink:</b> {escape(n)}.</p>" for n in notes)
    where = data["where"]
    feats = [[escape(n), number(m), escape(data["features"][n]["phase"]), number(data["features"][n]["scale"])]
             for n, m in sorted(where["per_feature_misfit"].items(), key=lambda x: -x[1])]
    phases = [[escape(p), number(100 * s, "%")] for p, s in where["phase_shares"].items()]
    spec_rows = [[escape(k), number(s.get("E_crosshead_Pa"), "Pa"), number(s.get("E_specimen_Pa"), "Pa"),
                  number(s.get("E_specimen_standard_error_Pa"), "Pa"),
                  ("-" if not s.get("E_specimen_interval_90_Pa") else
                   " to ".join(number(x, "Pa") for x in s["E_specimen_interval_90_Pa"])),
                  number(s.get("E_lab_xml_Pa"), "Pa"),
                  number(s.get("E_specimen_vs_lab_xml_pct"), "%"), number(s.get("strength_Pa"), "Pa"),
                  number(s.get("strength_uniaxial_Pa"), "Pa"), number(s.get("in_training_set"))]
                 for k, s in data["specimens"].items()]
    messages = "".join(f"<li>{escape(m)}</li>" for m in data["messages"]) or "<li>none</li>"
    skipped = "".join(f"<li>{escape(s['record'])}: {escape(s['reason'])}</li>"
                      for s in data["skipped_records"]) or "<li>none</li>"
    crit = data["criterion"]
    run = data["candidates"][0].get("dem_run") if data["candidates"] else None
    run = run if run and run.get("misfit_after") is not None else None
    dem_run = (f"<p><b>DEM run at the fit:</b> {escape(data['candidates'][0]['effect'])} re-simulated at "
               + ", ".join(f"{escape(p)} = {number(x)}" for vals in run["at"].values() for p, x in vals.items())
               + f": misfit after {number(run['misfit_after'])} (the table's interpolation: "
               f"{number(data['candidates'][0]['misfit_after'])}), score {number(run['score'])}.</p>") if run else ""
    method = data["records"]["held_out_method"]
    body = f"""
<p>Simulation: {escape(data['sim']['description'])}. Records: {len(data['records']['train'])} fitted,
{len(data['records']['held_out'])} held out{(' (' + escape(method) + ')') if method else ''}.</p>
<p class="verdict{' diagnosed' if v['diagnosed'] else ''}">{escape(v['text'])}</p>
<h2>Messages</h2><ul>{messages}</ul>
<h2>1. Where: the misfit per feature and phase (model alone)</h2>
<p>Total misfit {number(where['misfit'])} (sum of squared residuals in units of each feature's declared
resolution, see diagnosis.json: features).</p>
{table(['feature', 'misfit', 'phase', 'resolution (1)'], feats)}
{table(['phase', 'share of the misfit'], phases)}
<img src="{files['features']}" alt="misfit per feature and phase">
<h2>2. Which effect: candidates ranked</h2>
<p>Score = BIC(model alone) - BIC(model + effect), BIC = chi2 / c + k ln n, n = {crit['n_residuals']},
over-dispersion c = {number(crit['overdispersion_c'])}; diagnosed from {number(crit['threshold'])}.</p>
{table(['effect', 'fitted parameters', 'misfit before', 'misfit after', 'shrink', 'held-out shrink',
        'held-out E specimen vs extensometer / XML', 'score',
        'features moved outside its signature (not credited)'], cands)}
{held_notes}
{dem_run}
<img src="{files['scores']}" alt="scores">
<h2>3. How far it shrinks: curves before and after</h2>
<img src="{files['curves']}" alt="curves before and after">
<h2>Specimens: corrected quantities</h2>
{table(['record', 'E crosshead', 'E specimen', 'standard error', '90 % interval', 'E lab XML', 'E specimen vs XML',
        'strength', 'strength without end restraint', 'fitted'], spec_rows)}
<h2>Skipped records</h2><ul>{skipped}</ul>
"""
    return page("Sim-to-real diagnosis", body)


def write_pages(folder: Path) -> list[Path]:
    """Write ``diagnosis.html`` beside every ``diagnosis.json`` in ``folder`` and below it.

    Parameters
    ----------
    folder : Path
        Where to look (recursively).

    Returns
    -------
    list of Path
        The pages written, in path order.
    """
    pages = []
    for path in sorted(Path(folder).rglob("diagnosis.json")):
        data = json.loads(path.read_text())
        pages.append(write_text(path.with_name(data["files"]["html"]), diagnosis_page(data)))
    return pages
