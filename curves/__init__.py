"""Measures of a compression curve, one definition for simulation and lab alike.

The DEM summary (``dem.run``), the lab processing (``compare.lab``) and the
diagnosis features (``compare.gap.features``) all measure with these
functions, so that a simulated and a measured modulus or toe differ by the
material, not by the method. References: the ISRM suggested method for
uniaxial compression (Etan50, the tangent-line toe; Fairhurst & Hudson
1999) and EN 12390-13 (stabilised secant modulus of load cycles). Loads
and stresses are compression positive; strains and displacements are
shortening positive. Like ``atomicfiles`` this package imports neither fem,
dem nor compare.
"""

from __future__ import annotations

import numpy as np

BAND = 0.1
"""Half-width of the stress band around ``fraction`` x peak used for a tangent, as a fraction of the peak."""
HOLD_BAND = 0.01
"""A load hold of a cycle: samples within this fraction of the load range of the hold level."""
FAILURE_DROP = 0.2
"""A strength test failed if its load falls below this fraction of the peak after it."""


def peak(strain: np.ndarray, stress: np.ndarray) -> tuple[float, float, int]:
    """Peak stress (Pa), the strain at it (1) and its index.

    Parameters
    ----------
    strain : ndarray
        Strain, shortening positive (1).
    stress : ndarray
        Stress, compression positive (Pa).

    Returns
    -------
    peak_Pa : float
        The largest stress (Pa).
    strain_at_peak : float
        The strain at it (1).
    index : int
        Its sample index.
    """
    k = int(np.argmax(stress))
    return float(stress[k]), float(strain[k]), k


def rising_end(load: np.ndarray) -> int:
    """End (exclusive) of the first rising branch: the first sample at 98 % of the largest load.

    Parameters
    ----------
    load : ndarray
        Force (N) or stress (Pa), compression positive.

    Returns
    -------
    int
        The end index (exclusive).
    """
    return int(np.argmax(load >= 0.98 * load.max())) + 1


def tangent_line(x: np.ndarray, load: np.ndarray, fraction: float = 0.5, window: float = BAND) -> tuple[float, float]:
    """Slope and intercept of the least-squares line load(x) through the points of the first rising branch
    whose load lies within ``fraction`` +- ``window`` of the peak (ISRM Etan50 for fraction 0.5).

    Parameters
    ----------
    x : ndarray
        Abscissa: strain (1) or displacement (m), shortening positive.
    load : ndarray
        Stress (Pa) or force (N), compression positive.
    fraction : float
        Centre of the band as a fraction of the peak (1).
    window : float
        Half-width of the band as a fraction of the peak (1).

    Returns
    -------
    slope : float
        d load / d x (Pa for strain, N/m for displacement in m).
    intercept : float
        Load at x = 0 (units of ``load``).

    Raises
    ------
    ValueError
        Fewer than three points of the rising branch lie in the band.
    """
    n, top = rising_end(load), load.max()
    band = np.abs(load[:n] - fraction * top) <= window * top
    if band.sum() < 3:
        raise ValueError(f"fewer than three points within {fraction:g} +- {window:g} of the peak on the rising branch")
    xs, ys = x[:n][band], load[:n][band]
    dx = xs - xs.mean()
    slope = float(dx @ (ys - ys.mean()) / (dx @ dx))  # the least-squares line, centred (as np.polyfit, deg 1)
    return slope, float(ys.mean() - slope * xs.mean())


def tangent_modulus(strain: np.ndarray, stress: np.ndarray, fraction: float = 0.5, window: float = BAND) -> float:
    """Tangent modulus (Pa) at ``fraction`` of the peak on the first rising branch (ISRM Etan50 for 0.5).

    Parameters
    ----------
    strain : ndarray
        Strain, shortening positive (1).
    stress : ndarray
        Stress, compression positive (Pa).
    fraction : float
        Where on the rising branch, as a fraction of the peak (1).
    window : float
        Half-width of the stress band, as a fraction of the peak (1).

    Returns
    -------
    float
        The tangent modulus (Pa).

    Raises
    ------
    ValueError
        Fewer than three points of the rising branch lie in the band.
    """
    return tangent_line(strain, stress, fraction, window)[0]


def toe_length(displacement_m: np.ndarray, force_N: np.ndarray) -> float:
    """Seating (toe) length (m): where the tangent at 50 % of the peak meets zero load (ISRM tangent-line
    construction).

    Parameters
    ----------
    displacement_m : ndarray
        Crosshead displacement, shortening positive (m).
    force_N : ndarray
        Load, compression positive (N).

    Returns
    -------
    float
        The toe length (m).

    Raises
    ------
    ValueError
        Fewer than three points of the rising branch lie within 50 % +- ``BAND`` of the peak.
    """
    slope, intercept = tangent_line(displacement_m, force_N)
    return -intercept / slope


def toe_corrected_strain(displacement_m: np.ndarray, toe_m: float, height_m: float) -> np.ndarray:
    """Strain from crosshead displacement with the seating (toe, m) removed: (d - toe) / h (1).

    Parameters
    ----------
    displacement_m : ndarray
        Crosshead displacement, shortening positive (m).
    toe_m : float
        Seating length to remove (m).
    height_m : float
        Specimen height h (m).

    Returns
    -------
    ndarray
        Strain (1).
    """
    return (displacement_m - toe_m) / height_m


def first_crossing(x: np.ndarray, y: np.ndarray, level: float, start: int = 0, falling: bool = False) -> float | None:
    """x where y first crosses ``level`` after index ``start`` (rising or falling), linearly interpolated; None if
    it never does.

    Parameters
    ----------
    x : ndarray
        Abscissa (any unit).
    y : ndarray
        Ordinate (any unit).
    level : float
        The level to cross (units of ``y``).
    start : int
        First index searched.
    falling : bool
        Look for y <= ``level`` instead of y >= ``level``.

    Returns
    -------
    float or None
        The crossing (units of ``x``).
    """
    yy = y[start:]
    hit = np.flatnonzero(yy <= level) if falling else np.flatnonzero(yy >= level)
    if not len(hit):
        return None
    j = start + int(hit[0])
    if j == start:
        return float(x[j])
    y0, y1 = y[j - 1], y[j]
    w = (level - y0) / (y1 - y0) if y1 != y0 else 1.0
    return float(x[j - 1] + w * (x[j] - x[j - 1]))


def loading_start(force_N: np.ndarray) -> int:
    """The last sample at the bottom of the first rising branch (2 % of its range), after any settling rows.

    Parameters
    ----------
    force_N : ndarray
        Load, compression positive (N).

    Returns
    -------
    int
        The sample index.
    """
    n = rising_end(force_N)
    low = force_N[:n].min()
    return int(np.flatnonzero(force_N[:n] <= low + 0.02 * (force_N.max() - low))[-1])


def failed(force_N: np.ndarray) -> bool:
    """Whether the load falls below ``FAILURE_DROP`` of the peak after the peak.

    Parameters
    ----------
    force_N : ndarray
        Load, compression positive (N).

    Returns
    -------
    bool
        True for a failed (broken) specimen.
    """
    k = int(np.argmax(force_N))
    return bool((force_N[k:] < FAILURE_DROP * force_N[k]).any())


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Start and end (exclusive) of each run of True.

    Parameters
    ----------
    mask : ndarray of bool
        The samples.

    Returns
    -------
    list of (int, int)
        ``(start, end)`` of each run, end exclusive.
    """
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def last_cycle(force_N: np.ndarray, band: float = HOLD_BAND) -> tuple[slice, slice] | None:
    """(lower hold, upper hold) of the last loading cycle (EN 12390-13), or None for a record with fewer than two
    upper holds.

    Parameters
    ----------
    force_N : ndarray
        Load, compression positive (N).
    band : float
        Hold tolerance as a fraction of the load range (1).

    Returns
    -------
    (slice, slice) or None
        Sample slices of the lower and upper hold.
    """
    lo, hi = force_N.min(), force_N.max()
    span = hi - lo
    upper = []
    for run in true_runs(force_N >= hi - band * span):
        if upper and force_N[upper[-1][1]:run[0]].min() > lo + 0.5 * span:
            upper[-1] = (upper[-1][0], run[1])  # a dip within one hold, not an unloading
        else:
            upper.append(run)
    if len(upper) < 2:
        return None
    a, (b0, b1) = upper[-2][1], upper[-1]
    m = a + int(np.argmin(force_N[a:b0]))
    lower = next(r for r in true_runs(force_N[a:b0] <= force_N[m] + band * span) if r[0] <= m - a < r[1])
    if min(lower[1] - lower[0], b1 - b0) < 3:
        return None
    return slice(a + lower[0], a + lower[1]), slice(b0, b1)


def secant_modulus(force_N, shortening_m, length_m: float, area_m2: float, cycle: tuple[slice, slice]) -> float:
    """EN 12390-13 stabilised secant modulus (Pa) between the holds of ``cycle``: delta stress / delta strain.

    Parameters
    ----------
    force_N : ndarray
        Load, compression positive (N).
    shortening_m : ndarray
        Shortening over the gauge length (m).
    length_m : float
        Gauge length (m).
    area_m2 : float
        Loaded area (m^2).
    cycle : (slice, slice)
        Lower and upper hold, as ``last_cycle`` gives them.

    Returns
    -------
    float
        The secant modulus (Pa).
    """
    low, up = cycle
    stress = (force_N[up].mean() - force_N[low].mean()) / area_m2
    strain = (shortening_m[up].mean() - shortening_m[low].mean()) / length_m
    return float(stress / strain)
