"""A plain CSV record (``displacement_m,force_N[,time_s]``, the unit in each name's suffix) with a TOML or JSON
sidecar of the same stem giving the specimen's shape and size (docs/lab.md)."""

from __future__ import annotations

import csv
import json
import re
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, PositiveFloat, ValidationError, model_validator

from compare.lab.records import LabFileError, LabRecord, Table, check_time, compression_positive, line_of, read_lines


class PlainSidecar(BaseModel):
    """Specimen of a plain CSV record (SI): shape, side or diameter, height, age, platen condition."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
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
        line = line_of(text, key) if key else 1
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
    rows = list(csv.reader(read_lines(path, "utf-8-sig")))
    header = [n.strip() for n in rows[0]]
    names, units = [], []
    for n in header:
        quantity, _, unit = n.rpartition("_")
        names.append(quantity or n)
        units.append(unit if quantity else "")
    data = [(i, r) for i, r in enumerate(rows[1:], 2) if any(f.strip() for f in r)]
    if not data:
        raise LabFileError(path, 2, "no data rows")
    table = Table(names, units, 1, 1, data)
    iw = table.pick(path, "displacement_<unit>", lambda n: n == "displacement")
    iF = table.pick(path, "force_<unit>", lambda n: n == "force")
    ts = [i for i, n in enumerate(names) if n == "time"]
    time = table.column(path, ts[0], "s", ".") if ts else None
    if time is not None:
        check_time(time, table, path)
    force, disp = compression_positive(table.column(path, iF, "N", "."), table.column(path, iw, "m", "."))
    side = _sidecar_path(path)
    meta = read_sidecar(side).model_dump() if side else {}
    notes = () if side else (f"no sidecar {path.stem}.toml/.json: geometry from the command line",)
    return LabRecord(source=path, kind="plain", displacement_m=disp, force_N=force, time_s=time,
                     header={"columns": header, "sidecar": str(side) if side else None}, notes=notes,
                     sample_lines=table.lines, **meta)
