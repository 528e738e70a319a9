"""Lab records processed as ISRM / EN 12390 practice: one result per specimen, means per mix.

Strength (EN 12390-3), Etan50 from crosshead and extensometers and the toe (ISRM, ``curves``), the stabilised
secant modulus of E-modulus runs (EN 12390-13) checked against the lab's XML, and the flags that keep a record
out of the means (aborted, duplicate, inconsistent header, missing geometry, unstable extensometer, no cycles,
outlier samples, implausible results, a record that could not be processed) and the warnings that do not.
Definitions: docs/lab.md.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from atomicfiles import json_ready, write_csv, write_json
from compare.lab.checks import duplicates, specimen_checks
from compare.lab.emod_files import read_lab_xml
from compare.lab.plausibility import implausible
from compare.lab.plots import plot_mix
from compare.lab.readers import read_record
from compare.lab.records import LabFileError, LabRecord, age_from_dates
from curves import BAND, HOLD_BAND, last_cycle, loading_start, secant_modulus, tangent_line, tangent_modulus

FILLABLE = ("shape", "side_m", "diameter_m", "height_m", "age_days", "mix", "gauge_length_m", "platen")
"""Record fields that ``overrides`` (the command line) may give where the files do not."""
LAB_SUFFIXES = (".dat", ".csv", ".xml")


@dataclass
class SpecimenResult:
    """The measures of one record (SI); None where a measure does not apply or cannot be taken."""

    record: LabRecord = field(repr=False)
    peak_force_N: float
    strength_Pa: float | None = None
    E_tan50_crosshead_Pa: float | None = None
    E_tan50_extensometer_Pa: float | None = None
    E_secant_en12390_13_extensometer_Pa: float | None = None
    E_secant_en12390_13_crosshead_Pa: float | None = None
    E_lab_xml_Pa: float | None = None
    toe_m: float | None = None
    flags: list[str] = field(default_factory=list)
    remarks: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def file(self) -> str:
        """The record's file, as text."""
        return str(self.record.source)

    @property
    def group(self) -> str:
        """Test and age, e.g. 'cube 28d'."""
        age = self.record.age_days
        return f"{self.record.kind} {age:g}d" if age is not None else self.record.kind


# ---------------------------------------------------------------- curve measures


def etan50(strain: np.ndarray, stress_Pa: np.ndarray) -> float:
    """Tangent modulus at 50 % of the peak stress (Pa), the same measure as the DEM's (``curves``).

    Parameters
    ----------
    strain : ndarray
        Strain, shortening positive (1).
    stress_Pa : ndarray
        Stress, compression positive (Pa).

    Returns
    -------
    float
        Etan50 (Pa).

    Raises
    ------
    ValueError
        Fewer than three points of the rising branch around 50 % of the peak.
    """
    return tangent_modulus(strain, stress_Pa)


# ---------------------------------------------------------------- records to results


def _lab_summary_of(records: list[LabRecord], summaries: list[dict]) -> dict[int, tuple[dict, bool]]:
    """Index of each E-modulus run to its summary and whether the dates agree: first by run name and date, then by
    the run name alone where one summary of that name is left."""
    free, match = list(summaries), {}
    for dated in (True, False):
        for i, r in enumerate(records):
            if r.kind != "emod" or i in match:
                continue
            hits = [s for s in free if s["test_run"] == r.test_run and (not dated or s["tested_at"] == r.tested_at)]
            if hits and (dated or len(hits) == 1):
                match[i] = (hits[0], dated)
                free = [s for s in free if s is not hits[0]]
    return match


def attach_lab_summaries(records: list[LabRecord], summaries: list[dict]) -> tuple[list[LabRecord], list[dict]]:
    """E-modulus runs with their lab XML (same run name; the date where several share it): geometry, gauge length,
    mix, age, lab E. A run matched by its name whose XML gives another date gets the warning ``xml_date_differs``
    (its age is counted to the run's own date).

    Parameters
    ----------
    records : list of LabRecord
        The records of the batch; those that are not E-modulus runs pass unchanged.
    summaries : list of dict
        ``read_lab_xml`` results.

    Returns
    -------
    records : list of LabRecord
        The records, the matched runs with their XML's fields where the run had none (m, kg, days).
    unmatched : list of dict
        The summaries that no run matched.
    """
    match, out = _lab_summary_of(records, summaries), []
    for i, r in enumerate(records):
        if i not in match:
            out.append(r)
            continue
        s, dated = match[i]
        notes, warnings = r.notes, r.warnings
        if s["extensometers"] and set(s["extensometers"]) != set(r.extensometer_names):
            notes += (f"extensometers used {list(r.extensometer_names)}, the lab XML names {s['extensometers']}",)
        if not dated and r.tested_at and s["tested_at"]:
            warnings += ("xml_date_differs",)
            differs = (f"xml_date_differs: the run {r.test_run!r} is dated {r.tested_at}, its lab XML "
                       f"{Path(s['source']).name} {s['tested_at']} (matched by the run name; age from the run's date)")
            notes += (differs,)
        age = age_from_dates(s["specimen"], r.tested_at) if r.tested_at and s["specimen"] else s["age_days"]
        out.append(replace(
            r, lab_summary=s, shape=r.shape or "cylinder", diameter_m=r.diameter_m or s["diameter_m"],
            height_m=r.height_m or s["length_m"], mass_kg=r.mass_kg or s["mass_kg"],
            gauge_length_m=r.gauge_length_m or s["gauge_length_m"], mix=r.mix or s["mix"],
            specimen=r.specimen or s["specimen_id"], age_days=r.age_days if r.age_days is not None else age,
            notes=notes, warnings=warnings,
        ))
    return out, [s for s in summaries if not any(s is m for m, _ in match.values())]


def fill_missing(record: LabRecord, overrides: dict) -> LabRecord:
    """Fields the files did not give, from ``overrides`` (FILLABLE); the mix falls back to the folder's name.

    Parameters
    ----------
    record : LabRecord
        The record.
    overrides : dict
        ``FILLABLE`` fields: lengths in m (> 0), ``age_days`` in days (> 0), texts.

    Returns
    -------
    LabRecord
        A copy with the missing fields filled.

    Raises
    ------
    ValueError
        An unknown override, or a length or age that is not a number > 0.
    """
    unknown = set(overrides) - set(FILLABLE)
    if unknown:
        raise ValueError(f"unknown override(s) {sorted(unknown)} (known: {', '.join(FILLABLE)})")
    for k, v in overrides.items():
        if (k.endswith("_m") or k == "age_days") and not (isinstance(v, (int, float)) and v > 0):
            raise ValueError(f"override {k} = {v!r}: must be a number > 0 ({'d' if k == 'age_days' else 'm'})")
    given = {k: v for k, v in overrides.items() if getattr(record, k) is None}
    if record.mix is None and "mix" not in given:
        given["mix"] = record.source.parent.name
    return replace(record, **given)


def analyse(record: LabRecord, flags: list[str], remarks: list[str]) -> SpecimenResult:
    """Strength, Etan50 (crosshead, extensometers), toe, EN 12390-13 secant moduli of one record.

    Parameters
    ----------
    record : LabRecord
        The record (SI, compression positive).
    flags : list of str
        Its flags so far; ``geometry_missing`` and ``cycles_not_found`` are added here.
    remarks : list of str
        Their reasons.

    Returns
    -------
    SpecimenResult
        Stresses and moduli in Pa, the toe in m; None where a measure cannot be taken (the reason in ``remarks``).
    """
    F, d, A, h = record.force_N, record.displacement_m, record.area_m2, record.height_m
    res = SpecimenResult(record=record, peak_force_N=float(F.max()), flags=flags, remarks=remarks + list(record.notes),
                         warnings=list(record.warnings))
    if record.lab_summary:
        res.E_lab_xml_Pa = record.lab_summary["E_Pa"]
    elif record.kind == "emod":
        res.remarks.append(f"no lab XML for {record.test_run} ({record.tested_at})")
    if not (A and h):
        flags.append("geometry_missing")
        res.remarks.append("geometry_missing: no area or height in the file, its sidecar/XML or the command line")
        return res
    try:
        slope, intercept = tangent_line(d, F)
        res.E_tan50_crosshead_Pa = slope * h / A
        if record.kind != "emod":
            res.toe_m = -intercept / slope
            if F[loading_start(F)] > 0.05 * F.max():
                res.remarks.append(f"the record starts loaded ({F[loading_start(F)] / A / 1e6:.1f} MPa): seating "
                                   "before it is not recorded and the toe is measured from its first displacement")
    except ValueError as e:
        res.remarks.append(f"no crosshead Etan50: {e}")
    ext = record.extensometers_m.mean(axis=0) if record.extensometers_m is not None else None
    if ext is not None and record.gauge_length_m:
        try:
            res.E_tan50_extensometer_Pa = etan50(ext / record.gauge_length_m, F / A)
        except ValueError as e:
            res.remarks.append(f"no extensometer Etan50: {e}")
    if record.kind != "emod":
        res.strength_Pa = res.peak_force_N / A
        return res
    cycle = last_cycle(F)
    if cycle is None:
        flags.append("cycles_not_found")
        res.remarks.append("cycles_not_found: fewer than two upper-load holds")
        return res
    res.E_secant_en12390_13_crosshead_Pa = secant_modulus(F, d, h, A, cycle)
    if ext is not None and record.gauge_length_m:
        res.E_secant_en12390_13_extensometer_Pa = secant_modulus(F, ext, record.gauge_length_m, A, cycle)
    return res


def checked(record: LabRecord, flags: list[str], remarks: list[str]) -> SpecimenResult:
    """``analyse`` of a record whose samples are all finite, with the ``implausible`` flag for results outside the
    ranges of concrete and mortar (``compare.lab.plausibility``).

    Parameters
    ----------
    record : LabRecord
        The record (SI, compression positive).
    flags : list of str
        Its flags so far.
    remarks : list of str
        Their reasons.

    Returns
    -------
    SpecimenResult
        As ``analyse`` (Pa, m).

    Raises
    ------
    ValueError
        A NaN or inf load or crosshead sample.
    """
    for name, x in (("load", record.force_N), ("crosshead", record.displacement_m)):
        if not np.isfinite(x).all():
            raise ValueError(f"{name} not finite at sample {int(np.flatnonzero(~np.isfinite(x))[0]) + 1}")
    res = analyse(record, flags, remarks)
    k, h = int(np.argmax(record.force_N)), record.height_m
    strain = record.displacement_m[k] / h if record.kind != "emod" and h else None
    if odd := implausible({m: getattr(res, m) for m in MEASURES}, strain):
        res.flags.append("implausible")
        res.remarks.extend(odd)
    return res


def process(records: list[LabRecord]) -> list[SpecimenResult]:
    """One result per record, with the flags of each record and of duplicated specimens. A record that cannot be
    processed gets the flag ``not_processed`` with the error, and the batch goes on.

    Parameters
    ----------
    records : list of LabRecord
        The batch.

    Returns
    -------
    list of SpecimenResult
        In the order of ``records``.
    """
    dup = duplicates(records)
    results = []
    for i, r in enumerate(records):
        try:
            flags, remarks = specimen_checks(r)
            if i in dup:
                flags.append("duplicate")
                remarks.append(dup[i])
            results.append(checked(r, flags, remarks))
        except Exception as e:  # noqa: BLE001 - one record that breaks the processing must not stop the batch
            results.append(SpecimenResult(record=r, peak_force_N=math.nan, flags=["not_processed"],
                                          remarks=[f"not_processed: {r.source}: {type(e).__name__}: {e}"]))
    return results


# ---------------------------------------------------------------- per-mix summary

MEASURES = ("strength_Pa", "E_tan50_crosshead_Pa", "E_tan50_extensometer_Pa", "E_secant_en12390_13_extensometer_Pa",
            "E_secant_en12390_13_crosshead_Pa", "E_lab_xml_Pa", "toe_m")


def _mean(values: list) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def mix_means(results: list[SpecimenResult]) -> dict:
    """Per mix and group (test + age): means of each measure over the unflagged specimens.

    Parameters
    ----------
    results : list of SpecimenResult
        The batch.

    Returns
    -------
    dict
        Mix to group to ``n``, ``n_used``, ``excluded``, ``mean_<measure>`` (Pa; toe m) and ``std_strength_Pa``
        (Pa); per mix also ``cube_over_cylinder_strength_28d`` (1) where both were tested.
    """
    mixes = defaultdict(lambda: defaultdict(list))
    for r in results:
        mixes[r.record.mix][r.group].append(r)
    out = {}
    for mix, groups in sorted(mixes.items()):
        out[mix] = {}
        for group, members in sorted(groups.items()):
            good = [r for r in members if not r.flags]
            strengths = [r.strength_Pa for r in good if r.strength_Pa is not None]
            out[mix][group] = {
                "n": len(members), "n_used": len(good),
                "excluded": {r.file: r.flags for r in members if r.flags},
                **{f"mean_{m}": _mean([getattr(r, m) for r in good]) for m in MEASURES},
                "std_strength_Pa": float(np.std(strengths, ddof=1)) if len(strengths) > 1 else None,
            }
        cube, cyl = out[mix].get("cube 28d", {}), out[mix].get("cylinder 28d", {})
        if cube.get("mean_strength_Pa") and cyl.get("mean_strength_Pa"):
            out[mix]["cube_over_cylinder_strength_28d"] = cube["mean_strength_Pa"] / cyl["mean_strength_Pa"]
    return out


def e_modulus_check(results: list[SpecimenResult], tolerance: float = 0.03) -> list[dict]:
    """EN 12390-13 modulus from the raw extensometers against the lab's XML, and the crosshead's beside it.

    Parameters
    ----------
    results : list of SpecimenResult
        The batch; E-modulus runs with a lab XML are checked.
    tolerance : float
        Allowed relative difference from the XML's E (1).

    Returns
    -------
    list of dict
        Per run: the moduli (Pa), ``difference_percent`` (%), ``within_tolerance`` and ``crosshead_over_extensometer``
        (1).
    """
    rows = []
    for r in results:
        ext, lab, cross = r.E_secant_en12390_13_extensometer_Pa, r.E_lab_xml_Pa, r.E_secant_en12390_13_crosshead_Pa
        if r.record.kind != "emod" or ext is None or lab is None:
            continue
        rows.append({
            "file": r.file, "lab_xml": r.record.lab_summary["source"], "test_run": r.record.test_run,
            "E_secant_en12390_13_extensometer_Pa": ext, "E_lab_xml_Pa": lab,
            "difference_percent": 100 * (ext / lab - 1), "within_tolerance": abs(ext / lab - 1) <= tolerance,
            "E_secant_en12390_13_crosshead_Pa": cross,
            "crosshead_over_extensometer": cross / ext if cross is not None else None,
        })
    return rows


# ---------------------------------------------------------------- outputs

COLUMNS = ("file", "mix", "specimen", "age_days", "kind", "shape", "side_m", "diameter_m", "height_m", "area_m2",
           "peak_force_N", "peak_force_detector_N", *MEASURES, "flags", "warnings")
RESULT_COLUMNS = ("peak_force_N", *MEASURES)


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return value if isinstance(value, str) else f"{value:.10g}"


def specimen_row(r: SpecimenResult) -> list[str]:
    """One specimens.csv row: measures from the result, the specimen from its record.

    Parameters
    ----------
    r : SpecimenResult
        The result.

    Returns
    -------
    list of str
        The cells in ``COLUMNS`` order (SI units; '' for None).
    """
    def value(c: str):
        if c in ("flags", "warnings"):
            return ";".join(getattr(r, c))
        return r.file if c == "file" else getattr(r if c in RESULT_COLUMNS else r.record, c)

    return [_cell(value(c)) for c in COLUMNS]


def lab_files(paths: list[Path]) -> list[Path]:
    """The files given, with each folder expanded to its .dat, .csv and .xml files (sorted).

    Parameters
    ----------
    paths : list of Path
        Files or folders (searched recursively).

    Returns
    -------
    list of Path
        The files.
    """
    files = []
    for p in map(Path, paths):
        files += sorted(f for f in p.rglob("*") if f.suffix.lower() in LAB_SUFFIXES) if p.is_dir() else [p]
    return files


def read_all(paths: list[Path]) -> tuple[list[LabRecord], list[dict], list[dict]]:
    """Records, lab XML summaries and the bad files (file, line, error) of a batch: a bad file does not stop it.

    Parameters
    ----------
    paths : list of Path
        Files or folders.

    Returns
    -------
    records : list of LabRecord
        The ``.dat`` and ``.csv`` records read.
    summaries : list of dict
        The ``.xml`` summaries read (``read_lab_xml``).
    bad : list of dict
        ``file``, ``line`` (None for an OS error), ``step`` ('reading') and ``error`` of each file that could not be
        read.
    """
    records, summaries, bad = [], [], []
    for p in lab_files(paths):
        try:
            if p.suffix.lower() == ".xml":
                summaries.append(read_lab_xml(p))
            else:
                records.append(read_record(p))
        except LabFileError as e:
            bad.append({"file": str(p), "line": e.line, "step": "reading", "error": str(e)})
        except OSError as e:
            bad.append({"file": str(p), "line": None, "step": "reading", "error": f"{p}: {e.strerror}"})
    return records, summaries, bad


def run_lab(paths: list[Path], out: Path, overrides: dict | None = None, keep_results: bool = False):
    """Read, process and write a batch of lab files: specimens.csv, lab_summary.json, curves_<mix>.png.

    Parameters
    ----------
    paths : list of Path
        Lab files or folders.
    out : Path
        The output folder.
    overrides : dict or None
        The fields (``FILLABLE``: lengths in m, age in days) that the files do not give, as the command line does.
    keep_results : bool
        Also return the per-specimen results with their records.

    Returns
    -------
    dict or (dict, list of SpecimenResult)
        The summary written to lab_summary.json (SI units), and the results with ``keep_results``.

    Raises
    ------
    ValueError
        A bad override (``fill_missing``).
    """
    out = Path(out)
    records, summaries, bad = read_all(paths)
    records, unmatched = attach_lab_summaries(records, summaries)
    records = [fill_missing(r, overrides or {}) for r in records]
    results = process(records)
    write_csv(out / "specimens.csv", COLUMNS, [specimen_row(r) for r in results])
    by_mix = defaultdict(list)
    for r in results:
        by_mix[r.record.mix].append(r)
    plots = []
    for mix, rs in sorted(by_mix.items()):
        png, failed = plot_mix(mix, rs, out / f"curves_{mix}.png")
        plots.append(png.name)
        bad += failed
    summary = {
        "n_files": len(records) + len(summaries) + len(bad), "n_specimens": len(results),
        "mixes": mix_means(results),
        "e_modulus_check": e_modulus_check(results),
        "unmatched_lab_xml": [{"file": s["source"], "test_run": s["test_run"], "tested_at": s["tested_at"]}
                              for s in unmatched],
        "specimens": [{"file": r.file, "group": r.group, "flags": r.flags, "warnings": r.warnings,
                       "remarks": r.remarks} for r in results],
        "bad_files": bad,
        "files": {"specimens": "specimens.csv", "plots": plots},
        "methods": {
            "strength": "EN 12390-3: largest sampled load / area (cube: header Breite^2; cylinder: pi d^2/4)",
            "E_tan50": f"ISRM: least-squares slope at 50 +- {100 * BAND:g} % of the peak on the first rising branch",
            "toe": "tangent at 50 % of the peak extended to zero load: intercept on the displacement axis (m)",
            "E_secant_en12390_13": f"last cycle: mean of the upper hold minus mean of the lower hold before it "
                                   f"(holds within {100 * HOLD_BAND:g} % of the load range)",
        },
    }
    summary = json_ready(summary)
    write_json(out / "lab_summary.json", summary)
    return (summary, results) if keep_results else summary


def flagged_lines(summary: dict) -> list[str]:
    """One terminal line per specimen that is left out of the means (its flags) or has a warning, with the reasons.

    Parameters
    ----------
    summary : dict
        ``run_lab``'s summary.

    Returns
    -------
    list of str
        ``excluded FILE: reason; ...`` or ``warning FILE: reason``.
    """
    lines = []
    for sp in summary["specimens"]:
        names = sp["flags"] + sp.get("warnings", [])
        if names:
            why = [x for x in sp["remarks"] if x.split(":")[0] in names] or names
            lines.append(f"{'excluded' if sp['flags'] else 'warning'} {sp['file']}: {'; '.join(why)}")
    return lines
