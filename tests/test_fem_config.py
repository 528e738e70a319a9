"""Solver settings apart from material settings: the ``solver`` tables of FemConfig, DamageConfig and PlasticConfig,
the flat layout of earlier config.toml files, and config.toml files that rerun their run."""

import json
import tomllib

import pytest

from compare.cli import main
from fem.damage import DamageConfig, DamageSolverSettings
from fem.params import STICK_PENALTY_DAMAGE, STICK_PENALTY_PLASTIC, FemConfig, FemSolverSettings
from fem.plasticity import PlasticConfig, PlasticSolverSettings


def test_each_config_keeps_its_solver_settings_in_a_table_of_their_own():
    fem = FemConfig().model_dump()
    assert set(fem["solver"]) == {"method", "tol", "contact_tol", "contact_max_iter", "contact_load_steps"}
    assert not {"solver_tol", "contact_tol"} & set(fem)
    damage = DamageConfig().model_dump()
    assert {"tol", "max_iter", "step_strain", "friction_penalty"} <= set(damage["solver"])
    assert {"tensile_limit_Pa", "max_damage", "vtu_every"} <= set(damage) and "tol" not in damage
    plastic = PlasticConfig().model_dump()
    assert {"bbar", "tol", "growth", "friction_penalty"} <= set(plastic["solver"])
    assert "compressive_strength_Pa" in plastic and "tol" not in plastic
    # one definition of the Coulomb stick spring, a default per solver
    assert DamageSolverSettings().friction_penalty == STICK_PENALTY_DAMAGE == 1e3
    assert PlasticSolverSettings().friction_penalty == STICK_PENALTY_PLASTIC == 10.0


def test_the_flat_layout_of_earlier_files_means_the_same():
    assert FemConfig(solver="cg", solver_tol=1e-9, contact_tol=1e-8, contact_load_steps=3) == FemConfig(
        solver=FemSolverSettings(method="cg", tol=1e-9, contact_tol=1e-8, contact_load_steps=3))
    assert DamageConfig(max_iter=150, stop_fraction=0.9) == DamageConfig(solver={"max_iter": 150, "stop_fraction": 0.9})
    assert PlasticConfig(bbar=False, growth=2.0) == PlasticConfig(solver={"bbar": False, "growth": 2.0})
    # the table's value stands where both are given (a flag over a file of the flat layout)
    assert DamageConfig(tol=1e-3, solver={"tol": 1e-5}).solver.tol == 1e-5


def test_a_damage_run_reruns_from_its_config(tmp_path):
    first = tmp_path / "a"
    assert main(["fem", "--material", "damage", "--bc", "fixed", "--cells", "3", "--slices", "2", "--max-strain",
                 "0.008", "--tol", "5e-5", "--no-render", "--out", str(first)]) == 0
    written = tomllib.loads((first / "fixed" / "config.toml").read_text())
    assert written["cells"] == 3 and written["damage"]["solver"]["tol"] == 5e-5
    second = tmp_path / "b"
    assert main(["fem", "--material", "damage", "--config", str(first / "fixed" / "config.toml"), "--no-render",
                 "--out", str(second)]) == 0
    a = json.loads((first / "fixed" / "summary.json").read_text())
    b = json.loads((second / "fixed" / "summary.json").read_text())
    assert a["peak"] == b["peak"] and a["end"] == b["end"] and a["energy"] == b["energy"]
    assert a["parameters"]["tol"]["value"] == b["parameters"]["tol"]["value"] == 5e-5  # the summary's layout is flat


def test_a_config_of_the_flat_layout_reruns_with_a_flag_over_it(tmp_path, capsys):
    old = tmp_path / "old.toml"
    old.write_text('cells = 4\nslices = 3\nbc = "coulomb"\nmu = 0.2\nsolver = "cg"\nsolver_tol = 1e-10\n'
                   "contact_tol = 1e-9\ncontact_max_iter = 2000\ncontact_load_steps = 1\n")
    assert main(["fem", "--config", str(old), "--solver", "direct", "--no-render", "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "coulomb" / "summary.json").read_text())
    assert s["linear_solves"][0]["method"] == "direct"
    written = tomllib.loads((tmp_path / "o" / "coulomb" / "config.toml").read_text())
    assert written["solver"]["method"] == "direct" and "solver_tol" not in written


@pytest.mark.parametrize(
    "argv,words",
    [
        (["--material", "damage", "--tol", "-1"], ["solver.tol", "--tol", "-1.0", "0 < solver.tol < 0.1", "dimensionless"]),
        (["--material", "damage", "--step-strain", "0.002"],
         ["solver.step_strain (--step-strain)", "0.002", "solver.max_step_strain (--max-step-strain)"]),
        (["--material", "plastic", "--plateau-fraction", "0.9"], ["solver.plateau_fraction", "--plateau-fraction", "0.9", "< 0.5"]),
        (["--solver", "foo"], ["solver.method", "--solver", "'foo'", "'cg'"]),
    ],
)
def test_a_bad_solver_setting_names_its_flag_value_range_and_unit(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["fem", "--cells", "4", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err, err
    assert not out.exists()
