"""The walls' Verlet lists of the 3-D step (dem/spheres/walls.py): a wall visits only the spheres within its
reach (``WALL_REACH`` skins) or bonded to it, and its list is rebuilt in time for every sphere that comes to
touch it, whether the sphere or the wall moves."""

import numpy as np
import pytest
from dem3d_helpers import DENSITY, KN, R, contact_bond, law

from dem.spheres import groups as G
from dem.spheres.assembly import Assembly
from dem.spheres.walls import WALL_REACH, build_wall_lists


def spheres_above_the_bottom_platen(gaps_m) -> Assembly:
    """Spheres of radius R side by side in x, 3 R apart (no two touch), at the given gaps (m) above a bottom
    platen at z = 0; every other wall inactive."""
    gaps_m = np.asarray(gaps_m, dtype=float)
    pos = np.zeros((len(gaps_m), 3))
    pos[:, 0] = 3 * R * np.arange(len(gaps_m))
    pos[:, 2] = R + gaps_m
    a = Assembly(pos, np.full(len(gaps_m), R), DENSITY, law(), contact_bond())
    a.set_wall(G.BOTTOM, 0.0, KN, 0.2083 * KN)
    a.set_time_step()
    return a


def test_a_walls_list_holds_the_spheres_within_reach_and_those_bonded_to_it():
    probe = spheres_above_the_bottom_platen([0.0])
    reach = WALL_REACH * probe.neighbours.skin
    a = spheres_above_the_bottom_platen([-0.01 * R, 0.5 * reach, 0.99 * reach, 1.01 * reach, 10 * reach, 3 * reach])
    a.walls.bonded[4, G.BOTTOM] = 1  # bonded: on the list however far
    a.walls.normal_force[5, G.BOTTOM] = 1.0  # a stale slot off the list: cleared by the build
    a.walls.shear[5, G.BOTTOM] = (0.5, -0.5, 0.0)
    nb = a.neighbours
    build_wall_lists(a.spheres, a.walls, nb)
    assert list(nb.wall_spheres[G.BOTTOM, : nb.wall_count[G.BOTTOM]]) == [0, 1, 2, 4]
    assert nb.wall_count[G.TOP] == 0 and nb.wall_ref[G.BOTTOM] == 0.0
    assert a.walls.normal_force[5, G.BOTTOM] == 0.0 and not a.walls.shear[5, G.BOTTOM].any()


@pytest.mark.parametrize("mover", ["platen", "sphere"])
def test_a_sphere_met_from_beyond_the_walls_reach_is_pushed_from_the_step_it_touches(mover):
    """A held sphere 4 reaches below the top platen; in one run the platen closes on it (its list rebuilt
    because the wall moved), or the sphere rises to it (rebuilt with the pair list). At every step the platen's
    reaction is kn times that step's overlap, so the contact starts on the step the gap closes."""
    a = spheres_above_the_bottom_platen([50 * R])
    a.spheres.fixed[:] = True
    reach = WALL_REACH * a.neighbours.skin
    z0 = a.spheres.pos[0, 2]
    top0 = z0 + R + 4 * reach
    steps = 400
    speed = 5 * reach / (steps * a.dt)  # closes 4 reaches, then presses for one more
    a.set_wall(G.TOP, top0, KN, 0.2083 * KN, vel=-speed if mover == "platen" else 0.0)
    if mover == "sphere":
        a.spheres.vel[0, 2] = speed
    rebuilds = a.rebuilds
    rows = a.run(steps, record_every=1)
    k = np.arange(steps)
    overlap = R + (z0 - top0) + speed * a.dt * k  # at step k, before the step moves sphere and platen
    np.testing.assert_allclose(rows[:steps, G.REC_FTOP], KN * np.maximum(overlap, 0.0), rtol=0.0, atol=1e-6)
    touching = np.count_nonzero(rows[:steps, G.REC_FTOP])
    assert 0.15 * steps < touching < 0.25 * steps  # it touched for about the last fifth
    rebuilt = a.rebuilds - rebuilds  # the pair list: never with the sphere still; at each skin / 2 it rose
    assert rebuilt == 0 if mover == "platen" else rebuilt == 14  # 7.5 skins risen in 399 / 400 of the run
