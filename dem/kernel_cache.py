"""numba's on-disk cache of the DEM kernels, cleared when any source file of dem/ changes.

numba keys a cached function on its own source file only, but a kernel carries the code of the kernels it calls
from other files (``dem.spheres.step.run_steps`` inlines the laws of ``dem/spheres/laws.py``): after such a file
changed, the caller would load its old machine code and run the old laws. So the hash of every source file of
dem/ is kept beside the cache (``dem/__pycache__/kernel-sources``); where it differs, every cached kernel of dem/
is deleted and numba compiles them again on first use. Importing ``dem`` does the check.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from atomicfiles import write_text

PACKAGE = Path(__file__).resolve().parent
"""The folder whose sources and kernel cache are checked: dem/ and its subpackages."""


def sources_hash(package: Path = PACKAGE) -> str:
    """SHA-256 of the package's ``.py`` files (names and contents, in path order; hex)."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def clear_stale_kernels(package: Path = PACKAGE) -> int:
    """Delete the package's cached numba kernels (``__pycache__/*.nbi``, ``*.nbc``) if they were compiled from
    other sources than the package's present ones, and record the present ones.

    Returns
    -------
    int
        Number of cache files deleted (0 where the cache was current, or where the package's folder cannot be
        written: numba then caches elsewhere, keyed by the files' own time stamps).
    """
    stamp = package / "__pycache__" / "kernel-sources"
    current = sources_hash(package)
    try:
        if stamp.read_text() == current:
            return 0
    except OSError:
        pass
    deleted = 0
    try:
        for path in package.rglob("__pycache__/*.nb[ic]"):
            path.unlink(missing_ok=True)
            deleted += 1
        stamp.parent.mkdir(exist_ok=True)
        write_text(stamp, current)
    except OSError:
        pass
    return deleted
