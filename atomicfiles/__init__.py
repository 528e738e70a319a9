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
import re
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import tomli_w

PARTIAL_MARK = ".partial-"
"""What names a temporary file of ``atomic_path``: ``.<stem>.partial-<pid><suffix>``, the pid of its writer."""

PARTIAL_NAME = re.compile(r"^\..+\.partial-(\d+)(\.[^.]*)?$")


def is_partial(path: Path) -> bool:
    """Whether ``path`` is the temporary file of an atomic write (``atomic_path``), never a result.

    Parameters
    ----------
    path : Path
        Any file.

    Returns
    -------
    bool
        True for ``.<stem>.partial-<pid><suffix>``.
    """
    return PARTIAL_NAME.match(Path(path).name) is not None


def writer_alive(pid: int) -> bool:
    """Whether the process ``pid`` still runs on this machine (one that writes its partial file now).

    Parameters
    ----------
    pid : int
        A process id.

    Returns
    -------
    bool
        True where the process exists (also where it belongs to another user).
    """
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_partials(folder: Path) -> list[Path]:
    """Remove the partial files of atomic writes under ``folder`` whose writer is gone (a killed run's).

    Parameters
    ----------
    folder : Path
        The folder, searched with its sub-folders.

    Returns
    -------
    list of Path
        The files removed, sorted.
    """
    removed = []
    for path in sorted(Path(folder).rglob(f".*{PARTIAL_MARK}*")):
        m = PARTIAL_NAME.match(path.name)
        if m and path.is_file() and not writer_alive(int(m[1])):
            try:
                path.unlink()
            except FileNotFoundError:  # removed meanwhile by another run
                continue
            removed.append(path)
    return removed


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
    tmp = path.with_name(f".{path.stem}{PARTIAL_MARK}{os.getpid()}{path.suffix}")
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
