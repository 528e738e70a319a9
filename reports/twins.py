"""The page of the blind synthetic twins (``twins.html``), made from the ``twins.json`` beside it."""

from __future__ import annotations

import json
from pathlib import Path

from atomicfiles import write_text

from .html import escape, page


def _pct(v) -> str:
    return "-" if v is None else f"{v:.0f} %"


def _coverage_cell(cov: dict | None) -> str:
    if not cov or cov["n"] == 0:
        return "-"
    lo, hi = cov["clopper_pearson_pct"]
    return f"{cov['inside']}/{cov['n']} = {cov['coverage_pct']:.0f} % ({lo:.0f}-{hi:.0f} %)"


def _width(cov: dict | None) -> str:
    w = (cov or {}).get("median_relative_width")
    return "-" if w is None else f"{100 * w:.1f} %"


def twins_page(summary: dict) -> str:
    """The HTML page of a validation: coverage of the stated 90 % intervals with their binomial intervals, the rank
    histograms, the verdicts against the resolvability, the confusion matrix and recovery per kind.

    Parameters
    ----------
    summary : dict
        The content of ``twins.json`` (written by ``compare.gap.validate.twins.validate``).

    Returns
    -------
    str
        The HTML document.
    """
    labels = summary["labels"]
    head = "".join(f"<th>{escape(lab)}</th>" for lab in labels)
    rows = "".join(f"<tr><th>{escape(k)}</th>" + "".join(f"<td>{summary['confusion'][k][lab]}</td>"
                                                         for lab in labels) + "</tr>" for k in summary["confusion"])
    cal = ""
    for k, v in summary["per_kind"].items():
        primary = v.get("primary")
        cov = v.get("coverage", {}).get(primary) if primary else None
        others = "; ".join(f"{escape(n)} {_coverage_cell(c)}" for n, c in v.get("coverage", {}).items() if n != primary)
        sbc = v.get("sbc", {}).get(primary) if primary else None
        cal += (f"<tr><th>{escape(k)}</th><td>{v['n']}</td><td>{escape(primary or '-')}</td>"
                f"<td>{_coverage_cell(cov)}</td><td>{'-' if cov is None else ('yes' if cov['meets_target'] else 'no')}"
                f"</td><td>{'-' if sbc is None or sbc['p_value'] is None else format(sbc['p_value'], '.2g')}</td>"
                f"<td>{_width(cov)}</td><td>{_pct(v['recovered_pct'])}</td>"
                f"<td>{v['named_right_when_resolvable_count']}/{v['resolvable_count']}</td>"
                f"<td>{v['wrong_effect_count']}/{v['n']}</td><td>{v['not_resolvable_count']}</td>"
                f"<td>{v.get('cannot_tell_count', 0)}</td>"
                f"<td>{escape(others) or '-'}</td></tr>")
    tolerance = 100 * summary["recovery_tolerance"]
    per = "".join(f"<tr><th>{escape(k)}</th><td>{v['n']}</td><td>{_pct(v['named_right_pct'])}</td>"
                  f"<td>{_pct(v['recovered_pct'])}</td><td>{_pct(v['recovered_when_named_pct'])}</td>"
                  f"<td>{'-' if v['median_abs_relative_error'] is None else format(100 * v['median_abs_relative_error'], '.1f') + ' %'}"
                  f"</td><td>{escape(summary['ranges'].get(k, '-'))}</td></tr>" for k, v in summary["per_kind"].items())
    lo, hi = summary["coverage_target_pct"]
    body = f"""
<p>Twins per kind: {escape(', '.join(f'{k} {n}' for k, n in summary['cases_per_kind'].items()))}; seed
{summary['seed']}, noise {100 * summary['noise']:g} % per point, resampled 0.3-3 x; DEM twins on the
{escape(summary['dem_size'])} specimen. Target: {escape(summary['target'])}. Run time {summary['run_time_s']:.0f} s.
{summary['twins_needed']} twins per kind are the fewest that tell an observed 90 % from
{summary['coverage_tell_apart_pct'][0]:g} % and {summary['coverage_tell_apart_pct'][1]:g} % (Clopper-Pearson,
{100 * summary['coverage_confidence']:g} %).</p>
<h2>Do the stated 90 % intervals mean what they say?</h2>
<table><tr><th>twin</th><th>n</th><th>parameter</th><th>coverage (Clopper-Pearson 90 %)</th>
<th>within {lo:g}-{hi:g} %</th><th>SBC flatness p</th><th>median interval width / true value</th>
<th>parameter within {tolerance:g} % (earlier target)</th><th>right effect, of the resolvable</th>
<th>wrong effect named</th><th>"not resolvable"</th><th>"cannot tell apart"</th><th>other parameters' coverage</th></tr>{cal}</table>
<p>Coverage: the share of twins whose true value lies inside the 90 % interval the diagnosis states for it (no-effect
twins: the share of candidate intervals that hold the no-change value). Resolvable: the true value is at least the
smallest change the twin's record resolves (the diagnosis's own resolvability, measured before fitting).
SBC: the rank of each true value among {summary.get('sbc_draws', 19)} draws from the stated uncertainty
(Talts et al. 2018); the histogram is flat, within the grey binomial band, when the uncertainty is right.</p>
<img src="twins-sbc.png" alt="rank histograms, one panel per kind">
<h2>Confusion matrix (rows: the effect switched on; columns: the effect named)</h2>
<table><tr><th></th>{head}</tr>{rows}</table>
<h2>Per kind: naming and recovery</h2>
<table><tr><th>twin</th><th>n</th><th>named right</th><th>parameter within {tolerance:g} %</th>
<th>within, when named</th><th>median |error|</th><th>range of the random values</th></tr>{per}</table>
<img src="twins.png" alt="confusion matrix and parameter recovery">
"""
    return page("Synthetic twins diagnosed blind", body)


def write_twins_page(folder: Path) -> Path:
    """Write ``twins.html`` from the ``twins.json`` in ``folder``.

    Parameters
    ----------
    folder : Path
        The folder of the validation.

    Returns
    -------
    Path
        The page written.
    """
    summary = json.loads((Path(folder) / "twins.json").read_text())
    return write_text(Path(folder) / "twins.html", twins_page(summary))
