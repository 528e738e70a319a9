"""One-line messages for invalid parameters: name, value, allowed range, unit.

Works for any pydantic model whose fields record ``unit`` in
``json_schema_extra`` (``fem.params``, later ``dem.params``).
"""

from __future__ import annotations

import annotated_types as at
from pydantic import BaseModel, ValidationError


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
    """The field's bounds as text, e.g. ``-1 < nu < 0.5``."""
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
    """A single line naming every bad parameter with its value, allowed range and unit."""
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
