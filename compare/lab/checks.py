"""The flags one record shows by itself (aborted, an inconsistent header, an unstable extensometer, outlier
samples) and the specimens that several records share (duplicates). Definitions: docs/lab.md."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from compare.lab.plausibility import outliers
from compare.lab.records import LabRecord, specimen_id
from curves import failed, loading_start

DENSITY_KG_M3 = (1800.0, 2800.0)
"""Plausible density of normal concrete; outside it the header's geometry or mass is wrong."""
JUMP = 0.1
"""An extensometer step between two samples larger than this fraction of the channels' median range."""


def _jumping_channels(record: LabRecord) -> list[str]:
    """Extensometers with a step of JUMP x the channels' median 5-95 % range between two samples."""
    ext = record.extensometers_m[:, loading_start(record.force_N):]
    spread = np.median(np.percentile(ext, 95, axis=1) - np.percentile(ext, 5, axis=1))
    steps = np.abs(np.diff(ext, axis=1)).max(axis=1)
    return [n for n, s in zip(record.extensometer_names, steps) if s > JUMP * spread]


def specimen_checks(record: LabRecord) -> tuple[list[str], list[str]]:
    """Flags and their reasons that one record shows by itself (aborted, header, extensometers, outliers).

    Parameters
    ----------
    record : LabRecord
        The record.

    Returns
    -------
    flags : list of str
        ``aborted``, ``header_inconsistent``, ``extensometer_unstable``, ``outlier``.
    remarks : list of str
        One sentence per flag, with the numbers (kN, kg/m3).
    """
    flags, remarks = [], []
    F = record.force_N
    if record.kind in ("cube", "cylinder") and not failed(F):
        flags.append("aborted")
        remarks.append(f"aborted: the record ends at {100 * F[-1] / F.max():.0f} % of its peak load "
                       f"{F.max() / 1e3:.1f} kN without failing")
    area, h = record.area_m2, record.height_m
    if record.mass_kg and area and h:
        density = record.mass_kg / (area * h)
        if not DENSITY_KG_M3[0] <= density <= DENSITY_KG_M3[1]:
            flags.append("header_inconsistent")
            remarks.append(f"header_inconsistent: density {density:.0f} kg/m3 from the header's mass and geometry")
    named = specimen_id(record.source.stem)
    if record.specimen and named and named != record.specimen:
        flags.append("header_inconsistent")
        remarks.append(f"header_inconsistent: the header names specimen {record.specimen}, the file name {named}")
    if record.extensometers_m is not None and (jumps := _jumping_channels(record)):
        flags.append("extensometer_unstable")
        remarks.append(f"extensometer_unstable: steps between samples on channels {', '.join(jumps)}")
    if odd := outliers(record):
        flags.append("outlier")
        remarks += odd
    return flags, remarks


def duplicates(records: list[LabRecord]) -> dict[int, str]:
    """Index -> reason for each record whose specimen (mix, test, header label) appears in several records.

    Parameters
    ----------
    records : list of LabRecord
        The batch.

    Returns
    -------
    dict of int to str
        Index into ``records`` to the reason, naming every file of the specimen.
    """
    groups = defaultdict(list)
    for i, r in enumerate(records):
        if r.specimen:
            groups[(r.mix, r.kind, r.specimen)].append(i)
    reasons = {}
    for (mix, kind, label), members in groups.items():
        if len(members) > 1:
            where = "; ".join(f"{records[i].source.name} ({records[i].tested_at})" for i in members)
            for i in members:
                reasons[i] = f"duplicate: {mix} {kind} {label} is in {len(members)} records: {where}"
    return reasons
