"""Mohr–Coulomb failure index with a Rankine tension cut-off (Yu, Tung & Weng 2008, section 2.1, eq. 1).

The shear index is 1 on the Mohr-Coulomb envelope, the tension index s1 / T, the failure index the larger of the two
(docs/fem.md, "Failure index").
"""

from __future__ import annotations

import numpy as np

from .params import FailureCriterion

SHEAR, TENSION = 0, 1
"""Values of the ``failure_mode`` field."""


def principal_stresses(stress: np.ndarray) -> np.ndarray:
    """Principal stresses of a stress field.

    Parameters
    ----------
    stress : ndarray (3, 3, n)
        Stress (Pa).

    Returns
    -------
    ndarray (3, n)
        s1 >= s2 >= s3 (Pa), tension positive.
    """
    return np.linalg.eigvalsh(np.moveaxis(stress, -1, 0))[:, ::-1].T


def von_mises(stress: np.ndarray) -> np.ndarray:
    """Von Mises equivalent stress sqrt(3/2 s : s).

    Parameters
    ----------
    stress : ndarray (3, 3, n)
        Stress (Pa).

    Returns
    -------
    ndarray (n,)
        Von Mises stress (Pa).
    """
    dev = stress - np.einsum("ii...->...", stress) / 3 * np.eye(3)[:, :, None]
    return np.sqrt(1.5 * np.einsum("ij...,ij...->...", dev, dev))


def mohr_coulomb_index(principal: np.ndarray, criterion: FailureCriterion) -> np.ndarray:
    """Mohr–Coulomb shear index [(s1 - s3)/2 + (s1 + s3)/2 sin(phi)] / (c cos(phi)).

    Parameters
    ----------
    principal : ndarray (3, n)
        Principal stresses s1 >= s2 >= s3 (Pa).
    criterion : FailureCriterion
        c and phi.

    Returns
    -------
    ndarray (n,)
        The index (1): 1 on the envelope.
    """
    s1, s3 = principal[0], principal[2]
    phi = np.radians(criterion.friction_angle_deg)
    return ((s1 - s3) / 2 + (s1 + s3) / 2 * np.sin(phi)) / (criterion.cohesion_Pa * np.cos(phi))


def rankine_index(principal: np.ndarray, criterion: FailureCriterion) -> np.ndarray:
    """Rankine tension index s1 / T.

    Parameters
    ----------
    principal : ndarray (3, n)
        Principal stresses (Pa).
    criterion : FailureCriterion
        The tensile strength T.

    Returns
    -------
    ndarray (n,)
        The index (1).
    """
    return principal[0] / criterion.tensile_strength_Pa


def failure_index(principal: np.ndarray, criterion: FailureCriterion) -> tuple[np.ndarray, np.ndarray]:
    """Failure index max(Mohr-Coulomb, Rankine) and the governing mode.

    Parameters
    ----------
    principal : ndarray (3, n)
        Principal stresses (Pa).
    criterion : FailureCriterion
        The criterion.

    Returns
    -------
    index : ndarray (n,)
        The failure index (1); >= 1 means failure.
    mode : ndarray of int (n,)
        SHEAR or TENSION.
    """
    shear = mohr_coulomb_index(principal, criterion)
    tension = rankine_index(principal, criterion)
    return np.maximum(shear, tension), np.where(tension > shear, TENSION, SHEAR)
