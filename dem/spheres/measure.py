"""The 3-D cube's test in memory, no files: the numbers one sweep or calibration run reports (the counterpart of
``dem.run.measure_test`` for the 2-D model)."""

from __future__ import annotations

import time

from curves import peak

from .compression import compress, start_loading
from .genesis import make_cube
from .params import CubeConfig
from .run import modulus_or_none, poisson_ratio


def measure_cube(config: CubeConfig) -> dict:
    """Genesis and platen test of the cube in memory: its measures.

    Parameters
    ----------
    config : CubeConfig
        Validated (bad input is refused there).

    Returns
    -------
    dict
        ``n_spheres``, ``n_bonds``, ``porosity`` (1), ``E_Pa`` (ISRM Etan50, Pa; None without a positive slope),
        ``peak_stress_Pa`` (Pa), ``strain_at_peak`` (1), ``poisson_ratio`` (1 or None), ``cracks_tensile``,
        ``cracks_shear``, ``steps``, ``stop_reason`` and ``wall_time_s`` (s).
    """
    start = time.perf_counter()
    a, genesis = make_cube(config)
    loading = start_loading(a, config)
    reason = compress(a, loading, config)
    curve = loading.curve
    top, strain_top, _ = peak(curve[:, 3], curve[:, 4])
    return {
        "n_spheres": a.n,
        "n_bonds": genesis.n_bonds,
        "porosity": genesis.porosity,
        "E_Pa": modulus_or_none(curve[:, 3], curve[:, 4]),
        "peak_stress_Pa": top,
        "strain_at_peak": strain_top,
        "poisson_ratio": poisson_ratio(curve),
        "cracks_tensile": int(a.broken[0]),
        "cracks_shear": int(a.broken[1]),
        "steps": int(curve[-1, 0]),
        "stop_reason": reason,
        "wall_time_s": time.perf_counter() - start,
    }
