"""What a testing machine and a concrete or mortar specimen can produce: samples no machine records (beyond the
file's own peak detector, or an isolated jump far beyond the curve's range) and results outside the plausible
ranges of concrete and mortar (a unit label that disagrees with the values). The ranges and their reasons:
docs/lab.md."""

from __future__ import annotations

import numpy as np

from compare.lab.records import LabRecord

MODULUS_PA = (1e9, 100e9)
"""Plausible modulus of concrete and mortar (Pa), from the crosshead as from extensometers: EN 1992-1-1 Table 3.1
gives Ecm 27-44 GPa (C12/15-C90/105), lightweight concrete and mortars reach down to about 5 GPa, ultra-high
performance concrete up to about 60 GPa; a crosshead modulus includes the machine's compliance and the seating
(about half the extensometer modulus on the BAM records) and can be lower still."""
STRENGTH_PA = (0.5e6, 250e6)
"""Plausible compressive strength (Pa): masonry mortars from about 1 MPa (EN 998-2, M1), young or lean concrete
lower; EN 206 classes up to C100/115, ultra-high performance concrete up to about 200 MPa."""
STRAIN_AT_PEAK = (0.5e-3, 50e-3)
"""Plausible crosshead strain at the peak load of a strength test (1): the material's own 1.8-2.8 permil
(EN 1992-1-1 Table 3.1, up to about 5 permil for mortars and lightweight concrete) plus the machine's compliance
and the seating (6-8 permil on the BAM cubes, 1.8-4 permil on its cylinders); an aborted test ends lower."""
DETECTOR_MARGIN = 0.01
"""A sampled load above the file's peak detector by more than this fraction is not a load the machine saw."""
SPIKE = 10.0
"""An isolated sample that differs from its neighbours by more than this many times the channel's 5-95 % range."""
MODULI = ("E_tan50_crosshead_Pa", "E_tan50_extensometer_Pa", "E_secant_en12390_13_extensometer_Pa",
          "E_secant_en12390_13_crosshead_Pa", "E_lab_xml_Pa")
"""The moduli of a result that are checked against ``MODULUS_PA``."""


def _where(record: LabRecord, i: int) -> str:
    """Sample ``i`` by its file line where known."""
    return f"line {record.sample_lines[i]}" if record.sample_lines is not None else f"sample {i + 1}"


def spikes(x: np.ndarray, ends: bool) -> np.ndarray:
    """Indices of isolated samples: more than ``SPIKE`` x the 5-95 % range from both neighbours (and, with
    ``ends``, the first and last sample from their one neighbour).

    Parameters
    ----------
    x : ndarray
        One channel (any unit).
    ends : bool
        Also test the first and the last sample.

    Returns
    -------
    ndarray of int
        The sample indices, in order.
    """
    if len(x) < 3:
        return np.array([], dtype=int)
    limit = SPIKE * (np.percentile(x, 95) - np.percentile(x, 5))
    step = np.abs(np.diff(x))
    inner = np.flatnonzero(np.minimum(step[:-1], step[1:]) > limit) + 1
    if not ends:
        return inner
    return np.concatenate([[0] if step[0] > limit else [], inner, [len(x) - 1] if step[-1] > limit else []]).astype(int)


def outliers(record: LabRecord) -> list[str]:
    """Remarks on the samples no testing machine produces: loads beyond the file's peak detector; isolated loads
    and crosshead positions far beyond the curve's range (``SPIKE``; the crosshead's first and last samples are
    not tested, as it may be zeroed during a record).

    Parameters
    ----------
    record : LabRecord
        The record (SI).

    Returns
    -------
    list of str
        One ``outlier: ...`` remark per kind of outlier, naming the first sample's line; empty when there is none.
    """
    F, remarks = record.force_N, []
    detector = record.peak_force_detector_N
    if detector:
        above = np.flatnonzero(F > (1 + DETECTOR_MARGIN) * detector)
        if len(above):
            remarks.append(f"outlier: load {F[above[0]] / 1e3:.4g} kN at {_where(record, above[0])} beyond the "
                           f"file's peak detector {detector / 1e3:.4g} kN ({len(above)} sample(s))")
    for name, x, unit, scale, ends in (("load", F, "kN", 1e3, True), ("crosshead", record.displacement_m, "mm",
                                                                     1e-3, False)):
        hits = spikes(x, ends)
        if len(hits):
            remarks.append(f"outlier: {name} {x[hits[0]] / scale:.4g} {unit} at {_where(record, hits[0])} jumps from "
                           f"its neighbours by more than {SPIKE:g} x the curve's 5-95 % range ({len(hits)} sample(s))")
    return remarks


def implausible(values: dict[str, float | None], strain_at_peak: float | None) -> list[str]:
    """Remarks on the results outside the ranges of concrete and mortar (``MODULUS_PA``, ``STRENGTH_PA``,
    ``STRAIN_AT_PEAK``).

    Parameters
    ----------
    values : dict
        Measure name (``MODULI``, ``strength_Pa``) to its value (Pa) or None.
    strain_at_peak : float or None
        Crosshead strain at the peak load of a strength test (1).

    Returns
    -------
    list of str
        One ``implausible: ...`` remark per value out of range; empty when all are plausible.
    """
    checks = [(m, values.get(m), MODULUS_PA, 1e-9, "GPa") for m in MODULI]
    checks += [("strength_Pa", values.get("strength_Pa"), STRENGTH_PA, 1e-6, "MPa"),
               ("crosshead strain at peak", strain_at_peak, STRAIN_AT_PEAK, 1e3, "permil")]
    return [f"implausible: {name} {v * scale:.4g} {unit} outside {lo * scale:g}-{hi * scale:g} {unit}, the range of "
            "concrete and mortar (a unit label that disagrees with the values?)"
            for name, v, (lo, hi), scale, unit in checks if v is not None and not lo <= v <= hi]
