"""The figures of a benchmark case as one JSON line (``BENCH {...}``) with where they were measured
(``compare.runs.provenance``): what ``benchmarks/tables.py`` turns into docs/measured/benchmarks.md."""

from __future__ import annotations

import json

from compare.runs import provenance

PREFIX = "BENCH "


def emit(benchmark: str, **figures) -> dict:
    """Print ``figures`` (SI units in their names) of ``benchmark`` as one JSON line; returns the record."""
    record = {"benchmark": benchmark, **figures, "provenance": provenance()}
    print(PREFIX + json.dumps(record), flush=True)
    return record
