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
