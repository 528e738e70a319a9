"""The version of the DEM model: a hash of the dem/ source files that make its numbers.

A state or a result made by other code is not reused: checkpoints carry it
(dem.specimen) and the run cache keys on it (compare.runs). The modules that
only draw, export or post-process (pictures, particle VTU, crack events) are left out, so a change of a
picture or of the event clustering does not throw away finished runs.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

DRAWING_ONLY = ("pictures.py", "particles_vtk.py", "events.py")
DEM_SOURCES = sorted(p for p in Path(__file__).resolve().parent.glob("*.py") if p.name not in DRAWING_ONLY)
MODEL_VERSION = hashlib.sha256(b"".join(p.read_bytes() for p in DEM_SOURCES)).hexdigest()[:16]
"""Hash of the DEM source files (16 hex digits)."""
