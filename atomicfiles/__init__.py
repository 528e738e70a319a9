"""Atomic file writes shared by fem/ and dem/: write to a temporary file beside the target, then rename.

A killed run therefore never leaves a half-written result under its final name.
This package imports neither fem, dem nor compare, so both engines may use it.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import tomli_w


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path with the same suffix; on success move it onto ``path``.

    Parameters
    ----------
    path : Path
        The target file; its folder is created.

    Yields
    ------
    Path
        The temporary file to write (hidden, beside ``path``); removed if the block raises.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8).

    Parameters
    ----------
    path : Path
        The target file.
    text : str
        The content.

    Returns
    -------
    Path
        ``path``.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def json_ready(value):
    """``value`` as JSON can hold it, recursively: NaN and infinities as None, numpy scalars as Python's.

    Parameters
    ----------
    value : object
        A dict, list, tuple or scalar.

    Returns
    -------
    object
        The converted copy (dicts and lists rebuilt).
    """
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_json(path: Path, data) -> Path:
    """Write ``data`` as indented JSON atomically.

    Parameters
    ----------
    path : Path
        The target file.
    data : object
        JSON-serialisable data without NaN or infinities (see ``json_ready``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        ``data`` holds NaN or an infinity.
    """
    return write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def write_toml(path: Path, data: dict) -> Path:
    """TOML of ``data``; None values (unset optional parameters), in its tables too, are left out.

    Parameters
    ----------
    path : Path
        The target file (written atomically).
    data : dict
        The tables and values.

    Returns
    -------
    Path
        ``path``.
    """
    def kept(table: dict) -> dict:
        return {k: kept(v) if isinstance(v, dict) else v for k, v in table.items() if v is not None}

    return write_text(path, tomli_w.dumps(kept(data)))


def write_csv(path: Path, columns, rows, fmt: str = "{:.10g}") -> Path:
    """CSV with a header line; numbers formatted with ``fmt``, strings as they are (quoted where they hold a
    comma, a quote or a line break, as RFC 4180 and spreadsheets expect).

    Parameters
    ----------
    path : Path
        The target file (written atomically).
    columns : sequence of str
        Header names.
    rows : iterable of sequences
        One sequence of numbers or strings per line.
    fmt : str
        Format of the numbers.

    Returns
    -------
    Path
        ``path``.
    """
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([v if isinstance(v, str) else fmt.format(v) for v in row] for row in rows)
    return write_text(path, text.getvalue())
