"""Crack events: bond breaks close in space and time clustered into events, the acoustic-emission analogue of
Hazzard & Young (2000), and the power-law exponent of their sizes; for the 2-D disks and the 3-D spheres alike.

A break joins an event when it lies within ``distance_m`` (in space) and within ``window_steps`` (in time) of a
break already in it; linking is transitive (single linkage), so an event is a connected component of the graph
whose edges join the pairs of breaks that are close in both. The size of an event is its number of breaks.
The size distribution is fitted by the maximum-likelihood discrete power law P(s) ~ s^-alpha, s >= s_min
(Clauset, Shalizi & Newman 2009). Method, defaults and outputs: ``docs/events.md``.

References
----------
Hazzard, J. F. & Young, R. P. (2000). Simulating acoustic emissions in bonded-particle models of rock.
Int. J. Rock Mech. Min. Sci. 37, 867-872.
Clauset, A., Shalizi, C. R. & Newman, M. E. J. (2009). Power-law distributions in empirical data. SIAM Review
51(4), 661-703.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree
from scipy.spatial.distance import pdist
from scipy.special import zeta

from atomicfiles import write_csv

MODES = ("tensile", "shear")
"""The break modes of ``cracks.csv``, counted per event in this order."""
DISTANCE_DIAMETERS = 2.0
"""Default linking distance, in mean particle diameters: two breaks link when their contact points lie within
this many mean diameters, i.e. at most about one particle between them (Hazzard & Young scale the source
region by the particle size)."""
WINDOW_CROSSINGS = 1.0
"""Default linking window, in wave travel times over the linking distance: a break links to one at most the time
a bar wave (speed sqrt(E / rho_bulk)) takes to cross ``DISTANCE_DIAMETERS`` mean diameters earlier or later
(the time the stress change of one break needs to reach the neighbour it may break)."""
S_MIN = 1
"""Default smallest event size (breaks) that the power law is fitted above: every event."""
ALPHA_BOUNDS = (1.0 + 1e-9, 50.0)
"""The interval searched for the maximum-likelihood exponent (1)."""
EXTENT_PAIRS_MAX = 2000
"""Events of more breaks than this measure their extent on the convex hull's vertices, not on all pairs."""
B_GR_FACTOR = 1.5
"""b_GR = B_GR_FACTOR x (alpha - 1): the Gutenberg-Richter b for magnitudes M = (2/3) log10(size)."""


def _refuse(name: str, value, allowed: str, unit: str) -> ValueError:
    return ValueError(f"{name} = {value} is not allowed: {allowed} [unit: {unit}]")


def check_parameters(distance_m: float, window_steps: int, s_min: int = S_MIN) -> None:
    """Refuse linking parameters that cannot be used, in one line naming the parameter, value, range and unit.

    Parameters
    ----------
    distance_m : float
        Linking distance (m), finite and > 0.
    window_steps : int
        Linking window (steps), an integer >= 1.
    s_min : int
        Smallest fitted size (breaks), an integer >= 1.

    Raises
    ------
    ValueError
        The first parameter out of its range.
    """
    if isinstance(distance_m, bool) or not (isinstance(distance_m, (int, float, np.integer, np.floating))
                                            and math.isfinite(distance_m) and distance_m > 0):
        raise _refuse("distance_m", distance_m, "a finite number > 0", "m")
    if isinstance(window_steps, bool) or not isinstance(window_steps, (int, np.integer)) or window_steps < 1:
        raise _refuse("window_steps", window_steps, "an integer >= 1", "steps")
    if isinstance(s_min, bool) or not isinstance(s_min, (int, np.integer)) or s_min < 1:
        raise _refuse("s_min", s_min, "an integer >= 1", "breaks")


def _points(xyz, step) -> np.ndarray:
    """``xyz`` as an (n, 2) or (n, 3) float array, n = len(step)."""
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 2 or xyz.shape[1] not in (2, 3) or len(xyz) != len(step):
        raise ValueError(f"xyz of shape {xyz.shape} is not allowed: (n, 2) or (n, 3) with n = {len(step)} "
                         "breaks [unit: m]")
    return xyz


def linking_wave_speed(E_Pa: float | None, bulk_density_kg_m3: float, contact_stiffness_N_m: float, mass_kg: float,
               diameter_m: float) -> tuple[float, str]:
    """The wave speed that sets the default window, and where it comes from.

    The bar wave speed sqrt(E / rho_bulk) of the measured modulus; where the run has no modulus (``E_Pa``
    None), the long-wave speed of a chain of the mean particles, d sqrt(k / m).

    Parameters
    ----------
    E_Pa : float or None
        Young's modulus of the specimen (Pa).
    bulk_density_kg_m3 : float
        Density of the packing, grains and voids (kg/m3).
    contact_stiffness_N_m : float
        Normal stiffness of one contact (N/m).
    mass_kg : float
        Mean particle mass (kg).
    diameter_m : float
        Mean particle diameter (m).

    Returns
    -------
    (float, str)
        The speed (m/s) and its source, "bar: sqrt(E / rho_bulk)" or "chain: d sqrt(kn / m)".
    """
    if E_Pa:
        return math.sqrt(E_Pa / bulk_density_kg_m3), "bar: sqrt(E / rho_bulk)"
    return diameter_m * math.sqrt(contact_stiffness_N_m / mass_kg), "chain: d sqrt(kn / m)"


def window_steps_for(distance_m: float, wave_speed_m_s: float, dt_s: float,
                     crossings: float = WINDOW_CROSSINGS) -> int:
    """The default window: ``crossings`` travel times of a wave over ``distance_m``, in whole steps (at least 1).

    Parameters
    ----------
    distance_m : float
        Linking distance (m).
    wave_speed_m_s : float
        Wave speed (m/s), > 0.
    dt_s : float
        Time step (s), > 0.
    crossings : float
        Travel times (1).

    Returns
    -------
    int
        ceil(crossings x distance / (speed x dt)) steps, at least 1.
    """
    if not (math.isfinite(wave_speed_m_s) and wave_speed_m_s > 0):
        raise _refuse("wave_speed_m_s", wave_speed_m_s, "a finite number > 0", "m/s")
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise _refuse("dt_s", dt_s, "a finite number > 0", "s")
    return max(1, math.ceil(crossings * distance_m / (wave_speed_m_s * dt_s) - 1e-9))


def label_events(xyz: np.ndarray, step: np.ndarray, distance_m: float, window_steps: int) -> np.ndarray:
    """The event of every break: transitive linking of breaks within ``distance_m`` and ``window_steps``.

    Pairs close in space come from a k-d tree (``cKDTree.query_pairs``, no loop over all pairs; each bond
    breaks once, so a break has a bounded number of neighbours in space), are kept where also close in time,
    and the events are the connected components of that graph. Events are numbered 0, 1, ... in the order of
    their first break (by step, then by position in the log), so the labels do not depend on the graph search.

    Parameters
    ----------
    xyz : ndarray, shape (n, 2) or (n, 3)
        Contact points of the breaks (m).
    step : ndarray of int, shape (n,)
        Step of each break.
    distance_m : float
        Linking distance (m); pairs at a distance <= it link.
    window_steps : int
        Linking window (steps); pairs at most this many steps apart link.

    Returns
    -------
    ndarray of int, shape (n,)
        Event number of each break.
    """
    check_parameters(distance_m, window_steps)
    xyz, step = _points(xyz, step), np.asarray(step, dtype=np.int64)
    n = len(step)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(xyz).query_pairs(r=distance_m, output_type="ndarray")
    pairs = pairs[np.abs(step[pairs[:, 0]] - step[pairs[:, 1]]) <= window_steps]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, raw = connected_components(graph, directed=False)
    order = np.lexsort((np.arange(n), step))  # by step, then by position in the log
    first = np.full(raw.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, raw[order], np.arange(n))  # rank of each component's first break
    rank = np.empty_like(first)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[raw]


def _extent(points: np.ndarray) -> float:
    """The largest distance between two of ``points`` (m)."""
    if len(points) > EXTENT_PAIRS_MAX:
        try:
            points = points[ConvexHull(points).vertices]
        except QhullError:  # flat or degenerate: every pair
            pass
    return float(pdist(points).max())


@dataclass
class Events:
    """The events of a crack log, one entry per event, numbered in the order of their first break.

    Attributes
    ----------
    first_step, last_step : ndarray of int
        Steps of the first and last break.
    size : ndarray of int
        Number of breaks.
    by_mode : ndarray of int, shape (n_events, len(MODES))
        Breaks per mode, in the order of ``MODES``.
    centroid_m : ndarray, shape (n_events, dim)
        Mean contact point of the breaks (m).
    extent_m : ndarray
        Largest distance between two breaks of the event (m); 0 for one break.
    """

    first_step: np.ndarray
    last_step: np.ndarray
    size: np.ndarray
    by_mode: np.ndarray
    centroid_m: np.ndarray
    extent_m: np.ndarray

    def __len__(self) -> int:
        return len(self.size)


def crack_events(xyz: np.ndarray, step: np.ndarray, mode: np.ndarray, distance_m: float,
                 window_steps: int) -> Events:
    """Cluster a crack log into events (``label_events``) and measure each event.

    Parameters
    ----------
    xyz : ndarray, shape (n, 2) or (n, 3)
        Contact points of the breaks (m).
    step : ndarray of int, shape (n,)
        Step of each break.
    mode : ndarray of str, shape (n,)
        Mode of each break, one of ``MODES``.
    distance_m : float
        Linking distance (m).
    window_steps : int
        Linking window (steps).

    Returns
    -------
    Events
    """
    xyz, step, mode = _points(xyz, step), np.asarray(step, dtype=np.int64), np.asarray(mode)
    unknown = set(mode.tolist()) - set(MODES)
    if unknown:
        raise _refuse("mode", min(unknown), f"one of {', '.join(MODES)}", "no unit")
    label = label_events(xyz, step, distance_m, window_steps)
    m = int(label.max()) + 1 if len(label) else 0
    size = np.bincount(label, minlength=m)
    first, last = np.full(m, np.iinfo(np.int64).max), np.full(m, np.iinfo(np.int64).min)
    np.minimum.at(first, label, step)
    np.maximum.at(last, label, step)
    by_mode = np.stack([np.bincount(label[mode == name], minlength=m) for name in MODES], axis=1)
    centroid = np.stack([np.bincount(label, weights=xyz[:, k], minlength=m) for k in range(xyz.shape[1])],
                        axis=1) / np.maximum(size, 1)[:, None]
    extent = np.zeros(m)
    order = np.argsort(label, kind="stable")
    starts = np.concatenate(([0], np.cumsum(size)))
    for e in np.flatnonzero(size > 1):  # a loop over events, not over pairs of breaks
        extent[e] = _extent(xyz[order[starts[e]:starts[e + 1]]])
    return Events(first, last, size, by_mode, centroid, extent)


def fit_power_law(sizes: np.ndarray, s_min: int = S_MIN) -> dict:
    """Maximum-likelihood exponent of a discrete power law P(s) = s^-alpha / zeta(alpha, s_min), s >= s_min.

    The exact discrete MLE (Clauset et al. 2009, section 3.1 and appendix B): alpha maximises
    L = -n ln zeta(alpha, s_min) - alpha sum ln s_i, with the Hurwitz zeta function of scipy; its standard
    error is the inverse square root of the Fisher information, n d2/dalpha2 ln zeta(alpha, s_min) (the
    variance of ln s under the fitted law), taken by central differences. With b = alpha - 1, the number of
    events of at least s breaks falls as s^-b; for magnitudes M = (2/3) log10(s) it falls as 10^(-b_GR M)
    with b_GR = 1.5 b. The KS distance is the largest gap between the fitted and the observed cumulative
    distributions (Clauset et al., section 3.3).

    Parameters
    ----------
    sizes : ndarray of int
        Event sizes (breaks), >= 1; those below ``s_min`` are left out.
    s_min : int
        Smallest size fitted (breaks).

    Returns
    -------
    dict
        s_min, n_fitted, alpha and alpha_se (1), b and b_se (alpha - 1), b_gr and b_gr_se, ks_distance;
        the numbers are None where no finite maximum exists (fewer than two events, or all of size s_min),
        with the reason in ``note``.
    """
    check_parameters(1.0, 1, s_min)
    s = np.asarray(sizes, dtype=np.int64)
    s = s[s >= s_min]
    out = {"s_min": int(s_min), "n_fitted": len(s), "alpha": None, "alpha_se": None, "b": None,
           "b_se": None, "b_gr": None, "b_gr_se": None, "ks_distance": None, "note": None}
    if len(s) < 2 or s.max() == s_min:
        out["note"] = (f"no finite maximum-likelihood exponent: {len(s)} event(s) of at least {s_min} break(s)"
                       + (f", all of size {s_min}" if len(s) else ""))
        return out
    n, sum_log = len(s), float(np.log(s).sum())

    def log_zeta(a: float) -> float:
        return math.log(zeta(a, s_min))

    res = minimize_scalar(lambda a: n * log_zeta(a) + a * sum_log, bounds=ALPHA_BOUNDS, method="bounded",
                          options={"xatol": 1e-10})
    alpha = float(res.x)
    h = 1e-3 * (alpha - 1.0) if alpha - 1.0 < 1e-2 else 1e-3
    curvature = (log_zeta(alpha + h) - 2 * log_zeta(alpha) + log_zeta(alpha - h)) / h**2
    se = 1.0 / math.sqrt(n * curvature)
    u = np.unique(s)
    at = np.unique(np.concatenate((u, u[u > s_min] - 1)))  # each observed size and the integer just below it
    model = 1.0 - zeta(alpha, at + 1) / zeta(alpha, s_min)
    observed = np.searchsorted(np.sort(s), at, side="right") / n
    out.update(alpha=alpha, alpha_se=se, b=alpha - 1.0, b_se=se, b_gr=B_GR_FACTOR * (alpha - 1.0),
               b_gr_se=B_GR_FACTOR * se, ks_distance=float(np.abs(model - observed).max()))
    return out


def event_columns(dim: int) -> tuple:
    """Columns of ``events.csv`` for ``dim`` = 2 or 3."""
    return ("event", "first_step", "last_step", "n_breaks", *(f"n_{name}" for name in MODES),
            *("x_m", "y_m", "z_m")[:dim], "extent_m")


def write_events(path: Path, xyz: np.ndarray, step: np.ndarray, mode: np.ndarray, mean_diameter_m: float,
                 dt_s: float, wave: tuple[float, str]) -> dict:
    """Cluster a crack log with the default parameters, write ``events.csv`` and return the summary's ``events``.

    The linking distance is ``DISTANCE_DIAMETERS`` mean diameters, the window ``WINDOW_CROSSINGS`` wave
    travel times over it (``window_steps_for``); the size distribution is fitted above ``S_MIN``.

    Parameters
    ----------
    path : Path
        ``events.csv`` (written atomically), one row per event (``event_columns``).
    xyz : ndarray, shape (n, 2) or (n, 3)
        Contact points of the breaks (m).
    step : ndarray of int, shape (n,)
        Step of each break.
    mode : ndarray of str, shape (n,)
        Mode of each break, one of ``MODES``.
    mean_diameter_m : float
        Mean particle diameter (m).
    dt_s : float
        Time step (s).
    wave : (float, str)
        Wave speed (m/s) that sets the window, and its source (``linking_wave_speed``).

    Returns
    -------
    dict
        The parameters (SI units and steps), n_events, n_breaks, the largest event, the size distribution
        (sizes and counts) and the power-law fit (``fit_power_law``).
    """
    distance = DISTANCE_DIAMETERS * mean_diameter_m
    wave_speed_m_s, source = wave
    window = window_steps_for(distance, wave_speed_m_s, dt_s)
    xyz = _points(xyz, step)
    ev = crack_events(xyz, step, mode, distance, window)
    rows = [[e, int(ev.first_step[e]), int(ev.last_step[e]), int(ev.size[e]), *ev.by_mode[e].tolist(),
             *ev.centroid_m[e].tolist(), ev.extent_m[e]] for e in range(len(ev))]
    write_csv(path, event_columns(xyz.shape[1]), rows)
    sizes, counts = np.unique(ev.size, return_counts=True)
    largest = int(np.argmax(ev.size)) if len(ev) else None
    return {
        "distance_m": distance,
        "distance_diameters": DISTANCE_DIAMETERS,
        "mean_diameter_m": mean_diameter_m,
        "window_steps": window,
        "window_s": window * dt_s,
        "wave_speed_m_s": wave_speed_m_s,
        "wave_speed_source": source,
        "linking": f"a break joins an event when within distance_m and window_steps of a break already in it "
                   f"(transitive); window = {WINDOW_CROSSINGS:g} x distance / wave speed, in whole steps",
        "n_events": len(ev),
        "n_breaks": len(step),
        "largest_event": None if largest is None else {
            "event": largest, "n_breaks": int(ev.size[largest]), "first_step": int(ev.first_step[largest]),
            "last_step": int(ev.last_step[largest]), "extent_m": float(ev.extent_m[largest])},
        "size_distribution": {"n_breaks": sizes.tolist(), "n_events": counts.tolist()},
        "power_law": fit_power_law(ev.size),
    }
