"""The 3-D cube from an empty box to a crushed cube and its files (issue 18, step 2): genesis reaches its
porosity and is deterministic, the quick cube's curve rises, peaks and softens with cracks in both modes,
frictionless platens give a Poisson's ratio in (0, 0.5), and a resumed run writes the same curve bit for bit."""

import shutil

import numpy as np
import pytest

from dem.regions import REGIONS
from dem.spheres.checkpoint import assembly_arrays, read_state
from dem.spheres.genesis import make_cube
from dem.spheres.params import CubeConfig
from dem.spheres.run import run_cube

POROSITY_TOL = 0.01
"""Genesis reaches its target within this: the isotropic servo releases the locked-in stress of the expansion
by moving the walls out, which loosens the packing by 0.0005-0.005 (measured 0.4005 and 0.4050)."""


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """The quick cube (about 2000 spheres, frictional platens) run to half its peak past it: its folder and
    summary."""
    out = tmp_path_factory.mktemp("cube3d")
    summary = run_cube(CubeConfig(size="quick"), out, progress=lambda _: None)
    return out, summary


def read_curve(out):
    return np.loadtxt(out / "curve.csv", delimiter=",", skiprows=1)


def test_genesis_reaches_the_porosity_target(quick):
    _, s = quick
    g = s["genesis"]
    assert abs(g["porosity"] - g["porosity_target"]) <= POROSITY_TOL
    assert abs(s["porosity"] - CubeConfig().porosity) <= POROSITY_TOL
    assert 1800 <= s["n_spheres"] <= 2200  # the quick preset: about 2000
    assert g["n_bonds"] > s["n_spheres"]  # a connected bonded network (coordination > 2)
    assert g["isotropic_settled"] and g["seating_settled"] and g["standing_after_side_walls"]


def test_genesis_is_deterministic_for_a_seed(quick):
    out, _ = quick
    config = CubeConfig(size="quick")
    again, _ = make_cube(config)
    stored = read_state(out / "genesis.npz", config).assembly
    a, b = assembly_arrays(again), assembly_arrays(stored)
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def test_quick_cube_rises_peaks_and_softens(quick):
    out, s = quick
    curve = read_curve(out)
    stress = curve[:, 4]
    k = int(np.argmax(stress))
    assert 0 < k < len(stress) - 1
    assert stress[k] > 2 * stress[0]  # rises well above the seating stress
    assert stress[-1] < s["genesis"]["seating_stress_Pa"] + 0.5 * stress[k]  # softened past the peak
    assert s["stop_reason"].startswith("stress fell below 0.5")
    assert np.isfinite(s["peak_stress_Pa"]) and s["peak_stress_Pa"] == pytest.approx(stress[k], rel=1e-9)
    assert np.isfinite(s["E_Pa"]) and s["E_Pa"] > 0
    assert np.isfinite(s["strain_at_peak"]) and s["strain_at_peak"] > 0
    assert s["dt_s"] <= s["dt_critical_s"]


def test_quick_cube_cracks_in_both_modes(quick):
    out, s = quick
    cracks = s["cracks"]
    assert cracks["tensile"] > 0 and cracks["shear"] > 0
    assert cracks["total"] == cracks["tensile"] + cracks["shear"]
    rows = (out / "cracks.csv").read_text().splitlines()
    assert rows[0] == "step,x_m,y_m,z_m,mode,normal_x,normal_y,normal_z"
    assert len(rows) - 1 == cracks["total"]
    curve = read_curve(out)
    assert curve[-1, 8] == cracks["tensile"] and curve[-1, 9] == cracks["shear"]
    # by region: every crack placed once, every bond of loading start once, the broken ones the test's cracks
    regions = s["crack_regions"]
    assert sum(regions[r]["count"] for r in REGIONS) == cracks["total"] == regions["total"]
    assert sum(regions[r]["bonds_at_loading_start"] for r in REGIONS) == s["bonds_at_loading_start"]
    assert sum(regions[r]["bonds_broken"] for r in REGIONS) == cracks["total"]
    assert all(regions[r]["bonds_at_loading_start"] > 0 for r in REGIONS)


def test_frictionless_platens_give_a_poisson_ratio_between_0_and_half(tmp_path):
    # early in loading: stopped at 0.2 % strain, before the peak (about 0.37 %), so the band of 40-60 % of the
    # highest stress lies on the elastic part
    s = run_cube(CubeConfig(size="quick", platen="frictionless", max_strain=0.002), tmp_path,
                 progress=lambda _: None)
    assert s["stop_reason"].startswith("reached max_strain")
    assert 0 < s["poisson_ratio"] < 0.5
    curve = read_curve(tmp_path)
    assert np.all(curve[-1, 6:8] > 0)  # both lateral strains: extension


@pytest.mark.slow
def test_resume_writes_the_same_curve_bit_for_bit(quick, tmp_path):
    out, _ = quick
    shutil.copy(out / "genesis.npz", tmp_path / "genesis.npz")  # the same genesis, the test run again

    def stop_at_first_checkpoint(line):
        if "checkpoint" in line:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_cube(CubeConfig(size="quick"), tmp_path, progress=stop_at_first_checkpoint)
    assert (tmp_path / "checkpoint.npz").exists() and not (tmp_path / "curve.csv").exists()
    lines = []
    run_cube(CubeConfig(size="quick"), tmp_path, progress=lines.append)
    assert lines[0].startswith("resuming from") and "at loading step 5000" in lines[0]
    for name in ("curve.csv", "cracks.csv"):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name
