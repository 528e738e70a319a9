"""The diagnosis on real records (BAM series 7188): compliance fitted on some E-modulus runs recovers the others'
extensometer modulus from their crosshead; crosshead alone cannot separate compliance from the modulus; platen
friction explains the cube / cylinder strength ratio of a held-out mix; the outputs; the paper's cube."""

import json
from pathlib import Path

import pytest

from compare.gap.diagnose import diagnose
from compare.gap.paper_record import PAPER_CUBE, diagnose_paper
from compare.gap.records import select
from reports.diagnosis import write_pages

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "bam-7188"
pytestmark = pytest.mark.skipif(not DATA.exists(), reason=f"lab data not found at {DATA}")


def emod_files():
    return sorted(p for m in ("M01", "M02", "M03") for p in (DATA / m).glob("emod-*"))


@pytest.fixture(scope="module")
def emod_split(tmp_path_factory):
    out = tmp_path_factory.mktemp("emod")
    train = ["M01/emod-run03.csv", "M02/emod-run07.csv", "M03/emod-run13.csv"]
    result = diagnose(emod_files(), train=train, out=out, progress=lambda _: None, uncertainty=False)
    write_pages(out)  # the page is the caller's: the diagnosis writes its JSON and pictures
    return result, out


def test_compliance_fitted_on_some_runs_recovers_the_others_modulus(emod_split):
    result, _ = emod_split
    assert "compliance" in result["verdict"]["effect"]
    C = result["candidates"][0]["params"]["machine_compliance_m_N"]
    assert 0.8e-9 < C["value"] < 1.3e-9 and C["standard_error"] < 0.2 * C["value"]
    held = result["records"]["held_out"]
    assert len(held) == 5 and "emod-run12.csv" not in held + result["records"]["train"]  # flagged, skipped
    for key in held:
        s = result["specimens"][key]
        assert s["E_specimen_Pa"] > 1.5 * s["E_crosshead_Pa"]
        assert abs(s["E_specimen_vs_lab_xml_pct"]) < 15, key
        assert s["E_specimen_standard_error_Pa"] > 0
    best = result["candidates"][0]
    assert best["held_out_refits_E"] and "own modulus is refitted" in best["held_out_note"]
    check = best["held_out_E_specimen_check"]
    assert check["n"] == 5 and abs(check["rms_error_pct"]) < 15 and check["references"]


def test_outputs_of_a_diagnosis(emod_split):
    result, out = emod_split
    data = json.loads((out / "diagnosis.json").read_text())
    assert {"where", "candidates", "verdict", "specimens"} <= set(data)
    for c in data["candidates"]:
        assert {"effect", "params", "misfit_before", "misfit_after", "shrink_pct", "held_out_shrink_pct",
                "score"} <= set(c)
    assert set(data["specimens"]) == set(result["records"]["train"] + result["records"]["held_out"])
    assert sum(data["where"]["phase_shares"].values()) == pytest.approx(1.0)
    page = (out / "diagnosis.html").read_text()
    for name in ("diagnosis-curves.png", "diagnosis-features.png", "diagnosis-scores.png"):
        assert f'src="{name}"' in page and (out / name).stat().st_size > 1000
    assert "http" not in page
    assert "held-out shrink measured after each held-out specimen" in page.lower()


def test_crosshead_alone_cannot_separate_compliance_from_modulus():
    files = [DATA / "M01" / n for n in ("emod-run03.csv", "emod-Z04.xml")]
    result = diagnose(files, progress=lambda _: None, extensometers=False)
    assert result["verdict"]["effect"] != "compliance"
    text = " ".join(result["messages"])
    assert "cannot separate specimen stiffness from machine compliance" in text
    assert "extensometer" in text
    if result["verdict"]["diagnosed"]:  # whatever is named, the verdict itself says what the data leave open
        v = result["verdict"]["text"]
        assert "do not determine" in v or "cannot tell" in v, v


@pytest.mark.slow
def test_platen_friction_explains_the_cube_cylinder_ratio_of_a_held_out_mix():
    files = [p for m in ("M01", "M02", "M03") for p in sorted((DATA / m).glob("*-28d-*.dat"))]
    result = diagnose(files, train=["M01/*", "M02/*"], effects=["friction"], features_used=["peak_stress_Pa"],
                      progress=lambda _: None, uncertainty=False)
    best = result["candidates"][0]
    assert result["verdict"]["effect"] == "friction"
    assert 0.1 < best["params"]["platen_mu"]["value"] < 0.5
    assert best["held_out_shrink_pct"] > 50
    assert all(k.startswith("M03/") for k in result["records"]["held_out"])


def test_train_patterns_match_names_and_paths():
    paths = {"emod-run03.csv": "/d/M01/emod-run03.csv", "emod-run07.csv": "/d/M02/emod-run07.csv"}
    assert select(paths, ["M01/*"]) == ["emod-run03.csv"]
    assert select(paths, ["emod-run07.csv"]) == ["emod-run07.csv"]
    with pytest.raises(ValueError, match="matches none of the records"):
        select(paths, ["M09/*"])


def test_the_paper_cube(tmp_path):
    result = diagnose_paper(tmp_path, compliance_reference_m_N=1e-9, progress=lambda _: None)
    assert write_pages(tmp_path) == [tmp_path / "diagnosis.html"]
    assert not result["diagnosis"]["verdict"]["diagnosed"]
    assert any("cannot separate" in m for m in result["diagnosis"]["messages"])
    c = result["conclusion"]
    assert c["E_specimen_lower_bound_Pa"] == pytest.approx(PAPER_CUBE["E_crosshead_Pa"] / 1.0295, rel=0.01)
    ref = c["at_reference_compliance"]
    assert ref["E_specimen_frictionless_Pa"] > PAPER_CUBE["E_crosshead_Pa"]
    assert ref["kn_N_m_frictionless"] == pytest.approx(
        PAPER_CUBE["calibrated_kn_N_m"] * ref["E_specimen_frictionless_Pa"] / PAPER_CUBE["E_crosshead_Pa"])
    assert (tmp_path / "paper-modulus.png").exists() and (tmp_path / "diagnosis.html").exists()


def test_cross_validation_hides_the_held_out_extensometers():
    """Without --train every record is held out once: one with extensometers is then modelled by its crosshead
    (its extensometers hidden), and its corrected modulus is checked against them."""
    files = [DATA / "M01" / n for n in ("emod-run03.csv", "emod-Z04.xml")]
    files += [DATA / "M02" / n for n in ("emod-run07.csv", "emod-Z04.xml")]
    result = diagnose(files, effects=["compliance"], progress=lambda _: None, uncertainty=False)
    assert result["records"]["held_out_method"] == "2-fold cross-validation"
    c = result["candidates"][0]
    assert c["held_out_extensometers_hidden"] == sorted(result["records"]["train"])
    assert c["held_out_E_specimen_check"]["n"] == 2
