"""The execution layer: model runs as independent, cached tasks on a serial loop or a dask cluster.

A run is a ``DemConfig`` (2-D) or a ``CubeConfig`` (3-D); its result is cached on disk under the hash of the
configuration and of its model's code (``MODEL_VERSION``, ``CUBE_MODEL_VERSION``), written atomically as soon as
the run returns, so a repeated or resumed study computes only what is missing; on dask each run is one task keyed
by that hash, retried where its worker dies. Also the specimens the studies run on (``base_config``) and where a
measurement was made (``provenance``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import platform
import subprocess
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

from atomicfiles import write_json
from dem.params import DemConfig
from dem.spheres.params import CubeConfig
from dem.spheres.version import CUBE_MODEL_VERSION
from dem.version import MODEL_VERSION

RETRIES = 2
QUICK = {"width_m": 0.03, "height_m": 0.03, "r_min_m": 0.45e-3}
"""Quick specimen: 3 cm square, about 670 disks, a few seconds per run (the paper's is 5 cm)."""
SIZES = ("quick", "paper")
"""The DEM specimens that studies and twins run on: ``quick`` (``QUICK``) or ``paper`` (``DemConfig``'s defaults)."""


def processor_name() -> str | None:
    """The processor's model name (Linux: /proc/cpuinfo), else what ``platform`` reports, else None."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def provenance() -> dict:
    """Where and from what a measurement was made: machine, cores, Python, the git commit of the code (with
    ``+changes`` where the checkout differs from it; None outside a checkout) and the date (UTC).

    Returns
    -------
    dict
        ``machine``, ``processor``, ``cores``, ``python``, ``commit`` and ``date_utc``.
    """
    here = Path(__file__).resolve().parent

    def git(*words) -> str | None:
        try:
            done = subprocess.run(["git", *words], check=False, cwd=here, capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "--short=12", "HEAD")
    if commit and git("status", "--porcelain", "--untracked-files=no"):
        commit += "+changes"
    return {"machine": f"{platform.system()} {platform.machine()}", "processor": processor_name(),
            "cores": os.cpu_count(), "python": platform.python_version(), "commit": commit,
            "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime())}


def base_config(size: str, **overrides) -> DemConfig:
    """The paper's DEM defaults on the quick or the paper-size specimen (``SIZES``), with ``overrides``.

    Parameters
    ----------
    size : str
        ``quick`` (``QUICK``: a 3 cm square) or any other value for the paper's 5 cm specimen.
    **overrides
        ``DemConfig`` fields (in their units: m, N, N/m, deg, ...).

    Returns
    -------
    DemConfig
        The configuration.
    """
    return DemConfig(**({**QUICK} if size == "quick" else {}), **overrides)


def model_version(config: DemConfig | CubeConfig) -> str:
    """The version of the model a configuration runs on: ``dem.version.MODEL_VERSION`` for the 2-D disks,
    ``dem.spheres.version.CUBE_MODEL_VERSION`` for the 3-D cube."""
    return CUBE_MODEL_VERSION if isinstance(config, CubeConfig) else MODEL_VERSION


def run_key(config: DemConfig | CubeConfig) -> str:
    """Cache key of one run: its whole configuration and the version of its model.

    Parameters
    ----------
    config : DemConfig or CubeConfig
        The run (2-D or 3-D).

    Returns
    -------
    str
        24 hexadecimal digits of a SHA-256.
    """
    text = json.dumps({"config": config.model_dump(), "model_version": model_version(config)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def run_dem(config_json: str) -> dict:
    """One model run (the task a worker executes).

    Parameters
    ----------
    config_json : str
        A ``DemConfig`` as JSON.

    Returns
    -------
    dict
        The test's measures (``dem.run.measure_test``; SI units).
    """
    from dem.run import measure_test

    return measure_test(DemConfig.model_validate_json(config_json))


def run_cube(config_json: str) -> dict:
    """One run of the 3-D cube (the task a worker executes).

    Parameters
    ----------
    config_json : str
        A ``CubeConfig`` as JSON.

    Returns
    -------
    dict
        The test's measures (``dem.spheres.measure.measure_cube``; SI units).
    """
    from dem.spheres.measure import measure_cube

    return measure_cube(CubeConfig.model_validate_json(config_json))


class ResultCache:
    """One JSON file per finished run in ``folder``."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.damaged: set[Path] = set()
        """Entries found damaged (truncated, not JSON, no result): read as missing, so computed again."""

    def path(self, key: str) -> Path:
        """The cache file of the run ``key``.

        Parameters
        ----------
        key : str
            The run's key (``run_key``, with a task prefix where the task is not ``run_dem``).

        Returns
        -------
        Path
            ``folder/<key>.json``.
        """
        return self.folder / f"{key}.json"

    def get(self, key: str) -> dict | None:
        """The cached result of the run ``key``.

        Parameters
        ----------
        key : str
            The run's key.

        Returns
        -------
        dict or None
            The result; None where the run is not cached, or its entry is damaged (then in ``damaged``).
        """
        p = self.path(key)
        if not p.exists():
            return None
        try:
            return json.loads(p.read_text(encoding="utf-8"))["result"]
        except (ValueError, KeyError, TypeError):  # a truncated or damaged entry (JSON, UTF-8, layout): a miss
            self.damaged.add(p)
            return None

    def put(self, key: str, config: DemConfig | CubeConfig, result: dict) -> None:
        """Cache the ``result`` of the run ``key`` (written atomically with its configuration and the model version).

        Parameters
        ----------
        key : str
            The run's key.
        config : DemConfig or CubeConfig
            The run's configuration.
        result : dict
            What the task returned.
        """
        write_json(self.path(key), {"model_version": model_version(config), "config": config.model_dump(),
                                    "result": result})


@dataclass
class Backend:
    """Where runs execute: ``serial`` in this process, ``local`` on an embedded dask LocalCluster of
    ``workers`` processes, or an existing dask scheduler at ``address`` (tcp://host:port).

    Each ``execute`` opens and closes its own cluster, except inside ``with backend.session()``, where every
    ``execute`` (and ``submit``) shares one. ``priority`` orders its runs among the others on a shared cluster
    (higher first; dask's task priority)."""

    kind: str = "local"
    workers: int = 2
    address: str | None = None
    priority: int = 0
    client: object | None = field(default=None, repr=False, compare=False)

    def describe(self) -> str:
        """The backend in words, for progress lines."""
        if self.kind == "serial":
            return "serial (this process)"
        if self.kind == "local":
            return f"dask LocalCluster, {self.workers} worker processes x 1 thread"
        return f"dask scheduler {self.address}"

    def connect(self):
        """A new dask client (and the cluster it owns, None for a scheduler at ``address``)."""
        from dask.distributed import Client, LocalCluster

        if self.kind == "local":
            cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
            return Client(cluster), cluster
        return Client(self.address), None

    @contextmanager
    def session(self) -> Iterator[Backend]:
        """This backend with one cluster kept open for everything run through it inside the ``with``.

        Yields
        ------
        Backend
            A copy holding the open client (itself for ``serial``); ``dataclasses.replace`` of it (another
            ``priority``) shares the client.
        """
        if self.kind == "serial" or self.client is not None:
            yield self
            return
        client, cluster = self.connect()
        try:
            yield replace(self, client=client)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    def submit(self, function: Callable, *args, **kwargs):
        """Run ``function(*args, **kwargs)`` as one task on the session's cluster (a dask future; ``.result()``
        returns it or raises its error), or at once in this process for ``serial``, with the same interface."""
        if self.client is None:
            if self.kind != "serial":
                raise RuntimeError("Backend.submit needs an open session: with backend.session() as b: b.submit(...)")
            future: Future = Future()
            try:
                future.set_result(function(*args, **kwargs))
            except Exception as e:  # noqa: BLE001 - handed to whoever asks for the result, as dask does
                future.set_exception(e)
            return future
        return self.client.submit(function, *args, pure=False, priority=self.priority, **kwargs)


def execute(configs: list[DemConfig], cache: ResultCache, backend: Backend,
            progress: Callable[[str], None] = print, task: Callable[[str], dict] = run_dem) -> tuple[list[dict], int]:
    """Results of all runs in the order given, computing only those not cached; returns (results, computed).

    ``task`` computes one run from its configuration as JSON (default ``run_dem``: the test's measures); the
    results of another task are cached under its name, so two tasks never read each other's results.

    Progress: runs done / to do, elapsed time and an ETA from the mean time per run so far.

    Parameters
    ----------
    configs : list of DemConfig or CubeConfig
        The runs (of the model ``task`` runs).
    cache : ResultCache
        Where results are read and written.
    backend : Backend
        Where missing runs execute.
    progress : callable
        Receives one-line progress messages.
    task : callable
        Computes one run's result from its configuration as JSON (``run_dem``, ``run_cube``).

    Returns
    -------
    results : list of dict
        One result per configuration, in the order of ``configs``.
    computed : int
        How many runs were computed (not cached).
    """
    prefix = "" if task is run_dem else f"{task.__name__}-"  # another task's results never share a file name
    keys = [prefix + run_key(c) for c in configs]
    todo = {k: c for k, c in zip(keys, configs) if cache.get(k) is None}
    if cache.damaged:
        names = ", ".join(sorted(p.name for p in cache.damaged))
        progress(f"[cache] {len(cache.damaged)} damaged entries in {cache.folder} (truncated or not valid JSON) are "
                 f"computed again: {names}")
    progress(f"{len(configs)} runs, {len(configs) - len(todo)} cached, {len(todo)} to compute on {backend.describe()}")
    start = time.perf_counter()
    for done, (key, result) in enumerate(_compute(todo, backend, progress, task), 1):
        cache.put(key, todo[key], result)
        elapsed = time.perf_counter() - start
        progress(f"  {done}/{len(todo)} runs done, {elapsed:.1f} s elapsed, ETA {elapsed / done * (len(todo) - done):.1f} s")
    return [cache.get(k) for k in keys], len(todo)


def _compute(todo: dict[str, DemConfig], backend: Backend, progress, task) -> Iterable[tuple[str, dict]]:
    if not todo:
        return
    if backend.kind == "serial":
        for key, config in todo.items():
            yield key, task(config.model_dump_json())
        return
    from dask.distributed import as_completed

    client, cluster = (backend.client, None) if backend.client is not None else backend.connect()
    try:
        link = getattr(client, "dashboard_link", None)
        progress(f"  dask dashboard: {link}" if link else "  dask dashboard: not available")
        futures = {
            client.submit(task, config.model_dump_json(), key=f"{task.__name__}-{key}", pure=False,
                          retries=RETRIES, priority=backend.priority): key
            for key, config in todo.items()
        }
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        if client is not backend.client:
            client.close()
            if cluster is not None:
                cluster.close()
