"""The diagnosis checked on E-modulus runs whose extensometers it does not see: the machine compliance (and
seating) fitted on some runs (with their extensometers), each held-out run's specimen modulus recovered from its
crosshead curve alone and compared with the lab's own extensometer modulus; for a split, leave one out, and with
every extensometer hidden (docs/diagnosis.md)."""

from __future__ import annotations

import glob
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from atomicfiles import write_json
from compare.gap.diagnose import diagnose, public
from compare.gap.records import EXCLUDED_FLAGS, read_lab, record_keys
from compare.lab.processing import lab_files, process
from compare.runs import provenance


def emod_runs(paths: list[Path]) -> tuple[list, list[Path]]:
    """The E-modulus runs among the files (``kind == 'emod'``, whatever their names) with their lab XML attached,
    and the files to diagnose: those runs and every lab XML (the summaries they are matched to).

    Parameters
    ----------
    paths : list of Path
        Lab files or folders.

    Returns
    -------
    runs : list of LabRecord
        The E-modulus runs (SI).
    files : list of Path
        The runs' files and every lab XML.
    """
    records, _ = read_lab(paths)
    runs = [r for r in records if r.kind == "emod"]
    summaries = [p for p in lab_files(paths) if p.suffix.lower() == ".xml"]
    return runs, [r.source for r in runs] + summaries


def first_of_each_mix(runs: list, keys: dict[Path, str]) -> list[str]:
    """Keys of the first usable run (by key) of each mix (``LabRecord.mix``; runs without one count as one mix).

    Parameters
    ----------
    runs : list of LabRecord
        The E-modulus runs.
    keys : dict of Path to str
        File to record key (``record_keys``).

    Returns
    -------
    list of str
        The keys, sorted.
    """
    usable = [r for r, res in zip(runs, process(runs)) if not set(res.flags) & set(EXCLUDED_FLAGS)]
    first = {}
    for r in sorted(usable, key=lambda r: keys[r.source]):
        first.setdefault(r.mix or "(no mix)", keys[r.source])
    return sorted(first.values())


def _errors(result: dict, keys: list[str]) -> dict:
    rows = {k: result["specimens"][k] for k in keys if result["specimens"][k].get("E_specimen_vs_lab_xml_pct")
            is not None}
    err = np.array([r["E_specimen_vs_lab_xml_pct"] for r in rows.values()])
    per = {k: {"E_specimen_Pa": r["E_specimen_Pa"], "standard_error_Pa": r["E_specimen_standard_error_Pa"],
               "E_specimen_interval_90_Pa": r.get("E_specimen_interval_90_Pa"),
               "E_specimen_interval_basis": r.get("E_specimen_interval_basis"),
               "inside_interval_90": _inside(r.get("E_specimen_interval_90_Pa"), r["E_lab_xml_Pa"]),
               "E_lab_xml_Pa": r["E_lab_xml_Pa"], "error_pct": r["E_specimen_vs_lab_xml_pct"],
               "E_crosshead_Pa": r["E_crosshead_Pa"]} for k, r in rows.items()}
    return {
        "per_record": per, **coverage(per),
        "mean_error_pct": float(err.mean()) if len(err) else None,
        "rms_error_pct": float(np.sqrt(np.mean(err**2))) if len(err) else None,
        "max_abs_error_pct": float(np.abs(err).max()) if len(err) else None,
    }


def _inside(interval: list | None, E: float) -> bool | None:
    return None if not interval else bool(interval[0] <= E <= interval[1])


def coverage(per_record: dict) -> dict:
    """The share of records whose extensometer modulus lies inside the stated 90 % interval of their specimen
    modulus, with the count and its Clopper-Pearson 90 % interval.

    Parameters
    ----------
    per_record : dict
        Record key to ``inside_interval_90`` (None: no interval stated).

    Returns
    -------
    dict
        ``inside_90_count``, ``with_interval_count``, ``records``, ``inside_90_pct`` (%) and
        ``inside_90_clopper_pearson_pct`` (%).
    """
    from compare.gap.validate.coverage import clopper_pearson

    judged = [v["inside_interval_90"] for v in per_record.values() if v.get("inside_interval_90") is not None]
    k, n = sum(judged), len(judged)
    lo, hi = clopper_pearson(k, n) if n else (None, None)
    return {"inside_90_count": k, "with_interval_count": n, "records": len(per_record),
            "inside_90_pct": 100 * k / n if n else None,
            "inside_90_clopper_pearson_pct": [100 * lo, 100 * hi] if n else None}


def fitted_effect(result: dict) -> dict | None:
    """The diagnosed effect of a diagnosis result and its parameters, or None where none is diagnosed.

    Parameters
    ----------
    result : dict
        A ``diagnose`` result.

    Returns
    -------
    dict or None
        ``effect`` and ``params`` (values in the parameters' units).
    """
    best = result["candidates"][0] if result["verdict"]["diagnosed"] else None
    return {"effect": best["effect"], "params": best["params"]} if best else None


def emod_check(paths: list[Path], out: Path, train: list[str] | None = None,
               progress: Callable[[str], None] = print) -> dict:
    """E_specimen from the crosshead curve (extensometers hidden) against the lab XML (docs/diagnosis.md).

    ``train``: patterns of the training runs (default: the first usable run
    of each mix, ``LabRecord.mix`` from the lab XML, by key). The runs are
    found by their content (``kind == 'emod'``), not their names. Writes
    ``emod_check.json`` and the diagnosis of the split into ``out/split``.

    Parameters
    ----------
    paths : list of Path
        Lab files or folders with the E-modulus runs and their XML.
    out : Path
        The output folder.
    train : list of str or None
        Patterns of the training runs; None for the first usable run of each mix.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    dict
        The content of ``emod_check.json``: ``split``, ``leave_one_out`` (per record E_specimen and E_lab_xml in Pa,
        errors in %) and ``all_extensometers_hidden``.

    Raises
    ------
    ValueError
        No usable record, or a ``train`` pattern that selects none (``diagnose``).
    """
    start = time.perf_counter()
    out = Path(out)
    runs, files = emod_runs(paths)
    keys = record_keys([r.source for r in runs])
    if train is None:
        train = [glob.escape(k) for k in first_of_each_mix(runs, keys)]
    progress(f"emod check: {len(runs)} runs, training on {', '.join(train)}")
    split = diagnose(files, train=train, out=out / "split", progress=progress)
    held = split["records"]["held_out"]
    loo = {}
    usable = split["records"]["train"] + held
    for k in usable:
        progress(f"emod check, leave one out: {k}")
        r = diagnose(files, train=[x for x in usable if x != k], progress=lambda _: None, uncertainty=False)
        loo[k] = {"fit": fitted_effect(r), **_errors(r, [k])["per_record"].get(k, {})}
    errs = np.array([v["error_pct"] for v in loo.values() if "error_pct" in v])
    loo_coverage = coverage({k: v for k, v in loo.items() if "error_pct" in v})
    hidden = diagnose(files, train=None, progress=lambda _: None, extensometers=False)
    result = {
        "split": {"train": split["records"]["train"], "held_out": held, "fit": fitted_effect(split),
                  "verdict": split["verdict"]["text"], **_errors(split, held),
                  "held_out_shrink_pct": split["candidates"][0]["held_out_shrink_pct"] if split["candidates"] else None},
        "leave_one_out": {"per_record": loo, "mean_error_pct": float(errs.mean()) if len(errs) else None,
                          "rms_error_pct": float(np.sqrt(np.mean(errs**2))) if len(errs) else None,
                          "max_abs_error_pct": float(np.abs(errs).max()) if len(errs) else None,
                          **loo_coverage},
        "all_extensometers_hidden": {"verdict": hidden["verdict"]["text"], "messages": hidden["messages"]},
        "skipped_records": split["skipped_records"],
        "method": "crosshead curve of each held-out run (extensometers hidden) corrected for the machine compliance "
                  "and seating fitted on the training runs; E_specimen = EN 12390-13 secant of the corrected curve; "
                  "compared with the lab XML's extensometer modulus",
        "run_time_s": time.perf_counter() - start,
        "provenance": provenance(),
    }
    result = public(result)
    write_json(out / "emod_check.json", result)
    return result
