"""Command line: bad input stops early with one clear line and exit status 2; config round trip."""

import json
import shutil
import subprocess

import pytest

from compare.cli import main


@pytest.mark.parametrize(
    "argv,words",
    [
        (["--E=-3e9"], ["E_Pa", "--E", "-3000000000.0", "0 < E_Pa", "Pa"]),
        (["--nu", "0.5"], ["nu", "0.5", "-1 < nu < 0.5", "dimensionless"]),
        (["--nu", "-1.2"], ["nu", "-1.2", "-1 < nu < 0.5"]),
        (["--cells", "0"], ["cells", "0", "2 <= cells <= 64"]),
        (["--cells", "100"], ["cells", "100", "2 <= cells <= 64"]),
        (["--bc", "all", "--mu", "0.2"], ["mu", "0.2", "only used with bc = 'coulomb'", "dimensionless"]),
        (["--bc", "glued"], ["bc", "glued", "fixed", "coulomb", "all"]),
        (["--bc", "coulomb", "--mu", "-0.1"], ["mu", "-0.1", "0 <= mu", "dimensionless"]),
        (["--bc", "coulomb"], ["mu", "required"]),
        (["--friction-angle", "95"], ["friction_angle_deg", "95", "< 90", "deg"]),
        (["--order", "3"], ["order", "3", "one of 1 or 2"]),
        (["--cells", "4", "--slices", "5"], ["slices", "5", "at most cells//2 + 1 = 3"]),
    ],
)
def test_bad_values_fail_before_computing_with_one_line(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["fem", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err
    assert not out.exists()


def test_output_folder_that_is_a_file_is_refused_before_computing(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("not a folder")
    assert main(["fem", "--cells", "4", "--slices", "3", "--out", str(target)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_unreadable_config_is_reported(tmp_path, capsys):
    assert main(["fem", "--config", str(tmp_path)]) == 2  # a folder
    assert "cannot be read" in capsys.readouterr().err
    latin = tmp_path / "latin.toml"
    latin.write_bytes("cells = 4 # \xe9\n".encode("latin-1"))
    assert main(["fem", "--config", str(latin)]) == 2
    assert "cannot be read as UTF-8" in capsys.readouterr().err


def test_unknown_nested_parameter_lists_its_own_table(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[failure]\ncohesion = 3\n")
    assert main(["fem", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "unknown parameter 'failure.cohesion'" in err and "cohesion_Pa" in err and "cells" not in err


def test_unknown_or_bad_config_file_is_reported(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("cells = 4\nstiffness = 3\n")
    assert main(["fem", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "unknown parameter 'stiffness'" in capsys.readouterr().err
    broken = tmp_path / "broken.toml"
    broken.write_text("cells = = 4\n")
    assert main(["fem", "--config", str(broken)]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_written_config_reproduces_the_run(tmp_path):
    first = tmp_path / "a"
    assert main(["fem", "--bc", "coulomb", "--mu", "0.2", "--cells", "4", "--nu", "0.25", "--no-render", "--out", str(first)]) == 0
    second = tmp_path / "b"
    assert main(["fem", "--config", str(first / "coulomb" / "config.toml"), "--no-render", "--out", str(second)]) == 0
    a = json.loads((first / "coulomb" / "summary.json").read_text())
    b = json.loads((second / "coulomb" / "summary.json").read_text())
    for key in ("bc", "cells", "nu", "reaction_force_N", "sigma_zz_min_Pa", "contact"):
        if key == "contact":
            assert a[key]["iterations"] == b[key]["iterations"] and a[key]["mu"] == b[key]["mu"] == 0.2
        else:
            assert a[key] == b[key]


def test_console_script_help_names_units():
    script = shutil.which("cubestudy")
    assert script, "the cubestudy console script is not installed"
    out = subprocess.run([script, "fem", "--help"], capture_output=True, text=True, check=True).stdout
    for word in ("Pa", "in m", "deg", "--bc", "--mu", "coulomb", "field.vtu"):
        assert word in out
