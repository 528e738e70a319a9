"""The real-data checks find their records by the records' own fields (not the BAM file names), carry the
sensitivity of the cube / cylinder explanation to the FEM mesh and nu, and read the paper's numbers from
compare.paper."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from tolerances import solved

from compare.gap.fem_responses import FEM_CELLS, FemSpec, fem_response
from compare.gap.paper_record import PAPER_CUBE
from compare.gap.records import record_keys
from compare.gap.validate.emod import emod_runs, first_of_each_mix
from compare.gap.validate.strength_ratio import strength_ratio_check
from compare.paper import paper_value
from compare.studies import cube_cylinder, plastic_ratio
from compare.studies.cube_cylinder import capacity, concrete_like
from fem.damage import SHEAR, TENSION, DamageConfig, loading_index
from fem.params import FemConfig
from fem.plasticity import PlasticConfig

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "bam-7188"
lab = pytest.mark.skipif(not DATA.exists(), reason=f"lab data not found at {DATA}")


def test_paper_cube_reads_compare_paper():
    assert PAPER_CUBE["side_m"] == paper_value("cube_side")
    assert PAPER_CUBE["E_crosshead_Pa"] == paper_value("lab_E")
    assert PAPER_CUBE["strength_Pa"] == paper_value("lab_strength")
    assert PAPER_CUBE["calibrated_kn_N_m"] == paper_value("calibrated_kn")


@pytest.mark.parametrize("phi", [0.0, 30.0])
def test_concrete_like_fails_at_its_strengths_in_uniaxial_compression_and_tension(phi):
    f_cm = 38e6  # a C30/37: Model Code 2010 table 5.1-2 gives f_ctm = 2.9 MPa
    config = DamageConfig(**concrete_like(f_cm, phi))
    assert config.tensile_limit_Pa == pytest.approx(0.30 * 30.0 ** (2 / 3) * 1e6, rel=1e-12)
    assert config.tensile_limit_Pa == pytest.approx(2.9e6, abs=0.05e6)
    assert config.fracture_energy_J_per_m2 == pytest.approx(73.0 * 38.0**0.18, rel=1e-12)
    assert config.shear_retention_Pa / config.shear_limit_Pa == pytest.approx(4.5 / 10.5, rel=1e-12)
    compression = np.diag([0.0, 0.0, -f_cm])
    index, mode = loading_index(compression, config)
    assert index == pytest.approx(1.0, rel=1e-7) and mode == SHEAR  # closed-form eigenvalues: ~1e-8
    tension = np.diag([0.0, 0.0, config.tensile_limit_Pa])
    index, mode = loading_index(tension, config)
    assert index == pytest.approx(1.0, rel=1e-7) and mode == TENSION
    assert concrete_like(100e6, phi)["tensile_limit_Pa"] == pytest.approx(2.12e6 * math.log(11.0), rel=1e-12)


def test_concrete_like_tensile_strength_is_continuous_at_c50():
    below, above = (concrete_like(f, 30.0)["tensile_limit_Pa"] for f in (58e6 - 1.0, 58e6 + 1.0))
    assert below == pytest.approx(0.30 * 50.0 ** (2 / 3) * 1e6, rel=1e-6)
    assert above == pytest.approx(2.12e6 * math.log(6.8), rel=1e-6)
    assert above == pytest.approx(below, rel=0.005)  # the Model Code's two formulas meet at C50


def test_concrete_like_refuses_a_strength_outside_the_model_code():
    with pytest.raises(ValueError, match=r"f_cm_Pa = 5e\+06 .*2e7 and 1.28e8 \[unit: Pa\]"):
        concrete_like(5e6, 30.0)


def test_damage_ceiling_refuses_a_bad_strength_before_any_run(monkeypatch):
    import fem.damage_solve

    monkeypatch.setattr(fem.damage_solve, "DamageSolver", None)  # a run would fail on this, not on the check
    sizes = {"cube_side_m": 0.15, "cylinder_diameter_m": 0.1, "cylinder_height_m": 0.3}
    for bad in (5e6, float("nan")):
        with pytest.raises(ValueError, match="f_cm_Pa = "):
            cube_cylinder.damage_ceiling(sizes, bad, {}, progress=lambda _: None)


def test_capacity_is_the_measure_of_compare_effects():
    got = capacity("prism", 1.0, 0.2, "fixed", None, FEM_CELLS)
    assert got == pytest.approx(fem_response(FemSpec("prism", 1.0, 0.2, "fixed")).capacity_ratio, rel=1e-9)


def _renamed_copy(src: Path, dst: Path) -> Path:
    """M01's files under names without 'emod-', '-28d-', 'cube' or 'cylinder' (the headers still say what they are)."""
    dst.mkdir()
    for i, p in enumerate(sorted(src.iterdir())):
        shutil.copy(p, dst / f"rec{i:02d}{p.suffix}")
    return dst


@pytest.fixture(scope="module")
def small_grid():
    mp = pytest.MonkeyPatch()
    mp.setattr(cube_cylinder, "SENSITIVITY_CELLS", (8,))
    mp.setattr(cube_cylinder, "SENSITIVITY_NU", (0.15, 0.2))
    mp.setattr(cube_cylinder, "DAMAGE_CELLS", (4,))
    mp.setattr(plastic_ratio, "CELLS", 4)
    mp.setattr(plastic_ratio, "MESHES", (4,))
    mp.setattr(plastic_ratio, "MU_GRID", (0.05, 0.1, 0.15, 0.2))
    yield
    mp.undo()


@pytest.mark.slow
@lab
def test_one_mix_folder_and_renamed_files_give_the_ratio(tmp_path, small_grid):
    quiet = {"progress": lambda _: None, "uncertainty": False}
    one = strength_ratio_check([DATA / "M01"], tmp_path / "one", limit_studies=cube_cylinder.limit_studies, **quiet)
    renamed = strength_ratio_check([_renamed_copy(DATA / "M01", tmp_path / "renamed")], tmp_path / "two", **quiet)
    assert one["mixes"] == ["M01"] == renamed["mixes"]
    a, b = one["all_mixes"]["ratios"]["M01"], renamed["all_mixes"]["ratios"]["M01"]
    assert a["n_cubes"] == 3 and a["n_cylinders"] >= 2
    assert 1.0 < a["measured_ratio"] < 1.3
    assert b["measured_ratio"] == pytest.approx(a["measured_ratio"], rel=1e-12)
    # mu is fitted by the diagnosis' least_squares (scipy's default ftol = xtol = 1e-8); equal bit for bit here
    assert b["predicted_ratio"] == pytest.approx(a["predicted_ratio"], rel=solved(1e-8))
    assert {r["age_days"] for r in renamed["records"].values()} == {28.0}
    assert not one["leave_one_mix_out"] and one["leave_one_mix_out_note"]
    s = one["sensitivity"]
    assert s["cells"] == [8] and s["nu"] == [0.15, 0.2]
    assert set(s["ceiling_ratio"]) == {"cells_8"} and set(s["ceiling_ratio"]["cells_8"]) == {"nu_0.15", "nu_0.2"}
    assert s["ceiling_ratio"]["cells_8"]["nu_0.15"] < s["ceiling_ratio"]["cells_8"]["nu_0.2"]
    # the ratio at the fitted mu is ADMM-solved (default contact_tol), the ceiling fixed; both ratios are about 1
    contact = solved(FemConfig().solver.contact_tol)
    assert 1.0 < s["ratio_at_fitted_mu"]["cells_8"]["nu_0.2"] <= s["ceiling_ratio"]["cells_8"]["nu_0.2"] + contact
    assert s["ratio_at_fitted_mu"]["cells_8"]["nu_0.2"] == pytest.approx(a["predicted_ratio"], rel=0.01)
    assert "heuristic" in one["caveat"] and "heuristic" in one["method"]
    assert one["caveat"] in one["all_mixes"]["verdict"]
    limit = one["damage_limit_loads"]
    sizes = limit["sizes_m"]  # M01: 150 mm cubes, cylinders of about 99 x 300 mm (the data's README)
    assert sizes["cube_side_m"] == pytest.approx(0.150, rel=0.02)
    assert sizes["cylinder_diameter_m"] == pytest.approx(0.099, rel=0.03)
    assert sizes["cylinder_height_m"] == pytest.approx(0.300, rel=0.03)
    together = json.loads((tmp_path / "one" / "all" / "diagnosis.json").read_text())["specimens"]
    cylinders = [s["strength_Pa"] for k, s in together.items() if one["records"][k]["shape"] == "cylinder"]
    assert len(cylinders) == a["n_cylinders"]  # the records the diagnosis used (not the aborted duplicate)
    assert limit["f_cm_Pa"] == pytest.approx(np.mean(cylinders), rel=1e-12)
    assert limit["f_cm_Pa"] == pytest.approx(52.2e6, rel=0.02)  # M01's Z02 and Z03, read from the raw files
    rows = {(r["material"], r["friction_angle_deg"]): r for r in limit["rows"]}
    assert set(rows) == {("paper", 0.0), ("paper", 30.0), ("mix", 30.0)}
    for row in rows.values():  # frictionless platens: uniaxial stress in both shapes, the same peak
        assert row["floor_ratio"] == pytest.approx(1.0, abs=1e-6)
        assert all(v for k, v in row.items() if k.endswith("converged_to_peak"))
        assert row["ceiling_ratio"] > 1.0
    # confinement raises the restrained cube more where the shear onset depends on pressure
    assert rows["paper", 0.0]["ceiling_ratio"] < rows["paper", 30.0]["ceiling_ratio"]
    mix = rows["mix", 30.0]
    phi = math.radians(30.0)  # its frictionless peak is the uniaxial strength it was given: f_cm
    uniaxial = 2 * mix["strengths"]["shear_limit_Pa"] * math.cos(phi) / (1 - math.sin(phi))
    assert mix["cube_frictionless_peak_Pa"] == pytest.approx(limit["f_cm_Pa"], rel=1e-3)
    assert uniaxial == pytest.approx(limit["f_cm_Pa"], rel=1e-12)
    assert limit["summary"] in one["caveat"] and renamed["damage_limit_loads"] is None
    plastic = one["plastic_limit_loads"]  # mu fitted on perfectly plastic limit loads of the same specimens
    assert plastic["f_c_Pa"] == limit["f_cm_Pa"] and plastic["cells"] == 4
    assert plastic["ratio_curve"][0]["ratio"] == pytest.approx(1.0, abs=solved(PlasticConfig().solver.tol))  # Newton-solved
    assert plastic["fixed_ratio"] > 1.3 > a["measured_ratio"]  # unlike the damage model, it can reach the ratio
    assert 0.05 < plastic["all_mixes"]["platen_mu"] < 0.2
    assert plastic["checks"]["ratio_run_at_fitted_mu"] == pytest.approx(a["measured_ratio"], rel=5e-3)
    assert plastic["summary"] in one["caveat"] and renamed["plastic_limit_loads"] is None
    assert (tmp_path / "one" / "plastic-ratio.png").stat().st_size > 10_000


@lab
def test_emod_runs_and_training_set_by_mix_not_by_name(tmp_path):
    folder = _renamed_copy(DATA / "M01", tmp_path / "renamed")
    runs, files = emod_runs([folder])
    assert len(runs) == 3 and all(r.kind == "emod" and r.mix == "M01" for r in runs)
    assert sum(p.suffix == ".xml" for p in files) == 3
    keys = record_keys([r.source for r in runs])
    assert len(first_of_each_mix(runs, keys)) == 1
    both = [DATA / "M01", DATA / "M02"]
    runs, _ = emod_runs(both)
    train = first_of_each_mix(runs, record_keys([r.source for r in runs]))
    assert train == ["emod-run03.csv", "emod-run07.csv"]  # the first usable run of M01 and of M02
