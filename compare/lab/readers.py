"""Readers of lab compression records into one ``LabRecord`` (SI units, compression positive).

Formats: the MTS793 text export (``.dat``), the E-modulus run (``.csv``) and its lab summary (``.xml``) of the
BAM series 7188, and a plain CSV with a TOML or JSON sidecar. Every column is converted from the unit its file
states; a bad file raises ``LabFileError`` naming the file and the line. The formats in detail: docs/lab.md.
"""

from __future__ import annotations

import csv
import json
import math
import re
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, PositiveFloat, ValidationError, model_validator

UNITS = {
    "m": (1.0, "m"), "mm": (1e-3, "m"),
    "N": (1.0, "N"), "kN": (1e3, "N"),
    "s": (1.0, "s"), "sec": (1.0, "s"), "d": (86400.0, "s"),
}
"""Column unit -> (factor to SI, SI unit)."""

HEADER_UNITS = {"mm": 1e-3, "m": 1.0, "g": 1e-3, "kg": 1.0}
"""Units of MTS header fields -> factor to SI (m, kg)."""

XML_UNITS = {"N/mm²": 1e6, "mm": 1e-3, "mm²": 1e-6, "kg": 1.0, "N": 1.0, "mm/mm": 1.0, "g/mm³": 1e6, "%": 1.0}
"""Units of the lab XML summary -> factor to SI (Pa, m, m2, kg, N, 1, kg/m3, %)."""


class LabFileError(ValueError):
    """A lab file that cannot be read; the message names the file and the line (1-based)."""

    def __init__(self, path: Path, line: int, message: str):
        self.path, self.line = Path(path), line
        super().__init__(f"{path}, line {line}: {message}")


@dataclass(frozen=True)
class LabRecord:
    """One force-displacement record with its specimen, in SI, compression positive.

    ``kind`` is the test (cube, cylinder: MTS strength tests; emod: E-modulus
    cycles; plain: a plain CSV); ``shape`` the specimen geometry (cube,
    cylinder, prism). ``displacement_m`` is the crosshead shortening,
    ``extensometers_m`` (k, n) the shortening of each active clip-on
    extensometer over ``gauge_length_m``. ``header`` holds the raw header
    fields, ``channels`` the other columns in SI, ``notes`` what the reader
    noticed (oddities that do not change the numbers).
    """

    source: Path
    kind: str
    displacement_m: np.ndarray
    force_N: np.ndarray
    time_s: np.ndarray | None = None
    shape: str | None = None
    mix: str | None = None
    specimen: str | None = None
    age_days: float | None = None
    height_m: float | None = None
    side_m: float | None = None
    diameter_m: float | None = None
    mass_kg: float | None = None
    extensometers_m: np.ndarray | None = None
    extensometer_names: tuple[str, ...] = ()
    gauge_length_m: float | None = None
    peak_force_detector_N: float | None = None
    test_run: str | None = None
    tested_at: str | None = None
    platen: str | None = None
    lab_summary: dict | None = None
    header: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def area_m2(self) -> float | None:
        """Loaded cross-section (m2): side^2 for cubes and square prisms, pi d^2 / 4 for cylinders."""
        if self.shape in ("cube", "prism") and self.side_m:
            return self.side_m**2
        if self.shape == "cylinder" and self.diameter_m:
            return math.pi * self.diameter_m**2 / 4
        return None


# ---------------------------------------------------------------- text and numbers


def _lines(path: Path, encoding: str) -> list[str]:
    """The file's lines, decoded strictly; a decoding error names its line."""
    data = Path(path).read_bytes()
    if not data.strip():
        raise LabFileError(path, 1, "file is empty")
    if b"\x00" in data:
        raise LabFileError(path, data[: data.index(b"\x00")].count(b"\n") + 1,
                           f"NUL bytes: not {encoding} text (UTF-16?)")
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError as e:
        raise LabFileError(path, data[: e.start].count(b"\n") + 1, f"not valid {encoding} text ({e.reason})") from None
    return text.splitlines()


def _latin1_lines(path: Path) -> list[str]:
    """Lines of a Latin-1 file; UTF-8 text read as Latin-1 (e.g. 'PrÃ¼fkraft') is an error."""
    lines = _lines(path, "latin-1")
    for i, line in enumerate(lines, 1):
        if re.search("[ÃÂ][\x80-\xbf]", line):
            raise LabFileError(path, i, "UTF-8 text in a file that should be Latin-1 (wrong encoding)")
    return lines


def _number(text: str, path: Path, line: int, column: str, decimal: str = ".") -> float:
    try:
        return float(text.strip().replace(decimal, "."))
    except ValueError:
        raise LabFileError(path, line, f"cannot read {text!r} as a number in column {column!r}") from None


def _si_factor(unit: str, want: str, path: Path, line: int, column: str) -> float:
    """Factor from ``unit`` to the SI unit ``want`` (m, N, s); unknown or wrong units are errors."""
    if unit not in UNITS:
        raise LabFileError(path, line, f"unit {unit!r} of column {column!r} not recognised (known: {', '.join(UNITS)})")
    factor, si = UNITS[unit]
    if si != want:
        raise LabFileError(path, line, f"unit {unit!r} of column {column!r} is not a unit of {want}")
    return factor


@dataclass
class _Table:
    """A names line, a units line and rows of fields, with their (1-based) line numbers."""

    names: list[str]
    units: list[str]
    names_line: int
    units_line: int
    rows: list[tuple[int, list[str]]]

    def pick(self, path: Path, what: str, test) -> int:
        hits = [i for i, n in enumerate(self.names) if test(n.lower())]
        if len(hits) != 1:
            found = "no" if not hits else "more than one"
            raise LabFileError(path, self.names_line, f"missing column: {found} {what} column among {self.names}")
        return hits[0]

    def column(self, path: Path, i: int, want: str, decimal: str) -> np.ndarray:
        """Column ``i`` in SI unit ``want``; every row must have all fields."""
        factor = _si_factor(self.units[i], want, path, self.units_line, self.names[i])
        values = []
        for line, fields in self.rows:
            if len(fields) != len(self.names):
                raise LabFileError(path, line, f"row has {len(fields)} fields, the names line {len(self.names)} "
                                               "(truncated?)")
            values.append(_number(fields[i], path, line, self.names[i], decimal))
        return np.asarray(values) * factor

    def others(self, used: set[int], path: Path, decimal: str) -> tuple[dict, list[str]]:
        """Columns not in ``used`` whose unit is known, in SI; a note for each that is dropped."""
        kept, notes = {}, []
        for i, (name, unit) in enumerate(zip(self.names, self.units)):
            if i in used:
                continue
            if unit in UNITS:
                kept[name] = self.column(path, i, UNITS[unit][1], decimal)
            else:
                notes.append(f"column {name!r} with unit {unit!r} not read")
        return kept, notes


def _check_time(time_s: np.ndarray, table: _Table, path: Path) -> None:
    bad = np.flatnonzero(np.diff(time_s) <= 0)
    if len(bad):
        line = table.rows[bad[0] + 1][0]
        raise LabFileError(path, line, f"time does not increase ({time_s[bad[0]]:g} s then {time_s[bad[0] + 1]:g} s)")


def _compression_positive(force: np.ndarray, *others):
    """Negate force and displacements where the largest load is negative (compression negative)."""
    sign = -1.0 if abs(force.min()) > abs(force.max()) else 1.0
    return (sign * force, *(None if o is None else sign * o for o in others))


# ---------------------------------------------------------------- names in headers


def _tokens(text: str) -> list[str]:
    return [t for t in re.split(r"[_\-\s]+", text) if t]


def specimen_id(text: str) -> str | None:
    """The specimen label in a name, leading zeros dropped: '20240220_7188_M01_Z04_E' -> 'Z4', 'cube-7d-W01' -> 'W1'.

    Parameters
    ----------
    text : str
        A file stem or header label.

    Returns
    -------
    str or None
        The last label of a letter (not M) and digits; None where there is none.
    """
    labels = [t for t in _tokens(text) if re.fullmatch(r"[A-LN-Z]\d+", t)]
    return f"{labels[-1][0]}{int(labels[-1][1:])}" if labels else None


def mix_id(text: str) -> str | None:
    """The mix label in a name ('..._M01_...' -> 'M01').

    Parameters
    ----------
    text : str
        A file stem or header label.

    Returns
    -------
    str or None
        The first ``M<digits>`` token.
    """
    hits = [t for t in _tokens(text) if re.fullmatch(r"M\d+", t)]
    return hits[0] if hits else None


def age_in_name(text: str) -> float | None:
    """The age tag of a file name ('cube-28d-W04' -> 28).

    Parameters
    ----------
    text : str
        A file stem.

    Returns
    -------
    float or None
        The age (days).
    """
    hits = [t for t in _tokens(text) if re.fullmatch(r"\d+d", t)]
    return float(hits[0][:-1]) if hits else None


def age_from_dates(specimen: str, tested: str) -> float | None:
    """Days from the casting date that leads the specimen name (YYYYMMDD_...) to the test date (DD.MM.YYYY ...).

    Parameters
    ----------
    specimen : str
        The specimen name, e.g. ``20240220_7188_M01_Z04_E``.
    tested : str
        The test date, e.g. ``19.03.2024 10:15``.

    Returns
    -------
    float or None
        The age (days); None where either date is missing.
    """
    cast = re.match(r"(\d{4})(\d{2})(\d{2})_", specimen or "")
    test = re.search(r"(\d{2})\.(\d{2})\.(\d{4})", tested or "")
    if not (cast and test):
        return None
    d0 = date(*map(int, cast.groups()))
    d1 = date(int(test[3]), int(test[2]), int(test[1]))
    return float((d1 - d0).days)


def _age(path: Path, specimen: str | None, tested: str | None) -> tuple[float | None, list[str]]:
    """Age from the file name's tag, else from the header dates; a note where both exist and differ."""
    named, dated = age_in_name(path.stem), age_from_dates(specimen, tested)
    notes = []
    if named is not None and dated is not None and named != dated:
        notes.append(f"age {named:g} d in the file name, {dated:g} d from the header dates "
                     f"(specimen {specimen!r}, tested {tested!r}): the file name is used")
    return (named if named is not None else dated), notes


# ---------------------------------------------------------------- MTS793 .dat


@dataclass
class _HeaderFields:
    """The header block's fields (raw text) with their line numbers, read in SI on demand."""

    path: Path
    values: dict[str, str]
    lines: dict[str, int]
    unitless: list[str] = field(default_factory=list)

    def si(self, key: str, unit: str) -> float | None:
        """Field 'Key [unit]' (or a unit-less 'Key', read in ``unit`` and remembered) in SI, None if absent."""
        for name, value in self.values.items():
            m = re.fullmatch(rf"{key}(?:\s*\[(.+)\])?", name)
            if not (m and value):
                continue
            if not m[1]:
                self.unitless.append(name)
            if (m[1] or unit) not in HEADER_UNITS:
                raise LabFileError(self.path, self.lines[name], f"unit {m[1]!r} of header field {name!r} not "
                                   f"recognised (known: {', '.join(HEADER_UNITS)})")
            try:
                return float(value.replace(",", ".")) * HEADER_UNITS[m[1] or unit]
            except ValueError:
                raise LabFileError(self.path, self.lines[name],
                                   f"header field {name!r}: cannot read {value!r} as a number") from None
        return None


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


def _mts_tables(lines: list[str], start: int, path: Path) -> list[_Table]:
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
        tables.append(_Table(names, units, i + 2, i + 3, rows))
        i = j
    return tables


def _mts_geometry(header: _HeaderFields) -> tuple[dict, list[str]]:
    """Shape, side/diameter, height (m) and mass (kg) from the header block, and notes on it."""
    diameter, side = header.si("Durchmesser", "mm"), header.si("Breite", "mm")
    height = header.si("Höhe", "mm") or header.si("Länge", "mm")
    mass, filling = header.si("Masse", "g"), header.si("Länge Einfüllseite", "mm")
    notes = []
    if header.unitless:
        notes.append(f"header fields without a unit ({', '.join(header.unitless)}): mm and g assumed")
    if side and filling and abs(filling / side - 1) > 0.01:
        notes.append(f"filling-side length {filling * 1e3:g} mm differs from the side {side * 1e3:g} mm by "
                     f"{100 * (filling / side - 1):+.1f} % (not used: area = Breite², height = Höhe)")
    shape = "cylinder" if diameter else "cube" if side else None
    return {"shape": shape, "diameter_m": diameter, "side_m": side, "height_m": height, "mass_kg": mass}, notes


def _detector_peak(tables: list[_Table], force_name: str, path: Path, decimal: str) -> float | None:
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
    lines = _latin1_lines(path)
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
    _check_time(time, data, path)
    force, disp = _compression_positive(data.column(path, iF, "N", decimal), data.column(path, iw, "m", decimal))
    detector = _detector_peak(tables, data.names[iF], path, decimal)
    if detector is not None and force.max() < 0.95 * detector:
        raise LabFileError(path, data.rows[-1][0], f"the data end before the peak: largest sampled load "
                           f"{force.max() / 1e3:.1f} kN, peak detector {detector / 1e3:.1f} kN (truncated?)")
    channels, dropped = data.others({it, iw, iF}, path, decimal)
    geometry, notes = _mts_geometry(header)
    fields = header.values
    name = fields.get("Probe") or fields.get("Probebezeichnung") or ""
    age, age_notes = _age(path, name, fields.get("Datum") or fields["started"])
    kind = geometry["shape"] or ("cylinder" if "zylinder" in fields["title"].lower() else "cube")
    return LabRecord(
        source=path, kind=kind, displacement_m=disp, force_N=force, time_s=time,
        mix=mix_id(name), specimen=specimen_id(name), age_days=age, tested_at=fields["started"],
        peak_force_detector_N=detector, header=fields, channels=channels,
        notes=tuple(notes + age_notes + dropped), **geometry,
    )


# ---------------------------------------------------------------- E-modulus run .csv


def _active(ext: np.ndarray, names: list[str]) -> tuple[np.ndarray, list[str], list[str]]:
    """Channels that follow the load: a 5-95 % range of at least a tenth of the channels' median."""
    spread = np.percentile(ext, 95, axis=1) - np.percentile(ext, 5, axis=1)
    keep = spread >= 0.1 * np.median(spread)
    notes = [f"channel {n!r} barely moves ({s * 1e3:.4f} mm over 5-95 %): not used as an extensometer"
             for n, s, k in zip(names, spread, keep) if not k]
    return ext[keep], [n for n, k in zip(names, keep) if k], notes


def read_emod_csv(path: Path) -> LabRecord:
    """An E-modulus run (MTS TestSuite CSV): time, load, crosshead and clip-on extensometers (serial-number names,
    optional).

    The file carries no geometry: it comes from the matching lab XML
    (``compare.lab.processing.attach_lab_summaries``) or from the command line.

    Parameters
    ----------
    path : Path
        The ``.csv`` file (UTF-8, ``;``-separated, decimal comma).

    Returns
    -------
    LabRecord
        Kind ``emod``: time (s), crosshead shortening (m), load (N), the moving extensometers (m); no geometry.

    Raises
    ------
    LabFileError
        Missing names, units or rows, a missing or ambiguous column, an unknown unit, a bad number or time not
        increasing.
    """
    path = Path(path)
    rows = list(csv.reader(_lines(path, "utf-8-sig"), delimiter=";", quotechar='"'))
    start = next((i for i, r in enumerate(rows) if len(r) > 2), None)
    if start is None or start + 1 >= len(rows):
        raise LabFileError(path, len(rows), "no names and units lines (truncated?)")
    header = {}
    for r in rows[:start]:
        key, _, value = (r[0] if r else "").partition(":")
        if value:
            header[key.strip()] = value.strip()
    names = [n.strip() for n in rows[start]]
    units = [u.strip() for u in rows[start + 1]]
    if len(units) != len(names):
        raise LabFileError(path, start + 2, f"{len(units)} units for {len(names)} column names")
    data = [(i + 1, r) for i, r in enumerate(rows[start + 2:], start + 2) if any(f.strip() for f in r)]
    if not data:
        raise LabFileError(path, start + 2, "no data rows (truncated?)")
    table = _Table(names, units, start + 1, start + 2, data)
    it = table.pick(path, "time (Laufzeit)", lambda n: "laufzeit" in n)
    iw = table.pick(path, "displacement (Weg)", lambda n: "weg" in n)
    iF = table.pick(path, "force (Kraft, not Sollwert)", lambda n: "kraft" in n and "soll" not in n)
    serials = [i for i, n in enumerate(names) if n.isdigit()]
    time = table.column(path, it, "s", ",")
    _check_time(time, table, path)
    ext = np.array([table.column(path, i, "m", ",") for i in serials]) if serials else None
    force, disp, ext = _compression_positive(table.column(path, iF, "N", ","), table.column(path, iw, "m", ","), ext)
    ext, ext_names, notes = _active(ext, [names[i] for i in serials]) if serials else (None, [], [])
    channels, dropped = table.others({it, iw, iF, *serials}, path, ",")
    return LabRecord(
        source=path, kind="emod", displacement_m=disp, force_N=force, time_s=time,
        extensometers_m=ext, extensometer_names=tuple(ext_names), test_run=header.get("Testlauf"),
        tested_at=header.get("Datum"), header=header, channels=channels, notes=tuple(notes + dropped),
    )


# ---------------------------------------------------------------- lab XML summary


def _line_of(text: str, needle: str) -> int:
    k = text.find(needle)
    return text.count("\n", 0, k) + 1 if k >= 0 else 1


def read_lab_xml(path: Path) -> dict:
    """The lab's summary of an E-modulus test, in SI with compression positive.

    Keys: source, specimen (name as given), specimen_id, mix, test_name,
    test_run, tested_at, age_days, strength_Pa (the strength the lab set the
    cycles from), E_Pa (the lab's stabilised secant modulus), diameter_m,
    length_m, mass_kg, area_m2, gauge_length_m, strain_delta (the strain
    difference of the evaluated cycle), upper_force_N, lower_force_N,
    extensometers (serials of the clip-ons). The lab writes E, strain and
    forces negative in compression: their magnitudes are kept.

    Parameters
    ----------
    path : Path
        The ``.xml`` file.

    Returns
    -------
    dict
        The keys above: stresses and moduli in Pa, lengths in m, area in m^2, mass in kg, forces in N, age in days,
        strain_delta in 1.

    Raises
    ------
    LabFileError
        An empty or malformed file, an unknown unit, a missing field or a bad number.
    """
    path = Path(path)
    raw = path.read_bytes()
    if not raw.strip():
        raise LabFileError(path, 1, "file is empty")
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as e:
        raise LabFileError(path, e.position[0], f"not well-formed XML ({e})") from None
    text = raw.decode("utf-8", errors="replace")
    values = {}
    for v in root.iter("VariableData"):
        name, value, unit = v.findtext("Name"), v.findtext("Values/Value"), v.findtext("Unit")
        line = _line_of(text, f"<Name>{name}</Name>")
        if unit is not None and unit not in XML_UNITS:
            raise LabFileError(path, line, f"unit {unit!r} of {name!r} not recognised (known: {', '.join(XML_UNITS)})")
        values[name] = (value, XML_UNITS.get(unit, 1.0), line)

    def get(name: str, number: bool = True):
        if name not in values or values[name][0] is None:
            raise LabFileError(path, len(text.splitlines()), f"missing field {name!r}")
        value, factor, line = values[name]
        return abs(_number(value, path, line, name)) * factor if number else value

    def optional(name: str):
        return get(name) if name in values else None

    specimen = get("Probenname", number=False)
    tested = get("TestRunDate", number=False)
    return {
        "source": str(path), "specimen": specimen, "specimen_id": specimen_id(specimen), "mix": mix_id(specimen),
        "test_name": values.get("TestName", (None,))[0], "test_run": get("TestRunName", number=False),
        "tested_at": tested, "age_days": age_from_dates(specimen, tested),
        "strength_Pa": get("Druckfestigkeit"), "E_Pa": get("E_Modul"), "diameter_m": get("Durchmesser"),
        "length_m": get("Länge"), "mass_kg": optional("Masse"), "area_m2": optional("Grundfläche"),
        "gauge_length_m": get("Messlänge"), "strain_delta": optional("Dehnung"),
        "upper_force_N": optional("Ch1_obere_Prüfkraft"), "lower_force_N": optional("Ch1_untere_Prüfkraft"),
        "extensometers": sorted({m[1] for n in values if (m := re.match(r"ClipOn_(\d+)_", n))}),
    }


# ---------------------------------------------------------------- plain CSV + sidecar


class PlainSidecar(BaseModel):
    """Specimen of a plain CSV record (SI): shape, side or diameter, height, age, platen condition."""

    model_config = ConfigDict(extra="forbid")
    shape: Literal["cube", "cylinder", "prism"]
    side_m: PositiveFloat | None = None
    diameter_m: PositiveFloat | None = None
    height_m: PositiveFloat | None = None
    age_days: PositiveFloat | None = None
    platen: str | None = None
    mix: str | None = None
    specimen: str | None = None

    @model_validator(mode="after")
    def _geometry(self):
        need = {"cube": ["side_m"], "prism": ["side_m", "height_m"], "cylinder": ["diameter_m", "height_m"]}
        missing = [k for k in need[self.shape] if getattr(self, k) is None]
        if missing:
            raise ValueError(f"a {self.shape} needs {' and '.join(missing)}")
        if self.shape == "cube" and self.height_m is None:
            self.height_m = self.side_m
        return self


def read_sidecar(path: Path) -> PlainSidecar:
    """The TOML or JSON sidecar of a plain CSV; errors name the file and the line of the bad key.

    Parameters
    ----------
    path : Path
        The ``.toml`` or ``.json`` file.

    Returns
    -------
    PlainSidecar
        The specimen (m, days).

    Raises
    ------
    LabFileError
        Invalid TOML or JSON, or a key that is unknown, missing or out of range.
    """
    text = Path(path).read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise LabFileError(path, int(m[1]) if m else 1, f"not valid TOML ({e})") from None
    except json.JSONDecodeError as e:
        raise LabFileError(path, e.lineno, f"not valid JSON ({e.msg})") from None
    try:
        return PlainSidecar.model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        key = str(err["loc"][0]) if err["loc"] else ""
        line = _line_of(text, key) if key else 1
        raise LabFileError(path, line, f"{key or 'sidecar'}: {err['msg']}") from None


def _sidecar_path(path: Path) -> Path | None:
    found = [p for p in (path.with_suffix(".toml"), path.with_suffix(".json")) if p.exists()]
    if len(found) > 1:
        raise LabFileError(found[1], 1, f"two sidecars for {path.name}: {found[0].name} and {found[1].name}")
    return found[0] if found else None


def read_plain_csv(path: Path) -> LabRecord:
    """A plain CSV ``displacement_<unit>,force_<unit>[,time_<unit>]`` with its sidecar (geometry, age, platen).

    Parameters
    ----------
    path : Path
        The ``.csv`` file; its sidecar is ``<stem>.toml`` or ``<stem>.json`` beside it.

    Returns
    -------
    LabRecord
        Kind ``plain``: shortening (m), load (N), time (s) where given, and the sidecar's specimen.

    Raises
    ------
    LabFileError
        No data rows, a missing column, an unknown unit, a bad number, time not increasing, two sidecars or a bad one.
    """
    path = Path(path)
    rows = list(csv.reader(_lines(path, "utf-8-sig")))
    header = [n.strip() for n in rows[0]]
    names, units = [], []
    for n in header:
        quantity, _, unit = n.rpartition("_")
        names.append(quantity or n)
        units.append(unit if quantity else "")
    data = [(i, r) for i, r in enumerate(rows[1:], 2) if any(f.strip() for f in r)]
    if not data:
        raise LabFileError(path, 2, "no data rows")
    table = _Table(names, units, 1, 1, data)
    iw = table.pick(path, "displacement_<unit>", lambda n: n == "displacement")
    iF = table.pick(path, "force_<unit>", lambda n: n == "force")
    ts = [i for i, n in enumerate(names) if n == "time"]
    time = table.column(path, ts[0], "s", ".") if ts else None
    if time is not None:
        _check_time(time, table, path)
    force, disp = _compression_positive(table.column(path, iF, "N", "."), table.column(path, iw, "m", "."))
    side = _sidecar_path(path)
    meta = read_sidecar(side).model_dump() if side else {}
    notes = () if side else (f"no sidecar {path.stem}.toml/.json: geometry from the command line",)
    return LabRecord(source=path, kind="plain", displacement_m=disp, force_N=force, time_s=time,
                     header={"columns": header, "sidecar": str(side) if side else None}, notes=notes, **meta)


# ---------------------------------------------------------------- dispatch


def read_record(path: Path) -> LabRecord:
    """Any lab record by its form: ``.dat`` MTS793 export; ``.csv`` E-modulus run (quoted preamble) or plain CSV.

    Parameters
    ----------
    path : Path
        A ``.dat`` or ``.csv`` file.

    Returns
    -------
    LabRecord
        The record (SI, compression positive).

    Raises
    ------
    LabFileError
        Another suffix, or the reader's own errors.
    """
    path = Path(path)
    if path.suffix.lower() == ".dat":
        return read_mts_dat(path)
    if path.suffix.lower() == ".csv":
        with path.open("rb") as f:
            head = f.read(4)
        return read_emod_csv(path) if head.lstrip(b"\xef\xbb\xbf").startswith(b'"') else read_plain_csv(path)
    raise LabFileError(path, 1, f"unknown lab file type {path.suffix!r} (.dat, .csv, .xml)")
