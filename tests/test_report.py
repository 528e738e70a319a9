"""The side-by-side report: every paper number has a row with a value or a reason, the folder is
self-contained, and a real browser (headless Chromium) loads every picture without a console error."""

import html
import re
import shutil

import numpy as np
import pytest
from browser import load_page
from PIL import Image
from shared_data import BAM, needs_bam

from compare.cli import main
from compare.paper import PAPER_NUMBERS, comparison_rows, format_value
from compare.studies.damage_variants import compare_damage
from compare.studies.dimension import compare_dimensions
from compare.studies.hotspots import compare_hotspots
from compare.studies.reconcile import reconcile
from dem.params import DemConfig
from dem.run import run_test
from reports.main import build_report


@pytest.fixture(scope="module")
def results(tmp_path_factory, damage_variants):
    """A results folder as reproduce writes it, at small sizes: FEM 6^3, the quick DEM, one two-point sweep,
    the comparisons, the limit loads on 4^3, the damage variants and a mix of measured lab records; no
    calibration (its section must say so)."""
    folder = tmp_path_factory.mktemp("report")
    assert main(["fem", "--cells", "6", "--slices", "3", "--out", str(folder / "fem")]) == 0
    run_test(DemConfig(width_m=0.03, height_m=0.03, r_min_m=0.45e-3), folder / "dem", progress=lambda _: None)
    reconcile(folder / "fem" / "fixed", folder / "dem", folder / "compare")
    compare_dimensions(folder / "dem", folder / "compare")
    compare_hotspots(folder / "dem", folder / "compare", cells=12)
    assert main(["sweep", "kn", "--values", "5e8,1e9", "--seeds", "1", "--serial", "--out",
                 str(folder / "sweep-kn")]) == 0
    damage_folder, _ = damage_variants
    shutil.copytree(damage_folder, folder / "fem-damage")
    compare_damage(folder / "fem-damage", folder / "fem" / "fixed", folder / "dem", folder / "compare")
    assert main(["fem", "--material", "plastic", "--cells", "4", "--slices", "3", "--out",
                 str(folder / "fem-plastic")]) == 0
    assert main(["diagnose", "--paper", "--out", str(folder / "diagnosis" / "paper")]) == 0
    lab = ["--lab", str(BAM / "M01")] if BAM.exists() else []  # the measured records where they are at hand
    assert main(["report", "--out", str(folder), *lab]) == 0
    return folder


def test_every_paper_number_has_a_row_with_a_value_or_a_reason(results):
    rows = comparison_rows(results)
    assert [r["key"] for r in rows] == [p.key for p in PAPER_NUMBERS]
    for r in rows:
        assert r["workbench"] is not None or r["reason"], r
    not_run = {r["key"] for r in rows if r["status"] == "not run"}
    assert not_run == {"calibrated_kn", "calibrated_bond", "fig15_dent"}  # neither calibration nor surface here
    page = (results / "index.html").read_text()
    start = page.index("<section id='paper'>")
    table = page[start:page.index("</section>", start)]
    assert table.count("<tr>") == len(PAPER_NUMBERS) + 1  # header + one row per paper number
    for p in PAPER_NUMBERS:
        assert html.escape(p.what) in table
    assert (results / "paper_vs_workbench.csv").read_text().count("\n") == len(PAPER_NUMBERS) + 1


def test_report_leads_with_the_conditions_the_cracks_the_curves_and_five_headline_numbers(results):
    page = (results / "index.html").read_text()
    sections = re.findall(r"<section id='([a-z]+)'>", page)
    assert sections[0] == "glance" and sections[-2:] == ["paper", "files"]
    glance = page[page.index("<section id='glance'>"):page.index("</section>")]
    assert [src for src in re.findall(r'<img src="([^"]+)"', glance)] == [
        "fem/fixed/slices-failure_index.png", "fem/top-frictionless/slices-failure_index.png",
        "fem/both-frictionless/slices-failure_index.png", "dem/cracks.png", "compare/curves.png"]
    rows = {r["key"]: r for r in comparison_rows(results)}
    boxes = re.findall(r"<div>(.*?)</div>", glance[:glance.index("</div><p>")])
    assert len(boxes) == 5
    for key, box in zip(("lab_E", "lab_strength", "fem_uniform", "fig12_slope", "calibrated_kn"), boxes):
        r = rows[key]
        assert html.escape(r["what"]) in box and f"paper: {html.escape(format_value(r['paper'], r['unit']))}" in box


def test_report_is_self_contained_and_names_what_is_missing(results):
    page = (results / "index.html").read_text()
    sources = re.findall(r"<img src=\"([^\"]+)\"", page)
    assert len(sources) >= 3 * 3 + 3 + 2 + 2 + 1 + BAM.exists() + 6 + 7 + 1  # FEM 9, DEM 3, curves 2, 2-D 2,
    # sweep, lab (with the BAM records), limit loads 6, damage 7, the paper's diagnosis 1
    assert "fem-damage/brittle/slices-damage-end.png" in sources
    assert {f"fem-plastic/{bc}/{name}" for bc in ("fixed", "top-frictionless", "both-frictionless")
            for name in ("curve.png", "slices-plastic_strain.png")} <= set(sources)
    for src in sources:
        assert not re.match(r"[a-z]+:", src) and not src.startswith("/"), src  # relative, inside the folder
        assert (results / src).is_file(), src
    assert not re.search(r"(src|href)=[\"'](https?:)?//", page)  # nothing fetched from the network
    assert f"cubestudy sweep friction --out {results / 'sweep-friction'}" in page  # what is missing, and its command
    assert "The calibration (calibrate/calibration.json) not found" in page
    assert "diagnosis/paper/diagnosis.html" in page and "The real-data checks not found" in page


@needs_bam
def test_names_are_url_encoded_and_a_run_without_early_cracks_is_reported(results, tmp_path):
    import json

    folder = tmp_path / "cache" / "odd #1"  # a folder named cache above, a '#' and a space in the name
    shutil.copytree(results, folder)
    shutil.move(folder / "lab" / "curves_M01.png", folder / "lab" / "curves_M#1 ?.png")
    summary = json.loads((folder / "lab" / "lab_summary.json").read_text())
    summary["files"]["plots"] = ["curves_M#1 ?.png"]
    (folder / "lab" / "lab_summary.json").write_text(json.dumps(summary))
    hot = json.loads((folder / "compare" / "hotspots.json").read_text())
    hot["early_cracks_in_hot_spots"] = None  # as hotspots writes it when no bond broke before the peak
    (folder / "compare" / "hotspots.json").write_text(json.dumps(hot))
    page = build_report(folder).read_text()
    assert 'src="lab/curves_M%231%20%3F.png"' in page
    assert "no early cracks" in page
    assert "href='dem/curve.csv'" in page  # the files list is not emptied by the 'cache' folder above


def test_report_of_a_missing_folder_is_refused(tmp_path, capsys):
    assert main(["report", "--out", str(tmp_path / "nothing")]) == 2
    assert "no such results folder" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError):
        build_report(tmp_path / "nothing")


@pytest.mark.browser
def test_report_opens_in_headless_chromium_with_every_image_and_no_console_error(results, tmp_path):
    shot = tmp_path / "report.png"
    page = load_page(results / "index.html", shot)
    assert page.title.startswith("cubestudy")
    assert len(page.images) == (results / "index.html").read_text().count("<img ") >= 18
    broken = [i["src"] for i in page.images if not (i["complete"] and i["width"] > 0 and i["height"] > 0)]
    assert broken == []
    errors = [c for c in page.console if c["level"] in ("SEVERE", "WARNING")]
    assert errors == []
    assert page.resources and all(url.startswith("file://") for url in page.resources)
    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.shape[0] > 3000 and pixels.std() > 10  # the long page was drawn, not a blank sheet
    print(f"screenshot: {shot} ({pixels.shape[1]} x {pixels.shape[0]} px)")
    linked = sorted(set(re.findall(r"href='([^']+\.html)'", (results / "index.html").read_text())))
    assert "diagnosis/paper/diagnosis.html" in linked
    for page_name in linked:  # every linked page loads its pictures without a console error too
        sub = load_page(results / page_name, tmp_path / (page_name.replace("/", "-") + ".png"))
        assert all(i["complete"] and i["width"] > 0 for i in sub.images), page_name
        assert not [c for c in sub.console if c["level"] in ("SEVERE", "WARNING")], page_name


def test_limit_loads_section_gives_each_condition(results):
    page = (results / "index.html").read_text()
    section = page[page.index("<section id='plastic'>"):]
    section = section[:section.index("</section>")]
    for bc in ("fixed", "top-frictionless", "both-frictionless"):
        assert f"<td>{bc}</td>" in section
    assert '<td class="num">1.0000</td>' in section  # both-frictionless: f_c exactly


def test_every_picture_says_what_drew_it(results):
    """Each figure's caption names its renderer, read from the PNG itself: the FEM slices by the renderer their
    summary records (VTK, or matplotlib where VTK cannot render), every other picture by matplotlib."""
    import json

    page = (results / "index.html").read_text()
    figures = re.findall(r'<img src="([^"]+)"[^>]*></a><figcaption>([^<]*)</figcaption>', page)
    assert len(figures) == page.count("<img ")
    slices = json.loads((results / "fem" / "fixed" / "summary.json").read_text())["rendering"]["slices_drawn_by"]
    for src, caption in figures:
        drawn = {"vtk": "VTK", "matplotlib": "matplotlib"}[slices] if "/slices-" in src else "matplotlib"
        assert html.unescape(caption).endswith(f"(drawn by {drawn})"), (src, caption)
