"""Helpers of the FEM tests."""

import numpy as np


def lattice(result, name):
    """Nodal field ``name`` of a result as an [i, j, k] array."""
    return result.system.cube.to_lattice(np.asarray(result.fields[name]).T)
