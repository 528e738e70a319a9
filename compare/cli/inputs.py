"""Bad input, refused before any computation: the exceptions and exit statuses of the command line, one-line
messages that name a parameter, its value, the allowed range and the unit (``describe``, for any pydantic model
whose fields record ``unit`` in ``json_schema_extra``), and the checks every sub-command shares: the TOML config
with the flags over it, comma-separated values, the output folder, the lab paths."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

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
                message = message.replace(f"{key} = ", f"{key} ({flag}) = ")
            parts.append(message if name == "config" else f"{shown}: {message}")
            continue
        unit = (info.json_schema_extra or {}).get("unit", "?")
        unit_text = "dimensionless" if unit == "1" else ("no unit" if unit == "-" else unit)
        if e["type"] == "literal_error":
            allowed = "one of " + e["ctx"]["expected"]
        else:
            allowed = allowed_range(info, name) or e["msg"]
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
        ``text`` holds no values or one that is not a number.
    """
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise BadInput(f"{flag} = {text!r}: expected comma-separated numbers")
    if not values:
        raise BadInput(f"{flag} = {text!r}: no values")
    return values


def check_output_folder(out: Path) -> None:
    """The output folder must be a folder, or creatable (raises BadInput before any computation).

    Parameters
    ----------
    out : Path
        The ``--out`` folder; created where missing.

    Raises
    ------
    BadInput
        ``out`` exists as a file or cannot be created.
    """
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadInput(f"--out {out}: cannot be created: {e}")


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


