"""Curve measures (ISRM suggested method): peak, strain at peak, the tangent line at a fraction of the peak.

One definition for simulation and lab alike: ``compare.lab_processing``
measures lab records with these same functions, so that a simulated and a
measured Etan50 or toe differ by the material, not by the method.
"""

from __future__ import annotations

import numpy as np

BAND = 0.1
"""Half-width of the stress band around ``fraction`` x peak used for a tangent, as a fraction of the peak."""


def peak(strain: np.ndarray, stress: np.ndarray) -> tuple[float, float, int]:
    """Peak stress (Pa), the strain at it (1) and its index."""
    k = int(np.argmax(stress))
    return float(stress[k]), float(strain[k]), k


def rising_end(load: np.ndarray) -> int:
    """End (exclusive) of the first rising branch: the first sample at 98 % of the largest load."""
    return int(np.argmax(load >= 0.98 * load.max())) + 1


def tangent_line(x: np.ndarray, load: np.ndarray, fraction: float = 0.5, window: float = BAND) -> tuple[float, float]:
    """Slope and intercept of the least-squares line load(x) through the points of the first rising branch
    whose load lies within ``fraction`` +- ``window`` of the peak (ISRM Etan50 for fraction 0.5)."""
    n, top = rising_end(load), load.max()
    band = np.abs(load[:n] - fraction * top) <= window * top
    if band.sum() < 3:
        raise ValueError(f"fewer than three points within {fraction:g} +- {window:g} of the peak on the rising branch")
    slope, intercept = np.polyfit(x[:n][band], load[:n][band], 1)
    return float(slope), float(intercept)


def tangent_modulus(strain: np.ndarray, stress: np.ndarray, fraction: float = 0.5, window: float = BAND) -> float:
    """Tangent modulus (Pa) at ``fraction`` of the peak on the first rising branch (ISRM Etan50 for 0.5)."""
    return tangent_line(strain, stress, fraction, window)[0]
