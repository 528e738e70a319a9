"""Sweeps and calibration: backends agree, the cache reruns nothing, calibration recovers a known model."""

import csv
import json
from dataclasses import replace

import pytest

from compare.cli import main
from compare.runs import Backend, base_config
from compare.studies.calibration import calibrate, calibrated_config
from compare.studies.sweeps import build_sweep, run_sweep, stiffness
from dem.run import measure_test

QUIET = lambda _: None  # noqa: E731


def rows(folder):
    with open(folder / "sweep.csv", newline="") as fh:
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in csv.DictReader(fh)]


@pytest.fixture(scope="module")
def serial_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    fit = run_sweep(build_sweep("friction", "quick", [1], [10.0, 30.0]), out, Backend("serial"), QUIET)
    return out, fit


@pytest.mark.slow
def test_serial_and_local_cluster_give_identical_rows(serial_sweep, tmp_path):
    out, fit = serial_sweep
    assert fit["computed_now"] == 2
    fit_cluster = run_sweep(build_sweep("friction", "quick", [1], [10.0, 30.0]), tmp_path, Backend("local", workers=2), QUIET)
    assert fit_cluster["computed_now"] == 2
    assert rows(tmp_path) == rows(out)
    assert fit_cluster["slope"] == fit["slope"]


@pytest.mark.slow
def test_one_session_runs_sweeps_and_whole_steps_on_one_cluster_with_the_serial_rows(serial_sweep, tmp_path):
    """As reproduce arranges its steps: a sweep at a priority and a whole step (a task) on one open cluster; the
    rows are those of the serial sweep and the cluster stays open for the next."""
    out, _ = serial_sweep
    with Backend("local", workers=2).session() as pool:
        client = pool.client
        step = pool.submit(measure_test, base_config("quick", seed=2, friction_deg=10.0))
        fit = run_sweep(build_sweep("friction", "quick", [1], [10.0, 30.0]), tmp_path, replace(pool, priority=1), QUIET)
        assert fit["computed_now"] == 2 and rows(tmp_path) == rows(out)
        assert step.result()["E_Pa"] > 0 and pool.client is client and client.status == "running"
        assert len(client.scheduler_info()["workers"]) == 2
    assert client.status == "closed"


def test_a_serial_backend_runs_a_step_at_once_and_keeps_its_error_for_the_result():
    serial = Backend("serial")
    assert serial.submit(sum, [1, 2, 3]).result() == 6
    with pytest.raises(ZeroDivisionError):
        serial.submit(lambda: 1 / 0).result()
    with pytest.raises(RuntimeError, match="session"):
        Backend("local").submit(sum, [1])


@pytest.mark.slow
def test_cache_reruns_nothing_recomputes_a_deleted_run_and_only_changed_runs(serial_sweep):
    out, _ = serial_sweep
    before = rows(out)
    again = run_sweep(build_sweep("friction", "quick", [1], [10.0, 30.0]), out, Backend("serial"), QUIET)
    assert again["computed_now"] == 0 and rows(out) == before
    key = before[1]["cache_key"]
    (out / "cache" / f"{key}.json").unlink()
    refilled = run_sweep(build_sweep("friction", "quick", [1], [10.0, 30.0]), out, Backend("serial"), QUIET)
    assert refilled["computed_now"] == 1 and rows(out) == before  # recomputed bit for bit, no row lost or doubled
    changed = run_sweep(build_sweep("friction", "quick", [1], [10.0, 35.0]), out, Backend("serial"), QUIET)
    assert changed["computed_now"] == 1  # 10 deg is still cached, only 35 deg is new
    assert [r["friction_deg"] for r in rows(out)] == ["10", "35"]


def test_fit_and_plots_are_written(serial_sweep):
    out, fit = serial_sweep
    assert {"slope", "intercept", "R2", "per_value", "model_version"} <= set(fit)
    assert json.loads((out / "fit.json").read_text())["runs"] == 2
    assert (out / "peak_vs_friction.png").stat().st_size > 10_000


@pytest.mark.slow
def test_calibration_recovers_the_stiffness_and_bond_of_a_synthetic_target(tmp_path):
    kn, bond = 1.5e9, 2.5e4
    target = measure_test(base_config("quick", seed=1, **stiffness(kn), bond_normal_N=bond, bond_shear_N=bond))
    r = calibrate(target["E_Pa"], target["peak_stress_Pa"], 20.0, [1], "quick", tmp_path, Backend("serial"),
                  tolerance=0.01, progress=QUIET)
    assert r["found"]["kn_N_m"] == pytest.approx(kn, rel=0.03)
    assert r["found"]["bond_N"] == pytest.approx(bond, rel=0.05)
    assert r["converged"] and r["model_runs"] <= 10
    assert (tmp_path / "calibration.json").exists() and (tmp_path / "calibration.png").exists()
    again = measure_test(calibrated_config(r))  # the run drawn beside the lab is the calibration's last run
    assert (again["E_Pa"], again["peak_stress_Pa"]) == (r["history"][-1]["E_Pa"], r["history"][-1]["strength_Pa"])


@pytest.mark.parametrize("argv,words", [
    (["sweep", "stiffness"], ["study", "stiffness", "kn, friction, bond, surface"]),
    (["sweep", "kn", "--size", "huge"], ["size", "huge", "quick, paper"]),
    (["sweep", "kn", "--seeds", "0"], ["seeds", "0", "1 <= seeds"]),
    (["sweep", "friction", "--values", "ten"], ["--values", "comma-separated numbers"]),
    (["sweep", "friction", "--values", "95"], ["friction_deg", "95", "< 90", "deg"]),
    (["calibrate", "--E=-1"], ["E_Pa (--E) = -1", "0 < E_Pa", "Pa"]),
])
def test_bad_sweep_input_fails_before_computing(argv, words, tmp_path, capsys):
    out = tmp_path / "o"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err
    assert not out.exists()
