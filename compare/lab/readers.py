"""Readers of lab compression records into one ``LabRecord`` (SI units, compression positive).

Formats: the MTS793 text export (``.dat``), the E-modulus run (``.csv``) and its lab summary (``.xml``) of the
BAM series 7188, and a plain CSV with a TOML or JSON sidecar. Every column is converted from the unit its file
states; a bad file raises ``LabFileError`` naming the file and the line. The formats in detail: docs/lab.md."""

from __future__ import annotations

from pathlib import Path

from compare.lab.emod_files import read_emod_csv
from compare.lab.mts import read_mts_dat
from compare.lab.plain_csv import read_plain_csv
from compare.lab.records import LabFileError, LabRecord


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
