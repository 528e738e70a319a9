"""Stress-strain curve measures (ISRM suggested method): peak, strain at peak, Etan50."""

from __future__ import annotations

import numpy as np


def peak(strain: np.ndarray, stress: np.ndarray) -> tuple[float, float, int]:
    """Peak stress (Pa), the strain at it (1) and its index."""
    k = int(np.argmax(stress))
    return float(stress[k]), float(strain[k]), k


def tangent_modulus(strain: np.ndarray, stress: np.ndarray, fraction: float = 0.5, window: float = 0.1) -> float:
    """Tangent modulus (Pa) at ``fraction`` of the peak on the rising branch (ISRM Etan50 for 0.5).

    The slope of a least-squares line through the pre-peak points whose stress
    lies within ``fraction`` +- ``window`` of the peak stress.
    """
    top, _, k = peak(strain, stress)
    rising_s, rising_e = stress[: k + 1], strain[: k + 1]
    band = np.abs(rising_s - fraction * top) <= window * top
    if band.sum() < 2:
        raise ValueError(f"fewer than two curve points within {fraction:g} +- {window:g} of the peak stress")
    slope, _ = np.polyfit(rising_e[band], rising_s[band], 1)
    return float(slope)
