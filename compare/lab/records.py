"""One lab record in SI units, compression positive (``LabRecord``), the error naming a bad file's line
(``LabFileError``), and what every reader shares: text lines in a file's encoding, numbers and units of a column,
the sign convention, and the specimen, mix and age read from names and dates."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path

import numpy as np

UNITS = {
    "m": (1.0, "m"), "mm": (1e-3, "m"),
    "N": (1.0, "N"), "kN": (1e3, "N"),
    "s": (1.0, "s"), "sec": (1.0, "s"), "d": (86400.0, "s"),
}
"""Column unit -> (factor to SI, SI unit)."""
HEADER_UNITS = {"mm": 1e-3, "m": 1.0, "g": 1e-3, "kg": 1.0}
"""Units of MTS header fields -> factor to SI (m, kg)."""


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
    warnings: tuple[str, ...] = ()
    sample_lines: np.ndarray | None = None

    @property
    def area_m2(self) -> float | None:
        """Loaded cross-section (m2): side^2 for cubes and square prisms, pi d^2 / 4 for cylinders."""
        if self.shape in ("cube", "prism") and self.side_m:
            return self.side_m**2
        if self.shape == "cylinder" and self.diameter_m:
            return math.pi * self.diameter_m**2 / 4
        return None


def read_lines(path: Path, encoding: str) -> list[str]:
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


def latin1_lines(path: Path) -> list[str]:
    """Lines of a Latin-1 file; UTF-8 text read as Latin-1 (e.g. 'PrÃ¼fkraft') is an error."""
    lines = read_lines(path, "latin-1")
    for i, line in enumerate(lines, 1):
        if re.search("[ÃÂ][\x80-\xbf]", line):
            raise LabFileError(path, i, "UTF-8 text in a file that should be Latin-1 (wrong encoding)")
    return lines


def parse_number(text: str, path: Path, line: int, column: str, decimal: str = ".") -> float:
    """``text`` as a number, ``decimal`` its decimal separator; a bad number names the line and the column."""
    try:
        return float(text.strip().replace(decimal, "."))
    except ValueError:
        raise LabFileError(path, line, f"cannot read {text!r} as a number in column {column!r}") from None


def si_factor(unit: str, want: str, path: Path, line: int, column: str) -> float:
    """Factor from ``unit`` to the SI unit ``want`` (m, N, s); unknown or wrong units are errors."""
    if unit not in UNITS:
        raise LabFileError(path, line, f"unit {unit!r} of column {column!r} not recognised (known: {', '.join(UNITS)})")
    factor, si = UNITS[unit]
    if si != want:
        raise LabFileError(path, line, f"unit {unit!r} of column {column!r} is not a unit of {want}")
    return factor


@dataclass
class Table:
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

    @property
    def lines(self) -> np.ndarray:
        """The (1-based) file line of each row."""
        return np.array([line for line, _ in self.rows])

    def column(self, path: Path, i: int, want: str, decimal: str, finite: bool = True) -> np.ndarray:
        """Column ``i`` in SI unit ``want``; every row must have all fields and, with ``finite``, a finite value."""
        factor = si_factor(self.units[i], want, path, self.units_line, self.names[i])
        values = []
        for line, fields in self.rows:
            if len(fields) != len(self.names):
                raise LabFileError(path, line, f"row has {len(fields)} fields, the names line {len(self.names)} "
                                               "(truncated?)")
            values.append(parse_number(fields[i], path, line, self.names[i], decimal))
        values = np.asarray(values) * factor
        bad = np.flatnonzero(~np.isfinite(values)) if finite else []
        if len(bad):
            raise LabFileError(path, self.rows[bad[0]][0], f"{values[bad[0]]} in column {self.names[i]!r} is not a "
                               f"finite number ({len(bad)} such row(s); every sample of a curve must be)")
        return values

    def others(self, used: set[int], path: Path, decimal: str) -> tuple[dict, list[str]]:
        """Columns not in ``used`` whose unit is known, in SI; a note for each that is dropped."""
        kept, notes = {}, []
        for i, (name, unit) in enumerate(zip(self.names, self.units)):
            if i in used:
                continue
            if unit in UNITS:
                kept[name] = self.column(path, i, UNITS[unit][1], decimal, finite=False)
            else:
                notes.append(f"column {name!r} with unit {unit!r} not read")
        return kept, notes


def check_time(time_s: np.ndarray, table: Table, path: Path) -> None:
    bad = np.flatnonzero(np.diff(time_s) <= 0)
    if len(bad):
        line = table.rows[bad[0] + 1][0]
        raise LabFileError(path, line, f"time does not increase ({time_s[bad[0]]:g} s then {time_s[bad[0] + 1]:g} s)")


def compression_positive(force: np.ndarray, *others):
    """Negate force and displacements where the largest load is negative (compression negative)."""
    sign = -1.0 if abs(force.min()) > abs(force.max()) else 1.0
    return (sign * force, *(None if o is None else sign * o for o in others))


def name_tokens(text: str) -> list[str]:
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
    labels = [t for t in name_tokens(text) if re.fullmatch(r"[A-LN-Z]\d+", t)]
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
    hits = [t for t in name_tokens(text) if re.fullmatch(r"M\d+", t)]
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
    hits = [t for t in name_tokens(text) if re.fullmatch(r"\d+d", t)]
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


def record_age(path: Path, specimen: str | None, tested: str | None) -> tuple[float | None, list[str]]:
    """Age from the file name's tag, else from the header dates; a note where both exist and differ."""
    named, dated = age_in_name(path.stem), age_from_dates(specimen, tested)
    notes = []
    if named is not None and dated is not None and named != dated:
        notes.append(f"age {named:g} d in the file name, {dated:g} d from the header dates "
                     f"(specimen {specimen!r}, tested {tested!r}): the file name is used")
    return (named if named is not None else dated), notes


def line_of(text: str, needle: str) -> int:
    k = text.find(needle)
    return text.count("\n", 0, k) + 1 if k >= 0 else 1
