"""The 3-D cube as a cached run of the execution layer, and its calibration to a target E and strength."""

import json

import pytest

from compare.cli import main
from compare.cli.reproduce_steps import calibrated_cube_run
from compare.runs import Backend, ResultCache, execute, run_cube, run_key
from compare.studies.calibration import Model, calibrate, calibrated_config
from dem.spheres.measure import measure_cube
from dem.spheres.params import CubeConfig
from dem.spheres.run import run_cube as run_cube_files
from dem.spheres.version import CUBE_MODEL_VERSION
from dem.version import MODEL_VERSION

QUIET = lambda _: None
SMALL = Model(dim=3, size="quick", overrides=(("cube_side_m", 0.03), ("r_min_m", 1.3e-3)))
"""A 3 cm cube of about 700 spheres: seconds per run."""


def test_a_cube_run_is_keyed_on_the_3d_model_and_never_shares_a_2d_entry(tmp_path):
    cube = CubeConfig(size="quick")
    assert CUBE_MODEL_VERSION != MODEL_VERSION and len(CUBE_MODEL_VERSION) == 16
    cache = ResultCache(tmp_path)
    calls = []

    def fake(config_json: str) -> dict:  # a stand-in task: what it got, no model run
        calls.append(CubeConfig.model_validate_json(config_json))
        return {"E_Pa": 1.0}

    fake.__name__ = "run_cube"
    results, computed = execute([cube], cache, Backend("serial"), QUIET, task=fake)
    assert computed == 1 and results == [{"E_Pa": 1.0}] and calls == [cube]
    entry = json.loads((tmp_path / f"run_cube-{run_key(cube)}.json").read_text())
    assert entry["model_version"] == CUBE_MODEL_VERSION and entry["config"]["size"] == "quick"
    assert execute([cube], cache, Backend("serial"), QUIET, task=fake) == ([{"E_Pa": 1.0}], 0)  # cached


@pytest.mark.slow
def test_the_in_memory_measures_are_those_of_the_run_with_files(tmp_path):
    config = SMALL.config(1e7, 40.0, 1, 20.0)
    measured = run_cube(config.model_dump_json())
    summary = run_cube_files(config, tmp_path, progress=QUIET)
    for key in ("E_Pa", "peak_stress_Pa", "strain_at_peak", "poisson_ratio", "porosity", "n_bonds", "steps"):
        assert measured[key] == summary[key], key
    assert (measured["cracks_tensile"], measured["cracks_shear"]) == (summary["cracks"]["tensile"],
                                                                      summary["cracks"]["shear"])
    assert measured == {**measure_cube(config), "wall_time_s": measured["wall_time_s"]}  # deterministic


@pytest.mark.slow
def test_a_3d_calibration_finds_the_kn_and_bond_of_a_synthetic_target(tmp_path):
    """A target made by the cube itself (kn = 1.5e7 N/m, bond 60 N, seed 1) is found: kn within 1 % and the bond
    within 3 %, ``converged`` as the last iterate's distance to the targets says; the E-kn line passes through its
    two probes, one run per iterate, and the calibrated cube that reproduce runs with its files gives back the last
    iterate.

    The genesis makes one packing per seed whatever the kn (``dem.spheres.genesis.PACKING_STIFFNESS``), so the
    iterates differ by their parameters only. The peak of this 700-sphere cube is still no smooth function of them
    (it moves by 1-3 % against the trend between runs 1 % apart in the bond or 0.2 % in kn, docs/studies.md), so the targets are asked to 3 %."""
    target = measure_cube(SMALL.config(1.5e7, 60.0, 1, 20.0))
    tolerance = 0.03
    r = calibrate(target["E_Pa"], target["peak_stress_Pa"], 20.0, [1], SMALL, tmp_path, Backend("serial"),
                  tolerance=tolerance, max_iterations=6, progress=QUIET)
    assert r["converged"]
    assert r["found"]["kn_N_m"] == pytest.approx(1.5e7, rel=0.01)
    assert r["found"]["bond_N"] == pytest.approx(60.0, rel=0.03)
    assert r["dim"] == 3 and r["found_over_paper"] is None and r["units"]["bond_N"] == "N per contact bond"
    line = r["E_kn_line"]
    for kn, E in zip(line["probes_kn_N_m"], line["E_Pa"]):
        probe = measure_cube(SMALL.config(kn, 40.0, 1, 20.0))  # the probes at the first bond, 40 N
        assert probe["E_Pa"] == E and line["slope"] * kn + line["intercept_Pa"] == pytest.approx(E, rel=1e-12)
    assert r["model_runs"] == 2 + len(r["history"]) <= 8
    last = r["history"][-1]
    within = (abs(last["E_Pa"] - target["E_Pa"]) <= tolerance * target["E_Pa"]
              and abs(last["strength_Pa"] - target["peak_stress_Pa"]) <= tolerance * target["peak_stress_Pa"])
    assert r["converged"] == within
    assert r["found"]["kn_N_m"] == last["kn_N_m"] and r["found"]["ks_N_m"] == pytest.approx(0.2083 * last["kn_N_m"])
    report = json.loads((tmp_path / "calibration.json").read_text())
    assert calibrated_config(report).kn_N_m == last["kn_N_m"]
    calibrated_cube_run(report, tmp_path / "dem3d-calibrated")  # as reproduce draws it beside the lab
    again = json.loads((tmp_path / "dem3d-calibrated" / "summary.json").read_text())
    assert (again["E_Pa"], again["peak_stress_Pa"]) == (last["E_Pa"], last["strength_Pa"])
    # a warm start at the found values (as reproduce calibrates again from a recorded calibration): no probes, one
    # iterate, its run read from the cache
    warm = calibrate(target["E_Pa"], target["peak_stress_Pa"], 20.0, [1], SMALL, tmp_path, Backend("serial"),
                     tolerance=tolerance, progress=QUIET, start=(last["kn_N_m"], last["bond_N"]))
    assert warm["converged"] and warm["E_kn_line"] is None and len(warm["history"]) == 1
    assert (warm["model_runs"], warm["model_runs_computed_now"]) == (1, 0)
    assert warm["found"] == r["found"] and warm["warm_start"] == {"kn_N_m": last["kn_N_m"], "bond_N": last["bond_N"]}


@pytest.mark.parametrize("argv,words", [
    (["calibrate", "--dim", "3", "--size", "paper"], ["size (--size)", "'paper'", "quick, default"]),
    (["calibrate", "--dim", "2", "--size", "default"], ["size (--size)", "'default'", "quick, paper"]),
    (["calibrate", "--dim", "3", "--friction-angle", "95"], ["friction_deg (--friction-angle)", "95", "deg"]),
])
def test_bad_3d_calibration_input_fails_before_computing(argv, words, tmp_path, capsys):
    out = tmp_path / "o"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err
    assert not out.exists()


def test_a_model_of_an_unknown_dimension_or_size_is_refused():
    with pytest.raises(ValueError, match="dim = 4"):
        Model(dim=4)
    with pytest.raises(ValueError, match="size = 'paper' is not allowed with dim = 3"):
        Model(dim=3, size="paper")
