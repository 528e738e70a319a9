"""The threads of the DEM's parallel paths: numba's OpenMP layer where it loads, and the thread count.

numba runs a ``prange`` loop on one of three threading layers, tried in the order of
``numba.config.THREADING_LAYER_PRIORITY`` (default TBB, OpenMP, workqueue) when the first parallel loop is
launched. A DEM step launches two parallel loops, each a few tens of microseconds to a few milliseconds of
work, so the launch itself counts: on the 2-core development machine an empty launch took 3.3 us on the OpenMP
layer, 33 us on workqueue and 100-800 us on TBB (inside a compiled loop), and the second thread gave the 2-D
benchmark 0.96 x on OpenMP against 0.45 x on TBB, the 3-D kernel benchmark 1.82 x against 1.62 x
(``docs/dem.md``, "Threads"). So importing ``dem`` puts OpenMP first, then TBB, then workqueue, unless the
user chose a layer (``NUMBA_THREADING_LAYER`` or ``NUMBA_THREADING_LAYER_PRIORITY`` set): numba falls back to
the next where a layer's library (libgomp, libtbb) is missing, and the results do not depend on the layer.
"""

from __future__ import annotations

import os

import numba

PRIORITY = ("omp", "tbb", "workqueue")
"""The order the workbench asks numba to try its threading layers in."""

USER_CHOICES = ("NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY")
"""Environment variables by which a user picks the layer; either one set leaves numba's choice to them."""


def prefer_openmp() -> bool:
    """Ask numba to try OpenMP first (``PRIORITY``), unless the user chose a layer; returns whether it asked.

    Sets ``NUMBA_THREADING_LAYER_PRIORITY`` (so that dask's worker processes inherit it) and reloads numba's
    configuration; it takes effect if no parallel loop has run in this process yet.
    """
    if any(name in os.environ for name in USER_CHOICES):
        return False
    os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = " ".join(PRIORITY)
    numba.config.reload_config()
    return True


def set_threads(threads: int) -> None:
    """Run the next parallel loops on ``threads`` of numba's threads (1 to ``NUMBA_NUM_THREADS``)."""
    if not 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
        raise ValueError(f"threads = {threads}: allowed 1 to {numba.config.NUMBA_NUM_THREADS} (numba's threads "
                         f"on this machine) [unit: dimensionless]")
    numba.set_num_threads(threads)
