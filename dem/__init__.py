"""The 2-D bonded-particle (DEM) model of the concrete cube: genesis, kernels, the platen test, its files.

Yu, Tung & Weng (2008), section 4.2, modelled as PFC2D does (Cundall & Strack
1979; Potyondy & Cundall 2004); the user guide is ``docs/dem.md``. Importing it first deletes numba's cached
kernels of dem/ if they were compiled from other sources (``dem.kernel_cache``), and asks numba to run the
parallel paths on its OpenMP threading layer where that loads (``dem.threads``).
"""

from .kernel_cache import clear_stale_kernels
from .threads import prefer_openmp

clear_stale_kernels()
prefer_openmp()
