"""The version of the DEM model: a hash of the dem/ source files.

A state or a result made by other code is not reused: checkpoints carry it
(dem.specimen) and the run cache keys on it (compare.runs).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

DEM_SOURCES = sorted(Path(__file__).resolve().parent.glob("*.py"))
MODEL_VERSION = hashlib.sha256(b"".join(p.read_bytes() for p in DEM_SOURCES)).hexdigest()[:16]
"""Hash of the DEM source files (16 hex digits)."""
