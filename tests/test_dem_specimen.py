"""Genesis, the platen test, reproducibility, resume and the command line on small seeded specimens."""

import json

import numpy as np
import pytest

from compare.cli import main
from dem.compression import compress, start_loading
from dem.errors import TimeStepError
from dem.genesis import make_specimen
from dem.params import DemConfig
from dem.run import check_time_step, run_test

# a 3 cm specimen of about 670 disks: genesis and test in a few seconds
SMALL = dict(width_m=0.03, height_m=0.03, r_min_m=0.45e-3)


def small(**kw) -> DemConfig:
    return DemConfig(**{**SMALL, **kw})


def peak_of(config: DemConfig) -> tuple[float, np.ndarray]:
    spec, _ = make_specimen(config)
    loading = start_loading(spec)
    compress(spec, loading)
    return float(loading.curve[:, 4].max()), loading.curve


@pytest.fixture(scope="module")
def small_run():
    spec, report = make_specimen(small())
    loading = start_loading(spec)
    reason = compress(spec, loading)
    return spec, report, loading, reason


def test_genesis_meets_the_target_porosity_and_releases_the_locked_in_stress(small_run):
    spec, report, loading, _ = small_run
    assert abs(report.porosity - 0.15) <= 0.005
    assert report.unbalanced_ratio < spec.config.unbalanced_ratio
    assert report.n_bonds > 1.5 * report.n_particles  # a connected bonded packing
    assert report.seating_settled
    assert report.seating_stress_Pa == pytest.approx(spec.config.seating_stress_Pa, rel=0.2)
    assert loading.curve[0, 4] < 0.02 * loading.curve[:, 4].max()  # the curve starts near zero


def test_bonded_specimen_peaks_then_softens_and_cracks(small_run):
    spec, _, loading, reason = small_run
    c = loading.curve
    k = int(np.argmax(c[:, 4]))
    assert 0 < k < len(c) - 1
    assert reason.startswith("stress fell below")
    assert c[-1, 4] < 0.5 * c[k, 4]
    assert c[-1, 7] + c[-1, 8] > 20  # bonds broke
    assert c[k, 6] > 0  # the specimen bulges (lateral strain positive)


def test_same_seed_gives_the_same_curve_bit_for_bit(small_run):
    _, _, loading, _ = small_run
    _, again = peak_of(small())
    assert np.array_equal(loading.curve, again)


def test_height_numbering_is_the_fill_sorted_by_height():
    from dem.genesis import new_specimen

    fill, height = new_specimen(small()), new_specimen(small(numbering="height"))
    order = np.lexsort((fill.pos[:, 0], fill.pos[:, 1]))
    assert not np.array_equal(order, np.arange(fill.n))  # the fill is in no such order
    assert np.array_equal(height.pos, fill.pos[order]) and np.array_equal(height.radius, fill.radius[order])
    assert np.all(np.diff(height.pos[:, 1]) >= 0)


def test_another_seed_gives_another_specimen():
    a, _ = make_specimen(small())
    b, _ = make_specimen(small(seed=2))
    assert a.n != b.n or not np.array_equal(a.pos, b.pos)


def test_weak_bonds_behave_like_no_bonds(small_run):
    """Bonds of 1 N (a ten-thousandth of the default) break as soon as the side walls come off, and the
    specimen is then the unbonded one: both slump, neither stands up after step (6), and both carry
    less than 1 % of the bonded strength, within 20 % of each other."""
    bonded = small_run[2].curve[:, 4].max()
    weak_spec, weak_report = make_specimen(small(bond_normal_N=1.0, bond_shear_N=1.0, max_strain=0.03))
    none_spec, none_report = make_specimen(small(bond_normal_N=0.0, bond_shear_N=0.0, max_strain=0.03))
    assert weak_report.genesis_cracks > 0.9 * weak_report.n_bonds
    assert small_run[1].standing_after_side_walls
    weak, none = [], []
    for spec, peaks in ((weak_spec, weak), (none_spec, none)):
        loading = start_loading(spec)
        compress(spec, loading)
        peaks.append(loading.curve[:, 4].max())
    assert weak[0] < 0.01 * bonded and none[0] < 0.01 * bonded
    assert weak[0] == pytest.approx(none[0], rel=0.2)


def test_a_step_above_critical_is_refused_with_both_numbers():
    with pytest.raises(TimeStepError, match=r"dt_s = 1e-05 s is above the critical time step [0-9.e-]+ s .*the paper's 1e-5 s"):
        check_time_step(DemConfig(dt_s=1e-5))


@pytest.mark.slow
def test_resumed_run_repeats_the_uninterrupted_run(tmp_path):
    cfg = small(checkpoint_every=4000)
    whole = run_test(cfg, tmp_path / "whole", progress=lambda _: None, render=False)

    import dem.run as run_module

    real_compress = run_module.compress
    calls = {"n": 0}

    def interrupted(spec, loading, checkpoint, progress, on_peak=None, after_chunk=None):
        def stop_after_first(s, ld):
            checkpoint(s, ld)
            calls["n"] += 1
            raise KeyboardInterrupt

        return real_compress(spec, loading, stop_after_first, progress, on_peak, after_chunk)

    run_module.compress = interrupted
    try:
        with pytest.raises(KeyboardInterrupt):
            run_test(cfg, tmp_path / "parts", progress=lambda _: None, render=False)
    finally:
        run_module.compress = real_compress
    assert calls["n"] == 1 and (tmp_path / "parts" / "checkpoint.npz").exists()
    resumed = run_test(cfg, tmp_path / "parts", progress=lambda _: None, render=False)
    a = np.loadtxt(tmp_path / "whole" / "curve.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(tmp_path / "parts" / "curve.csv", delimiter=",", skiprows=1)
    assert np.array_equal(a, b)
    assert resumed["peak_stress_Pa"] == whole["peak_stress_Pa"]


@pytest.mark.slow
def test_a_state_from_another_configuration_or_code_version_is_not_resumed(tmp_path):
    from dem.run import RunConflict

    cfg = small()
    run_test(cfg, tmp_path, progress=lambda _: None, render=False)
    with pytest.raises(RunConflict, match="another configuration"):
        run_test(small(seed=cfg.seed + 1), tmp_path, progress=lambda _: None, render=False)
    with np.load(tmp_path / "checkpoint.npz") as data:
        arrays = {k: data[k] for k in data.files}
    arrays["model_version"] = np.array("0123456789abcdef")  # as if an older dem/ had written it
    np.savez(tmp_path / "checkpoint.npz", **arrays)
    with pytest.raises(RunConflict, match="another version of the DEM code"):
        run_test(cfg, tmp_path, progress=lambda _: None, render=False)
    del arrays["model_version"]  # written before checkpoints carried a version
    np.savez(tmp_path / "checkpoint.npz", **arrays)
    with pytest.raises(RunConflict, match="an older version"):
        run_test(cfg, tmp_path, progress=lambda _: None, render=False)
    assert run_test(cfg, tmp_path, progress=lambda _: None, render=False, restart=True)["steps"] > 0


def test_cli_writes_the_output_contract(tmp_path):
    out = tmp_path / "dem"
    argv = ["dem", "--out", str(out)]
    cfg = tmp_path / "small.toml"
    cfg.write_text("width_m = 0.03\nheight_m = 0.03\nr_min_m = 0.00045\n")
    assert main([*argv, "--config", str(cfg)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"config.toml", "curve.csv", "cracks.csv", "summary.json", "cracks.png", "force_chains.png",
            "force_chains-end.png", "particles.vtu", "contacts.vtu", "genesis.npz", "checkpoint.npz", "peak.npz",
            "before_first_crack.npz"} <= names
    header = (out / "curve.csv").read_text().splitlines()[0].split(",")
    assert header == ["step", "time_s", "platen_displacement_m", "axial_strain", "axial_stress_Pa", "axial_force_N",
                      "lateral_strain", "bonds_broken_tensile", "bonds_broken_shear"]
    assert (out / "cracks.csv").read_text().splitlines()[0] == "step,x_m,y_m,mode,normal_angle_deg"
    s = json.loads((out / "summary.json").read_text())
    for key in ("n_particles", "n_bonds", "porosity", "dt_s", "dt_critical_s", "steps", "E_Pa", "peak_stress_Pa",
                "strain_at_peak", "cracks", "wall_time_s", "particle_steps_per_s", "crack_regions", "quasi_static"):
        assert key in s
    assert s["dt_s"] < s["dt_critical_s"]
    assert s["cracks"]["tensile"] + s["cracks"]["shear"] == s["cracks"]["total"] > 0
    assert sum(s["crack_regions"][r]["count"] for r in ("cones", "skins", "core")) == s["cracks"]["total"]
    # the state kept before the first crack: its cell-averaged stress carries the platen load
    from dem import kernels as K
    from dem.particles_vtk import cell_stress
    from dem.specimen import Specimen

    before = Specimen.load(out / "before_first_crack.npz")
    assert before.n_cracks == 0 and before.step > 0
    box = (before.pos[:, 0].min() - before.radius.max(), before.pos[:, 0].max() + before.radius.max(),
           before.wall_pos[K.BOTTOM], before.wall_pos[K.TOP])
    cells = cell_stress(before, box, 4, 4)
    platen = before.wall_normal_force[:, K.TOP].sum() / ((box[1] - box[0]) * before.config.thickness_m)
    assert cells[:, :, 1, 1].mean() == pytest.approx(-platen, rel=0.05)
    assert abs(cells[:, :, 0, 0].mean()) < 0.1 * platen  # free sides: little lateral stress
    # the same command again finds the finished run's checkpoint: nothing left to do, the same results
    curve = (out / "curve.csv").read_text()
    assert main([*argv, "--config", str(cfg)]) == 0
    assert (out / "curve.csv").read_text() == curve


@pytest.mark.parametrize("argv,words", [
    (["--dt", "1e-5"], ["dt_s", "1e-05", "critical", "paper"]),
    (["--porosity", "0.6"], ["porosity", "0.6", "< 0.5", "dimensionless"]),
    (["--platen", "glued"], ["platen", "glued", "bonded", "frictional"]),
    (["--kn=-1"], ["kn_N_m", "--kn", "0 < kn_N_m", "N/m"]),
    (["--r-min", "0.005"], ["r_max", "too large"]),
])
def test_cli_bad_dem_input_fails_before_computing(argv, words, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["dem", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err
    assert not out.exists()


@pytest.mark.slow
def test_halving_the_platen_speed_changes_the_peak_by_less_than_3_percent():
    """The same 5 cm specimen (766 disks) loaded at the default platen speed and at half of it.

    (On smaller specimens the failure cascade makes the peak of one specimen scatter by a few per cent
    with any perturbation, the speed included; seed-to-seed scatter is larger still.)"""
    base = DemConfig(r_min_m=0.7e-3)
    fast, _ = peak_of(base)
    slow, _ = peak_of(base.model_copy(update={"platen_speed_m_s": base.platen_speed_m_s / 2}))
    assert abs(fast - slow) < 0.03 * slow


def test_parallel_bonded_specimen_peaks_softens_and_cracks():
    peak, curve = peak_of(small(bond_model="parallel"))
    k = int(np.argmax(curve[:, 4]))
    assert 0 < k < len(curve) - 1 and curve[-1, 4] < 0.5 * peak
    assert curve[-1, 7] + curve[-1, 8] > 20


@pytest.mark.slow
def test_paper_default_specimen_peaks_softens_and_reports_where_it_cracks(tmp_path):
    s = run_test(DemConfig(), tmp_path, progress=lambda _: None, render=False)
    assert 2500 < s["n_particles"] < 3500
    assert s["stop_reason"].startswith("stress fell below") and s["final_stress_Pa"] < 0.5 * s["peak_stress_Pa"]
    assert 0.1 < s["strength_over_paper"] < 10  # the bond-unit reading gives the paper's order of strength
    regions = s["crack_regions"]
    assert sum(regions[r]["count"] for r in ("cones", "skins", "core")) == s["cracks"]["total"] > 100
