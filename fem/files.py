"""Atomic file writes: write to a temporary file beside the target, then rename.

A killed run therefore never leaves a half-written result under its final name.
"""

from __future__ import annotations

import json
import os
from contextlib import contextmanager
from pathlib import Path

import tomli_w


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path with the same suffix; on success move it onto ``path``."""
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
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(path: Path, data) -> Path:
    return write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def write_toml(path: Path, data: dict) -> Path:
    return write_text(path, tomli_w.dumps(data))
