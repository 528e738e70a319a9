"""Fault cases of a DEM run (issue 21): damaged, inconsistent and old checkpoints, a diverged state, kills
during checkpointing. Every case is tallied under the group "dem" (tests/faults.py)."""

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import faults
import numpy as np
import pytest
from dem_helpers import config, lattice

import dem.kernels as K
import dem.specimen
from dem.checkpoint import read_state
from dem.compression import LOADING_PREFIX
from dem.errors import Diverged
from dem.params import DemConfig
from dem.run import run_test

GROUP = "dem"
REPO = Path(__file__).resolve().parents[1]
QUICK = "width_m = 0.03\nheight_m = 0.03\nr_min_m = 0.00045\ncheckpoint_every = 2000\n"
"""The quick specimen (about 670 disks) with a checkpoint every chunk (2000 steps)."""
SHORT = QUICK + "max_strain = 0.006\n"
"""... stopped at 0.6 % strain: five chunks."""


def toml_config(text: str) -> DemConfig:
    import tomllib

    return DemConfig(**tomllib.loads(text))


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A short run stopped (KeyboardInterrupt) after its first checkpoint, and its TOML."""
    folder = tmp_path_factory.mktemp("dem-faults")
    toml = folder / "short.toml"
    toml.write_text(SHORT)
    import dem.run as run_module

    real = run_module.compress

    def stop_after_first(spec, loading, checkpoint, progress, on_peak=None, after_chunk=None):
        def first(s, ld):
            checkpoint(s, ld)
            raise KeyboardInterrupt

        return real(spec, loading, first, progress, on_peak, after_chunk)

    run_module.compress = stop_after_first
    try:
        with pytest.raises(KeyboardInterrupt):
            run_test(toml_config(SHORT), folder / "run", progress=lambda _: None, render=False)
    finally:
        run_module.compress = real
    return folder / "run", toml


def copy_of(interrupted, tmp_path) -> Path:
    run, _ = interrupted
    shutil.copytree(run, tmp_path / "run")
    return tmp_path / "run"


def argv(interrupted, out: Path) -> list[str]:
    return ["dem", "--config", str(interrupted[1]), "--out", str(out), "--no-render"]


def rewrite(path: Path, edit) -> None:
    """Rewrite an .npz with ``edit(arrays)`` applied (np.savez, as a hand-made file would be)."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    edit(arrays)
    np.savez(path, **arrays)


def cut_curve(arrays):
    arrays[LOADING_PREFIX + "curve"] = arrays[LOADING_PREFIX + "curve"][:-5]


def kept_ahead(arrays):
    arrays["kept.before_first_crack.step"] = np.array(int(arrays["step"]) + 2000)


def nan_position(arrays):
    arrays["pos"][3, 0] = np.nan


def old_two_files(arrays):
    for name in [k for k in arrays if k.startswith((LOADING_PREFIX, "kept."))]:
        del arrays[name]
    del arrays["checkpoint_format"]


@pytest.mark.parametrize("case,edit,words", [
    ("checkpoint whose curve lacks its last rows", cut_curve, ("checkpoint.npz", "inconsistent", "--restart")),
    ("checkpoint whose kept state is ahead of it", kept_ahead, ("checkpoint.npz", "inconsistent", "--restart")),
    ("checkpoint holding a NaN position", nan_position, ("checkpoint.npz", "not finite", "--restart")),
    ("checkpoint of the old two-file format", old_two_files, ("checkpoint.npz", "two-file", "--restart")),
])
def test_a_checkpoint_whose_parts_disagree_is_refused(case, edit, words, interrupted, tmp_path):
    run = copy_of(interrupted, tmp_path)
    rewrite(run / "checkpoint.npz", edit)
    if edit is old_two_files:  # the second file of the old pair, as the old code wrote it
        np.savez(run / "checkpoint-loading.npz", curve=np.zeros((3, 9)))
    before = (run / "checkpoint.npz").read_bytes()
    out = faults.run_cli(argv(interrupted, run))
    kind = faults.record(GROUP, case, faults.kind_of(out, words))
    assert kind == faults.CLEAR_ERROR and out.status == 2, out.err + (out.traceback or "")
    assert len(out.err.strip().splitlines()) == 1
    assert (run / "checkpoint.npz").read_bytes() == before


@pytest.mark.parametrize("name", ["checkpoint.npz", "genesis.npz"])
def test_a_truncated_state_file_names_itself_and_the_restart(name, interrupted, tmp_path):
    run = copy_of(interrupted, tmp_path)
    data = (run / name).read_bytes()
    (run / name).write_bytes(data[: len(data) // 2])
    faults.expect_clear_error(GROUP, argv(interrupted, run), words=(name, "damaged", "--restart"))


@pytest.mark.parametrize("case,inject", [
    ("a disk's velocity made huge during the test", lambda s: s.vel.__setitem__((5, 0), 1e6)),
    ("a disk's position made NaN during the test", lambda s: s.pos.__setitem__((5, 0), np.nan)),
    ("a disk's position made 1e200 m during the test", lambda s: s.pos.__setitem__((5, 0), 1e200)),
])
def test_a_diverged_run_stops_with_exit_3_and_keeps_the_last_good_checkpoint(case, inject, interrupted, tmp_path,
                                                                             monkeypatch):
    run = copy_of(interrupted, tmp_path)
    real = dem.specimen.Specimen.run
    calls = {"n": 0}

    def corrupted(self, nsteps, *a, **k):  # the second chunk after the resume starts from a bad state
        calls["n"] += 1
        if calls["n"] == 2:
            inject(self)
        return real(self, nsteps, *a, **k)

    monkeypatch.setattr(dem.specimen.Specimen, "run", corrupted)
    out = faults.expect_clear_error(GROUP, argv(interrupted, run), words=("diverged", "last good checkpoint"),
                                    status=3)
    assert "loading step 4000" in out.err
    monkeypatch.undo()
    state = read_state(run / "checkpoint.npz", toml_config(SHORT))  # whole, consistent and finite
    assert state.spec.step - state.loading.start_step == 4000


KERNEL_CASE = """
import sys
import numpy as np
sys.path.insert(0, "tests")
from dem_helpers import config, lattice
from dem.errors import Diverged
s = lattice("hex", 8, 8, config(bond_normal_N=1e12, bond_shear_N=1e12))
case = sys.argv[1]
if case == "nan":
    s.pos[3, 0] = np.nan
elif case == "huge":
    s.pos[3, 0] = 1e300
else:
    s.dt = 20 * s.dt_critical
    s.vel[:] = np.random.default_rng(1).normal(0, 1e-3, s.vel.shape)
try:
    for _ in range(50):
        s.run(1000, 1000)
except Diverged as e:
    print("DIVERGED", e)
    sys.exit(3)
"""


@pytest.mark.parametrize("case", ["nan", "huge", "dt 20 x critical"])
def test_the_kernels_survive_a_bad_state_and_report_it(case, tmp_path):
    """In a process of its own: the neighbour search must not write out of bounds (an abort, exit 134)."""
    script = tmp_path / "kernel_case.py"
    script.write_text(KERNEL_CASE)
    p = subprocess.run([sys.executable, str(script), case], cwd=REPO, capture_output=True, text=True, timeout=300, check=False,
                       env={**os.environ, "PYTHONPATH": str(REPO)})
    kind = (faults.CLEAR_ERROR if p.returncode == 3 and "DIVERGED the DEM state diverged" in p.stdout else
            faults.SILENT if p.returncode == 0 else faults.TRACEBACK)
    faults.record(GROUP, f"Specimen.run on a lattice: {case}", kind)
    assert kind == faults.CLEAR_ERROR, (p.returncode, p.stdout, p.stderr[-2000:])


def test_a_state_diverging_in_place_is_caught_by_the_chunk_check():
    s = lattice("hex", 4, 4, config())
    s.vel[2, 0] = 1e6  # m/s: a hundred radii per step
    with pytest.raises(Diverged, match="moves .* its radius per step"):
        s.run(1, 1)


def test_a_disk_thrown_beyond_the_box_is_held_as_debris_and_held_again_after_a_resume():
    """A fragment thrown off by the failure flies on (a free disk feels no damping); beyond BOX_MARGIN specimen
    sizes it is debris, held still where it is, not a diverged scheme (the run it stopped: a loading-rate twin)."""
    s = lattice("hex", 4, 4, config())
    k = s.n - 1
    ours = (s.pi[: s.n_pairs] == k) | (s.pj[: s.n_pairs] == k)
    s.state[: s.n_pairs][ours] = K.UNBONDED  # cut loose
    c = s.config
    edge = -dem.specimen.BOX_MARGIN * max(c.width_m, c.height_m)
    s.pos[k, 0] = edge + 1e-4  # just inside the box, far from the others, between the platens
    s.vel[k] = (-20.0, 0.0)  # m/s: out of the box within 1e-4 / 20 = 5 us
    steps = math.ceil(1e-5 / s.dt)
    s.run(steps, steps)
    assert s.debris == 1 and s.fixed[k] and s.pos[k, 0] < edge
    assert (s.vel[k] == 0).all() and s.omega[k] == 0 and s.divergence() is None
    resumed = dem.specimen.Specimen.from_arrays(s.arrays())
    for spec in (s, resumed):
        spec.run(100, 100)
    assert resumed.debris == 1 and np.array_equal(resumed.pos, s.pos) and np.array_equal(resumed.vel, s.vel)


def curve_of(folder: Path) -> bytes:
    return (folder / "curve.csv").read_bytes()


@pytest.mark.slow
def test_runs_killed_while_checkpointing_resume_to_the_same_curve(tmp_path):
    """SIGKILL at a random moment, then four times while a checkpoint is being written; every rerun resumes, and
    the finished curve.csv is the uninterrupted run's, byte for byte."""
    toml = tmp_path / "quick.toml"
    toml.write_text(QUICK + "max_strain = 0.02\n")
    run_test(toml_config(toml.read_text()), tmp_path / "whole", progress=lambda _: None, render=False)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "compare.cli", "dem", "--config", str(toml), "--out", str(out), "--no-render"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    rng = np.random.default_rng(21)
    kills = 0
    for attempt in range(5):
        p = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + (rng.uniform(2, 6) if attempt == 0 else 120)  # the first: any moment
        while p.poll() is None and time.monotonic() < deadline:  # wait for a checkpoint being written
            if any(out.glob(".checkpoint.partial*")) and (attempt == 4 or rng.uniform() < 0.5):
                break
            time.sleep(rng.uniform(0, 0.002))
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
            kills += 1
        p.wait()
        if (out / "checkpoint.npz").exists():
            read_state(out / "checkpoint.npz", toml_config(toml.read_text()))  # whole and consistent
    final = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300, check=False)
    same = final.returncode == 0 and curve_of(out) == curve_of(tmp_path / "whole")
    faults.record(GROUP, f"{kills} SIGKILLs while checkpointing, then a rerun", faults.HANDLED if same else
                  faults.SILENT)
    assert kills >= 3 and same, final.stderr[-2000:]
