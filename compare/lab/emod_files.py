"""An E-modulus test as the lab writes it: the run's ``.csv`` (UTF-8 with a byte-order mark, semicolons,
quoted, decimal commas, a preamble of key: value lines; the clip-on extensometers named by serial number) and
the lab's ``.xml`` summary of the same run (strength, E, geometry, gauge length, the evaluated cycle; docs/lab.md)."""

from __future__ import annotations

import csv
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from compare.lab.records import (
    LabFileError,
    LabRecord,
    Table,
    age_from_dates,
    check_time,
    compression_positive,
    line_of,
    mix_id,
    parse_number,
    read_lines,
    specimen_id,
)

XML_UNITS = {"N/mm²": 1e6, "mm": 1e-3, "mm²": 1e-6, "kg": 1.0, "N": 1.0, "mm/mm": 1.0, "g/mm³": 1e6, "%": 1.0}
"""Units of the lab XML summary -> factor to SI (Pa, m, m2, kg, N, 1, kg/m3, %)."""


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
    rows = list(csv.reader(read_lines(path, "utf-8-sig"), delimiter=";", quotechar='"'))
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
    table = Table(names, units, start + 1, start + 2, data)
    it = table.pick(path, "time (Laufzeit)", lambda n: "laufzeit" in n)
    iw = table.pick(path, "displacement (Weg)", lambda n: "weg" in n)
    iF = table.pick(path, "force (Kraft, not Sollwert)", lambda n: "kraft" in n and "soll" not in n)
    serials = [i for i, n in enumerate(names) if n.isdigit()]
    time = table.column(path, it, "s", ",")
    check_time(time, table, path)
    ext = np.array([table.column(path, i, "m", ",") for i in serials]) if serials else None
    force, disp, ext = compression_positive(table.column(path, iF, "N", ","), table.column(path, iw, "m", ","), ext)
    ext, ext_names, notes = _active(ext, [names[i] for i in serials]) if serials else (None, [], [])
    channels, dropped = table.others({it, iw, iF, *serials}, path, ",")
    return LabRecord(
        source=path, kind="emod", displacement_m=disp, force_N=force, time_s=time,
        extensometers_m=ext, extensometer_names=tuple(ext_names), test_run=header.get("Testlauf"),
        tested_at=header.get("Datum"), header=header, channels=channels, notes=tuple(notes + dropped),
        sample_lines=table.lines,
    )


def read_lab_xml(path: Path) -> dict:
    """The lab's summary of an E-modulus test, in SI with compression positive.

    Keys: source, specimen (name as given), specimen_id, mix, test_name,
    test_run, tested_at, age_days, strength_Pa (the strength the lab set the
    cycles from), E_Pa (the lab's stabilised secant modulus), diameter_m,
    length_m, mass_kg, area_m2, gauge_length_m, strain_delta (the strain
    difference of the evaluated cycle), upper_force_N, lower_force_N,
    extensometers (serials of the clip-ons). The lab writes E, strain and
    forces negative in compression: their magnitudes are kept. Only the run
    name is required (it matches the summary to its run); a field that is
    absent, empty or ``-`` is None (no E_Modul: a lab that measured or gave
    no modulus). Numbers take a decimal point or a decimal comma.

    Parameters
    ----------
    path : Path
        The ``.xml`` file.

    Returns
    -------
    dict
        The keys above: stresses and moduli in Pa, lengths in m, area in m^2, mass in kg, forces in N, age in days,
        strain_delta in 1; None where the file does not give them.

    Raises
    ------
    LabFileError
        An empty or malformed file, an unknown unit, no run name, or a number that cannot be read or is not finite.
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
        line = line_of(text, f"<Name>{name}</Name>")
        if unit is not None and unit not in XML_UNITS:
            raise LabFileError(path, line, f"unit {unit!r} of {name!r} not recognised (known: {', '.join(XML_UNITS)})")
        values[name] = (value, XML_UNITS.get(unit, 1.0), line)

    def text_of(name: str) -> str | None:
        value = values.get(name, (None,))[0]
        return None if value is None or value.strip() in ("", "-") else value.strip()

    def number(name: str) -> float | None:
        value = text_of(name)
        if value is None:
            return None
        _, factor, line = values[name]
        x = parse_number(value, path, line, name, "," if "," in value and "." not in value else ".")
        if not math.isfinite(x):
            raise LabFileError(path, line, f"{value!r} in field {name!r} is not a finite number")
        return abs(x) * factor

    run = text_of("TestRunName")
    if run is None:
        raise LabFileError(path, len(text.splitlines()), "missing field 'TestRunName' (the run this summary is of)")
    specimen, tested = text_of("Probenname"), text_of("TestRunDate")
    return {
        "source": str(path), "specimen": specimen, "specimen_id": specimen_id(specimen or ""),
        "mix": mix_id(specimen or ""), "test_name": text_of("TestName"), "test_run": run,
        "tested_at": tested, "age_days": age_from_dates(specimen, tested),
        "strength_Pa": number("Druckfestigkeit"), "E_Pa": number("E_Modul"), "diameter_m": number("Durchmesser"),
        "length_m": number("Länge"), "mass_kg": number("Masse"), "area_m2": number("Grundfläche"),
        "gauge_length_m": number("Messlänge"), "strain_delta": number("Dehnung"),
        "upper_force_N": number("Ch1_obere_Prüfkraft"), "lower_force_N": number("Ch1_untere_Prüfkraft"),
        "extensometers": sorted({m[1] for n in values if (m := re.match(r"ClipOn_(\d+)_", n))}),
    }
