"""Mohr–Coulomb failure index with a Rankine tension cut-off (paper section 2.1, eq. 1).

Principal stresses s1 >= s2 >= s3 with tension positive. The Mohr–Coulomb
envelope tau = c - sigma tan(phi) is reached when

    (s1 - s3)/2 + (s1 + s3)/2 sin(phi) = c cos(phi),

so the shear index is the left side over c cos(phi): 1 on the envelope and,
in uniaxial compression |s3| / UCS with UCS = 2 c cos(phi) / (1 - sin(phi)).
The Rankine index is s1 / T. The failure index is the larger of the two;
values >= 1 mean failure, and ``failure_mode`` says which criterion governs.
"""

from __future__ import annotations

import numpy as np

from .params import FailureCriterion

SHEAR, TENSION = 0, 1
"""Values of the ``failure_mode`` field."""


def principal_stresses(stress: np.ndarray) -> np.ndarray:
    """(3, n) principal stresses (Pa) s1 >= s2 >= s3 of a (3, 3, n) stress field."""
    return np.linalg.eigvalsh(np.moveaxis(stress, -1, 0))[:, ::-1].T


def von_mises(stress: np.ndarray) -> np.ndarray:
    """(n,) von Mises equivalent stress (Pa) of a (3, 3, n) stress field."""
    dev = stress - np.einsum("ii...->...", stress) / 3 * np.eye(3)[:, :, None]
    return np.sqrt(1.5 * np.einsum("ij...,ij...->...", dev, dev))


def mohr_coulomb_index(principal: np.ndarray, criterion: FailureCriterion) -> np.ndarray:
    """(n,) Mohr–Coulomb shear index (1) of principal stresses (3, n) in Pa."""
    s1, s3 = principal[0], principal[2]
    phi = np.radians(criterion.friction_angle_deg)
    return ((s1 - s3) / 2 + (s1 + s3) / 2 * np.sin(phi)) / (criterion.cohesion_Pa * np.cos(phi))


def rankine_index(principal: np.ndarray, criterion: FailureCriterion) -> np.ndarray:
    """(n,) Rankine tension index s1 / T (1)."""
    return principal[0] / criterion.tensile_strength_Pa


def failure_index(principal: np.ndarray, criterion: FailureCriterion) -> tuple[np.ndarray, np.ndarray]:
    """Failure index max(MC, Rankine) (1) and the governing mode (SHEAR or TENSION) per point."""
    shear = mohr_coulomb_index(principal, criterion)
    tension = rankine_index(principal, criterion)
    return np.maximum(shear, tension), np.where(tension > shear, TENSION, SHEAR)
