"""A run's resume points, each one file written atomically: ``genesis.npz`` and ``checkpoint.npz``.

``genesis.npz`` holds the specimen after genesis and the genesis report;
``checkpoint.npz`` the specimen during the test with its loading record, the
genesis report and the states kept for the pictures (at the peak, before the
first crack). A file's parts therefore always belong together, and a killed
write leaves the previous file whole. A resume reads them through
:func:`read_state`, which refuses a damaged, inconsistent or foreign file
(``docs/dem.md``, "The test").
"""

from __future__ import annotations

import dataclasses
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from .compression import Loading, loading_arrays, loading_from
from .errors import RunConflict
from .genesis import GenesisReport
from .params import DemConfig
from .specimen import Specimen, save_arrays
from .version import MODEL_VERSION

CHECKPOINT_FORMAT = 2
"""1: the specimen and its loading record in two files renamed one after the other; 2: one file."""
KEPT = ("peak", "before_first_crack")
"""The states kept with a checkpoint, each also written as ``NAME.npz`` at the end of the run."""
RESTART = "--restart starts over (or use another --out)"


@dataclass
class State:
    """What one resume point holds: the specimen, the genesis report and, for a checkpoint, the loading record
    and the kept states (name -> Specimen or None)."""

    spec: Specimen
    genesis: GenesisReport
    loading: Loading | None = None
    kept: dict = dataclasses.field(default_factory=dict)


def save_genesis(path: Path, spec: Specimen, report: GenesisReport) -> None:
    """Write the specimen after genesis with its report, as one file.

    Parameters
    ----------
    path : Path
        ``genesis.npz``.
    spec : Specimen
    report : GenesisReport
    """
    save_arrays(path, {**spec.arrays(), "genesis_report_json": np.array(json.dumps(dataclasses.asdict(report)))})


def save_checkpoint(path: Path, spec: Specimen, loading: Loading, report: GenesisReport, kept: dict) -> None:
    """Write a resume point of the test as one file: specimen, loading record, genesis report, kept states.

    Parameters
    ----------
    path : Path
        ``checkpoint.npz``.
    spec : Specimen
    loading : Loading
    report : GenesisReport
    kept : dict
        Name (``KEPT``) -> Specimen, or None where no state is kept yet.
    """
    arrays = {**spec.arrays(), **loading_arrays(loading), "checkpoint_format": np.array(CHECKPOINT_FORMAT),
              "genesis_report_json": np.array(json.dumps(dataclasses.asdict(report)))}
    for name, state in kept.items():
        if state is not None:
            arrays.update(state.arrays(prefix=f"kept.{name}."))
    save_arrays(path, arrays)


def read_state(path: Path, config: DemConfig) -> State:
    """Read and check ``genesis.npz`` or ``checkpoint.npz`` for a resume with ``config``.

    Parameters
    ----------
    path : Path
        The file; a checkpoint when it holds a loading record or is named ``checkpoint.npz``.
    config : DemConfig
        The configuration of the run to resume.

    Returns
    -------
    State

    Raises
    ------
    RunConflict
        One line naming the file and why it cannot be resumed: damaged (truncated, not an ``.npz``), made by
        another version of the code or with another configuration, a part missing, or parts that disagree.
    """
    path = Path(path)
    try:
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files}  # reads every part: a damaged one raises here
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as e:
        raise RunConflict(f"{path} is damaged ({type(e).__name__}: {e}) and cannot be resumed; {RESTART}") from None
    why = _conflict(arrays, config)
    if why:
        raise RunConflict(f"{path} {why}; {RESTART}")
    checkpoint = path.name == "checkpoint.npz" or "checkpoint_format" in arrays
    if checkpoint and int(arrays.get("checkpoint_format", 1)) != CHECKPOINT_FORMAT:
        raise RunConflict(f"{path} holds no loading record: a checkpoint of the earlier two-file format "
                          f"(checkpoint.npz, checkpoint-loading.npz), whose parts may disagree; {RESTART}")
    try:
        state = State(spec=Specimen.from_arrays(arrays),
                      genesis=GenesisReport(**json.loads(str(arrays["genesis_report_json"]))))
        if checkpoint:
            state.loading = loading_from(arrays)
            state.kept = {name: Specimen.from_arrays(arrays, prefix=f"kept.{name}.")
                          if f"kept.{name}.pos" in arrays else None for name in KEPT}
    except (KeyError, TypeError, ValueError) as e:
        raise RunConflict(f"{path} lacks a part of its state ({type(e).__name__}: {e}); {RESTART}") from None
    why = inconsistency(state)
    if why:
        raise RunConflict(f"{path} is inconsistent: {why}; {RESTART}")
    return state


def _conflict(arrays: dict, config: DemConfig) -> str | None:
    """Why a state cannot be resumed with ``config`` and this code, or None if it can."""
    made_by = str(arrays["model_version"]) if "model_version" in arrays else "an older version"
    if made_by != MODEL_VERSION:
        return f"was made by another version of the DEM code ({made_by}, this is {MODEL_VERSION})"
    try:
        saved = DemConfig.model_validate_json(str(arrays["config_json"]))
    except (KeyError, ValidationError):
        return "holds a configuration this version cannot read"
    return "was made with another configuration" if saved != config else None


def inconsistency(state: State) -> str | None:
    """Where the parts of a resume point disagree, or None.

    The state has not diverged (``Specimen.divergence``), the time step is within the critical step and the
    crack log matches the break counts; for a checkpoint,
    the curve holds exactly one row per ``record_every`` steps from the start of the test to the specimen's
    step, and the kept states lie between the two.

    Parameters
    ----------
    state : State

    Returns
    -------
    str or None
    """
    spec = state.spec
    diverged = spec.divergence()
    if diverged:
        return f"its state has diverged: {diverged}"
    if not 0 < spec.dt <= spec.dt_critical:
        return f"its time step {spec.dt:.4g} s is outside (0, critical {spec.dt_critical:.4g} s]"
    if int(spec.broken.sum()) != min(spec.n_cracks, len(spec.cracks)):
        return f"its {spec.n_cracks} logged cracks disagree with the break counts {spec.broken.tolist()}"
    loading = state.loading
    if loading is None:
        return None
    every = spec.config.record_every
    first, last = loading.start_step // every + 1, spec.step // every
    expected = np.arange(first, last + 1) * every - loading.start_step
    steps = loading.curve[:, 0]
    if not (len(steps) == len(expected) and np.array_equal(steps, expected)):
        return (f"the specimen is at loading step {spec.step - loading.start_step} but its curve has "
                f"{len(steps)} rows, to step {int(steps[-1]) if len(steps) else 0} (expected {len(expected)})")
    for name, kept in state.kept.items():
        if kept is not None and not loading.start_step <= kept.step <= spec.step:
            return (f"the state kept {name.replace('_', ' ')} is at step {kept.step}, outside the test so far "
                    f"({loading.start_step} to {spec.step})")
    return None
