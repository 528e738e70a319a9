"""Bad input, refused before any computation: the exceptions and exit statuses of the command line, one-line
messages that name a parameter, its value, the allowed range and the unit (``describe``, for any pydantic model
whose fields record ``unit`` in ``json_schema_extra``), and the checks every sub-command shares: the TOML config
with the flags over it, comma-separated values, the output folder, the lab paths."""

from __future__ import annotations

import argparse
import math
import os
import re
import socket
import tomllib
from pathlib import Path
from urllib.parse import urlsplit

import annotated_types as at
from pydantic import BaseModel, ValidationError

EXIT_BAD_INPUT = 2


EXIT_NOT_CONVERGED = 3


class BadInput(Exception):
    """A user error found before computing; reported in one line with exit status 2."""


class NotConverged(Exception):
    """A solve that did not converge; reported in one line with exit status 3."""


def _field(model: type[BaseModel], loc: tuple):
    """The FieldInfo at ``loc`` (nested models followed), or None."""
    info = None
    for part in loc:
        if not (isinstance(model, type) and issubclass(model, BaseModel)) or part not in model.model_fields:
            return None
        info = model.model_fields[part]
        model = info.annotation
    return info


def allowed_range(info, name: str) -> str:
    """The field's bounds as text, e.g. ``-1 < nu < 0.5``.

    Parameters
    ----------
    info : pydantic.fields.FieldInfo
        The field; its ``annotated_types`` bounds are read.
    name : str
        The name shown between the bounds.

    Returns
    -------
    str
        The bounds, or '' where the field has none.
    """
    lower = upper = ""
    for m in info.metadata:
        if isinstance(m, at.Gt):
            lower = f"{m.gt:g} < "
        elif isinstance(m, at.Ge):
            lower = f"{m.ge:g} <= "
        elif isinstance(m, at.Lt):
            upper = f" < {m.lt:g}"
        elif isinstance(m, at.Le):
            upper = f" <= {m.le:g}"
    return f"{lower}{name}{upper}" if (lower or upper) else ""


TYPE_ERRORS = {
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "finite_number": "expected a finite number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "int_from_float": "expected an integer",
    "bool_type": "expected true or false",
    "bool_parsing": "expected true or false",
    "string_type": "expected a string",
    "dict_type": "expected a table",
    "model_type": "expected a table",
}
"""pydantic's error types of a value of the wrong type, and what the message says was expected."""


def describe(error: ValidationError, model: type[BaseModel], flags: dict[str, str] | None = None) -> str:
    """A single line naming every bad parameter with its value, allowed range and unit.

    Parameters
    ----------
    error : pydantic.ValidationError
        The failed validation.
    model : type of pydantic.BaseModel
        The validated model; its fields' ``json_schema_extra['unit']`` give the units.
    flags : dict of str to str or None
        Field name (dotted for nested tables) to its command-line flag, named beside the parameter.

    Returns
    -------
    str
        The message, the parameters separated by '; '.
    """
    flags = flags or {}
    parts = []
    for e in error.errors():
        loc = tuple(p for p in e["loc"] if isinstance(p, str))
        name = ".".join(loc) or "config"
        shown = f"{name} ({flags[name]})" if name in flags else name
        info = _field(model, loc)
        value = e.get("input")
        if e["type"] == "extra_forbidden":
            parent = _field(model, loc[:-1]).annotation if len(loc) > 1 and _field(model, loc[:-1]) else model
            known = ", ".join(parent.model_fields)
            parts.append(f"unknown parameter '{name}' (known: {known})")
            continue
        if info is None:
            message = e["msg"].removeprefix("Value error, ")
            for key, flag in flags.items():  # name the command-line flag of each parameter mentioned
                message = re.sub(rf"(?<![\w.]){re.escape(key)} = ", f"{key} ({flag}) = ", message)
            parts.append(message if name == "config" else f"{shown}: {message}")
            continue
        unit = (info.json_schema_extra or {}).get("unit", "?")
        unit_text = "dimensionless" if unit == "1" else ("no unit" if unit == "-" else unit)
        bounds = allowed_range(info, name)
        if e["type"] == "literal_error":
            allowed = "one of " + e["ctx"]["expected"]
        elif e["type"] in TYPE_ERRORS:
            allowed = TYPE_ERRORS[e["type"]] + (f", {bounds}" if bounds else "")
        else:
            allowed = bounds or e["msg"]
        parts.append(f"{shown} = {value!r} is not allowed: {allowed} [unit: {unit_text}]")
    return "; ".join(parts)


def config_data(args: argparse.Namespace, flags: dict[str, str]) -> dict:
    """Parameters from ``--config`` (TOML) overridden by the flags given (raises BadInput).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``args.config``: a TOML path or None).
    flags : dict of str to str
        Field name (dotted: ``table.name`` for a nested table) to its flag.

    Returns
    -------
    dict
        The parameters, the flags given over the file's.

    Raises
    ------
    BadInput
        ``--config`` is missing, unreadable or not valid TOML.
    """
    data: dict = {}
    if args.config is not None:
        try:
            data = tomllib.loads(args.config.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise BadInput(f"--config {args.config}: file not found")
        except (OSError, UnicodeDecodeError) as e:
            raise BadInput(f"--config {args.config}: cannot be read as UTF-8 text: {e}")
        except tomllib.TOMLDecodeError as e:
            raise BadInput(f"--config {args.config}: not valid TOML: {e}")
    for key, flag in flags.items():
        value = getattr(args, flag.lstrip("-").replace("-", "_"))
        if value is None:
            continue
        if "." in key:
            table, name = key.split(".", 1)
            data.setdefault(table, {})[name] = value
        else:
            data[key] = value
    return data


def given_flags(args: argparse.Namespace, flags: dict[str, str]) -> list[str]:
    """The flags of ``flags`` given on the command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    flags : dict of str to str
        Field name to flag.

    Returns
    -------
    list of str
        The flags whose value is not None.
    """
    return [flag for flag in flags.values() if getattr(args, flag.lstrip("-").replace("-", "_")) is not None]


def floats(text: str | None, flag: str) -> list[float] | None:
    """Comma-separated numbers of the flag ``flag``.

    Parameters
    ----------
    text : str or None
        The flag's value, e.g. ``1e8,2e8``.
    flag : str
        The flag, named in the error.

    Returns
    -------
    list of float or None
        The values; None where ``text`` is None.

    Raises
    ------
    BadInput
        ``text`` holds no values or one that is not a finite number.
    """
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise BadInput(f"{flag} = {text!r}: expected comma-separated numbers")
    if not values:
        raise BadInput(f"{flag} = {text!r}: no values")
    if not all(math.isfinite(v) for v in values):
        raise BadInput(f"{flag} = {text!r}: expected comma-separated finite numbers")
    return values


def check_output_folder(out: Path) -> None:
    """The output folder must be a folder that this process can write, or creatable (raises BadInput before any
    computation); the partial files that killed writes left in it are removed, and listed on the terminal.

    Writability is tested by creating and removing a probe file (permission bits say nothing for root, and
    nothing of read-only or virtual file systems such as /proc).

    Parameters
    ----------
    out : Path
        The ``--out`` folder; created where missing.

    Raises
    ------
    BadInput
        ``out`` exists as a file, cannot be created, or cannot be written.
    """
    from atomicfiles import remove_stale_partials

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadInput(f"--out {out}: cannot be created: {e.strerror or e}")
    probe = out / f".cubestudy-probe-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise BadInput(f"--out {out}: cannot be written (a probe file cannot be created there: {e.strerror or e})")
    removed = remove_stale_partials(out)
    if removed:
        names = ", ".join(str(p.relative_to(out)) for p in removed[:5]) + (" ..." if len(removed) > 5 else "")
        print(f"[out] removed {len(removed)} partial file(s) left in {out} by a killed write: {names}", flush=True)


def check_lab_paths(paths: list[Path] | None) -> None:
    """Every ``--lab`` path must exist.

    Parameters
    ----------
    paths : list of Path or None
        The lab files or folders.

    Raises
    ------
    BadInput
        One or more paths do not exist.
    """
    missing = [str(p) for p in paths or [] if not Path(p).exists()]
    if missing:
        raise BadInput(f"--lab: {', '.join(missing)}: no such file or folder")




def number(name: str, unit: str, gt: float | None = None, ge: float | None = None, lt: float | None = None,
           le: float | None = None, integer: bool = False):
    """The argparse ``type=`` of a numeric option: a finite number (an integer with ``integer``) within the bounds.

    Parameters
    ----------
    name : str
        The parameter's name, shown in the message beside the flag argparse names.
    unit : str
        Its unit, shown in the message (``dimensionless``, ``count``, ``Pa``, ...).
    gt, ge, lt, le : float or None
        The bounds (greater than, at least, less than, at most); None for none.
    integer : bool
        Accept integers only.

    Returns
    -------
    callable
        ``str -> float`` (or int) raising ``argparse.ArgumentTypeError`` with a one-line message: the value, the
        allowed range and the unit.
    """
    parts = ([f"{gt:g} < " if gt is not None else f"{ge:g} <= " if ge is not None else ""] + [name]
             + [f" < {lt:g}" if lt is not None else f" <= {le:g}" if le is not None else ""])
    bounds = "".join(parts) if (gt, ge, lt, le) != (None,) * 4 else ""
    kind = "an integer" if integer else "a finite number"
    allowed = kind + (f", {bounds}" if bounds else "")

    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            value = None
        if value is None or not math.isfinite(value) or not (
                (gt is None or value > gt) and (ge is None or value >= ge)
                and (lt is None or value < lt) and (le is None or value <= le)):
            raise argparse.ArgumentTypeError(f"{name} = {text} is not allowed: {allowed} [unit: {unit}]")
        return value

    parse.__name__ = name
    return parse


NEGATIVE_VALUE = re.compile(r"-(\d|\.\d|inf|nan)", re.IGNORECASE)
"""A command-line word that is a negative number (``-1e9``, ``-.5``, ``-inf``), not a flag."""


def join_negative_values(argv: list[str]) -> list[str]:
    """``--flag -1e9`` as ``--flag=-1e9``: argparse takes ``-1e9`` for a flag (it knows only ``-1`` and ``-1.5`` as
    numbers), so a negative value reaches the option's range check instead of "expected one argument".

    Parameters
    ----------
    argv : list of str
        The arguments after the program name.

    Returns
    -------
    list of str
        The same arguments, a long flag without ``=`` and the negative number after it joined.
    """
    joined: list[str] = []
    for word in argv:
        last = joined[-1] if joined else ""
        if NEGATIVE_VALUE.match(word) and last.startswith("--") and "=" not in last and last != "--":
            joined[-1] = f"{last}={word}"
        else:
            joined.append(word)
    return joined


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, ``cubestudy CMD: error: ...`` (exit status 2), the usage left
    to ``--help``."""

    def error(self, message: str):
        """Print ``message`` in one line and exit with status 2; a ``number`` option's message as BadInput's,
        ``name (--flag) = value is not allowed: ...``."""
        message = re.sub(r"^argument (--[\w-]+): (\w+) = ", r"\2 (\1) = ", message)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


SCHEDULER_TIMEOUT_S = 3.0
"""How long ``--scheduler`` may take to accept a connection before the command refuses it (s)."""


def check_scheduler(address: str) -> None:
    """A dask scheduler address must accept a TCP connection within ``SCHEDULER_TIMEOUT_S`` (raises BadInput).

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (``tls://``, ``ws://``, ``wss://`` too; no scheme means tcp, no port dask's 8786).

    Raises
    ------
    BadInput
        The address has no host, another scheme, or nothing accepts a connection there.
    """
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parts.hostname, parts.port or 8786
    except ValueError as e:  # a port that is not a number
        raise BadInput(f"--scheduler {address}: not an address tcp://host:port ({e})")
    if parts.scheme not in ("tcp", "tls", "ws", "wss") or not host:
        raise BadInput(f"--scheduler {address}: not an address tcp://host:port")
    try:
        socket.create_connection((host, port), timeout=SCHEDULER_TIMEOUT_S).close()
    except OSError as e:
        raise BadInput(f"--scheduler {address}: no dask scheduler answers at {host}:{port} within "
                       f"{SCHEDULER_TIMEOUT_S:g} s ({e.strerror or e})")


GEOMETRY_FLAGS = {"shape": "--shape", "side_m": "--side", "diameter_m": "--diameter", "height_m": "--height",
                  "age_days": "--age"}
"""The record fields a command line may give where the lab files give none, and their flags."""


def add_geometry_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--shape``, ``--side``, ``--diameter``, ``--height`` and ``--age``: the specimen where the files give none.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser (``lab``, ``diagnose``).
    """
    p.add_argument("--shape", choices=("cube", "cylinder", "prism"),
                   help="specimen shape where the files give none: cube | cylinder | prism")
    p.add_argument("--side", type=number("side_m", "m", gt=0, le=10),
                   help="cube or prism side in m where the files give none")
    p.add_argument("--diameter", type=number("diameter_m", "m", gt=0, le=10),
                   help="cylinder diameter in m where the files give none")
    p.add_argument("--height", type=number("height_m", "m", gt=0, le=10),
                   help="specimen height in m where the files give none")
    p.add_argument("--age", type=number("age_days", "d", gt=0, le=1e5), help="age at test in days where the files give none")


def geometry_overrides(args: argparse.Namespace) -> dict:
    """The specimen fields given on the command line (``add_geometry_arguments``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    dict
        ``shape``, ``side_m``, ``diameter_m``, ``height_m``, ``age_days`` (m, d) where given.
    """
    return {key: value for key, flag in GEOMETRY_FLAGS.items()
            if (value := getattr(args, flag.removeprefix("--"))) is not None}
