"""The real-data checks find their records by the records' own fields (not the BAM file names), carry the
sensitivity of the cube / cylinder explanation to the FEM mesh and nu, and read the paper's numbers from
compare.paper."""

import shutil
from pathlib import Path

import pytest

from compare import effects as fx
from compare import lab_checks
from compare.diagnose import record_keys
from compare.lab_checks import (
    PAPER_CUBE,
    capacity,
    first_of_each_mix,
    strength_ratio_check,
)
from compare.paper import paper_value

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "bam-7188"
lab = pytest.mark.skipif(not DATA.exists(), reason=f"lab data not found at {DATA}")


def test_paper_cube_reads_compare_paper():
    assert PAPER_CUBE["side_m"] == paper_value("cube_side")
    assert PAPER_CUBE["E_crosshead_Pa"] == paper_value("lab_E")
    assert PAPER_CUBE["strength_Pa"] == paper_value("lab_strength")
    assert PAPER_CUBE["calibrated_kn_N_m"] == paper_value("calibrated_kn")


def test_capacity_is_the_measure_of_compare_effects():
    got = capacity("prism", 1.0, 0.2, "fixed", None, fx.FEM_CELLS)
    assert got == pytest.approx(fx.fem_response(fx.FemSpec("prism", 1.0, 0.2, "fixed")).capacity_ratio, rel=1e-9)


def _renamed_copy(src: Path, dst: Path) -> Path:
    """M01's files under names without 'emod-', '-28d-', 'cube' or 'cylinder' (the headers still say what they are)."""
    dst.mkdir()
    for i, p in enumerate(sorted(src.iterdir())):
        shutil.copy(p, dst / f"rec{i:02d}{p.suffix}")
    return dst


@pytest.fixture(scope="module")
def small_grid():
    mp = pytest.MonkeyPatch()
    mp.setattr(lab_checks, "SENSITIVITY_CELLS", (8,))
    mp.setattr(lab_checks, "SENSITIVITY_NU", (0.15, 0.2))
    mp.setattr(lab_checks, "DAMAGE_CELLS", (4,))
    yield
    mp.undo()


@lab
def test_one_mix_folder_and_renamed_files_give_the_ratio(tmp_path, small_grid):
    quiet = {"progress": lambda _: None, "uncertainty": False}
    one = strength_ratio_check([DATA / "M01"], tmp_path / "one", **quiet)
    renamed = strength_ratio_check([_renamed_copy(DATA / "M01", tmp_path / "renamed")], tmp_path / "two", sensitivity=False,
                                   **quiet)
    assert one["mixes"] == ["M01"] == renamed["mixes"]
    a, b = one["all_mixes"]["ratios"]["M01"], renamed["all_mixes"]["ratios"]["M01"]
    assert a["n_cubes"] == 3 and a["n_cylinders"] >= 2
    assert 1.0 < a["measured_ratio"] < 1.3
    assert b["measured_ratio"] == pytest.approx(a["measured_ratio"], rel=1e-12)
    assert b["predicted_ratio"] == pytest.approx(a["predicted_ratio"], rel=1e-9)
    assert {r["age_days"] for r in renamed["records"].values()} == {28.0}
    assert not one["leave_one_mix_out"] and one["leave_one_mix_out_note"]
    s = one["sensitivity"]
    assert s["cells"] == [8] and s["nu"] == [0.15, 0.2]
    assert set(s["ceiling_ratio"]) == {"cells_8"} and set(s["ceiling_ratio"]["cells_8"]) == {"nu_0.15", "nu_0.2"}
    assert s["ceiling_ratio"]["cells_8"]["nu_0.15"] < s["ceiling_ratio"]["cells_8"]["nu_0.2"]
    assert 1.0 < s["ratio_at_fitted_mu"]["cells_8"]["nu_0.2"] <= s["ceiling_ratio"]["cells_8"]["nu_0.2"] + 1e-9
    assert s["ratio_at_fitted_mu"]["cells_8"]["nu_0.2"] == pytest.approx(a["predicted_ratio"], rel=0.01)
    assert "heuristic" in one["caveat"] and "heuristic" in one["method"]
    assert one["caveat"] in one["all_mixes"]["verdict"]
    limit = one["damage_limit_loads"]
    tresca, coulomb = sorted(limit["rows"], key=lambda r: r["friction_angle_deg"])
    for row in (tresca, coulomb):  # frictionless platens: uniaxial stress in both shapes, the same peak
        assert row["floor_ratio"] == pytest.approx(1.0, abs=1e-6)
        assert all(v for k, v in row.items() if k.endswith("converged_to_peak"))
    assert 1.0 < tresca["ceiling_ratio"] < coulomb["ceiling_ratio"]  # confinement raises the restrained cube more
    assert limit["summary"] in one["caveat"] and renamed["damage_limit_loads"] is None


@lab
def test_emod_runs_and_training_set_by_mix_not_by_name(tmp_path):
    folder = _renamed_copy(DATA / "M01", tmp_path / "renamed")
    runs, files = lab_checks._emod_runs([folder])
    assert len(runs) == 3 and all(r.kind == "emod" and r.mix == "M01" for r in runs)
    assert sum(p.suffix == ".xml" for p in files) == 3
    keys = record_keys([r.source for r in runs])
    assert len(first_of_each_mix(runs, keys)) == 1
    both = [DATA / "M01", DATA / "M02"]
    runs, _ = lab_checks._emod_runs(both)
    train = first_of_each_mix(runs, record_keys([r.source for r in runs]))
    assert train == ["emod-run03.csv", "emod-run07.csv"]  # the first usable run of M01 and of M02
