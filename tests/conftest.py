import numpy as np
import pytest

from fem.params import FemConfig
from fem.study import SystemCache


@pytest.fixture(scope="session")
def cache():
    """Assembled systems shared by the whole session (assembly is the costly step)."""
    return SystemCache()


@pytest.fixture
def paper():
    """The paper's material and loading: E = 3.269 GPa, nu = 0.2, strain 1e-3, L = 0.05 m."""
    return FemConfig()


def lattice(result, name):
    """Nodal field ``name`` of a result as an [i, j, k] array."""
    return result.system.cube.to_lattice(np.asarray(result.fields[name]).T)
