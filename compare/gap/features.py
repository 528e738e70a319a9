"""Features of a compression curve and the one misfit measure of the sim-to-real diagnosis.

The same features on simulation and lab (toe, Etan50, secant and cycle moduli, peak, strain at peak, energy,
post-peak slope, residual strength, where the damage sits; measured with ``curves``), the residuals in units of
each feature's declared resolution, their sum of squares (the misfit) and its share per phase of the curve.
Definitions and why they do not depend on sampling: docs/diagnosis.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from curves import failed, first_crossing, last_cycle, loading_start, rising_end, secant_modulus, tangent_line

AT_PEAK = 0.98
"""The strain at peak is where the rising branch first reaches this fraction of the peak."""
POST_PEAK_LEVEL = 0.8
"""The post-peak slope is the secant from the peak to the first point at this fraction of the peak."""
RESIDUAL_AT = 1.5
"""Residual strength: the stress on the post-peak branch at this multiple of the strain at peak."""
CANONICAL_POINTS = 4000
"""Points of the equal-arc-length resampling on which the band fits are taken."""
MIN_POST_PEAK_SAMPLES = 3
"""A lab record's softening branch is recorded if more samples than this lie between the peak and its drop."""
LOADED_START = 0.05
"""A curve whose first stress exceeds this fraction of its largest starts loaded (no toe, no secant from 0)."""

PHASES = ("toe", "linear", "pre-peak", "post-peak", "pattern")
"""Phases of the curve (and the failure pattern) that the features belong to."""


@dataclass(frozen=True)
class Feature:
    """One feature: its unit, phase, the reference that normalises its difference, and its declared resolution."""

    name: str
    unit: str
    phase: str
    reference: str  # "self" (the lab value), "peak" (the lab's peak stress), "strain_at_peak" (the lab's), "one"
    scale: float
    description: str


FEATURES = (
    Feature("toe_strain", "1", "toe", "strain_at_peak", 0.01, "seating: tangent at 50 % of the peak at zero stress"),
    Feature("E_tan50_Pa", "Pa", "linear", "self", 0.01, "ISRM tangent modulus at 50 % of the peak"),
    Feature("E_sec50_Pa", "Pa", "linear", "self", 0.01, "secant modulus from the origin to 50 % of the peak"),
    Feature("E_cycle_Pa", "Pa", "linear", "self", 0.01, "EN 12390-13 stabilised secant of the last cycle"),
    Feature("peak_stress_Pa", "Pa", "pre-peak", "self", 0.01, "peak stress"),
    Feature("strain_at_peak", "1", "pre-peak", "strain_at_peak", 0.01, "strain at the peak"),
    Feature("energy_to_peak_J_m3", "J/m3", "pre-peak", "self", 0.02, "area under the curve up to the peak"),
    Feature("post_peak_slope_Pa", "Pa", "post-peak", "strain_at_peak", 0.02,
            f"secant from the peak to {POST_PEAK_LEVEL:g} x peak (compared through its strain span)"),
    Feature("residual_strength_Pa", "Pa", "post-peak", "peak", 0.02,
            f"post-peak stress at {RESIDUAL_AT:g} x the strain at peak"),
    Feature("damage_cones", "1", "pattern", "one", 0.03, "share of damage in the platen cones"),
    Feature("damage_skins", "1", "pattern", "one", 0.03, "share of damage in the lateral skins"),
    Feature("damage_core", "1", "pattern", "one", 0.03, "share of damage in the core"),
)
BY_NAME = {f.name: f for f in FEATURES}
NAMES = tuple(f.name for f in FEATURES)


@dataclass(frozen=True)
class Curve:
    """A stress-strain curve in time order (SI), with what it can tell.

    ``failed``: the curve reaches a peak it cannot pass (a strength test or a
    simulation to failure); False for E-modulus cycles, whose largest stress
    is an upper load, not a strength. ``post_peak``: a softening branch is
    recorded (False for load-controlled tests whose load drops at once).
    ``pattern``: damage share per region (cones, skins, core), where known.
    """

    strain: np.ndarray
    stress_Pa: np.ndarray
    failed: bool = True
    post_peak: bool = True
    pattern: dict | None = None
    label: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        strain, stress = np.asarray(self.strain, float), np.asarray(self.stress_Pa, float)
        if strain.shape != stress.shape or strain.ndim != 1 or len(strain) < 3:
            raise ValueError(f"a curve needs matching 1-D strain and stress arrays of at least 3 points "
                             f"(got {strain.shape} and {stress.shape})")
        if not (np.isfinite(strain).all() and np.isfinite(stress).all()):
            raise ValueError("a curve has non-finite strain or stress values")
        if stress.max() <= 0:
            raise ValueError(f"a curve needs a positive (compressive) stress; largest is {stress.max():g} Pa")
        object.__setattr__(self, "strain", strain)
        object.__setattr__(self, "stress_Pa", stress)

    def with_strain(self, strain: np.ndarray) -> Curve:
        """The same curve with another strain (1).

        Parameters
        ----------
        strain : ndarray
            The new strain, one per sample (1).

        Returns
        -------
        Curve
            A copy.
        """
        return replace(self, strain=np.asarray(strain, float))

    @property
    def peak_index(self) -> int:
        """Index of the largest stress."""
        return int(np.argmax(self.stress_Pa))


def canonical(strain: np.ndarray, stress: np.ndarray, points: int = CANONICAL_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The polyline resampled at ``points`` points of equal arc length in (strain / strain at peak, stress / peak).

    Strain at peak is replaced by the strain span where it is not positive.

    Parameters
    ----------
    strain : ndarray
        Strain (1).
    stress : ndarray
        Stress, compression positive (Pa).
    points : int
        Points of the resampling.

    Returns
    -------
    strain, stress : ndarray
        The resampled polyline (1, Pa).
    """
    k = int(np.argmax(stress))
    sx = strain[k] - strain[0] if strain[k] - strain[0] > 0 else max(float(np.ptp(strain)), 1e-300)
    sy = stress[k]
    step = np.hypot(np.diff(strain) / sx, np.diff(stress) / sy)
    s = np.concatenate([[0.0], np.cumsum(step)])
    keep = np.concatenate([[True], step > 0])
    s, x, y = s[keep], strain[keep], stress[keep]
    t = np.linspace(0.0, s[-1], points)
    return np.interp(t, s, x), np.interp(t, s, y)


def features(curve: Curve) -> dict[str, float | None]:
    """Every feature of ``curve`` (SI, docs/diagnosis.md); None where the curve does not have it.

    Parameters
    ----------
    curve : Curve
        Strain (1) and stress (Pa), compression positive.

    Returns
    -------
    dict of str to float or None
        Feature name (``NAMES``) to value, in the unit of its ``Feature``: Pa, 1 or J/m3.
    """
    e, s = curve.strain - curve.strain[0], curve.stress_Pa
    out: dict[str, float | None] = dict.fromkeys(NAMES)
    k = curve.peak_index
    top = float(s[k])
    loaded = s[0] > LOADED_START * top
    end = k + 1 if curve.failed else rising_end(s)  # up to the peak (the first loading of cycles)
    ce, cs = canonical(e[:end], s[:end])
    try:
        slope, intercept = tangent_line(ce, cs)
        out["E_tan50_Pa"] = slope  # ISRM Etan50: the tangent line's slope (curves.tangent_modulus)
        if not loaded and slope > 0:
            out["toe_strain"] = -intercept / slope
    except ValueError:
        pass
    if not loaded:
        e50 = first_crossing(ce, cs, 0.5 * top)
        if e50 and e50 > 0:
            out["E_sec50_Pa"] = 0.5 * top / e50
    cycle = last_cycle(s) if not curve.failed else None
    if cycle is not None:
        out["E_cycle_Pa"] = secant_modulus(s, e, 1.0, 1.0, cycle)
    j = rising_end(s) - 1
    ep = first_crossing(e[: j + 1], s[: j + 1], AT_PEAK * top) if j > 0 else float(e[j])
    out["strain_at_peak"] = ep
    if curve.failed:
        out["peak_stress_Pa"] = top
    if not loaded:
        upto = e[: j + 1] <= ep
        out["energy_to_peak_J_m3"] = float(np.trapezoid(np.append(s[: j + 1][upto], AT_PEAK * top),
                                                        np.append(e[: j + 1][upto], ep)))
    if curve.failed and curve.post_peak:
        e80 = first_crossing(e, s, POST_PEAK_LEVEL * top, start=k, falling=True)
        if e80 is not None:
            out["post_peak_slope_Pa"] = -(1 - POST_PEAK_LEVEL) * top / max(e80 - ep, 1e-12 * max(ep, 1e-12))
        target = RESIDUAL_AT * ep
        after = np.flatnonzero(e[k:] >= target)
        if len(after) and ep > 0 and after[0] > 0:
            i = k + int(after[0])
            out["residual_strength_Pa"] = float(np.interp(target, e[i - 1: i + 1], s[i - 1: i + 1]))
    if curve.pattern:
        for region in ("cones", "skins", "core"):
            if curve.pattern.get(region) is not None:
                out[f"damage_{region}"] = float(curve.pattern[region])
    return out


def reference_value(feature: Feature, lab: dict) -> float | None:
    """What a feature's difference is normalised by on the record ``lab`` (``Feature.reference``): 1, the lab's own
    value, its peak stress (Pa) or its strain at peak (1); None where the record lacks it."""
    if feature.reference == "one":
        return 1.0
    if feature.reference == "self":
        v = lab.get(feature.name)
        return abs(v) if v else None
    if feature.reference == "peak":
        return lab.get("peak_stress_Pa") or None
    return lab.get("strain_at_peak") or None


def compared_value(name: str, value: float, side: dict) -> float:
    """The quantity a feature is compared through: the post-peak slope through its strain span (with the peak
    of its own side)."""
    if name == "post_peak_slope_Pa":
        return -(1 - POST_PEAK_LEVEL) * side["peak_stress_Pa"] / value if side.get("peak_stress_Pa") else math.nan
    return value


def residuals(sim: dict, lab: dict, use: tuple[str, ...] | None = None,
              scatter: dict[str, float] | None = None) -> dict[str, float]:
    """Normalised residuals (sim - lab) / (s x reference) of the features both sides have (1).

    s is the feature's declared resolution, or where the model's own scatter ``scatter`` {feature: spread /
    reference} is known (a DEM run: ``compare.gap.basemodels.CurveBase.scatter``), the two added in quadrature: a
    model that is one realisation of a chaotic process cannot be compared more finely than it repeats itself.

    Parameters
    ----------
    sim, lab : dict
        ``features`` of the simulation and of the lab record (SI).
    use : tuple of str or None
        The features compared; None for all.
    scatter : dict of str to float or None
        The model's own spread per feature, in units of the reference (1).

    Returns
    -------
    dict of str to float
        Feature name to residual (1).
    """
    out = {}
    scatter = scatter or {}
    for f in FEATURES:
        if use is not None and f.name not in use:
            continue
        a, b = sim.get(f.name), lab.get(f.name)
        ref = reference_value(f, lab)
        if a is None or b is None or ref is None:
            continue
        if f.name == "post_peak_slope_Pa":
            a, b = compared_value(f.name, a, sim), compared_value(f.name, b, lab)
        r = (a - b) / (math.hypot(f.scale, scatter.get(f.name, 0.0)) * ref)
        if math.isfinite(r):
            out[f.name] = float(r)
    return out


def misfit(sim: dict, lab: dict, use: tuple[str, ...] | None = None, scatter: dict[str, float] | None = None) -> float:
    """Sum of squared normalised residuals (chi-square in units of the resolutions, ``residuals``).

    Parameters
    ----------
    sim, lab : dict
        ``features`` of the simulation and of the lab record (SI).
    use : tuple of str or None
        The features compared; None for all.
    scatter : dict of str to float or None
        The model's own spread per feature (1).

    Returns
    -------
    float
        The misfit (1).
    """
    return float(sum(r * r for r in residuals(sim, lab, use, scatter).values()))


def phase_shares(res: dict[str, float]) -> dict[str, float]:
    """Share (1) of the misfit carried by each phase; zeros when the misfit is zero.

    Parameters
    ----------
    res : dict of str to float
        ``residuals`` (1).

    Returns
    -------
    dict of str to float
        Phase (``PHASES``) to share (1), summing to 1.
    """
    total = sum(r * r for r in res.values())
    shares = dict.fromkeys(PHASES, 0.0)
    for name, r in res.items():
        shares[BY_NAME[name].phase] += r * r / total if total > 0 else 0.0
    return shares


def resample(curve: Curve, factor: float) -> Curve:
    """The same polyline sampled ``factor`` times as densely (factor > 1) or more sparsely, keeping the ends.

    Parameters
    ----------
    curve : Curve
        The curve.
    factor : float
        Samples per original sample (1); at least 3 samples are kept.

    Returns
    -------
    Curve
        The resampled copy, linearly interpolated by sample index.
    """
    n = len(curve.strain)
    t_old = np.arange(n)
    t_new = np.linspace(0, n - 1, max(3, round((n - 1) * factor) + 1))
    return replace(curve, strain=np.interp(t_new, t_old, curve.strain), stress_Pa=np.interp(t_new, t_old, curve.stress_Pa))


def record_curve(record, channel: str = "crosshead") -> Curve:
    """The curve of a lab record (``compare.lab.records.LabRecord``) from the start of its loading.

    ``channel``: ``crosshead`` (displacement / specimen height) or
    ``extensometers`` (their mean / gauge length). A strength test's softening
    branch counts as recorded only if at least ``MIN_POST_PEAK_SAMPLES``
    samples lie between the peak and the drop to ``POST_PEAK_LEVEL``.

    Parameters
    ----------
    record : LabRecord
        The record (SI, compression positive).
    channel : str
        ``crosshead`` or ``extensometers``.

    Returns
    -------
    Curve
        Strain (1) and stress (Pa); ``meta`` holds ``channel``, ``height_m`` (m) and ``area_m2`` (m^2).

    Raises
    ------
    ValueError
        No geometry, no extensometers or gauge length for ``extensometers``, or an unknown ``channel``.
    """
    F, A, h = record.force_N, record.area_m2, record.height_m
    if not (A and h):
        raise ValueError(f"{record.source}: no area or height: the record's geometry is needed for its curve")
    start = loading_start(F)
    if channel == "crosshead":
        d, length = record.displacement_m, h
    elif channel == "extensometers":
        if record.extensometers_m is None or not record.gauge_length_m:
            raise ValueError(f"{record.source}: no extensometers or no gauge length")
        d, length = record.extensometers_m.mean(axis=0), record.gauge_length_m
    else:
        raise ValueError(f"channel = {channel!r} is not one of crosshead, extensometers")
    d, F = d[start:], F[start:]
    is_failed = record.kind != "emod" and failed(F)
    k = int(np.argmax(F))
    drop = np.flatnonzero(F[k:] <= POST_PEAK_LEVEL * F[k])
    post = bool(is_failed and len(drop) and drop[0] > MIN_POST_PEAK_SAMPLES)
    if is_failed:  # a strength test's curve ends where its load has fallen to nothing
        gone = np.flatnonzero(F[k:] <= 0.05 * F[k])
        end = k + int(gone[0]) + 1 if len(gone) else len(F)
        d, F = d[:end], F[:end]
    return Curve((d - d[0]) / length, F / A, failed=is_failed, post_peak=post, label=record.source.name,
                 meta={"channel": channel, "height_m": h, "area_m2": A})
