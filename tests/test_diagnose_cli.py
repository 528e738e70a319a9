"""`cubestudy diagnose` on the command line: its modes, its files and its one-line errors."""

import json

from shared_data import BAM, needs_bam

from compare.cli import main


def test_paper_mode_writes_the_bounds_and_the_diagnosis(tmp_path):
    assert main(["diagnose", "--paper", "--out", str(tmp_path)]) == 0
    p = json.loads((tmp_path / "paper.json").read_text())
    c = p["conclusion"]
    # one crosshead record: E_specimen >= E_crosshead / (fixed-platen stiffening), and no upper bound
    assert 3.0e9 < c["E_specimen_lower_bound_Pa"] < 3.269e9 and c["E_specimen_upper_bound_Pa"] is None
    assert {"diagnosis.html", "diagnosis.json", "paper-modulus.png"} <= {f.name for f in tmp_path.iterdir()}


@needs_bam
def test_lab_mode_fits_the_compliance_on_one_run_and_recovers_the_other(tmp_path):
    files = [BAM / "M01" / f for f in ("emod-run03.csv", "emod-run05.csv", "emod-Z04.xml", "emod-Z05.xml")]
    assert main(["diagnose", "--lab", *map(str, files), "--train", "M01/emod-run03*", "--no-bootstrap",
                 "--out", str(tmp_path)]) == 0
    d = json.loads((tmp_path / "diagnosis.json").read_text())
    assert d["verdict"]["diagnosed"] and "compliance" in d["verdict"]["effect"]
    held = d["specimens"]["emod-run05.csv"]
    assert not held["in_training_set"]
    assert abs(held["E_specimen_Pa"] / held["E_lab_xml_Pa"] - 1) < 0.10  # within 10 % of the lab's extensometers
    assert held["E_crosshead_Pa"] < 0.6 * held["E_lab_xml_Pa"]  # what the crosshead alone reads
    assert (tmp_path / "diagnosis.html").exists()


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["diagnose", "--lab", str(tmp_path / "none.dat"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["diagnose", "--lab", str(tmp_path), "--effects", "magic", "--out", str(tmp_path / "o")]) == 2
    assert "effects (--effects) = magic is not allowed" in capsys.readouterr().err
    assert main(["diagnose", "--validate", "--twins", "ghost", "--out", str(tmp_path / "o")]) == 2
    assert "twins (--twins) = ghost" in capsys.readouterr().err
    assert main(["diagnose", "--paper", "--dem-size", "paper", "--cases", "3", "--out", str(tmp_path / "o")]) == 2
    assert "--cases, --dem-size: options of --validate" in capsys.readouterr().err
    assert main(["diagnose", "--validate", "--cases", "0", "--out", str(tmp_path / "o")]) == 2
    assert "cases (--cases) = 0 is not allowed" in capsys.readouterr().err
    assert main(["diagnose", "--lab", str(tmp_path), "--nu", "0.7", "--out", str(tmp_path / "o")]) == 2
