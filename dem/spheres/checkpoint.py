"""A 3-D run's resume points, each one file written atomically: ``genesis.npz`` and ``checkpoint.npz``.

A file holds the whole state of the assembly (every array the next step reads: spheres, the pair list and the
reference positions of its last build, walls, crack log, counters; the list's adjacency is rebuilt from the
list), the configuration, the genesis report and, in
a checkpoint, the loading record; its parts therefore always belong together, and a killed write leaves the
previous file whole. Restored, the run goes on with the same bits (``docs/dem3d.md``, "Files and resume").
"""

from __future__ import annotations

import dataclasses
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from atomicfiles import atomic_path

from ..errors import RunConflict
from .assembly import Assembly
from .compression import Loading, loading_arrays, loading_from
from .genesis import GenesisReport
from .laws import pair_vectors, set_pair_vectors
from .neighbours import build_adjacency
from .params import CubeConfig

FORMAT = 2
"""2: the loading record holds the centres and the bonds at its start (``Loading.pos0_m``, ``bonded0``)."""
RESTART = "restart=True starts over (or use another folder)"
COUNTERS = ("n_pairs", "n_cracks", "step", "rebuilds", "dt")


@dataclass
class State:
    """What one resume point holds: the assembly, the genesis report and, for a checkpoint, the loading record."""

    assembly: Assembly
    genesis: GenesisReport
    loading: Loading | None = None


def assembly_arrays(a: Assembly) -> dict:
    """Every array and counter of ``a`` that a later step reads, by name (the pair list to its length; its
    adjacency, the scratch of the neighbour search and the per-step contact outputs are rebuilt from these)."""
    arrays = {f"spheres.{k}": v for k, v in a.spheres._asdict().items()}
    arrays.update({f"pairs.{k}": v[: a.n_pairs] for k, v in a.pairs._asdict().items() if k != "vectors"})
    arrays["pairs.normal_dir"], arrays["pairs.shear"] = pair_vectors(a.pairs, a.n_pairs)
    arrays.update({f"walls.{k}": v for k, v in a.walls._asdict().items()})
    arrays.update({"neighbours.ref_pos": a.neighbours.ref_pos, "cracks": a.cracks[: a.n_cracks],
                   "broken": a.broken})
    arrays.update({f"counter.{k}": np.array(getattr(a, k)) for k in COUNTERS})
    return arrays


def restore_assembly(arrays: dict, config: CubeConfig) -> Assembly:
    """The assembly stored by :func:`assembly_arrays`, with the contact law and bond of ``config``."""
    a = Assembly(arrays["spheres.pos"], arrays["spheres.radius"], config.density_kg_m3, config.law(), config.bond())
    n_pairs = int(arrays["counter.n_pairs"])
    for group, prefix in ((a.spheres, "spheres"), (a.walls, "walls")):
        for k, v in group._asdict().items():
            np.copyto(v, arrays[f"{prefix}.{k}"])
    for k, v in a.pairs._asdict().items():
        v[...] = 0
        if k != "vectors":
            v[:n_pairs] = arrays[f"pairs.{k}"]
    set_pair_vectors(a.pairs, arrays["pairs.normal_dir"], arrays["pairs.shear"])
    nb = a.neighbours
    np.copyto(nb.ref_pos, arrays["neighbours.ref_pos"])
    build_adjacency(a.n, a.pairs, n_pairs, nb)
    cracks = arrays["cracks"]
    a.cracks[...] = 0.0
    a.cracks[: len(cracks)] = cracks
    np.copyto(a.broken, arrays["broken"])
    a.n_pairs, a.n_cracks, a.step, a.rebuilds = (int(arrays[f"counter.{k}"]) for k in COUNTERS[:4])
    a.dt = float(arrays["counter.dt"])
    return a


def save_state(path: Path, a: Assembly, config: CubeConfig, report: GenesisReport,
               loading: Loading | None = None) -> None:
    """Write a resume point as one ``.npz`` atomically: the assembly, the configuration, the genesis report and,
    for a checkpoint, the loading record."""
    arrays = {**assembly_arrays(a), "format": np.array(FORMAT), "config_json": np.array(config.model_dump_json()),
              "genesis_report_json": np.array(json.dumps(dataclasses.asdict(report)))}
    if loading is not None:
        arrays.update(loading_arrays(loading))
    with atomic_path(Path(path)) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)


def read_state(path: Path, config: CubeConfig) -> State:
    """Read ``genesis.npz`` or ``checkpoint.npz`` for a resume with ``config``.

    Raises
    ------
    RunConflict
        One line naming the file and why it cannot be resumed: damaged, of another format or configuration, or
        a part missing.
    """
    path = Path(path)
    try:
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files}
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as e:
        raise RunConflict(f"{path} is damaged ({type(e).__name__}: {e}) and cannot be resumed; {RESTART}") from None
    try:
        if int(arrays["format"]) != FORMAT:
            raise RunConflict(f"{path} is of format {int(arrays['format'])}, this code reads {FORMAT}; {RESTART}")
        if CubeConfig.model_validate_json(str(arrays["config_json"])) != config:
            raise RunConflict(f"{path} was made with another configuration; {RESTART}")
        state = State(restore_assembly(arrays, config), GenesisReport(**json.loads(str(arrays["genesis_report_json"]))))
        if "loading.curve" in arrays:
            state.loading = loading_from(arrays)
    except (KeyError, TypeError, ValueError, ValidationError) as e:
        raise RunConflict(f"{path} lacks a part of its state ({type(e).__name__}: {e}); {RESTART}") from None
    return state
