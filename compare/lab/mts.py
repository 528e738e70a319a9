"""The MTS793 text export (``.dat``) of a strength test: Latin-1, tab-separated, the decimal separator of its
signature line, a header block of specimen fields, then data blocks with their names and units lines (the
machine's peak detector and the sampled channels; docs/lab.md)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare.lab.records import (
    HEADER_UNITS,
    LabFileError,
    LabRecord,
    Table,
    check_time,
    compression_positive,
    latin1_lines,
    mix_id,
    record_age,
    specimen_id,
)

NOT_GIVEN = ("", "-", "--", "—", "–")
"""Header values that mean "not given" (the lab writes ``-`` for a field that does not apply)."""


@dataclass
class _HeaderFields:
    """The header block's fields (raw text) with their line numbers, read in SI on demand."""

    path: Path
    values: dict[str, str]
    lines: dict[str, int]
    unitless: list[str] = field(default_factory=list)
    unread: dict[str, tuple[int, str]] = field(default_factory=dict)

    def si(self, key: str, unit: str) -> float | None:
        """Field 'Key [unit]' (or a unit-less 'Key', read in ``unit`` and remembered) in SI; None where it is absent
        or not given (``NOT_GIVEN``). A value that is not a number is kept in ``unread`` (the error naming its line)
        and read as None: whether the record needs it is for the caller to say (``need``)."""
        for name, value in self.values.items():
            m = re.fullmatch(rf"{key}(?:\s*\[(.+)\])?", name)
            if not m or value.strip() in NOT_GIVEN:
                continue
            if not m[1]:
                self.unitless.append(name)
            if (m[1] or unit) not in HEADER_UNITS:
                raise LabFileError(self.path, self.lines[name], f"unit {m[1]!r} of header field {name!r} not "
                                   f"recognised (known: {', '.join(HEADER_UNITS)})")
            try:
                return float(value.replace(",", ".")) * HEADER_UNITS[m[1] or unit]
            except ValueError:
                self.unread[key] = (self.lines[name], f"header field {name!r}: cannot read {value!r} as a number")
                return None
        return None

    def need(self, keys: tuple[str, ...], shape: str | None) -> list[str]:
        """Raise the error of the first of ``keys`` (the fields the record needs) that could not be read; a note for
        each other field that could not be read (not needed by a ``shape``, so not used)."""
        for key in keys:
            if key in self.unread:
                raise LabFileError(self.path, *self.unread[key])
        needed_by = f" for a {shape}" if shape else ""
        return [f"{message} (line {line}): not needed{needed_by}, not used" for line, message in self.unread.values()]


def _mts_header(lines: list[str], path: Path) -> tuple[_HeaderFields, int]:
    """The header block's fields and the index of the line after the block."""
    start = next((i for i, l in enumerate(lines) if l.startswith("Bediener Information")), None)
    if start is None:
        raise LabFileError(path, 2, "no header block ('Bediener Information')")
    first = [f for f in lines[start].split("\t") if f.strip()]
    header = _HeaderFields(path, {"title": first[1] if len(first) > 1 and first[1] != "Zeit:" else "",
                                  "started": first[-1]}, {"title": start + 1, "started": start + 1})
    for i in range(start + 1, len(lines)):
        if lines[i].startswith("Bediener Information Ende"):
            return header, i + 1
        key, _, value = lines[i].partition("\t")
        if key.strip():
            header.values[key.strip().rstrip(":").strip()] = value.strip()
            header.lines[key.strip().rstrip(":").strip()] = i + 1
    raise LabFileError(path, len(lines), "header block not closed by 'Bediener Information Ende' (truncated?)")


def _mts_tables(lines: list[str], start: int, path: Path) -> list[Table]:
    """The ``Datenerfassung`` blocks after the header."""
    tables, i = [], start
    while i < len(lines):
        if not lines[i].startswith("Datenerfassung"):
            i += 1
            continue
        if i + 2 >= len(lines):
            raise LabFileError(path, len(lines), "data block without names and units lines (truncated?)")
        names = [n.strip() for n in lines[i + 1].split("\t")]
        units = [u.strip() for u in lines[i + 2].split("\t")]
        if len(units) != len(names):
            raise LabFileError(path, i + 3, f"{len(units)} units for {len(names)} column names")
        rows, j = [], i + 3
        while j < len(lines) and lines[j].strip() and not lines[j].startswith("Datenerfassung"):
            rows.append((j + 1, lines[j].split("\t")))
            j += 1
        tables.append(Table(names, units, i + 2, i + 3, rows))
        i = j
    return tables


def _mts_geometry(header: _HeaderFields) -> tuple[dict, list[str]]:
    """Shape, side/diameter, height (m) and mass (kg) from the header block, and notes on it. Only the fields the
    shape needs (a cylinder's diameter, a cube's width, the height) must be numbers where they are given."""
    diameter, side = header.si("Durchmesser", "mm"), header.si("Breite", "mm")
    height = header.si("Höhe", "mm") or header.si("Länge", "mm")
    mass, filling = header.si("Masse", "g"), header.si("Länge Einfüllseite", "mm")
    shape = "cylinder" if diameter else "cube" if side else None
    section = {"cylinder": ("Durchmesser",), "cube": ("Breite",)}.get(shape, ("Durchmesser", "Breite"))
    notes = header.need(section + (() if height else ("Höhe", "Länge")), shape)
    if header.unitless:
        notes.append(f"header fields without a unit ({', '.join(header.unitless)}): mm and g assumed")
    if side and filling and abs(filling / side - 1) > 0.01:
        notes.append(f"filling-side length {filling * 1e3:g} mm differs from the side {side * 1e3:g} mm by "
                     f"{100 * (filling / side - 1):+.1f} % (not used: area = Breite², height = Höhe)")
    return {"shape": shape, "diameter_m": diameter, "side_m": side, "height_m": height, "mass_kg": mass}, notes


def _detector_peak(tables: list[Table], force_name: str, path: Path, decimal: str) -> float | None:
    """The largest |load| (N) of the peak-detector block (two rows, max and min), if the file has one."""
    for t in tables:
        if len(t.rows) == 2 and force_name in t.names and not any("laufzeit" in n.lower() for n in t.names):
            return float(np.abs(t.column(path, t.names.index(force_name), "N", decimal)).max())
    return None


def read_mts_dat(path: Path) -> LabRecord:
    """An MTS793 text export: a cube or cylinder strength test (Laufzeit, Ch 1 Weg, Ch 1 Prüfkraft/Kraft).

    Parameters
    ----------
    path : Path
        The ``.dat`` file (Latin-1).

    Returns
    -------
    LabRecord
        Kind ``cube`` or ``cylinder``; time (s), crosshead shortening (m), load (N), geometry (m) and mass (kg).

    Raises
    ------
    LabFileError
        The file is not an MTS793 export, is truncated or ends before the peak, or has an unknown unit, a bad
        number or time not increasing (named with its line).
    """
    path = Path(path)
    lines = latin1_lines(path)
    if not lines[0].startswith("MTS793"):
        raise LabFileError(path, 1, "not an MTS793 text export (the first line should start with 'MTS793')")
    signature = lines[0].split("|")
    decimal = signature[5] if len(signature) > 5 else ","
    header, after = _mts_header(lines, path)
    tables = _mts_tables(lines, after, path)
    data = next((t for t in tables if any("laufzeit" in n.lower() for n in t.names)), None)
    if data is None:
        raise LabFileError(path, len(lines), "no data block with a 'Laufzeit' (time) column (truncated?)")
    if not data.rows:
        raise LabFileError(path, data.names_line + 1, "data block has no rows (truncated?)")
    it = data.pick(path, "time (Laufzeit)", lambda n: "laufzeit" in n)
    iw = data.pick(path, "displacement (Weg)", lambda n: "weg" in n)
    iF = data.pick(path, "force (Kraft, not Sollwert)", lambda n: "kraft" in n and "soll" not in n)
    time = data.column(path, it, "s", decimal)
    check_time(time, data, path)
    force, disp = compression_positive(data.column(path, iF, "N", decimal), data.column(path, iw, "m", decimal))
    detector = _detector_peak(tables, data.names[iF], path, decimal)
    if detector is not None and force.max() < 0.95 * detector:
        raise LabFileError(path, data.rows[-1][0], f"the data end before the peak: largest sampled load "
                           f"{force.max() / 1e3:.1f} kN, peak detector {detector / 1e3:.1f} kN (truncated?)")
    channels, dropped = data.others({it, iw, iF}, path, decimal)
    geometry, notes = _mts_geometry(header)
    fields = header.values
    name = fields.get("Probe") or fields.get("Probebezeichnung") or ""
    age, age_notes = record_age(path, name, fields.get("Datum") or fields["started"])
    kind = geometry["shape"] or ("cylinder" if "zylinder" in fields["title"].lower() else "cube")
    return LabRecord(
        source=path, kind=kind, displacement_m=disp, force_N=force, time_s=time,
        mix=mix_id(name), specimen=specimen_id(name), age_days=age, tested_at=fields["started"],
        peak_force_detector_N=detector, header=fields, channels=channels,
        notes=tuple(notes + age_notes + dropped), sample_lines=data.lines, **geometry,
    )
