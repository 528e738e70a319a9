"""The page of the blind synthetic twins (``twins.html``), made from the ``twins.json`` beside it."""

from __future__ import annotations

import json
from pathlib import Path

from atomicfiles import write_text
from compare.gap.validate.twin_makers import RESOLVABLE_CHI2

from .html import escape, page


def _pct(v) -> str:
    return "-" if v is None else f"{v:.0f} %"


def twins_page(summary: dict) -> str:
    """The HTML page of a validation: the confusion matrix, recovery per kind, the ranges of the twins' values.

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
    per = "".join(f"<tr><th>{escape(k)}</th><td>{v['n']}</td><td>{_pct(v['named_right_pct'])}</td>"
                  f"<td>{_pct(v['recovered_pct'])}</td><td>{_pct(v['recovered_when_named_pct'])}</td>"
                  f"<td>{'-' if v['median_abs_relative_error'] is None else format(100 * v['median_abs_relative_error'], '.1f') + ' %'}"
                  f"</td><td>{_pct(v.get('resolvable_pct'))}</td><td>{_pct(v.get('recovered_when_resolvable_pct'))}</td>"
                  f"<td>{escape(summary['ranges'].get(k, '-'))}</td></tr>" for k, v in summary["per_kind"].items())
    tolerance = 100 * summary["recovery_tolerance"]
    body = f"""
<p>{summary['cases_per_effect']} twins per kind, seed {summary['seed']}, noise {100 * summary['noise']:g} % per point,
resampled 0.3-3 x; DEM twins on the {escape(summary['dem_size'])} specimen. Target:
{escape(summary['target'])}. Run time {summary['run_time_s']:.0f} s.</p>
<h2>Confusion matrix (rows: the effect switched on; columns: the effect named)</h2>
<table><tr><th></th>{head}</tr>{rows}</table>
<h2>Per kind</h2>
<table><tr><th>twin</th><th>n</th><th>named right</th><th>parameter within {tolerance:g} %</th>
<th>within, when named</th><th>median |error|</th><th>resolvable by the model (DEM)</th>
<th>within, when resolvable</th><th>range of the random values</th></tr>{per}</table>
<p>Resolvable: the DEM re-run at (1 -+ {tolerance:g} %) x the twin's value differs from the twin by a misfit of at
least {RESOLVABLE_CHI2:g} on each side, on the twin's features and in its resolutions: where it does not, the small
specimen's response is flat there (it moves in steps as single bonds and platen contacts change state) and no fit of
that model can recover the value to {tolerance:g} %.</p>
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
