"""The 2-D step on numba's threads (dem.kernels_parallel) against the serial one (dem.kernels), bit for bit:
a jittered bonded hexagonal lattice crushed between platens until bonds break in tension and shear and the
pair list is rebuilt, with both bond models and the viscous dashpots."""

import faults
import numba
import numpy as np
import pytest
from dem_helpers import R, config, lattice

STATE = ("pos", "vel", "omega", "force", "moment", "pi", "pj", "state", "shear", "normal", "pb", "wall_shear",
         "wall_normal_force", "wall_force", "cracks", "broken")


def crushed(threads: int, bond_model: str, viscous_damping: float):
    cfg = config(bond_model=bond_model, local_damping=0.7, viscous_damping=viscous_damping, bond_normal_N=3e3,
                 bond_shear_N=3e3, pb_tensile_Pa=1.5e6, pb_shear_Pa=1.5e6, threads=threads)
    s = lattice("hex", 16, 14, cfg)
    rng = np.random.default_rng(3)
    s.pos += rng.uniform(-0.02, 0.02, s.pos.shape) * R
    s.strength[:] = rng.uniform(0.8, 1.2, s.n)
    s.wall_active[:] = True  # side walls too: every wall's contacts and reactions
    s.wall_pos[2], s.wall_pos[3] = -0.2 * R, s.pos[:, 0].max() + 1.1 * R
    s.wall_vel[0], s.wall_vel[1] = 1.0, -1.0
    s.wall_bonded[:, 0] = s.pos[:, 1] < 1.5 * R  # the bonded platen condition on the bottom
    rows = np.concatenate([s.run(400, 50) for _ in range(3)])
    return s, rows


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread")
@pytest.mark.parametrize("bond_model, viscous_damping", [("contact", 0.0), ("parallel", 0.1)])
def test_two_threads_give_the_serial_bits(bond_model, viscous_damping):
    serial, rows1 = crushed(1, bond_model, viscous_damping)
    parallel, rows2 = crushed(2, bond_model, viscous_damping)
    assert serial.broken.min() > 0 and serial.rebuilds > 1  # the run breaks bonds both ways and rebuilds
    assert 0 < serial.n_bonds < (serial.state == 1).size
    for name in STATE:
        assert np.array_equal(getattr(serial, name), getattr(parallel, name)), name
    assert np.array_equal(rows1, rows2)
    assert (serial.n_pairs, serial.n_cracks, serial.rebuilds) == (parallel.n_pairs, parallel.n_cracks,
                                                                   parallel.rebuilds)


@pytest.mark.parametrize("threads, words", [(200, ("threads = 200", "1 <= threads <=", "numba's threads")),
                                            (0, ("threads = 0", "1 <= threads <= 256"))])
def test_threads_beyond_numbas_or_below_one_are_refused_before_anything_runs(threads, words, tmp_path):
    config = tmp_path / "c.toml"
    config.write_text(f"threads = {threads}\n")
    outcome = faults.expect_clear_error("dem threads", ["dem", "--config", str(config), "--out", str(tmp_path / "o")],
                                        words)
    assert len(outcome.err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread")
@pytest.mark.parametrize("numbering", ["fill", "height"])
def test_two_threads_give_the_serial_bits_through_a_genesis_and_a_test(numbering):
    """A random polydisperse packing (disks with 4 or more contacts as i, where a lattice has 3: a sum the
    compiler could reorder shows only there): the seven genesis steps and 3000 loading steps, serial and on 2 threads,
    with the disks numbered as filled and by height."""
    from dem.compression import start_loading
    from dem.genesis import make_specimen
    from dem.params import DemConfig

    runs = []
    for threads in (1, 2):
        spec, report = make_specimen(DemConfig(width_m=0.02, height_m=0.02, r_min_m=0.3e-3, threads=threads,
                                               numbering=numbering))
        start_loading(spec)
        rows = spec.run(3000, 100)
        runs.append((spec, report, rows))
    (serial, report1, rows1), (parallel, report2, rows2) = runs
    k = serial.n_pairs
    assert np.bincount(serial.pi[:k][serial.normal[:k] > 0]).max() >= 4  # disks with 4 or more contacts as i
    assert report1 == report2
    for name in serial.SAVED:
        assert np.array_equal(getattr(serial, name), getattr(parallel, name)), name
    assert np.array_equal(rows1, rows2)


def test_a_removed_wall_carries_nothing_from_then_on():
    """The side walls hold a bonded lattice under the platens, then are removed mid-run: their contacts are
    cleared, and their slots and reactions stay zero while the lattice spreads where they were."""
    s = lattice("hex", 10, 8, config(local_damping=0.7))
    s.wall_active[:] = True
    s.wall_pos[2], s.wall_pos[3] = 0.0, s.pos[:, 0].max() + R
    s.wall_vel[0], s.wall_vel[1] = 0.05, -0.05
    s.run(300, 300)
    assert all(np.count_nonzero(s.wall_normal_force[:, w]) > 0 for w in (2, 3))  # they held the lattice
    s.remove_wall(2)
    s.remove_wall(3)
    s.run(300, 300)
    for w in (2, 3):
        assert not s.wall_normal_force[:, w].any() and not s.wall_shear[:, w].any()
        assert not s.wall_force[w].any()
    assert np.count_nonzero(s.wall_normal_force[:, 0]) > 0  # the platens still touch
