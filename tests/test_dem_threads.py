"""dem.threads: importing ``dem`` puts numba's OpenMP layer first unless the user chose a layer, and the thread
count is checked. Each case runs in a fresh interpreter, since numba loads its layer once per process."""

import os
import subprocess
import sys

import pytest

from dem.threads import PRIORITY, set_threads

LAUNCH = """
import numba, numpy as np
import dem
@numba.njit(parallel=True)
def f(x):
    for k in numba.prange(x.shape[0]):
        x[k] += 1.0
x = np.zeros(8)
f(x)
assert (x == 1.0).all()
print(numba.threading_layer())
"""


def layer_loaded(env_extra: dict[str, str]) -> str:
    """The threading layer numba loads in a fresh interpreter that imports ``dem`` and runs a parallel loop."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING_LAYER")}
    env.update(env_extra)
    done = subprocess.run([sys.executable, "-c", LAUNCH], env=env, capture_output=True, text=True, timeout=240,
                          check=True)
    return done.stdout.strip().splitlines()[-1]


def first_loadable() -> str:
    """The first layer of ``dem.threads.PRIORITY`` whose numba module loads here (libgomp, libtbb present or not)."""
    probe = ("import importlib\n"
             f"for name in {PRIORITY!r}:\n"
             "    module = {'omp': 'omppool', 'tbb': 'tbbpool'}.get(name, name)\n"
             "    try:\n"
             "        importlib.import_module('numba.np.ufunc.' + module)\n"
             "    except ImportError:\n"
             "        continue\n"
             "    print(name)\n"
             "    break\n")
    return subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                          check=True).stdout.strip()


def test_importing_dem_loads_the_first_layer_of_its_priority_that_this_machine_has():
    assert layer_loaded({}) == first_loadable()


def test_a_layer_the_user_named_is_kept():
    assert layer_loaded({"NUMBA_THREADING_LAYER": "workqueue"}) == "workqueue"
    assert layer_loaded({"NUMBA_THREADING_LAYER_PRIORITY": "workqueue omp tbb"}) == "workqueue"


@pytest.mark.parametrize("threads", [0, 100_000])
def test_a_thread_count_outside_numbas_is_refused_with_the_range(threads):
    with pytest.raises(ValueError, match=rf"threads = {threads}: allowed 1 to \d+"):
        set_threads(threads)
