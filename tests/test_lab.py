"""Lab data: the BAM 7188 readers (units, sign), strength by hand, Etan50 and toe of a known curve,
EN 12390-13 modulus against the lab's XML, bad files, plain CSV + sidecar, flagged duplicates.

The BAM files are read where they lie (../shared/data/bam-7188 beside the repository), never copied.
"""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from shared_data import BAM, needs_bam

from compare.lab.emod_files import read_emod_csv, read_lab_xml
from compare.lab.mts import read_mts_dat
from compare.lab.plain_csv import read_plain_csv
from compare.lab.processing import attach_lab_summaries, process, read_all, run_lab
from compare.lab.readers import read_record
from compare.lab.records import LabFileError, LabRecord
from curves import last_cycle, secant_modulus, toe_corrected_strain, toe_length

DATA = BAM
MIXES = ("M01", "M02", "M03")


@pytest.fixture(scope="module")
def bam(tmp_path_factory):
    """run_lab over the three mixes, once: (summary, output folder)."""
    out = tmp_path_factory.mktemp("lab")
    return run_lab([DATA / m for m in MIXES], out), out


def by_file(rows: list[dict], name: str) -> dict:
    """The row (specimens.csv or lab_summary.json) of the BAM file ``name`` (e.g. 'M01/cube-7d-W01.dat')."""
    return next(r for r in rows if Path(r["file"]) == DATA / name)


def raw_rows(path: Path, column: str) -> list[float]:
    """The values of ``column`` in the data block of an MTS .dat, by plain string handling."""
    lines = path.read_text(encoding="latin-1").splitlines()
    names_at = max(i for i, l in enumerate(lines) if "Laufzeit" in l.split("\t"))
    k = lines[names_at].split("\t").index(column)
    return [float(l.split("\t")[k].replace(",", ".")) for l in lines[names_at + 2:] if l.strip()]


# ---------------------------------------------------------------- (a) units and sign of each file type


@needs_bam
def test_mts_cube_in_newtons_and_metres_compression_positive():
    path = DATA / "M01" / "cube-7d-W01.dat"
    r = read_mts_dat(path)
    assert (r.kind, r.shape, r.mix, r.specimen, r.age_days) == ("cube", "cube", "M01", "W1", 7.0)
    assert r.side_m == pytest.approx(0.150) and r.height_m == pytest.approx(0.150)
    assert r.area_m2 == pytest.approx(0.0225) and r.mass_kg == pytest.approx(7.985)
    # first data row: 45349  0,4028675  35,75293  -0,0024795451  -16,820095  (d, d, s, mm, kN)
    assert r.time_s[0] == pytest.approx(35.75293, rel=1e-12)
    assert r.displacement_m[0] == pytest.approx(0.0024795451e-3, rel=1e-12)
    assert r.force_N[0] == pytest.approx(16820.095, rel=1e-12)
    k = int(np.argmax(r.force_N))
    assert r.force_N[k] == pytest.approx(1105.9701e3, rel=1e-9) and r.displacement_m[k] > 0.9e-3
    assert r.peak_force_detector_N == pytest.approx(1108.199e3)
    assert r.peak_force_detector_N >= r.force_N.max()


@pytest.mark.parametrize("name, force, diameter, height, peak_kN", [
    ("M01/cylinder-28d-Z02.dat", "Ch 1 Kraft", 98.9, 299.5, 387.02505),  # unit-less header; Sollwert, Kraft, Weg
    ("M03/cylinder-28d-Z01.dat", "Ch 1 Prüfkraft", 98.9, 299.9, 362.93188),  # "[mm]" header; Laufzeit first
])
@needs_bam
def test_mts_cylinders_both_layouts(name, force, diameter, height, peak_kN):
    r = read_mts_dat(DATA / name)
    assert (r.kind, r.shape, r.age_days) == ("cylinder", "cylinder", 28.0)
    assert r.diameter_m == pytest.approx(diameter * 1e-3) and r.height_m == pytest.approx(height * 1e-3)
    assert r.area_m2 == pytest.approx(math.pi * (diameter * 1e-3) ** 2 / 4)
    assert r.force_N.max() == pytest.approx(peak_kN * 1e3, rel=1e-9)
    assert np.allclose(r.force_N, -1e3 * np.array(raw_rows(DATA / name, force)), rtol=1e-12)
    assert np.allclose(r.displacement_m, -1e-3 * np.array(raw_rows(DATA / name, "Ch 1 Weg")), rtol=1e-12)
    assert r.displacement_m[np.argmax(r.force_N)] > 0.7e-3
    assert np.all(np.diff(r.time_s) > 0)


@needs_bam
def test_emod_csv_extensometers_in_metres_compression_positive():
    r = read_emod_csv(DATA / "M01" / "emod-run03.csv")
    assert (r.kind, r.test_run, r.tested_at) == ("emod", "Test Run 3", "19.03.2024 10:08:34")
    assert r.extensometer_names == ("1470533", "1470534", "1470535")  # the 4th channel (1281068) barely moves
    assert r.extensometers_m.shape == (3, len(r.force_N))
    # first data row: Laufzeit 125,44140625 s; Kraft -40,41028125 kN; Weg -0,00757277030061232 mm
    assert r.time_s[0] == pytest.approx(125.44140625) and r.force_N[0] == pytest.approx(40410.28125)
    assert r.displacement_m[0] == pytest.approx(0.00757277030061232e-3)
    k = int(np.argmax(r.force_N))
    assert r.force_N[k] == pytest.approx(134766.296875)
    assert np.all(r.extensometers_m[:, k] > 30e-6) and np.all(r.extensometers_m[:, k] < 40e-6)
    assert r.area_m2 is None and r.gauge_length_m is None  # geometry comes with the lab XML


@needs_bam
def test_lab_xml_in_si_compression_positive():
    x = read_lab_xml(DATA / "M01" / "emod-Z04.xml")
    assert (x["test_run"], x["tested_at"], x["specimen_id"], x["mix"], x["age_days"]) == (
        "Test Run 3", "19.03.2024 10:08:34", "Z4", "M01", 28.0)
    assert x["E_Pa"] == pytest.approx(37407.1801038422e6) and x["strength_Pa"] == pytest.approx(52.8e6)
    assert x["diameter_m"] == pytest.approx(0.0987) and x["length_m"] == pytest.approx(0.3021)
    assert x["gauge_length_m"] == pytest.approx(0.1) and x["mass_kg"] == pytest.approx(5.474)
    assert x["area_m2"] == pytest.approx(math.pi * 0.0987**2 / 4)
    # the lab's E is its own forces and strain: (upper - lower) / area / strain
    E = (x["upper_force_N"] - x["lower_force_N"]) / x["area_m2"] / x["strain_delta"]
    assert E == pytest.approx(x["E_Pa"], rel=1e-9)


# ---------------------------------------------------------------- (b) strength by hand


@needs_bam
@pytest.mark.parametrize("name", ["M01/cube-28d-W04.dat", "M02/cube-7d-W02.dat"])
def test_cube_strength_equals_hand_recomputation(bam, name):
    """Peak of -'Ch 1 Prüfkraft' [kN] over the nominal 150 mm x 150 mm (the header's Breite, which the reader uses)."""
    peak_N = max(-f for f in raw_rows(DATA / name, "Ch 1 Prüfkraft")) * 1e3
    by_hand = peak_N / (0.150 * 0.150)
    (result,) = process([read_record(DATA / name)])
    assert result.strength_Pa == pytest.approx(by_hand, rel=1e-12)
    assert result.record.area_m2 == pytest.approx(0.0225, rel=1e-12)
    row = by_file(list(csv.DictReader((bam[1] / "specimens.csv").open())), name)
    assert float(row["strength_Pa"]) == pytest.approx(by_hand, rel=1e-9)


# ---------------------------------------------------------------- (c) Etan50 and toe of a known curve


def synthetic(E=13e9, toe=0.1e-3, side=0.15, peak=40e6):
    """A cube curve: parabolic toe tangent to a line of slope E at 2 x toe, linear to 80 % of the peak, rounded top.

    The toe ends at E toe / side (8.7 MPa by default), below the Etan50 band (40-60 % of the peak).
    """
    k = E * side  # N/m: E A / h
    d1 = 2 * toe
    d = np.linspace(0, 2.2 * (toe + peak * side / E), 4001)
    F = np.where(d < d1, k * d**2 / (4 * toe), k * (d - toe))
    top = peak * side**2
    knee = 0.8 * top
    F = np.where(F > knee, knee + (top - knee) * np.tanh((F - knee) / (top - knee)), F)
    F = np.concatenate([F, [0.05 * top]])  # failure
    d = np.concatenate([d, [d[-1] + 1e-5]])
    return LabRecord(source=Path("synthetic.csv"), kind="plain", shape="cube", side_m=side, height_m=side,
                     displacement_m=d, force_N=F, time_s=np.arange(len(d), dtype=float))


def test_etan50_and_toe_of_synthetic_curve_recovered_exactly():
    rec = synthetic()
    (r,) = process([rec])
    assert r.E_tan50_crosshead_Pa == pytest.approx(13e9, rel=1e-9)
    assert r.toe_m == pytest.approx(0.1e-3, rel=1e-9)
    assert toe_length(rec.displacement_m, rec.force_N) == pytest.approx(0.1e-3, rel=1e-9)
    assert r.strength_Pa == pytest.approx(rec.force_N.max() / 0.15**2, rel=1e-12)
    linear = (rec.force_N > 0.3 * rec.force_N.max()) & (rec.force_N < 0.7 * rec.force_N.max())
    strain = toe_corrected_strain(rec.displacement_m, r.toe_m, 0.15)[linear]
    assert np.allclose(strain, rec.force_N[linear] / 0.15**2 / 13e9, rtol=1e-9)
    assert r.flags == []


def test_etan50_sees_a_different_slope_and_toe():
    (r,) = process([synthetic(E=30e9, toe=0.02e-3, side=0.1)])
    assert r.E_tan50_crosshead_Pa == pytest.approx(30e9, rel=1e-9) and r.toe_m == pytest.approx(0.02e-3, rel=1e-9)


# ---------------------------------------------------------------- (d) EN 12390-13 against the lab XML


RUNS = {  # run file -> the lab XML of the same run (same "Test Run N" and date)
    "M01/emod-run03.csv": "M01/emod-Z04.xml", "M01/emod-run05.csv": "M01/emod-Z05.xml",
    "M01/emod-run06.csv": "M01/emod-Z06.xml", "M02/emod-run07.csv": "M02/emod-Z04.xml",
    "M02/emod-run08.csv": "M02/emod-Z05.xml", "M02/emod-run09.csv": "M02/emod-Z06.xml",
    "M03/emod-run13.csv": "M03/emod-Z04.xml", "M03/emod-run14.csv": "M03/emod-Z05.xml",
}


@needs_bam
def test_runs_match_their_xml_by_run_name_and_date(bam):
    summary, _ = bam
    matched = {str(Path(c["file"]).relative_to(DATA)): str(Path(c["lab_xml"]).relative_to(DATA))
               for c in summary["e_modulus_check"]}
    assert matched == RUNS
    assert [Path(u["file"]).relative_to(DATA).as_posix() for u in summary["unmatched_lab_xml"]] == ["M03/emod-Z06.xml"]
    run12 = by_file(summary["specimens"], "M03/emod-run12.csv")  # no XML (M03 Z04 is run 13): no geometry
    assert "geometry_missing" in run12["flags"] and "extensometer_unstable" in run12["flags"]


@needs_bam
def test_en12390_13_modulus_from_extensometers_matches_xml_and_crosshead_is_lower(bam):
    summary, _ = bam
    checks = summary["e_modulus_check"]
    assert len(checks) == len(RUNS)
    for c in checks:
        assert abs(c["difference_percent"]) < 3.0, c
        assert c["within_tolerance"]
        assert c["E_secant_en12390_13_crosshead_Pa"] < c["E_secant_en12390_13_extensometer_Pa"]
        assert 0.4 < c["crosshead_over_extensometer"] < 0.6  # "about half" (README)


@needs_bam
def test_last_cycle_holds_are_the_lab_forces():
    """The detected holds of the last cycle carry the lab's upper and lower forces (within 0.3 %)."""
    rec = read_emod_csv(DATA / "M02" / "emod-run08.csv")
    xml = read_lab_xml(DATA / "M02" / "emod-Z05.xml")
    low, up = last_cycle(rec.force_N)
    assert rec.force_N[up].mean() == pytest.approx(xml["upper_force_N"], rel=3e-3)
    assert rec.force_N[low].mean() == pytest.approx(xml["lower_force_N"], rel=3e-3)
    assert low.stop <= up.start and rec.time_s[up][-1] - rec.time_s[up][0] > 10  # a hold, not a turning point
    E = secant_modulus(rec.force_N, rec.extensometers_m.mean(axis=0), xml["gauge_length_m"], xml["area_m2"],
                       (low, up))
    assert E == pytest.approx(xml["E_Pa"], rel=0.03)


def test_monotonic_test_has_no_cycles():
    assert last_cycle(synthetic().force_N) is None


# ---------------------------------------------------------------- (e) bad files


def dat_lines() -> list[str]:
    return (DATA / "M01" / "cube-7d-W01.dat").read_text(encoding="latin-1").splitlines()


def swap_time(lines, at):
    """Swap the times of the 1-based lines ``at`` and ``at + 1``."""
    a, b = lines[at - 1].split("\t"), lines[at].split("\t")
    a[2], b[2] = b[2], a[2]
    lines[at - 1], lines[at] = "\t".join(a), "\t".join(b)
    return lines


def bad_dat(kind: str) -> tuple[bytes, int]:
    """A broken copy of cube-7d-W01.dat (line 21 names, 22 units, 23 the first row) and the line to blame."""
    lines = dat_lines()
    text = lambda ls: ("\n".join(ls) + "\n").encode("latin-1")  # noqa: E731
    if kind == "empty":
        return b"", 1
    if kind == "truncated_row":
        return ("\n".join(lines[:30] + [lines[30][:12]])).encode("latin-1"), 31
    if kind == "truncated_before_peak":
        return text(lines[:100]), 100
    if kind == "truncated_header":
        return text(lines[:8]), 8
    if kind == "wrong_encoding":
        return ("\n".join(lines) + "\n").encode("utf-8"), 3
    if kind == "missing_column":
        return text(lines[:20] + [l.rsplit("\t", 1)[0] for l in lines[20:]]), 21
    if kind == "non_monotonic_time":
        return text(swap_time(lines, 50)), 51
    if kind == "unknown_unit":
        lines[21] = lines[21].replace("kN", "lbf")
        return text(lines), 22
    if kind == "header_unit":
        lines[7] = lines[7].replace("[mm]", "[in]")
        return text(lines), 8
    if kind == "header_number":
        lines[8] = lines[8].replace("150", "15O")
        return text(lines), 9
    raise KeyError(kind)


DAT_CASES = ["empty", "truncated_row", "truncated_before_peak", "truncated_header", "wrong_encoding",
             "missing_column", "non_monotonic_time", "unknown_unit", "header_unit", "header_number"]


@needs_bam
@pytest.mark.parametrize("kind", DAT_CASES)
def test_bad_dat_names_file_and_line(tmp_path, kind):
    content, line = bad_dat(kind)
    path = tmp_path / f"{kind}.dat"
    path.write_bytes(content)
    with pytest.raises(LabFileError) as e:
        read_record(path)
    assert e.value.line == line and str(path) in str(e.value) and f"line {line}:" in str(e.value)


def emod_text() -> str:
    return (DATA / "M01" / "emod-run03.csv").read_text(encoding="utf-8-sig")


@pytest.mark.parametrize("kind, line", [
    ("wrong_encoding", 1), ("utf16", 1), ("unknown_unit", 8), ("missing_column", 7), ("truncated_row", 40),
    ("non_monotonic_time", 21),
])
@needs_bam
def test_bad_emod_csv_names_file_and_line(tmp_path, kind, line):
    lines = emod_text().splitlines()
    if kind == "unknown_unit":
        lines[7] = lines[7].replace('"kN"', '"kip"')
    if kind == "missing_column":
        lines[6] = lines[6].replace('"Ch 1 Weg "', '"Ch 1 X "')
    if kind == "truncated_row":
        lines = lines[:39] + [lines[39][:30]]
    if kind == "non_monotonic_time":
        a, b = lines[19].split(";"), lines[20].split(";")
        a[1], b[1] = b[1], a[1]
        lines[19], lines[20] = ";".join(a), ";".join(b)
    text = "\n".join(lines) + "\n"
    data = {"wrong_encoding": text.encode("cp1252"), "utf16": text.encode("utf-16")}.get(
        kind, b"\xef\xbb\xbf" + text.encode("utf-8"))
    path = tmp_path / f"emod-{kind}.csv"
    path.write_bytes(data)
    with pytest.raises(LabFileError) as e:
        read_record(path)
    assert e.value.line == line and str(path) in str(e.value), str(e.value)


@needs_bam
def test_bad_xml_names_file_and_line(tmp_path):
    text = (DATA / "M01" / "emod-Z04.xml").read_text(encoding="utf-8")
    unit = tmp_path / "unit.xml"
    unit.write_text(text.replace("<Unit>N/mm²</Unit>", "<Unit>psi</Unit>", 1), encoding="utf-8")
    with pytest.raises(LabFileError, match=r"unit\.xml, line 29: unit 'psi' of 'Druckfestigkeit'"):
        read_lab_xml(unit)
    cut = tmp_path / "cut.xml"
    cut.write_text("\n".join(text.splitlines()[:40]), encoding="utf-8")
    with pytest.raises(LabFileError, match=r"cut\.xml, line \d+: not well-formed"):
        read_lab_xml(cut)


@needs_bam
def test_batch_goes_on_and_lists_bad_files(tmp_path):
    bad = {}
    for kind in ("empty", "wrong_encoding", "unknown_unit"):
        content, line = bad_dat(kind)
        (tmp_path / f"{kind}.dat").write_bytes(content)
        bad[f"{kind}.dat"] = line
    (tmp_path / "broken.xml").write_text("<a><b></a>", encoding="utf-8")
    bad["broken.xml"] = 1
    good = [DATA / "M02" / "cube-28d-W04.dat", DATA / "M02" / "emod-run07.csv", DATA / "M02" / "emod-Z04.xml"]
    out = tmp_path / "out"
    summary = run_lab(good + [tmp_path], out)
    assert {Path(b["file"]).name: b["line"] for b in summary["bad_files"]} == bad
    assert all(Path(b["file"]).name in b["error"] for b in summary["bad_files"])
    rows = list(csv.DictReader((out / "specimens.csv").open()))
    assert [Path(r["file"]).name for r in rows] == ["cube-28d-W04.dat", "emod-run07.csv"]
    assert float(rows[1]["E_lab_xml_Pa"]) == pytest.approx(40404.3259275986e6)
    assert json.loads((out / "lab_summary.json").read_text())["bad_files"] == summary["bad_files"]


# ---------------------------------------------------------------- (f) plain CSV + sidecar


def write_plain(folder: Path, stem: str, header: str, rows: list[tuple], sidecar: str | None, suffix=".toml"):
    path = folder / f"{stem}.csv"
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.12g}" for v in r) for r in rows) + "\n")
    if sidecar is not None:
        (folder / f"{stem}{suffix}").write_text(sidecar)
    return path


def test_plain_csv_with_toml_sidecar(tmp_path):
    rec = synthetic()
    rows = list(zip(rec.displacement_m, rec.force_N, rec.time_s))
    side = 'shape = "cube"\nside_m = 0.15\nage_days = 28\nplaten = "dry steel"\nmix = "paper"\n'
    path = write_plain(tmp_path, "lab", "displacement_m,force_N,time_s", rows, side)
    r = read_plain_csv(path)
    assert (r.kind, r.shape, r.side_m, r.height_m, r.age_days, r.platen, r.mix) == (
        "plain", "cube", 0.15, 0.15, 28.0, "dry steel", "paper")
    assert np.allclose(r.force_N, rec.force_N, rtol=1e-11) and np.allclose(r.time_s, rec.time_s)
    (res,) = process([r])
    assert res.E_tan50_crosshead_Pa == pytest.approx(13e9, rel=1e-9) and res.toe_m == pytest.approx(0.1e-3, rel=1e-9)


def test_plain_csv_json_sidecar_mm_kN_and_negative_compression(tmp_path):
    d = np.linspace(0, 2, 50)  # mm
    F = -np.minimum(100 * d, 150)  # kN, compression negative
    side = json.dumps({"shape": "cylinder", "diameter_m": 0.1, "height_m": 0.2, "age_days": 7})
    path = write_plain(tmp_path, "cyl", "displacement_mm,force_kN", list(zip(-d, F)), side, ".json")
    r = read_record(path)
    assert r.shape == "cylinder" and r.area_m2 == pytest.approx(math.pi * 0.1**2 / 4) and r.time_s is None
    assert r.force_N.max() == pytest.approx(150e3) and r.displacement_m.max() == pytest.approx(2e-3)


def test_plain_csv_without_sidecar_takes_geometry_from_overrides(tmp_path):
    rec = synthetic()
    path = write_plain(tmp_path, "bare", "displacement_m,force_N", list(zip(rec.displacement_m, rec.force_N)), None)
    assert read_plain_csv(path).area_m2 is None
    summary = run_lab([path], tmp_path / "out", overrides={"shape": "cube", "side_m": 0.15, "height_m": 0.15})
    row = next(csv.DictReader((tmp_path / "out" / "specimens.csv").open()))
    assert float(row["E_tan50_crosshead_Pa"]) == pytest.approx(13e9, rel=1e-9) and row["flags"] == ""
    assert summary["bad_files"] == []
    with pytest.raises(ValueError, match="unknown override"):
        run_lab([path], tmp_path / "out2", overrides={"sides": 0.1})
    with pytest.raises(ValueError, match=r"override height_m = -0.1: must be a number > 0 \(m\)"):
        run_lab([path], tmp_path / "out2", overrides={"height_m": -0.1})


@pytest.mark.parametrize("sidecar, line, match", [
    ('shape = "cube"\nage_days = 3\n', 1, "a cube needs side_m"),
    ('shape = "cube"\nside_m = -0.1\n', 2, "side_m"),
    ('shape = "sphere"\nside_m = 0.1\n', 1, "shape"),
    ('shape = "cube"\nside_m = 0.1\ncolour = "red"\n', 3, "colour"),
    ('shape = "cube\n', 1, "not valid TOML"),
])
def test_bad_sidecar_names_file_and_line(tmp_path, sidecar, line, match):
    path = write_plain(tmp_path, "s", "displacement_m,force_N", [(0, 0), (1e-3, 1e3)], sidecar)
    with pytest.raises(LabFileError, match=match) as e:
        read_plain_csv(path)
    assert e.value.path.name == "s.toml" and e.value.line == line


def test_plain_csv_bad_rows(tmp_path):
    path = write_plain(tmp_path, "t", "displacement_m,force_N,time_s", [(0, 0, 0), (1e-3, 1e3, 2), (2e-3, 2e3, 1)],
                       'shape = "cube"\nside_m = 0.1\n')
    with pytest.raises(LabFileError, match=r"t\.csv, line 4: time does not increase"):
        read_plain_csv(path)
    path.write_text("displacement_m,load_N\n0,0\n")
    with pytest.raises(LabFileError, match=r"line 1: missing column"):
        read_plain_csv(path)


# ---------------------------------------------------------------- (g) duplicate / aborted M01 Z0, outputs


@needs_bam
def test_m01_z0_duplicate_and_aborted_z01_are_flagged_and_left_out(bam):
    summary, out = bam
    z0 = by_file(summary["specimens"], "M01/cylinder-28d-Z0.dat")
    z01 = by_file(summary["specimens"], "M01/cylinder-28d-Z01.dat")
    assert "duplicate" in z0["flags"] and "header_inconsistent" in z0["flags"]  # its header names specimen Z1
    assert "aborted" in z01["flags"] and "duplicate" in z01["flags"]  # ends at 71 % of 210 kN, same specimen
    rows = list(csv.DictReader((out / "specimens.csv").open()))
    used = [float(by_file(rows, f"M01/cylinder-28d-Z0{i}.dat")["strength_Pa"]) for i in (2, 3)]
    cyl = summary["mixes"]["M01"]["cylinder 28d"]
    assert cyl["n"] == 4 and cyl["n_used"] == 2
    assert cyl["mean_strength_Pa"] == pytest.approx(np.mean(used), rel=1e-9)
    assert set(Path(f).name for f in cyl["excluded"]) == {"cylinder-28d-Z0.dat", "cylinder-28d-Z01.dat"}


@needs_bam
def test_outputs_one_row_per_file_and_a_plot_per_mix(bam):
    summary, out = bam
    rows = list(csv.DictReader((out / "specimens.csv").open()))
    assert len(rows) == summary["n_specimens"] == 37  # 18 cubes, 10 cylinders, 9 E-modulus runs
    for col in ("file", "mix", "age_days", "kind", "height_m", "area_m2", "peak_force_N", "strength_Pa",
                "E_tan50_crosshead_Pa", "E_tan50_extensometer_Pa", "E_secant_en12390_13_extensometer_Pa",
                "E_secant_en12390_13_crosshead_Pa", "E_lab_xml_Pa", "toe_m", "flags"):
        assert col in rows[0]
    assert summary["files"]["plots"] == [f"curves_{m}.png" for m in MIXES]
    for m in MIXES:
        assert (out / f"curves_{m}.png").stat().st_size > 20_000
    unflagged = [r for r in rows if not r["flags"] and r["kind"] == "cube"]
    assert all(0 < float(r["toe_m"]) < 0.5e-3 for r in unflagged)
    assert summary["bad_files"] == []


@needs_bam
def test_read_all_reads_a_folder(tmp_path):
    records, summaries, bad = read_all([DATA / "M03"])
    assert (len(records), len(summaries), bad) == (12, 3, [])
    records, unmatched = attach_lab_summaries(records, summaries)
    assert [s["test_run"] for s in unmatched] == ["Test Run 15"]


@needs_bam
def test_cli_lab_runs_a_mix_and_refuses_bad_input(tmp_path, capsys):
    from compare.cli import main

    assert main(["lab", str(DATA / "M02"), "--out", str(tmp_path / "ok")]) == 0
    assert "M02 cube 28d" in capsys.readouterr().out
    assert (tmp_path / "ok" / "specimens.csv").exists()
    for argv, words in ((["--side=-1"], ["side_m", "-1", "0 < side_m", "m"]), (["--shape", "sphere"], ["shape", "sphere"])):
        assert main(["lab", str(DATA / "M02"), *argv, "--out", str(tmp_path / "bad")]) == 2
        err = capsys.readouterr().err
        assert all(w in err for w in words) and not (tmp_path / "bad").exists()
    assert main(["lab", str(tmp_path / "missing"), "--out", str(tmp_path / "bad")]) == 2


@needs_bam
def test_the_checks_of_issue_21_flag_nothing_new_on_the_bam_records(bam):
    """No BAM record has an outlier sample, an implausible result or a date slip: the flagged ones are the three
    known since the readers were written."""
    summary, _ = bam
    flagged = {Path(s["file"]).relative_to(DATA).as_posix(): s["flags"] + s["warnings"]
               for s in summary["specimens"] if s["flags"] or s["warnings"]}
    assert flagged == {"M01/cylinder-28d-Z0.dat": ["header_inconsistent", "duplicate"],
                       "M01/cylinder-28d-Z01.dat": ["aborted", "duplicate"],
                       "M03/emod-run12.csv": ["extensometer_unstable", "geometry_missing"]}
