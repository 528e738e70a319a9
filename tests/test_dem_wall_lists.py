"""The walls' Verlet lists of the 2-D step (dem.kernels.build_wall_lists): a wall visits only the disks within its
reach (``WALL_REACH`` skins) or bonded to it, and its list is rebuilt in time for every disk that comes to touch
it, whether the disk or the wall moves."""

import numpy as np
import pytest
from dem_helpers import R, config

from dem import kernels as K
from dem.specimen import Specimen


def disks_above_the_bottom_platen(gaps_m, threads: int = 1) -> Specimen:
    """Disks of radius R side by side in x, 3 R apart (no two touch), at the given gaps (m) above the bottom
    platen at y = 0; every other wall inactive."""
    gaps_m = np.asarray(gaps_m, dtype=float)
    pos = np.column_stack([3 * R * np.arange(len(gaps_m)), R + gaps_m])
    s = Specimen(pos=pos, radius=np.full(len(gaps_m), R), config=config(threads=threads))
    s.set_time_step(None)
    s.friction = s.config.friction
    s.wall_pos[:] = (0.0, 1.0, 0.0, 0.0)
    s.wall_active[:] = (True, False, False, False)
    return s


def test_a_walls_list_holds_the_disks_within_reach_and_those_bonded_to_it():
    probe = disks_above_the_bottom_platen([0.0])
    reach = K.WALL_REACH * probe.skin
    s = disks_above_the_bottom_platen([-0.01 * R, 0.5 * reach, 0.99 * reach, 1.01 * reach, 10 * reach, 3 * reach])
    s.wall_bonded[4, K.BOTTOM] = 1  # bonded: on the list however far
    s.wall_normal_force[5, K.BOTTOM] = 1.0  # a stale slot off the list: cleared by the build
    s.wall_shear[5, K.BOTTOM] = 0.5
    nb = s._neighbours()
    K.build_wall_lists(s._particles(), s._walls(), nb)
    assert list(nb.wall_near[:, K.BOTTOM]) == [1, 1, 1, 0, 1, 0]
    assert not nb.wall_near[:, K.TOP].any() and nb.wall_ref[K.BOTTOM] == 0.0
    assert s.wall_normal_force[5, K.BOTTOM] == 0.0 and s.wall_shear[5, K.BOTTOM] == 0.0


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("mover", ["platen", "disk"])
def test_a_disk_met_from_beyond_the_walls_reach_is_pushed_from_the_step_it_touches(mover, threads):
    """A disk 4 reaches below the top platen; in one run the platen closes on the held disk (its list rebuilt
    because the wall moved), or the free disk rises to it (rebuilt with the pair list). The platen's reaction is
    zero until the step the gap closes and then wall_kn times that step's overlap."""
    s = disks_above_the_bottom_platen([50 * R], threads)
    s.wall_active[K.BOTTOM] = False
    reach = K.WALL_REACH * s.skin
    y0 = float(s.pos[0, 1])
    top0 = y0 + R + 4 * reach
    steps = 400
    speed = 5 * reach / (steps * s.dt)  # closes 4 reaches, then presses for one more
    s.wall_pos[K.TOP] = top0
    s.wall_active[K.TOP] = True
    if mover == "platen":
        s.fixed[:] = True
        s.wall_vel[K.TOP] = -speed
    else:
        s.vel[0, 1] = speed
    rebuilds = s.rebuilds
    rows = s.run(steps, 1)
    wall_kn = s.config.wall_kn_N_m * s.config.thickness_m
    k = np.arange(steps)
    if mover == "platen":
        overlap = R + y0 - (top0 - speed * s.dt * k)  # at step k, before the step moves the platen
    else:
        y = np.empty(steps)  # the free flight's positions, step by step as the integration adds them
        y[0] = y0
        for step in range(1, steps):
            y[step] = y[step - 1] + speed * s.dt
        overlap = R + y - top0
    first = int(np.argmax(overlap > 0.0))
    assert 0.15 * steps < steps - first < 0.25 * steps  # it touched for about the last fifth
    # the free disk is slowed once it touches: the free flight holds to the step after the first of contact (the
    # first's overlap is a fraction of a step's travel, its force too small to slow it)
    upto = steps if mover == "platen" else first + 2
    np.testing.assert_allclose(rows[:upto, K.REC_FTOP], wall_kn * np.maximum(overlap[:upto], 0.0), rtol=1e-6,
                               atol=1e-6)
    assert rows[first + 1, K.REC_FTOP] > 1.0  # N: a contact, not round-off
    rebuilt = s.rebuilds - rebuilds
    assert rebuilt == 1 if mover == "platen" else rebuilt > 5  # the held disk: only the run's first build
