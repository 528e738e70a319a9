"""The version of the 3-D model: a hash of the dem/spheres/ source files that make its numbers.

As ``dem.version`` for the 2-D model: the run cache (``compare.runs``) keys a 3-D result on it, so a result of
other code is not reused. The modules that only export or describe a finished state are left out.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

DRAWING_ONLY = ("vtu.py", "clusters.py", "version.py")
"""Modules that only export or describe a finished state (and every ``pictures*.py``)."""
CUBE_SOURCES = sorted(p for p in Path(__file__).resolve().parent.glob("*.py")
                      if p.name not in DRAWING_ONLY and not p.name.startswith("pictures"))
CUBE_MODEL_VERSION = hashlib.sha256(b"".join(p.read_bytes() for p in CUBE_SOURCES)).hexdigest()[:16]
"""Hash of the 3-D model's source files (16 hex digits)."""
