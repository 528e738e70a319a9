"""``cubestudy dem --dim 3``: the quick 3-D cube from the command line (files, summary line, resume through its own
config.toml, a damaged checkpoint), the flags of one dimension refused with the other, and the configuration of
every platen condition read back as it was written (group cli)."""

import csv
import json
import tomllib

import faults
import pytest

from compare.cli.dem import CUBE_ONLY_FLAGS, DEM_FLAGS
from compare.cli.dem3d import CUBE_FLAGS, CUBE_HELP
from dem.spheres.compression import CURVE_COLUMNS
from dem.spheres.params import CubeConfig
from dem.spheres.run import CRACK_COLUMNS

GROUP = "cli"


def test_every_cube_field_has_a_flag_and_the_shared_ones_are_the_2d_flags():
    assert set(CUBE_FLAGS) == set(CubeConfig.model_fields)
    assert set(DEM_FLAGS.items()) <= set(CUBE_FLAGS.items())  # a field both models have keeps its 2-D flag
    assert set(CUBE_ONLY_FLAGS.values()) == set(CUBE_HELP)


@pytest.mark.parametrize("platen", ["bonded", "frictional", "frictionless"])
def test_the_written_configuration_validates_again(platen):
    # config.toml and the checkpoint's configuration of every platen condition (a bonded cube's dump held the
    # unused platen_friction and was refused when read back)
    c = CubeConfig(size="quick", platen=platen, seed=3)
    assert CubeConfig(**c.model_dump()) == c
    assert CubeConfig.model_validate_json(c.model_dump_json()) == c


@pytest.fixture(scope="module")
def quick_cube(tmp_path_factory):
    out = tmp_path_factory.mktemp("cube3d") / "quick"
    return out, faults.run_cli(["dem", "--dim", "3", "--size", "quick", "--out", str(out)])


@pytest.mark.slow
def test_quick_cube_writes_its_files_and_the_summary_line(quick_cube):
    out, outcome = quick_cube
    assert outcome.status == 0 and outcome.traceback is None, (outcome.err, outcome.traceback)
    for name in ("curve.csv", "cracks.csv", "summary.json", "config.toml", "genesis.json", "checkpoint.npz"):
        assert (out / name).is_file(), name
    with open(out / "curve.csv") as f:
        assert tuple(next(csv.reader(f))) == CURVE_COLUMNS
    with open(out / "cracks.csv") as f:
        assert tuple(next(csv.reader(f))) == CRACK_COLUMNS
    s = json.loads((out / "summary.json").read_text())
    lines = outcome.out.strip().splitlines()
    assert any(line.startswith("genesis") for line in lines) and any(line.startswith("loading:") for line in lines)
    assert lines[-2] == f"[dem --dim 3] files in {out}: config.toml, genesis.json, curve.csv, cracks.csv, " \
                        "events.csv, summary.json, clusters.csv, particles.vtu, contacts.vtu, slices-broken-bonds.png, " \
                        "clusters-3d.png, force-chains-mid.png, genesis.npz, checkpoint.npz"
    last = lines[-1]
    for words in (f"{s['n_spheres']} spheres", f"E (Etan50) {s['E_Pa'] / 1e9:.3f} GPa",
                  f"peak {s['peak_stress_Pa'] / 1e6:.2f} MPa", f"Poisson's ratio {s['poisson_ratio']:.3f}",
                  f"cracks {s['cracks']['tensile']} tensile / {s['cracks']['shear']} shear", str(out)):
        assert words in last, (words, last)
    assert CubeConfig(**tomllib.loads((out / "config.toml").read_text())) == CubeConfig(size="quick")


@pytest.mark.slow
def test_its_own_config_toml_resumes_to_the_same_summary(quick_cube):
    out, first = quick_cube
    assert first.status == 0, first.err
    before = json.loads((out / "summary.json").read_text())
    curve = (out / "curve.csv").read_bytes()
    again = faults.run_cli(["dem", "--dim", "3", "--config", str(out / "config.toml"), "--out", str(out)])
    assert again.status == 0, (again.err, again.traceback)
    assert "resuming from" in again.out
    after = json.loads((out / "summary.json").read_text())
    for key in ("n_spheres", "n_bonds", "steps", "E_Pa", "peak_stress_Pa", "strain_at_peak", "poisson_ratio",
                "cracks"):
        assert after[key] == before[key], key
    assert (out / "curve.csv").read_bytes() == curve


@pytest.mark.slow
def test_a_damaged_checkpoint_is_one_line_that_names_restart(quick_cube, tmp_path):
    out, first = quick_cube
    assert first.status == 0, first.err
    copy = tmp_path / "copy"
    copy.mkdir()
    data = (out / "checkpoint.npz").read_bytes()
    (copy / "checkpoint.npz").write_bytes(data[: len(data) // 2])
    outcome = faults.expect_clear_error(GROUP, ["dem", "--dim", "3", "--size", "quick", "--out", str(copy)],
                                        ("checkpoint.npz", "damaged", "--restart starts over"))
    assert len(outcome.err.strip().splitlines()) == 1 and "restart=True" not in outcome.err
    other = faults.expect_clear_error(GROUP, ["dem", "--dim", "3", "--size", "quick", "--seed", "2", "--out",
                                              str(out)], ("another configuration", "--restart starts over"))
    assert len(other.err.strip().splitlines()) == 1


@pytest.mark.slow
def test_no_render_skips_the_pictures_and_keeps_the_vtu_files(quick_cube, tmp_path):
    out, first = quick_cube
    assert first.status == 0, first.err
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ("checkpoint.npz", "genesis.npz"):  # the finished run: resumed, nothing left to step
        (copy / name).write_bytes((out / name).read_bytes())
    again = faults.run_cli(["dem", "--dim", "3", "--config", str(out / "config.toml"), "--no-render", "--out",
                            str(copy)])
    assert again.status == 0, (again.err, again.traceback)
    assert not list(copy.glob("*.png")) and (copy / "particles.vtu").is_file() and (copy / "contacts.vtu").is_file()
    s = json.loads((copy / "summary.json").read_text())
    assert "pictures" not in s and s["cracks"] == json.loads((out / "summary.json").read_text())["cracks"]


def test_a_3d_only_flag_with_dim_2_is_refused(tmp_path):
    for argv, words in ((["dem", "--size", "quick"], ("--size: not used with --dim 2",)),
                        (["dem", "--dim", "2", "--threads", "2", "--isotropic-stress", "1e5"],
                         ("--isotropic-stress, --threads: not used with --dim 2", "need --dim 3"))):
        outcome = faults.expect_clear_error(GROUP, [*argv, "--out", str(tmp_path / "o")], words)
        assert len(outcome.err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
