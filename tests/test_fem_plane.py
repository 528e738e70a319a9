"""2-D plane-stress / plane-strain square: exact uniform states and the effect of restraint."""

import numpy as np
import pytest
from tolerances import ELASTIC  # fem.plane solves directly (spsolve)

from fem.plane import solve_plane

E, NU, L, STRAIN = 3.269e9, 0.2, 0.05, 1e-3


@pytest.mark.parametrize("mode,modulus", [("stress", E), ("strain", E / (1 - NU**2))])
def test_frictionless_square_is_uniform_uniaxial(mode, modulus):
    """Free sides: sigma_yy = -E' strain with E' = E (plane stress) or E / (1 - nu^2) (plane strain)."""
    r = solve_plane(L, 8, E, NU, mode, "frictionless", STRAIN)
    np.testing.assert_allclose(r.stress_Pa[1, 1], -modulus * STRAIN, rtol=ELASTIC)
    assert np.abs(r.stress_Pa[0, 0]).max() < 1e-6 * modulus * STRAIN
    assert r.reaction_force_N == pytest.approx(-modulus * STRAIN * L, rel=ELASTIC)
    expected_zz = -NU * modulus * STRAIN if mode == "strain" else 0.0
    np.testing.assert_allclose(r.stress_Pa[2, 2], expected_zz, atol=1e-6 * modulus * STRAIN)


def test_fixed_platens_stiffen_and_plane_strain_is_stiffer_than_plane_stress():
    stress_free = solve_plane(L, 16, E, NU, "stress", "frictionless", STRAIN).apparent_modulus_Pa
    stress_fixed = solve_plane(L, 16, E, NU, "stress", "fixed", STRAIN).apparent_modulus_Pa
    strain_fixed = solve_plane(L, 16, E, NU, "strain", "fixed", STRAIN).apparent_modulus_Pa
    assert stress_free < stress_fixed < strain_fixed
    assert stress_free == pytest.approx(E, rel=ELASTIC)


def test_fixed_square_is_symmetric_about_its_vertical_mid_line():
    r = solve_plane(L, 10, E, NU, "stress", "fixed", STRAIN)
    x, y = r.points_m
    order = np.lexsort((y, x))
    mirror = np.lexsort((y, L - x))
    np.testing.assert_allclose(r.stress_Pa[1, 1][order], r.stress_Pa[1, 1][mirror], rtol=ELASTIC)


def test_bad_mode_or_platen_is_refused():
    with pytest.raises(ValueError, match="mode"):
        solve_plane(L, 4, E, NU, "membrane", "fixed")
    with pytest.raises(ValueError, match="platen"):
        solve_plane(L, 4, E, NU, "stress", "glued")
