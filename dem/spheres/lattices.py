"""Regular packings of equal spheres touching their neighbours: the specimens of the closed-form checks."""

from __future__ import annotations

import math

import numpy as np


def simple_cubic(nx: int, ny: int, nz: int, radius: float) -> np.ndarray:
    """Centres (m) of a simple cubic lattice of spacing 2 r, the lowest sphere touching the planes x = y = z = 0.

    Parameters
    ----------
    nx, ny, nz : int
        Spheres along x, y and z.
    radius : float
        Sphere radius r (m).

    Returns
    -------
    ndarray, shape (nx ny nz, 3)
        Ordered with x fastest, then y, then z.
    """
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    return radius + 2.0 * radius * np.column_stack([i.ravel(), j.ravel(), k.ravel()]).astype(float)


def face_centred_cubic(nx: int, ny: int, nz: int, radius: float) -> np.ndarray:
    """Centres (m) of a face-centred cubic lattice of cells a = 2 sqrt(2) r (twelve touching neighbours),
    its cube axes along x, y, z and its lowest spheres touching the planes x = y = z = 0.

    Parameters
    ----------
    nx, ny, nz : int
        Cubic cells along x, y and z (4 spheres each).
    radius : float
        Sphere radius r (m).

    Returns
    -------
    ndarray, shape (4 nx ny nz, 3)
    """
    a = 2.0 * math.sqrt(2.0) * radius
    basis = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]])
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    corners = np.column_stack([i.ravel(), j.ravel(), k.ravel()]).astype(float)
    return radius + a * (corners[:, None, :] + basis[None, :, :]).reshape(-1, 3)
