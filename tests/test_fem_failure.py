"""Mohr–Coulomb / Rankine failure index against closed-form stress states."""

import math

import numpy as np
import pytest

from fem.failure import SHEAR, TENSION, failure_index, mohr_coulomb_index, principal_stresses, von_mises
from fem.params import FailureCriterion

C = FailureCriterion()


def diag(*s):
    return np.diag(s).astype(float)[:, :, None]


def test_default_cohesion_gives_the_lab_strength():
    assert C.uniaxial_compressive_strength_Pa == pytest.approx(33e6, rel=1e-4)


@pytest.mark.parametrize("stress", [-10e6, -33e6, -50e6])
def test_uniaxial_compression_index_is_stress_over_ucs(stress):
    p = principal_stresses(diag(0, 0, stress))
    index, mode = failure_index(p, C)
    assert index[0] == pytest.approx(abs(stress) / C.uniaxial_compressive_strength_Pa, rel=1e-12)
    assert mode[0] == SHEAR


def test_state_on_the_mohr_coulomb_envelope_has_index_one():
    phi = math.radians(C.friction_angle_deg)
    s3 = -40e6  # confined: choose s1 on the envelope s1 = s3 (1 - sin)/(1 + sin) + 2 c cos/(1 + sin)
    s1 = s3 * (1 - math.sin(phi)) / (1 + math.sin(phi)) + 2 * C.cohesion_Pa * math.cos(phi) / (1 + math.sin(phi))
    assert mohr_coulomb_index(principal_stresses(diag(s1, s3, s3)), C)[0] == pytest.approx(1.0, rel=1e-12)


def test_tension_cut_off_governs_in_tension():
    index, mode = failure_index(principal_stresses(diag(C.tensile_strength_Pa, 0, 0)), C)
    assert index[0] == pytest.approx(1.0, rel=1e-12)
    assert mode[0] == TENSION


def test_principal_stresses_are_ordered_and_rotation_invariant():
    rng = np.random.default_rng(1)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    s = q @ np.diag([3e6, -1e6, -7e6]) @ q.T
    np.testing.assert_allclose(principal_stresses(s[:, :, None])[:, 0], [3e6, -1e6, -7e6], rtol=1e-12)
    assert von_mises(s[:, :, None])[0] == pytest.approx(von_mises(diag(3e6, -1e6, -7e6))[0], rel=1e-12)
    assert von_mises(diag(0, 0, -5e6))[0] == pytest.approx(5e6, rel=1e-12)
