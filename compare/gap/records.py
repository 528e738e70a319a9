"""Lab records as diagnosis cases: their keys, the FEM specimen of their geometry, the features both sides have,
and which records are fitted and which held out."""

from __future__ import annotations

import fnmatch
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from compare.gap.basemodels import CurveBase, ElasticBase, Sim
from compare.gap.cases import Case
from compare.gap.features import NAMES, features, record_curve
from compare.gap.fem_responses import FemSpec

NU_DEFAULT = 0.2
"""Poisson's ratio of the FEM specimens (the records do not give it)."""
EXCLUDED_FLAGS = ("aborted", "duplicate", "geometry_missing", "cycles_not_found", "extensometer_unstable",
                  "header_inconsistent", "outlier", "implausible", "not_processed")
"""Lab records with any of these flags (``compare.lab.processing``) are left out, with the reason."""


def record_keys(paths: list[Path]) -> dict[Path, str]:
    """Each record's key: its file name, or as many parent folders as make it unique ('M01/cube-28d-W04.dat').

    Parameters
    ----------
    paths : list of Path
        The records' files.

    Returns
    -------
    dict of Path to str
        File to key.
    """
    paths = [Path(p) for p in paths]
    depth = 1
    while depth < 8:
        keys = ["/".join(p.parts[-depth:]) for p in paths]
        if len(set(keys)) == len(keys):
            break
        depth += 1
    return {p: "/".join(p.parts[-depth:]) for p in paths}


def select(paths: dict[str, str], patterns: list[str]) -> list[str]:
    """Keys of the records {key: path} whose key, file name or path (its end) matches any of ``patterns``
    (fnmatch).

    Parameters
    ----------
    paths : dict of str to str
        Record key to file path.
    patterns : list of str
        ``--train`` patterns.

    Returns
    -------
    list of str
        The keys chosen.

    Raises
    ------
    ValueError
        No record matches.
    """
    def hit(key: str, path: str, p: str) -> bool:
        return (fnmatch.fnmatch(key, p) or fnmatch.fnmatch(key.split("/")[-1], p)
                or fnmatch.fnmatch(path, p) or fnmatch.fnmatch(path, f"*/{p}"))

    chosen = [k for k, path in paths.items() if any(hit(k, path, p) for p in patterns)]
    if not chosen:
        raise ValueError(f"--train {patterns} matches none of the records ({', '.join(sorted(paths))})")
    return chosen


def fem_spec_of(record, nu: float) -> FemSpec:
    """The frictionless FEM specimen of a record's geometry (cube/prism: square section; cylinder).

    Parameters
    ----------
    record : LabRecord
        The record (geometry in m).
    nu : float
        Poisson's ratio (1).

    Returns
    -------
    FemSpec
        Aspect = height / side or diameter (1).

    Raises
    ------
    ValueError
        The shape or its dimensions are missing.
    """
    if record.shape in ("cube", "prism") and record.side_m and record.height_m:
        return FemSpec("prism", record.height_m / record.side_m, nu)
    if record.shape == "cylinder" and record.diameter_m and record.height_m:
        return FemSpec("cylinder", record.height_m / record.diameter_m, nu)
    raise ValueError(f"{record.source}: shape {record.shape!r} without its dimensions: no FEM specimen")


def lab_modulus(f: dict) -> float | None:
    """The modulus a record gives: its cycle modulus (EN 12390-13), else its Etan50 (Pa; None for neither).

    Parameters
    ----------
    f : dict
        ``features`` of the record (SI).

    Returns
    -------
    float or None
        The modulus (Pa).
    """
    return f.get("E_cycle_Pa") or f.get("E_tan50_Pa")


def usable_features(case: Case, only: tuple[str, ...] | None) -> tuple[str, ...]:
    """The features that the record and its model (at the starting guesses) both have.

    Parameters
    ----------
    case : Case
        The record and its model.
    only : tuple of str or None
        The features allowed (``--features``); None for all.

    Returns
    -------
    tuple of str
        Feature names, in the order of ``NAMES``.
    """
    model = features(case.base.curve([], case.E_guess, case.ucs_guess))
    return tuple(n for n in NAMES if case.lab_features.get(n) is not None and model.get(n) is not None
                 and (only is None or n in only))


def lab_cases(records: list, sim: Sim | None, train: list[str] | None, nu: float = NU_DEFAULT,
              only: tuple[str, ...] | None = None, table_folder: Path | None = None, backend=None,
              progress: Callable[[str], None] = print, extensometers: bool = True,
              ) -> tuple[list[Case], list[dict], list[str] | None]:
    """Cases of the usable records, the skipped ones with their reason, and the keys of the training records.

    Without ``sim``: a training record with extensometers is modelled by its
    measured strain; every other record by the frictionless FEM specimen of its
    geometry with its own modulus and its material's strength fitted.
    ``extensometers`` False hides them on every record.

    Parameters
    ----------
    records : list of LabRecord
        The records (SI, compression positive).
    sim : Sim or None
        The simulation given (``load_sim``); None for the FEM of each record's specimen.
    train : list of str or None
        ``--train`` patterns; None: every record is fitted (cross-validation for the held-out numbers).
    nu : float
        Poisson's ratio of the FEM specimens (1).
    only : tuple of str or None
        The features allowed; None for all.
    table_folder : Path or None
        The cache of a DEM's response tables.
    backend : Backend or None
        Where DEM runs execute.
    progress : callable
        Receives one-line progress messages.
    extensometers : bool
        Use the extensometers of the training records.

    Returns
    -------
    cases : list of Case
        The usable records.
    skipped : list of dict
        ``record`` and ``reason``.
    train_keys : list of str or None
        The training records' keys; None with ``train`` None.

    Raises
    ------
    ValueError
        ``train`` matches no record, or only records that were skipped.
    """
    from compare.lab.processing import process

    keys = record_keys([r.source for r in records])
    results = process(records)
    train_keys = None if train is None else set(select({k: str(p) for p, k in keys.items()}, train))
    cases, skipped = [], []
    for r, res in zip(records, results):
        key = keys[r.source]
        bad = [f for f in res.flags if f in EXCLUDED_FLAGS]
        if bad:
            skipped.append({"record": key, "reason": "; ".join(x for x in res.remarks if x.split(":")[0] in bad)
                            or ", ".join(bad)})
            continue
        try:
            lab = record_curve(r)
        except ValueError as e:
            skipped.append({"record": key, "reason": str(e)})
            continue
        lab_f = features(lab)
        group = f"{r.mix} {r.age_days:g}d" if r.mix and r.age_days is not None else key
        in_train = train_keys is None or key in train_keys
        def crosshead_case() -> Case:
            spec = fem_spec_of(r, nu)
            base = ElasticBase(spec, None, None, lab.stress_Pa, lab.failed, dict(lab.meta),
                               label=f"linear-elastic FEM {spec.kind} H/D = {spec.aspect:g}")
            return Case(key, lab, base, (), group, free_E=True, free_ucs=lab.failed, E_guess=lab_modulus(lab_f),
                        ucs_guess=lab_f.get("peak_stress_Pa"), record=r, lab_features=lab_f)

        if sim is None and extensometers and in_train and r.extensometers_m is not None and r.gauge_length_m:
            ext = replace(record_curve(r, "extensometers"), meta=dict(lab.meta), label="extensometers")
            base = CurveBase(ext, "measured", label="the specimen's measured strain (extensometers)")
            case = Case(key, lab, base, (), group, record=r, lab_features=lab_f)
            if train_keys is None:  # cross-validation: held out, its extensometers are hidden
                try:
                    variant = crosshead_case()
                except ValueError:
                    variant = None
                if variant is not None:
                    variant.use = usable_features(variant, only)
                    case.held_variant = variant if variant.use else None
        elif sim is None:
            case = crosshead_case()
        elif sim.kind == "fem":
            base = ElasticBase(sim.fem_spec, sim.E_Pa, sim.ucs_Pa, lab.stress_Pa, lab.failed, dict(lab.meta),
                               label=sim.description)
            case = Case(key, lab, base, (), group, record=r, lab_features=lab_f)
        else:
            curve0 = replace(sim.curve, meta=dict(lab.meta))
            base = CurveBase(curve0, sim.kind, sim.config, table_folder, backend, progress, label=sim.description)
            case = Case(key, lab, base, (), group, record=r, lab_features=lab_f)
        case.use = usable_features(case, only)
        if not case.use:
            skipped.append({"record": key, "reason": "no feature in common with the model"})
            continue
        cases.append(case)
    if train_keys is not None:
        train_keys = sorted(k for k in train_keys if any(c.key == k for c in cases))
        if not train_keys:
            raise ValueError(f"--train {train}: every record it selects was skipped")
    return cases, skipped, train_keys


def read_lab(paths: list[Path], overrides: dict | None = None) -> tuple[list, list[dict]]:
    """Records (with their lab XML attached) of the files and folders given, and the unreadable files.

    Parameters
    ----------
    paths : list of Path
        Lab files or folders.
    overrides : dict or None
        Fields the files do not give (``compare.lab.processing.fill_missing``: shape, lengths in m, age in days).

    Returns
    -------
    records : list of LabRecord
        The records (SI), the mix falling back to the folder's name.
    bad : list of dict
        ``file``, ``line`` and ``error`` of each unreadable file.
    """
    from compare.lab.processing import attach_lab_summaries, fill_missing, read_all

    records, summaries, bad = read_all([Path(p) for p in paths])
    records, _ = attach_lab_summaries(records, summaries)
    return [fill_missing(r, overrides or {}) for r in records], bad
