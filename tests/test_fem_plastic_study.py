"""The limit-load study (fem.plastic_study) and ``cubestudy fem --material plastic``: exact answers, files, CLI."""

import json
import tomllib

import meshio
import numpy as np
import pytest
from tolerances import solved

from compare.cli import main
from fem.params import FemConfig
from fem.plastic_study import CURVE_COLUMNS, run_plastic_study
from fem.plasticity import PlasticConfig

F_C = 40e6
NEWTON = solved(PlasticConfig().solver.tol)  # the limit load and its fields are Newton-solved


def test_frictionless_limit_is_the_uniaxial_strength_with_a_uniform_field(tmp_path):
    s = run_plastic_study(FemConfig(cells=3, bc="both-frictionless"), PlasticConfig(compressive_strength_Pa=F_C),
                          tmp_path, progress=lambda _: None, render=False)
    assert s["reached_plateau"] and s["stop_reason"] == "plateau"
    assert s["limit_stress_Pa"] == pytest.approx(F_C, rel=NEWTON)
    assert s["limit_force_N"] == pytest.approx(F_C * 0.05**2, rel=NEWTON)
    lines = (tmp_path / "curve.csv").read_text().splitlines()
    assert lines[0].split(",") == CURVE_COLUMNS and len(lines) == s["steps"] + 3  # header, unloaded, first yield
    cell = meshio.read(tmp_path / "plastic.vtu").cell_data
    stress = cell["stress_Pa"][0].reshape(-1, 3, 3)
    uniaxial = np.zeros((3, 3))
    uniaxial[2, 2] = -F_C
    assert np.allclose(stress, uniaxial, atol=NEWTON * F_C)  # float32 in the file (6e-8) adds nothing of note
    assert np.allclose(cell["von_mises_Pa"][0], F_C, rtol=NEWTON)
    assert np.allclose(cell["cone_point_fraction"][0], 1.0)
    delta = s["end"]["displacement_m"]
    plastic = delta / 0.05 - F_C / 3.269e9  # the axial strain past first yield is all plastic, deviatoric at psi = 0
    assert np.allclose(cell["equivalent_plastic_strain"][0], plastic, rtol=NEWTON)
    assert np.allclose(cell["volumetric_plastic_strain"][0], 0.0, atol=1e-9)  # psi = 0: no plastic volume change


def test_coulomb_platens_lie_between_frictionless_and_fixed_and_the_faces_slip_outwards(tmp_path):
    limits = {}
    for bc, mu in (("coulomb", 0.05), ("coulomb", 0.2), ("fixed", 0.0)):
        out = tmp_path / f"{bc}{mu}"
        s = run_plastic_study(FemConfig(cells=4, bc=bc, mu=mu), PlasticConfig(compressive_strength_Pa=F_C), out,
                              progress=lambda _: None, render=False)
        assert s["reached_plateau"]
        limits[mu] = s["limit_over_f_c"]
        force = float(np.genfromtxt(out / "curve.csv", delimiter=",", names=True)["force_N"][-1])
        sigma_zz = meshio.read(out / "plastic.vtu").cell_data["sigma_zz_Pa"][0]
        # the field is the last step's: equal up to the Newton residual and float32 (measured 1.2e-7 at most); the
        # last two steps' forces differ by 2.6e-5 (mu = 0.05), 3.9e-4 (mu = 0.2) and 1.5e-3 (fixed)
        assert -sigma_zz.mean() * 0.05**2 == pytest.approx(force, rel=NEWTON)
    assert 1.0 < limits[0.05] < limits[0.2] < limits[0.0]
    vtu = meshio.read(tmp_path / "coulomb0.2" / "plastic.vtu")
    z = vtu.points[:, 2]
    slip = vtu.point_data["platen_slip_m"]
    on_platen = np.isclose(z, 0.0) | np.isclose(z, 0.05)
    assert np.all(slip[~on_platen] == 0.0) and np.all(slip[:, 2] == 0.0)
    outward = np.einsum("ij,ij->i", slip[:, :2], vtu.points[:, :2] - 0.025)
    sliding = vtu.point_data["platen_sliding"] == 1.0
    assert set(np.unique(vtu.point_data["platen_sliding"])) <= {0.0, 1.0} and sliding.sum() > 0
    assert np.all(outward[sliding] > 0)  # the lateral expansion drags the faces outwards
    u = vtu.point_data["displacement_m"][sliding, :2]
    # a sliding point's slip is its displacement less the stick spring's small elastic part
    assert np.allclose(slip[sliding, :2], u, atol=0.05 * np.abs(u).max())


def test_a_travel_cap_before_first_yield_ends_elastic(tmp_path):
    s = run_plastic_study(FemConfig(cells=3, bc="fixed"), PlasticConfig(max_strain=0.001), tmp_path,
                          progress=lambda _: None, render=False)
    assert s["stop_reason"] == "max_strain" and s["steps"] == 0 and s["end"]["strain"] == pytest.approx(0.001)
    assert s["limit_force_N"] is None and s["largest_stress_Pa"] < 33e6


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
        (["--material", "plastic", "--friction-angle", "45"], ["--friction-angle", "--dp-friction-angle"]),
        (["--material", "plastic", "--strain", "0.002"], ["--strain", "not used with --material plastic"]),
        (["--material", "plastic", "--bc", "coulomb", "--mu", "0"], ["mu", "0", "mu > 0", "both-frictionless"]),
        (["--material", "plastic", "--tension-cutoff", "2e7"],
         ["tensile_strength_Pa (--tension-cutoff)", "2e+07", "cone's own uniaxial tensile strength", "Pa"]),
        (["--material", "plastic", "--tensile-strength", "3e6"], ["--tensile-strength", "--tension-cutoff"]),
        (["--tension-cutoff", "3e6"], ["--tension-cutoff", "need --material plastic"]),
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


@pytest.mark.slow
def test_the_tension_cut_off_is_written_marked_in_the_vtu_and_rerun_from_the_config(tmp_path):
    out = tmp_path / "cut"
    assert main(["fem", "--material", "plastic", "--bc", "fixed", "--cells", "4", "--no-render",
                 "--tension-cutoff", "1e6", "--out", str(out)]) == 0
    s = json.loads((out / "fixed" / "summary.json").read_text())
    assert s["material"]["tensile_strength_Pa"] == 1e6 and s["reached_plateau"]
    assert s["material"]["cone_tensile_strength_Pa"] == pytest.approx(3 * 33e6 * 0.5 / 3.5, rel=1e-12)
    cells = meshio.read(out / "fixed" / "plastic.vtu").cell_data
    assert cells["tension_point_fraction"][0].max() > 0
    plain = tmp_path / "plain"
    assert main(["fem", "--material", "plastic", "--bc", "fixed", "--cells", "4", "--no-render", "--out",
                 str(plain)]) == 0
    p = json.loads((plain / "fixed" / "summary.json").read_text())
    assert p["material"]["tensile_strength_Pa"] is None
    assert not meshio.read(plain / "fixed" / "plastic.vtu").cell_data["tension_point_fraction"][0].any()
    assert s["limit_force_N"] < p["limit_force_N"]  # a cut-off below what the cone carries lowers the limit
    again = tmp_path / "again"
    assert main(["fem", "--material", "plastic", "--no-render", "--config", str(out / "fixed" / "config.toml"),
                 "--out", str(again)]) == 0
    r = json.loads((again / "fixed" / "summary.json").read_text())
    assert r["limit_force_N"] == pytest.approx(s["limit_force_N"], rel=1e-12) and r["material"] == s["material"]
    table = tomllib.loads((plain / "fixed" / "config.toml").read_text())["plastic"]
    assert "tensile_strength_Pa" not in table and table["compressive_strength_Pa"] == 33e6  # TOML has no null
    assert main(["fem", "--material", "plastic", "--no-render", "--config", str(plain / "fixed" / "config.toml"),
                 "--out", str(tmp_path / "plain-again")]) == 0
    q = json.loads((tmp_path / "plain-again" / "fixed" / "summary.json").read_text())
    assert q["limit_force_N"] == pytest.approx(p["limit_force_N"], rel=1e-12) and q["material"] == p["material"]


def test_a_plastic_config_needs_the_plastic_material(tmp_path, capsys):
    config = tmp_path / "c.toml"
    config.write_text("cells = 3\nslices = 2\nbc = 'both-frictionless'\n[plastic]\ncompressive_strength_Pa = 2e7\n")
    assert main(["fem", "--config", str(config), "--out", str(tmp_path / "a")]) == 2
    assert "[plastic] table needs --material plastic" in capsys.readouterr().err
    out = tmp_path / "b"  # the flag overrides the table
    assert main(["fem", "--material", "plastic", "--no-render", "--config", str(config), "--compressive-strength",
                 "3e7", "--out", str(out)]) == 0
    s = json.loads((out / "both-frictionless" / "summary.json").read_text())
    assert s["limit_stress_Pa"] == pytest.approx(3e7, rel=NEWTON)
    config.write_text("plastic = 3\n")
    assert main(["fem", "--material", "plastic", "--config", str(config), "--out", str(tmp_path / "c")]) == 2
    assert "plastic must be a table" in capsys.readouterr().err


def test_plain_strains_lock_where_b_bar_does_not(tmp_path):
    runs = {bbar: run_plastic_study(FemConfig(cells=4, bc="fixed"), PlasticConfig(bbar=bbar),
                                    tmp_path / str(bbar), progress=lambda _: None, render=False)
            for bbar in (True, False)}
    assert runs[True]["reached_plateau"] and not runs[False]["reached_plateau"]
    assert runs[False]["largest_stress_Pa"] > runs[True]["limit_stress_Pa"]  # locking: a spurious extra strength
