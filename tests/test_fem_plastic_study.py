"""The limit-load study (fem.plastic_study) and ``cubestudy fem --material plastic``: exact answers, files, CLI."""

import json

import meshio
import numpy as np
import pytest

from compare.cli import main
from fem.params import FemConfig
from fem.plastic_study import CURVE_COLUMNS, PlasticConfig, run_plastic_study

F_C = 40e6


def test_frictionless_limit_is_the_uniaxial_strength_with_a_uniform_field(tmp_path):
    s = run_plastic_study(FemConfig(cells=3, bc="both-frictionless"), PlasticConfig(compressive_strength_Pa=F_C),
                          tmp_path, progress=lambda _: None, render=False)
    assert s["reached_plateau"] and s["stop_reason"] == "plateau"
    assert s["limit_stress_Pa"] == pytest.approx(F_C, rel=1e-6)
    assert s["limit_force_N"] == pytest.approx(F_C * 0.05**2, rel=1e-6)
    lines = (tmp_path / "curve.csv").read_text().splitlines()
    assert lines[0].split(",") == CURVE_COLUMNS and len(lines) == s["steps"] + 3  # header, unloaded, first yield
    cell = meshio.read(tmp_path / "plastic.vtu").cell_data
    stress = cell["stress_Pa"][0].reshape(-1, 3, 3)
    uniaxial = np.zeros((3, 3))
    uniaxial[2, 2] = -F_C
    assert np.allclose(stress, uniaxial, atol=1e-4 * F_C)  # float32 in the file
    assert np.allclose(cell["von_mises_Pa"][0], F_C, rtol=1e-4)
    assert np.allclose(cell["cone_point_fraction"][0], 1.0)
    strain = cell["equivalent_plastic_strain"][0]
    assert strain.min() > 0 and np.ptp(strain) < 1e-6 * strain.max()
    assert np.allclose(cell["volumetric_plastic_strain"][0], 0.0, atol=1e-9)  # psi = 0: no plastic volume change


def test_coulomb_platens_raise_the_limit_and_the_specimen_slips_outwards(tmp_path):
    limits = {}
    for mu in (0.05, 0.2):
        out = tmp_path / f"mu{mu}"
        s = run_plastic_study(FemConfig(cells=4, bc="coulomb", mu=mu), PlasticConfig(compressive_strength_Pa=F_C),
                              out, progress=lambda _: None, render=False)
        assert s["reached_plateau"]
        limits[mu] = s["limit_over_f_c"]
    assert 1.0 < limits[0.05] < limits[0.2]
    vtu = meshio.read(tmp_path / "mu0.2" / "plastic.vtu")
    z = vtu.points[:, 2]
    slip = vtu.point_data["platen_slip_m"]
    on_platen = np.isclose(z, 0.0) | np.isclose(z, 0.05)
    assert np.all(slip[~on_platen] == 0.0) and np.all(slip[:, 2] == 0.0)
    outward = np.einsum("ij,ij->i", slip[:, :2], vtu.points[:, :2] - 0.025)
    moved = np.linalg.norm(slip, axis=1) > 1e-9
    assert moved.sum() > 0 and np.all(outward[moved] > 0)  # the lateral expansion drags the faces outwards
    assert set(np.unique(vtu.point_data["platen_sliding"])) <= {0.0, 1.0}


def test_a_run_without_plateau_reports_no_limit(tmp_path):
    s = run_plastic_study(FemConfig(cells=3, bc="fixed"), PlasticConfig(max_strain=0.012), tmp_path,
                          progress=lambda _: None, render=False)
    assert not s["reached_plateau"] and s["stop_reason"] == "max_strain"
    assert s["limit_force_N"] is None and s["limit_over_f_c"] is None
    assert s["largest_stress_Pa"] > 33e6 and s["end"]["strain"] == pytest.approx(0.012)


def test_cli_runs_renders_and_reruns_from_its_config(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["fem", "--material", "plastic", "--bc", "coulomb", "--mu", "0.1", "--cells", "3", "--slices", "2",
                 "--compressive-strength", "30e6", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    s = json.loads((out / "coulomb" / "summary.json").read_text())
    assert s["reached_plateau"] and f"{s['limit_over_f_c']:.4f} f_c" in printed
    assert s["limit_over_f_c"] > 1.0  # end restraint
    for name in ("curve.png", "slices-plastic_strain.png"):
        assert (out / "coulomb" / name).stat().st_size > 1000
    again = tmp_path / "again"
    assert main(["fem", "--material", "plastic", "--no-render", "--config",
                 str(out / "coulomb" / "config.toml"), "--out", str(again)]) == 0
    r = json.loads((again / "coulomb" / "summary.json").read_text())
    assert r["limit_force_N"] == pytest.approx(s["limit_force_N"], rel=1e-12)
    assert r["material"]["compressive_strength_Pa"] == 30e6


@pytest.mark.parametrize(
    "argv,words",
    [
        (["--material", "plastic", "--dilation-angle", "40"],
         ["dilation_angle_deg", "--dilation-angle", "40", "friction_angle_deg", "deg"]),
        (["--material", "plastic", "--compressive-strength", "-1"], ["compressive_strength_Pa", "-1", "Pa"]),
        (["--material", "plastic", "--dp-friction-angle", "70"], ["friction_angle_deg", "70", "< 60", "deg"]),
        (["--material", "plastic", "--order", "2"], ["order", "2", "--material plastic"]),
        (["--material", "plastic", "--tensile-limit", "3e6"], ["--tensile-limit", "need --material damage"]),
        (["--dp-friction-angle", "30"], ["--dp-friction-angle", "need --material plastic"]),
        (["--material", "damage", "--no-bbar"], ["--no-bbar", "need --material plastic"]),
        (["--max-strain", "0.01"], ["--max-strain", "need --material damage or plastic"]),
    ],
)
def test_bad_plastic_input_fails_before_computing(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["fem", "--cells", "3", "--slices", "2", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err, err
    assert not out.exists()
