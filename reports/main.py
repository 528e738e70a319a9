"""The report of a results folder: one self-contained ``index.html``.

It leads with what a reader came for (the three platen conditions side by
side, the DEM crack profile, the curves on common axes and five headline
numbers beside the paper's), then every study's details and the whole
paper-vs-workbench table. It only arranges what the other commands wrote (the
package that owns the data draws its pictures); a section whose results are
missing says which command makes them."""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

from atomicfiles import write_text
from compare.paper import comparison_rows, format_value, write_comparison_csv
from dem.version import MODEL_VERSION
from reports.dem3d import dem3d_section
from reports.html import escape, figure, figure_rows, href, page, table
from reports.sections import (
    FEM_CONDITIONS,
    FEM_FIELDS,
    curves_section,
    damage_section,
    dem_section,
    diagnosis_section,
    dimension_section,
    fem_section,
    lab_section,
    plastic_section,
    sweeps_section,
)

HEADLINE = ("lab_E", "lab_strength", "fem_uniform", "fig12_slope", "calibrated_kn")
"""The paper's numbers shown first, each beside the workbench's (compare.paper)."""


def glance_section(folder: Path) -> str:
    """The headline numbers, the three platen conditions' failure index side by side, the DEM crack profile and
    the curves on common axes.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML (missing pictures noted in place).
    """
    rows = {r["key"]: r for r in comparison_rows(folder)}
    boxes = []
    for key in HEADLINE:
        r = rows[key]
        diff = f" ({100 * r['relative_difference']:+.0f} %)" if r["relative_difference"] is not None else ""
        boxes.append(f"<div>{escape(r['what'])}<b>{escape(format_value(r['workbench'], r['unit']))}{diff}</b>"
                     f"paper: {escape(format_value(r['paper'], r['unit']))} <span class='meta'>"
                     f"[{escape(r['status'])}]</span></div>")
    slices = [figure(folder, f"fem/{bc}/slices-failure_index.png", f"{bc}: {FEM_FIELDS['failure_index']}")
              for bc in FEM_CONDITIONS]
    dem = figure(folder, "dem/cracks.png", "DEM crack profile at the end of the test (paper Fig. 10b)")
    curves = figure(folder, "compare/curves.png", "Stress-strain: lab (paper record), FEM, DEM")
    return (f"<div class='headline'>{''.join(boxes)}</div>"
            "<p>The paper's three platen conditions side by side (failure index on slices from the outer face to "
            "the centre), the DEM's cracks and the curves of lab, FEM and DEM; details below, every number of the "
            "paper in <a href='#paper'>the last table</a>.</p>"
            + figure_rows(slices, 3) + figure_rows([dem, curves], 2))


def paper_section(folder: Path) -> str:
    """Every number of the paper beside the workbench's, with the difference and the reason (compare.paper); also writes
    paper_vs_workbench.csv.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML.
    """
    rows = []
    write_comparison_csv(folder)
    for r in comparison_rows(folder):
        diff = f"{100 * r['relative_difference']:+.1f} %" if r["relative_difference"] is not None else "-"
        rows.append([escape(r["what"]), escape(r["where"]), escape(format_value(r["paper"], r["unit"])),
                     escape(format_value(r["workbench"], r["unit"])), diff,
                     f'<span class="{escape(r["status"])}">{escape(r["status"])}</span>', escape(r["reason"])])
    return ("<p>Every number the paper reports (listed once, in <code>compare/paper.py</code>), the value this "
            "workbench produced from the files in this folder, the relative difference, and the reason where "
            "they differ or where the number is a model input. Also in <code>paper_vs_workbench.csv</code>.</p>"
            + table(["paper number", "where", "paper", "this workbench", "difference", "status", "reason"],
                     rows, {2, 3, 4}))


def files_section(folder: Path) -> str:
    """Every CSV, JSON, VTU, PVD and TOML file of the folder, linked; hidden files (the partial files of atomic
    writes, ``.<stem>.partial-<pid><suffix>``) and the caches left out.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML.
    """
    kinds = (".csv", ".json", ".vtu", ".pvd", ".toml")
    files = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")
                   if p.is_file() and p.suffix in kinds and not p.name.startswith(".")
                   and "cache" not in p.relative_to(folder).parts)
    items = "".join(f"<li><a href='{href(f)}'>{escape(f)}</a></li>" for f in files)
    items = f"<ul class='files'>{items}</ul>"
    return (f"<p>Open these elsewhere: CSV in a spreadsheet, VTU/PVD in ParaView, JSON and TOML in any editor. "
            f"The FEM and DEM folders hold the <code>config.toml</code> they were made with; sweeps and the "
            f"calibration keep every run's configuration in their <code>cache/</code>.</p>{items}")


def build_report(folder: Path, title: str = "cubestudy: the failure of a concrete cube", command_line: str = "") -> Path:
    """Write ``folder/index.html`` from the results in ``folder``; returns its path.

    Parameters
    ----------
    folder : Path
        The results folder.
    title : str
        The page's title and heading.
    command_line : str
        The command that made the report, shown in the meta line ('' for none).

    Returns
    -------
    Path
        ``folder/index.html``.

    Raises
    ------
    FileNotFoundError
        ``folder`` is not a folder.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such results folder (run cubestudy reproduce --out {folder})")
    sections = [
        ("glance", "At a glance", glance_section(folder)),
        ("fem", "FEM: three platen conditions side by side", fem_section(folder)),
        ("dem", "DEM: crack profile and force chains", dem_section(folder)),
        ("dem3d", "3-D DEM: the bonded-sphere cube", dem3d_section(folder)),
        ("curves", "Lab, FEM and DEM on common axes", curves_section(folder)),
        ("lab", "Measured lab records", lab_section(folder)),
        ("dimension", "2-D against 3-D: the dimension simplification", dimension_section(folder)),
        ("sweeps", "Parametric studies and calibration", sweeps_section(folder)),
        ("plastic", "FEM limit loads: a perfectly plastic concrete", plastic_section(folder)),
        ("damage", "FEM past the peak: brittle damage", damage_section(folder)),
        ("diagnosis", "Sim-to-real diagnosis", diagnosis_section(folder)),
        ("paper", "Paper vs this workbench", paper_section(folder)),
        ("files", "Files", files_section(folder)),
    ]
    sections = [s for s in sections if s[2] is not None]
    nav = "".join(f"<a href='#{key}'>{escape(name)}</a>" for key, name, _ in sections)
    body = "".join(f"<section id='{key}'><h2>{escape(name)}</h2>{content}</section>" for key, name, content in sections)
    meta = (f"Yu, Tung &amp; Weng (2008), <i>The failure mechanism of a concrete cube</i>, reproduced from the "
            f"results in this folder. Generated {time.strftime('%Y-%m-%d %H:%M:%S %Z')} on {escape(platform.machine())} "
            f"with {os.cpu_count()} cores, Python {escape(platform.python_version())}, DEM code {MODEL_VERSION}"
            + (f" by <code>{escape(command_line)}</code>" if command_line else "") + ".")
    path = folder / "index.html"
    write_text(path, page(title, f"<nav>{nav}</nav>{body}", meta))
    return path
