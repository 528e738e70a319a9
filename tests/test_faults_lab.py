"""Fault cases of ``cubestudy lab`` (issue 21, group "lab"): damaged copies of the shared BAM 7188 files and small
hand-made files in their formats, each run through the command line in a batch of its own and classified by what
the batch did with it:

- a file the code must refuse is listed as a bad file naming the file and its line, and the batch ends with exit 0
  ("clear error");
- a record whose samples no machine produces (outliers) or whose results no concrete or mortar gives (a unit label
  that disagrees with the values) is kept, flagged in specimens.csv, named on the terminal and left out of the
  means ("handled");
- a header or summary variant that labs write (a ``-`` for a field the shape does not need, no E_Modul, a decimal
  comma, a date slip) is read with the same numbers as the undamaged file ("handled").

The shared files are read where they lie; every damaged copy is written into tmp_path.
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import faults
import numpy as np
import pytest
from shared_data import BAM, needs_bam

from compare.lab.plots import plot_mix
from compare.lab.processing import SpecimenResult, process
from compare.lab.readers import read_record
from compare.lab.records import LabRecord

GROUP = "lab"
COMPARED = ("mix", "specimen", "age_days", "kind", "shape", "side_m", "diameter_m", "height_m", "area_m2",
            "peak_force_N", "peak_force_detector_N", "strength_Pa", "E_tan50_crosshead_Pa", "E_tan50_extensometer_Pa",
            "E_secant_en12390_13_extensometer_Pa", "E_secant_en12390_13_crosshead_Pa", "E_lab_xml_Pa", "toe_m",
            "flags")
"""The specimens.csv cells an accepted variant must give exactly as its undamaged file does."""
ENCODING = {".dat": "latin-1", ".csv": "utf-8-sig", ".xml": "utf-8"}
CUBE, CYL, CYL_UNITLESS = "M01/cube-7d-W01.dat", "M03/cylinder-28d-Z01.dat", "M01/cylinder-28d-Z02.dat"
RUN, XML = "M01/emod-run03.csv", "M01/emod-Z04.xml"
# cube-7d-W01.dat: the peak detector's names on line 15, units 16, rows 17-18; the data's names 21, units 22, rows
# from 23 (Datum, Tageszeit, Laufzeit, Ch 1 Weg, Ch 1 Prüfkraft). emod-run03.csv: names 7, units 8, rows from 9
# (Zeit, Laufzeit, Sollwert, Ch 1 Kraft, Ch 1 Weg, three extensometers, a fourth channel).


@dataclass
class Lab:
    """One ``cubestudy lab`` batch: its outcome, specimens.csv rows and lab_summary.json, by file."""

    outcome: faults.Outcome
    rows: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)

    @property
    def bad(self) -> dict:
        return {b["file"]: b for b in self.summary.get("bad_files", [])}

    def excluded(self, path: Path) -> bool:
        """Whether the mix means leave ``path`` out."""
        return any(str(path) in g["excluded"] for m in self.summary["mixes"].values() for g in m.values()
                   if isinstance(g, dict))


def run_lab_cli(tmp_path: Path, *paths: Path) -> Lab:
    out = tmp_path / "out"
    outcome = faults.run_cli(["lab", *map(str, paths), "--out", str(out)])
    if not (out / "lab_summary.json").exists():
        return Lab(outcome)
    rows = {r["file"]: r for r in csv.DictReader((out / "specimens.csv").open(encoding="utf-8"))}
    return Lab(outcome, rows, json.loads((out / "lab_summary.json").read_text(encoding="utf-8")))


def damaged(tmp_path: Path, source: str, edit, name: str | None = None) -> Path:
    """A copy of the shared file ``source`` in tmp_path/damaged, its lines edited by ``edit`` (lines -> lines, or
    bytes for the whole file)."""
    src = BAM / source
    lines = src.read_text(encoding=ENCODING[src.suffix]).splitlines()
    new = edit(list(lines))
    folder = tmp_path / "damaged"
    folder.mkdir(exist_ok=True)
    path = folder / (name or src.name)
    path.write_bytes(new if isinstance(new, bytes) else ("\n".join(new) + "\n").encode(ENCODING[src.suffix]))
    return path


def cell(lines: list[str], line: int, column: int, value: str, sep: str = "\t") -> list[str]:
    """``lines`` with field ``column`` of the 1-based ``line`` set to ``value`` (quoted in a ';' CSV)."""
    fields = lines[line - 1].split(sep)
    fields[column] = f'"{value}"' if sep == ";" else value
    lines[line - 1] = sep.join(fields)
    return lines


def swap(lines: list[str], line: int, column: int) -> list[str]:
    """``lines`` with field ``column`` of the 1-based ``line`` and of the next line swapped (tab-separated)."""
    a, b = lines[line - 1].split("\t"), lines[line].split("\t")
    a[column], b[column] = b[column], a[column]
    lines[line - 1], lines[line] = "\t".join(a), "\t".join(b)
    return lines


def column_values(lines: list[str], first: int, column: int, value: str, sep: str = "\t") -> list[str]:
    for line in range(first, len(lines) + 1):
        if lines[line - 1].strip():
            cell(lines, line, column, value, sep)
    return lines


def insert(lines: list[str], after: int, text: str) -> list[str]:
    return lines[:after] + [text] + lines[after:]


def xml_field(lines: list[str], name: str, value: str | None) -> list[str]:
    """The XML with field ``name`` given ``value`` (None: the whole VariableData of it removed)."""
    text = "\n".join(lines)
    block = re.search(rf"\s*<VariableData>\s*<Name>{name}</Name>.*?</VariableData>", text, re.DOTALL)
    if value is None:
        return (text[:block.start()] + text[block.end():]).splitlines()
    old = block[0]
    new = re.sub(r"<Value>.*?</Value>", f"<Value>{value}</Value>", old, count=1)
    return text.replace(old, new).splitlines()


def plain(tmp_path: Path, header: str, scale_d: float, scale_F: float, change=None) -> Path:
    """A plain CSV of the shared cube W01's curve (``header`` names its columns; values scaled) with a TOML sidecar."""
    rec = read_record(BAM / CUBE)
    d, F = rec.displacement_m * scale_d, rec.force_N * scale_F
    rows = [f"{a:.10g},{b:.10g},{t:.10g}" for a, b, t in zip(d, F, rec.time_s)]
    if change:
        rows = change(rows)
    folder = tmp_path / "damaged"
    folder.mkdir(exist_ok=True)
    path = folder / "cube-7d-P01.csv"
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    path.with_suffix(".toml").write_text('shape = "cube"\nside_m = 0.15\nmix = "P"\n', encoding="utf-8")
    return path


# ---------------------------------------------------------------- the cases

REFUSE = {  # case: (source, edit, line blamed, words of the error)
    "dat empty": (CUBE, lambda ls: b"", 1, "empty"),
    "dat blank lines only": (CUBE, lambda ls: b"\n\n  \n", 1, "empty"),
    "dat truncated mid-row": (CUBE, lambda ls: ls[:30] + [ls[30][:12]], 31, "truncated"),
    "dat truncated before the peak": (CUBE, lambda ls: ls[:100], 100, "before the peak"),
    "dat truncated in the header": (CUBE, lambda ls: ls[:8], 8, "not closed"),
    "dat in UTF-8": (CUBE, lambda ls: ("\n".join(ls) + "\n").encode("utf-8"), 3, "UTF-8"),
    "dat in UTF-16": (CUBE, lambda ls: ("\n".join(ls) + "\n").encode("utf-16"), 1, "NUL"),
    "dat not an MTS export": (CUBE, lambda ls: ["Messdaten"] + ls[1:], 1, "MTS793"),
    "dat force column missing": (CUBE, lambda ls: ls[:20] + [x.rsplit("\t", 1)[0] for x in ls[20:]], 21,
                                 "missing column"),
    "dat time not increasing": (CUBE, lambda ls: swap(ls, 50, 2), 51, "does not increase"),
    "dat unknown force unit": (CUBE, lambda ls: cell(ls, 22, 4, "lbf"), 22, "lbf"),
    "dat unknown header unit": (CUBE, lambda ls: [x.replace("Breite [mm]", "Breite [in]") for x in ls], 8, "'in'"),
    "dat letter in the height": (CUBE, lambda ls: [x.replace("Höhe [mm]:\t150", "Höhe [mm]:\t15O") for x in ls], 9,
                                 "15O"),
    "dat no data rows": (CUBE, lambda ls: ls[:22], 22, "no rows"),
    "dat NaN force row": (CUBE, lambda ls: cell(ls, 120, 4, "nan"), 120, "finite"),
    "dat NaN force rows after the peak": (CUBE, lambda ls: column_values(ls, 400, 4, "NaN"), 400, "finite"),
    "dat inf displacement row": (CUBE, lambda ls: cell(ls, 200, 3, "inf"), 200, "finite"),
    "dat NaN time row": (CUBE, lambda ls: cell(ls, 60, 2, "nan"), 60, "finite"),
    "dat NaN in the peak detector": (CUBE, lambda ls: cell(ls, 18, 1, "nan"), 18, "finite"),
    "csv empty": (RUN, lambda ls: b"", 1, "empty"),
    "csv in cp1252": (RUN, lambda ls: ("\n".join(ls) + "\n").encode("cp1252"), 1, "utf-8"),
    "csv in UTF-16": (RUN, lambda ls: ("\n".join(ls) + "\n").encode("utf-16"), 1, "NUL"),
    "csv unknown force unit": (RUN, lambda ls: [ls[i] if i != 7 else ls[7].replace('"kN"', '"kip"') for i in
                                                range(len(ls))], 8, "kip"),
    "csv displacement column missing": (RUN, lambda ls: [x.replace('"Ch 1 Weg "', '"Ch 1 X "') for x in ls], 7,
                                        "missing column"),
    "csv truncated mid-row": (RUN, lambda ls: ls[:39] + [ls[39][:30]], 40, "truncated"),
    "csv only its preamble": (RUN, lambda ls: ls[:8], 8, "no data rows"),
    "csv NaN force row": (RUN, lambda ls: cell(ls, 300, 3, "NaN", ";"), 300, "finite"),
    "csv inf extensometer row": (RUN, lambda ls: cell(ls, 500, 6, "inf", ";"), 500, "finite"),
    "xml empty": (XML, lambda ls: b"", 1, "empty"),
    "xml not well-formed": (XML, lambda ls: ls[:40], 41, "well-formed"),  # the end of the 40 lines
    "xml unknown unit": (XML, lambda ls: [x.replace("<Unit>N/mm²</Unit>", "<Unit>psi</Unit>") for x in ls], 29,
                         "psi"),
    "xml no run name": (XML, lambda ls: xml_field(ls, "TestRunName", None), None, "TestRunName"),
    "xml NaN modulus": (XML, lambda ls: xml_field(ls, "E_Modul", "NaN"), 36, "finite"),
    "xml letter in the diameter": (XML, lambda ls: xml_field(ls, "Durchmesser", "98.7x"), 43, "98.7x"),
}


@needs_bam
@pytest.mark.parametrize("case", REFUSE)
def test_a_damaged_file_is_refused_with_its_file_and_line_and_the_batch_goes_on(tmp_path, case):
    source, edit, line, words = REFUSE[case]
    path = damaged(tmp_path, source, edit)
    good = BAM / "M02" / "cube-28d-W04.dat"
    lab = run_lab_cli(tmp_path, path, good)
    bad = lab.bad.get(str(path))
    if lab.outcome.traceback is not None or lab.outcome.status != 0:
        kind = faults.TRACEBACK
    elif bad and f"[lab] bad file: {path}, line {bad['line']}: " in lab.outcome.out and words in bad["error"]:
        kind = faults.CLEAR_ERROR
    else:
        kind = faults.SILENT
    faults.record(GROUP, f"lab: {case}", kind)
    assert kind == faults.CLEAR_ERROR, (lab.outcome.out, lab.outcome.traceback, bad)
    assert bad["line"] == (line or len(path.read_text(encoding="utf-8").splitlines()))
    assert str(path) not in lab.rows and lab.rows[str(good)]["flags"] == ""  # the batch went on


FLAG = {  # case: (make(tmp_path) -> (damaged file, companions), flag, words of its remark)
    "dat a force of 1e30 kN in one row": (
        lambda t: (damaged(t, CUBE, lambda ls: cell(ls, 150, 4, "-1e30")), ()), "outlier", "line 150"),
    "dat a force of +1e30 kN in one row": (
        lambda t: (damaged(t, CUBE, lambda ls: cell(ls, 150, 4, "1e30")), ()), "outlier", "peak detector"),
    "dat a force ten times the peak in one row": (
        lambda t: (damaged(t, CUBE, lambda ls: cell(ls, 150, 4, "-11000")), ()), "outlier", "line 150"),
    "dat a crosshead position of 1e6 mm in one row": (
        lambda t: (damaged(t, CUBE, lambda ls: cell(ls, 150, 3, "1e6")), ()), "outlier", "crosshead"),
    "dat force labelled N, values in kN": (
        lambda t: (damaged(t, CUBE, lambda ls: cell(cell(ls, 16, 1, "N"), 22, 4, "N")), ()), "implausible",
        "strength_Pa"),
    "dat displacement labelled m, values in mm": (
        lambda t: (damaged(t, CUBE, lambda ls: cell(cell(ls, 16, 0, "m"), 22, 3, "m")), ()), "implausible",
        "strain at peak"),
    "dat cylinder without diameter": (
        lambda t: (damaged(t, CYL, lambda ls: [x.replace("Durchmesser [mm]:\t98,9", "Durchmesser [mm]:\t-")
                                               for x in ls]), ()), "geometry_missing", "no area"),
    "csv a force of 1e30 kN in one row": (
        lambda t: (damaged(t, RUN, lambda ls: cell(ls, 300, 3, "-1e30", ";")), (BAM / XML,)), "outlier", "line 300"),
    "csv force labelled N, values in kN": (
        lambda t: (damaged(t, RUN, lambda ls: cell(ls, 8, 3, "N", ";")), (BAM / XML,)), "implausible",
        "E_secant_en12390_13_extensometer_Pa"),
    "csv extensometers labelled m, values in mm": (
        lambda t: (damaged(t, RUN, lambda ls: cell(cell(cell(ls, 8, 5, "m", ";"), 8, 6, "m", ";"), 8, 7, "m", ";")),
                   (BAM / XML,)), "implausible", "E_secant_en12390_13_extensometer_Pa"),
    "xml without a diameter": (
        lambda t: (BAM / RUN, (damaged(t, XML, lambda ls: xml_field(ls, "Durchmesser", None)),)), "geometry_missing",
        "no area"),
    "plain CSV with a force of 1e30 N in one row": (
        lambda t: (plain(t, "displacement_m,force_N,time_s", 1.0, 1.0,
                         lambda rows: rows[:99] + [re.sub(r",[^,]+,", ",1e30,", rows[99])] + rows[100:]), ()),
        "outlier", "line 101"),
    "plain CSV labelled m, values in mm": (
        lambda t: (plain(t, "displacement_m,force_N,time_s", 1e3, 1.0), ()), "implausible", "E_tan50_crosshead_Pa"),
}


@needs_bam
@pytest.mark.parametrize("case", FLAG)
def test_an_impossible_record_is_flagged_named_and_left_out_of_the_means(tmp_path, case):
    make, flag, words = FLAG[case]
    path, companions = make(tmp_path)
    lab = run_lab_cli(tmp_path, path, *companions)
    row = lab.rows.get(str(path))
    said = [x for x in lab.outcome.out.splitlines() if x.startswith(f"[lab] excluded {path}: ")]
    if lab.outcome.traceback is not None or lab.outcome.status != 0:
        kind = faults.TRACEBACK
    elif row is None:
        kind = faults.CLEAR_ERROR if str(path) in lab.bad else faults.SILENT
    elif flag in row["flags"].split(";") and lab.excluded(path) and said and f"{flag}: " in said[0]:
        kind = faults.HANDLED
    else:
        kind = faults.SILENT
    faults.record(GROUP, f"lab: {case}", kind)
    assert kind == faults.HANDLED, (lab.outcome.out, lab.outcome.traceback, row)
    assert words in said[0], said[0]


ACCEPT = {  # case: (the undamaged files, the damaged file's source and edit, the warning it must show)
    # (an accepted XML without E_Modul gives the same row but for the lab's own E: see the test)
    "dat cylinder with 'Breite [mm]: -'": (
        (CYL,), CYL, lambda ls: insert(ls, 8, "Breite [mm]:\t-"), None),
    "dat cylinder with an empty 'Breite [mm]:'": (
        (CYL,), CYL, lambda ls: insert(ls, 8, "Breite [mm]:\t"), None),
    "dat cylinder with 'Breite [mm]: n. a.'": (
        (CYL,), CYL, lambda ls: insert(ls, 8, "Breite [mm]:\tn. a."), None),
    "dat unit-less cylinder header with 'Breite -'": (
        (CYL_UNITLESS,), CYL_UNITLESS, lambda ls: insert(ls, 8, "Breite\t-"), None),
    "dat cube with 'Durchmesser [mm]: -'": (
        (CUBE,), CUBE, lambda ls: insert(ls, 8, "Durchmesser [mm]:\t-"), None),
    "dat cube with 'Masse [g]: -'": (
        (CUBE,), CUBE, lambda ls: [x.replace("Masse [g]:\t7985", "Masse [g]:\t-") for x in ls], None),
    "dat NaN in a column no measure uses": (
        (CUBE,), CUBE, lambda ls: cell(ls, 100, 1, "nan"), None),
    "xml without E_Modul": (
        (RUN, XML), XML, lambda ls: xml_field(ls, "E_Modul", None), None),
    "xml with E_Modul '-'": (
        (RUN, XML), XML, lambda ls: xml_field(ls, "E_Modul", "-"), None),
    "xml with a decimal comma in the diameter": (
        (RUN, XML), XML, lambda ls: xml_field(ls, "Durchmesser", "98,7"), None),
    "xml with decimal commas throughout": (
        (RUN, XML), XML, lambda ls: [re.sub(r"<Value>(-?\d+)\.(\d+)</Value>", r"<Value>\1,\2</Value>", x)
                                     for x in ls], None),
    "xml with another date than its run": (
        (RUN, XML), XML, lambda ls: xml_field(ls, "TestRunDate", "19.03.2023 10:08:34"), "xml_date_differs"),
}


@needs_bam
@pytest.mark.parametrize("case", ACCEPT)
def test_a_variant_labs_write_is_read_with_the_numbers_of_the_original(tmp_path, case):
    originals, source, edit, warning = ACCEPT[case]
    ref = run_lab_cli(tmp_path / "ref", *(BAM / f for f in originals))
    path = damaged(tmp_path, source, edit)
    given = [path if f == source else BAM / f for f in originals]
    lab = run_lab_cli(tmp_path / "variant", *given)
    target = str(given[0])  # the record (the run, where the variant is its XML)
    row, want = lab.rows.get(target), ref.rows[str(BAM / originals[0])]
    same = [c for c in COMPARED if not ("E_Modul" in case and c == "E_lab_xml_Pa")]
    said = [x for x in lab.outcome.out.splitlines() if x.startswith(f"[lab] warning {target}: ")]
    if lab.outcome.traceback is not None or lab.outcome.status != 0:
        kind = faults.TRACEBACK
    elif row is None or str(path) in lab.bad:
        kind = faults.CLEAR_ERROR if str(path) in lab.bad else faults.SILENT
    elif all(row[c] == want[c] for c in same) and row.get("warnings", "") == (warning or "") and (
            bool(said) == bool(warning)):
        kind = faults.HANDLED
    else:
        kind = faults.SILENT
    faults.record(GROUP, f"lab: {case}", kind)
    assert kind == faults.HANDLED, ({c: (row[c], want[c]) for c in same if row and row[c] != want[c]},
                                    lab.outcome.out, lab.outcome.traceback, lab.bad)
    if "E_Modul" in case:
        assert row["E_lab_xml_Pa"] == "" and want["E_lab_xml_Pa"] != ""  # only the lab's own E is missing
        assert not lab.excluded(Path(target))
    if warning:
        assert f"{warning}: " in said[0] and "19.03.2023" in said[0] and not lab.excluded(Path(target))


@needs_bam
def test_flagged_results_stay_out_of_the_means(tmp_path):
    """Two cubes of one mix, one with a force of 1e30 kN in a row: the mean strength is the good cube's."""
    path = damaged(tmp_path, CUBE, lambda ls: cell(ls, 150, 4, "-1e30"), name="cube-7d-W01.dat")
    good = BAM / "M01" / "cube-7d-W02.dat"
    lab = run_lab_cli(tmp_path, path, good)
    group = lab.summary.get("mixes", {}).get("M01", {}).get("cube 7d", {})
    good_strength = float(lab.rows[str(good)]["strength_Pa"]) if str(good) in lab.rows else math.nan
    if lab.outcome.traceback is not None or lab.outcome.status != 0:
        kind = faults.TRACEBACK
    elif (group.get("n"), group.get("n_used")) == (2, 1) and "[lab] M01 cube 7d: 1/2 used" in lab.outcome.out:
        kind = faults.HANDLED
    else:
        kind = faults.SILENT
    faults.record(GROUP, "lab: a force of 1e30 kN in one of two cubes of a mix", kind)
    assert kind == faults.HANDLED, (lab.outcome.out, group)
    # specimens.csv writes 10 significant digits: a relative rounding of at most 5e-11
    assert group["mean_strength_Pa"] == pytest.approx(good_strength, rel=1e-10)
    assert float(lab.rows[str(path)]["strength_Pa"]) > 1e30  # kept, with its number, but flagged


# ---------------------------------------------------------------- every step: processing and plotting


def nan_record() -> LabRecord:
    """A cube record whose load has NaN rows (built in memory, as another reader or a caller might)."""
    d = np.linspace(0, 1e-3, 200)
    F = np.minimum(1e9 * d, 0.8e6)
    F[-20:] = 1e4
    F[120:125] = np.nan
    return LabRecord(source=Path("nan-cube.csv"), kind="cube", shape="cube", side_m=0.15, height_m=0.15,
                     displacement_m=d, force_N=F, mix="N")


def good_record() -> LabRecord:
    d = np.linspace(0, 1e-3, 200)
    F = np.minimum(30e9 * 0.15 * d, 1.0e6)
    F[-5:] = 1e4
    return LabRecord(source=Path("good-cube.csv"), kind="cube", shape="cube", side_m=0.15, height_m=0.15,
                     displacement_m=d, force_N=F, mix="N")


def test_processing_a_record_with_nan_rows_flags_it_and_goes_on():
    try:
        results = process([nan_record(), good_record()])
        bad, good = results
        ok = bad.flags == ["not_processed"] and "nan-cube.csv" in bad.remarks[0] and not good.flags
        kind = faults.HANDLED if ok else faults.SILENT
    except Exception:  # noqa: BLE001 - an escaped exception is the outcome this case classifies
        kind = faults.TRACEBACK
    faults.record(GROUP, "lab: processing a record with NaN load rows", kind)
    assert kind == faults.HANDLED
    assert good.strength_Pa == pytest.approx(1.0e6 / 0.15**2, rel=1e-12)


def test_plotting_a_record_with_nan_rows_reports_it_and_draws_the_others(tmp_path):
    """A result whose record has NaN load rows reaches the plot (the IndexError of issue 21): it is reported with
    its file, the mix's picture is written with the other records."""
    good = process([good_record()])[0]
    broken = SpecimenResult(record=nan_record(), peak_force_N=math.nan)
    try:
        png, failed = plot_mix("N", [broken, good], tmp_path / "curves_N.png")
        ok = png.exists() and [f["file"] for f in failed] == ["nan-cube.csv"] and failed[0]["step"] == "plotting"
        kind = faults.HANDLED if ok else faults.SILENT
    except Exception:  # noqa: BLE001 - an escaped exception is the outcome this case classifies
        kind = faults.TRACEBACK
    faults.record(GROUP, "lab: plotting a record with NaN load rows", kind)
    assert kind == faults.HANDLED


@needs_bam
def test_the_diagnosis_skips_an_outlier_record_with_the_reason(tmp_path):
    """The flags that keep a record out of the means keep it out of the diagnosis (``compare.gap.records``)."""
    from compare.gap.records import lab_cases

    record = read_record(damaged(tmp_path, CUBE, lambda ls: cell(ls, 150, 4, "-1e30")))
    cases, skipped, _ = lab_cases([record], None, None, progress=lambda m: None)
    kind = faults.HANDLED if not cases and "outlier: load" in skipped[0]["reason"] else faults.SILENT
    faults.record(GROUP, "diagnose: a lab record with a force of 1e30 kN in one row", kind)
    assert kind == faults.HANDLED, skipped
