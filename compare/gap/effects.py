"""Candidate effects of the sim-to-real gap: physical models with named, bounded parameters and a signature.

Each effect (``EFFECTS``: seating, compliance, friction, dimension, heterogeneity, loading_rate) says which
features it can move, on which models it acts and what data tell it apart from the others; seating and
compliance transform a curve in closed form, the others re-simulate the FEM (``compare.gap.fem_responses``) or
the DEM (``compare.gap.dem_tables``). The models and their references: docs/diagnosis.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from compare.gap.features import Curve
from compare.gap.fem_responses import MODES, FemSpec

SOFT_LOG_SPAN = 1e4
"""Decades resolved above a lower bound of 0 by a ``log`` parameter (see ``Param.to_unit``)."""


@dataclass(frozen=True)
class Param:
    """A named, bounded parameter of an effect (SI unit); ``choices`` makes it discrete."""

    name: str
    unit: str
    lower: float
    upper: float
    description: str
    log: bool = False
    choices: tuple[float, ...] | None = None
    labels: tuple[str, ...] | None = None

    def check(self, value) -> float:
        """``value`` as a float, or ValueError naming the parameter, the value, the range and the unit.

        Parameters
        ----------
        value : float
            The value (in ``unit``).

        Returns
        -------
        float
            ``value``.

        Raises
        ------
        ValueError
            ``value`` is outside [``lower``, ``upper``] or not one of ``choices``.
        """
        if self.choices is not None:
            if value not in self.choices:
                allowed = ", ".join(f"{c:g} ({lab})" for c, lab in zip(self.choices, self.labels or self.choices))
                raise ValueError(f"{self.name} = {value!r} is not one of {allowed} [unit: {self.unit}]")
            return float(value)
        if not (isinstance(value, (int, float)) and self.lower <= value <= self.upper):
            raise ValueError(f"{self.name} = {value!r} is outside [{self.lower:g}, {self.upper:g}] [unit: {self.unit}]")
        return float(value)

    def to_unit(self, value: float) -> float:
        """The value mapped to [0, 1]: linearly, logarithmically (``log``), or for ``log`` with a lower bound of
        0 on the curve v = lower + (upper - lower) (e^(u L) - 1) / (e^L - 1), L = ln(SOFT_LOG_SPAN), which
        resolves four decades above 0.

        Parameters
        ----------
        value : float
            The value (in ``unit``).

        Returns
        -------
        float
            The unit coordinate (1).
        """
        if self.log and self.lower > 0:
            return math.log(value / self.lower) / math.log(self.upper / self.lower)
        if self.log:
            L = math.log(SOFT_LOG_SPAN)
            return math.log1p((value - self.lower) / (self.upper - self.lower) * math.expm1(L)) / L
        return (value - self.lower) / (self.upper - self.lower)

    def from_unit(self, u: float) -> float:
        """The inverse of ``to_unit``; ``u`` is clipped to [0, 1].

        Parameters
        ----------
        u : float
            The unit coordinate (1).

        Returns
        -------
        float
            The value (in ``unit``).
        """
        u = min(max(float(u), 0.0), 1.0)
        if self.log and self.lower > 0:
            return self.lower * (self.upper / self.lower) ** u
        if self.log:
            L = math.log(SOFT_LOG_SPAN)
            return self.lower + (self.upper - self.lower) * math.expm1(u * L) / math.expm1(L)
        return self.lower + u * (self.upper - self.lower)

    def label(self, value: float) -> str:
        """The value as text: its choice's label, or 4 significant digits with the unit.

        Parameters
        ----------
        value : float
            The value (in ``unit``).

        Returns
        -------
        str
            The text.
        """
        if self.choices is not None and self.labels:
            return self.labels[self.choices.index(value)]
        return f"{value:.4g}" if self.unit == "1" else f"{value:.4g} {self.unit}"


@dataclass(frozen=True)
class Effect:
    """A candidate effect: parameters, the features it can move, the models it applies to."""

    name: str
    title: str
    params: tuple[Param, ...]
    signature: frozenset
    bases: frozenset
    primary: str
    separating: str
    physics: str
    resim: bool = False

    def param(self, name: str) -> Param:
        """The parameter called ``name``.

        Parameters
        ----------
        name : str
            ``Param.name``.

        Returns
        -------
        Param
            The parameter.

        Raises
        ------
        StopIteration
            The effect has no such parameter.
        """
        return next(p for p in self.params if p.name == name)

    @property
    def invertible(self) -> bool:
        """Whether the effect can be removed from a measured curve in closed form (``remove``)."""
        return type(self).remove is not Effect.remove

    def remove(self, curve: Curve, values: dict) -> Curve:
        """The measured ``curve`` with the effect at ``values`` taken out (the inverse of ``transform``, up to
        the crosshead's monotone post-peak); only closed-form effects have one.

        Parameters
        ----------
        curve : Curve
            The measured curve (strain 1, stress Pa; ``meta``: ``height_m``, ``area_m2``).
        values : dict
            Parameter name to value (in the parameter's unit).

        Returns
        -------
        Curve
            The corrected curve.

        Raises
        ------
        NotImplementedError
            The effect is re-simulated.
        """
        raise NotImplementedError(f"effect {self.name} has no closed-form inverse: it is re-simulated")

    def checked(self, values: dict) -> dict:
        """``values`` checked against the parameters (all of them needed, no others).

        Parameters
        ----------
        values : dict
            Parameter name to value (in the parameter's unit).

        Returns
        -------
        dict of str to float
            The checked values.

        Raises
        ------
        ValueError
            A parameter missing or unknown, or a value out of range (``Param.check``).
        """
        names = {p.name for p in self.params}
        if set(values) != names:
            raise ValueError(f"effect {self.name} takes {sorted(names)}, got {sorted(values)}")
        return {p.name: p.check(values[p.name]) for p in self.params}


class Seating(Effect):
    """Platen seating: a soft layer of closure g that closes with the largest stress so far, counted from the
    record's first reading (``load_since_start``)."""

    @staticmethod
    def load_since_start(stress_Pa: np.ndarray) -> np.ndarray:
        """The largest stress so far above the first reading (Pa, at least 0): the load that closes the layer.

        Counted from the first reading, where a record's strain is zeroed, because the law is memoryless: a
        layer loaded from sigma_0 closes as g exp(-sigma_0 / sigma_s) (1 - exp(-(sigma - sigma_0) / sigma_s)),
        the same law with the gap left at the first reading. Counted from zero stress, the noise of a record's
        first readings (0.2 % of the peak against a sigma_s of 0.5-3 %) closed up to a third of the gap before
        the strain's zero in the model and not in the record, and a fit made sigma_s larger to undo it (the
        series seating twins: sigma_s fitted at a median 3.5 x its truth; docs/diagnosis.md).

        Parameters
        ----------
        stress_Pa : ndarray
            The curve's stress in time order (Pa).

        Returns
        -------
        ndarray
            max(running maximum - first reading, 0) (Pa).
        """
        s = np.asarray(stress_Pa, float)
        return np.maximum(np.maximum.accumulate(s) - s[0], 0.0)

    def closure_m(self, values: dict, stress_max_Pa: np.ndarray) -> np.ndarray:
        """Closure (m) of the layer under the load ``stress_max_Pa`` (``load_since_start``):
        g (1 - exp(-sigma_max / sigma_s)).

        Parameters
        ----------
        values : dict
            ``seating_gap_m`` (m) and ``seating_stress_Pa`` (Pa).
        stress_max_Pa : ndarray
            The load that closes the layer (Pa, ``load_since_start``).

        Returns
        -------
        ndarray
            The closure (m).
        """
        return values["seating_gap_m"] * -np.expm1(-np.asarray(stress_max_Pa) / values["seating_stress_Pa"])

    def transform(self, curve: Curve, values: dict) -> Curve:
        """The ``curve`` with the seating closure added to its strain (closure / height).

        Parameters
        ----------
        curve : Curve
            The model's curve (strain 1, stress Pa; ``meta['height_m']`` in m).
        values : dict
            ``seating_gap_m`` (m) and ``seating_stress_Pa`` (Pa).

        Returns
        -------
        Curve
            The curve as the crosshead would record it.
        """
        h = curve.meta["height_m"]
        strain = curve.strain + self.closure_m(values, self.load_since_start(curve.stress_Pa)) / h
        return curve.with_strain(_crosshead_monotone(curve, strain))

    def remove(self, curve: Curve, values: dict) -> Curve:
        """The measured ``curve`` with the seating closure taken out of its strain.

        Parameters
        ----------
        curve : Curve
            The measured curve (strain 1, stress Pa; ``meta['height_m']`` in m).
        values : dict
            ``seating_gap_m`` (m) and ``seating_stress_Pa`` (Pa).

        Returns
        -------
        Curve
            The corrected curve.
        """
        h = curve.meta["height_m"]
        return curve.with_strain(curve.strain - self.closure_m(values, self.load_since_start(curve.stress_Pa)) / h)


class Compliance(Effect):
    """Testing-machine compliance: a linear spring C (m/N) in series with the specimen."""

    def transform(self, curve: Curve, values: dict) -> Curve:
        """The ``curve`` with the machine's shortening C F added to its strain (C F / height).

        Parameters
        ----------
        curve : Curve
            The model's curve (strain 1, stress Pa; ``meta``: ``height_m`` in m, ``area_m2`` in m^2).
        values : dict
            ``machine_compliance_m_N`` (m/N).

        Returns
        -------
        Curve
            The curve as the crosshead would record it.
        """
        h, area = curve.meta["height_m"], curve.meta["area_m2"]
        strain = curve.strain + values["machine_compliance_m_N"] * curve.stress_Pa * area / h
        return curve.with_strain(_crosshead_monotone(curve, strain))

    def remove(self, curve: Curve, values: dict) -> Curve:
        """The measured ``curve`` with the machine's shortening C F taken out of its strain.

        Parameters
        ----------
        curve : Curve
            The measured curve (strain 1, stress Pa; ``meta``: ``height_m`` in m, ``area_m2`` in m^2).
        values : dict
            ``machine_compliance_m_N`` (m/N).

        Returns
        -------
        Curve
            The corrected curve.
        """
        h, area = curve.meta["height_m"], curve.meta["area_m2"]
        return curve.with_strain(curve.strain - values["machine_compliance_m_N"] * curve.stress_Pa * area / h)


def _crosshead_monotone(curve: Curve, strain: np.ndarray) -> np.ndarray:
    """A test to failure under crosshead control cannot shorten less after its peak: a snap-back of the specimen
    with the added displacement is recorded as a drop at constant crosshead."""
    if not curve.failed:
        return strain
    k = curve.peak_index
    out = strain.copy()
    out[k:] = np.maximum.accumulate(strain[k:])
    return out


class Friction(Effect):
    """Platen friction (end restraint): Coulomb mu on both platens, re-simulated."""

    def fem_spec(self, spec: FemSpec, values: dict) -> FemSpec:
        """The FEM specimen ``spec`` with Coulomb platens at ``platen_mu`` (frictionless at 0).

        Parameters
        ----------
        spec : FemSpec
            A 3-D specimen.
        values : dict
            ``platen_mu`` (1).

        Returns
        -------
        FemSpec
            The re-simulated specimen.

        Raises
        ------
        ValueError
            ``spec`` is the 2-D square.
        """
        mu = values["platen_mu"]
        if spec.kind == "square":
            raise ValueError("the 2-D plane model has no Coulomb platens: friction applies to 3-D FEM specimens")
        return replace(spec, condition="coulomb" if mu > 0 else "both-frictionless", mu=mu)

    def dem_overrides(self, value: float) -> dict:
        """The ``DemConfig`` fields of frictional platens with friction coefficient ``value``.

        Parameters
        ----------
        value : float
            ``platen_mu`` (1).

        Returns
        -------
        dict
            ``platen`` and ``platen_friction``.
        """
        return {"platen": "frictional", "platen_friction": value}


class Dimension(Effect):
    """2-D plane stress against plane strain and the 3-D specimen (FEM of the same square / cube and platens)."""

    def fem_spec(self, spec: FemSpec, values: dict) -> FemSpec:
        """The FEM specimen ``spec`` as the model ``dimension`` picks: plane stress, plane strain (the square) or 3-D.

        Parameters
        ----------
        spec : FemSpec
            A prism or square specimen.
        values : dict
            ``dimension``: the index into ``MODES`` (0, 1 or 2).

        Returns
        -------
        FemSpec
            The re-simulated specimen.

        Raises
        ------
        ValueError
            ``spec`` is a cylinder.
        """
        mode = MODES[int(values["dimension"])]
        if spec.kind == "cylinder":
            raise ValueError("dimension applies to the square / cube: a cylinder has no 2-D model here")
        if mode == "3d":
            return replace(spec, kind="prism", mode="3d")
        return replace(spec, kind="square", mode=mode)


class Heterogeneity(Effect):
    """Material heterogeneity: Weibull scatter of the DEM's bond strengths, re-simulated."""

    def dem_overrides(self, value: float) -> dict:
        """The ``DemConfig`` field of a bond-strength scatter ``value``.

        Parameters
        ----------
        value : float
            ``bond_strength_cov`` (1).

        Returns
        -------
        dict
            ``bond_strength_cov``.
        """
        return {"bond_strength_cov": value}


class LoadingRate(Effect):
    """Loading rate: the DEM's platen speed (inertial rate dependence), re-simulated."""

    def dem_overrides(self, value: float) -> dict:
        """The ``DemConfig`` field of a platen speed ``value``.

        Parameters
        ----------
        value : float
            ``platen_speed_m_s`` (m/s).

        Returns
        -------
        dict
            ``platen_speed_m_s``.
        """
        return {"platen_speed_m_s": value}


STRAIN = frozenset({"E_tan50_Pa", "E_sec50_Pa", "E_cycle_Pa", "strain_at_peak", "energy_to_peak_J_m3",
                    "post_peak_slope_Pa", "residual_strength_Pa"})
STRENGTH = frozenset({"peak_stress_Pa", "energy_to_peak_J_m3", "residual_strength_Pa", "post_peak_slope_Pa"})
PATTERN = frozenset({"damage_cones", "damage_skins", "damage_core"})
SEATING = Seating(
    "seating", "platen seating (closing gap / soft layer)",
    (Param("seating_gap_m", "m", 0.0, 2e-3, "closure of the layer at full load", log=True),
     Param("seating_stress_Pa", "Pa", 1e4, 3e7, "stress at which 63 % of the layer has closed", log=True)),
    frozenset({"toe_strain", "E_sec50_Pa", "E_tan50_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "residual_strength_Pa"}),
    frozenset({"fem", "dem", "curve", "measured"}), "seating_gap_m",
    "the toe: a record that starts from zero load (not preloaded), or an extensometer beside the crosshead",
    "delta = g (1 - exp(-sigma_max / sigma_s)) added to the shortening, sigma_max the largest stress so far "
    "(irreversible closure; ISRM's toe for sigma_s -> 0)",
)
COMPLIANCE = Compliance(
    "compliance", "testing-machine compliance (spring in series)",
    (Param("machine_compliance_m_N", "m/N", 0.0, 1e-7, "machine compliance C between crosshead and specimen",
           log=True),),
    STRAIN, frozenset({"fem", "dem", "curve", "measured"}), "machine_compliance_m_N",
    "an extensometer (or strain gauges) on at least one specimen tested on the same machine (use it for --train), "
    "specimens of another height / area on the same machine (1/k = h/(E A) + C is linear in h/A), or a "
    "compliance calibration of the machine with a steel dummy",
    "delta = C F added to the shortening: 1/k_crosshead = h/(E A) + C (springs in series)",
)
FRICTION = Friction(
    "friction", "platen friction / end restraint (Coulomb mu)",
    (Param("platen_mu", "1", 0.0, 1.0, "Coulomb friction coefficient of both platens (FEM cube, nu = 0.2: at mu = 0.3 the apparent modulus and capacity are within 0.2 % of fixed platens, at 0.5 every response equals fixed)"),),
    frozenset({"E_tan50_Pa", "E_sec50_Pa", "E_cycle_Pa", "peak_stress_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "post_peak_slope_Pa", "residual_strength_Pa"}) | PATTERN,
    frozenset({"fem", "dem"}), "platen_mu",
    "specimens of another slenderness (cube and cylinder of one mix), or tests with lubricated / brush platens",
    "Coulomb stick/slip on both platens, re-simulated (FEM: fem.platens coulomb; DEM: frictional platens)",
    resim=True,
)
DIMENSION = Dimension(
    "dimension", "2-D plane stress vs plane strain vs 3-D (FEM)",
    (Param("dimension", "-", 0.0, 2.0, "the model the specimen behaves as", choices=(0.0, 1.0, 2.0),
           labels=MODES),),
    frozenset({"E_tan50_Pa", "E_sec50_Pa", "E_cycle_Pa", "peak_stress_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "post_peak_slope_Pa", "residual_strength_Pa"}),
    frozenset({"fem", "dem"}), "dimension",
    "the lateral strain or a specimen of another depth",
    "the FEM of the same square (plane stress, plane strain) or cube (3-D) and platens; the DEM is taken as plane "
    "stress and scaled by the FEM's ratios",
    resim=True,
)
HETEROGENEITY = Heterogeneity(
    "heterogeneity", "material heterogeneity (Weibull scatter of bond strength)",
    (Param("bond_strength_cov", "1", 0.0, 0.6, "coefficient of variation of the bond strengths (Weibull)"),),
    frozenset({"E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "post_peak_slope_Pa", "residual_strength_Pa", "toe_strain"}) | PATTERN,
    frozenset({"dem"}), "bond_strength_cov",
    "the scatter of strength between specimens, cracking (acoustic emission) before the peak",
    "per-disk Weibull bond-strength multipliers, a bond the weaker of its two (dem.genesis.bond_multipliers), "
    "re-simulated",
    resim=True,
)
LOADING_RATE = LoadingRate(
    "loading_rate", "loading rate (DEM platen speed)",
    (Param("platen_speed_m_s", "m/s", 0.025, 0.4, "speed of each platen", log=True),),
    frozenset({"E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak", "energy_to_peak_J_m3",
               "post_peak_slope_Pa", "residual_strength_Pa", "toe_strain"}) | PATTERN,
    frozenset({"dem"}), "platen_speed_m_s",
    "tests at two loading rates",
    "DEM platen speed, re-simulated (inertial rate dependence of the bonded packing)",
    resim=True,
)
EFFECTS = {e.name: e for e in (SEATING, COMPLIANCE, FRICTION, DIMENSION, HETEROGENEITY, LOADING_RATE)}


def applicable(base_kind: str, spec: FemSpec | None = None) -> list[Effect]:
    """The effects that act on a model of ``base_kind`` (and, for the FEM, its specimen).

    Parameters
    ----------
    base_kind : str
        ``fem``, ``dem``, ``curve`` or ``measured``.
    spec : FemSpec or None
        The FEM specimen: friction is left out for the square, dimension for a cylinder.

    Returns
    -------
    list of Effect
        In the order of ``EFFECTS``.
    """
    out = []
    for e in EFFECTS.values():
        if base_kind not in e.bases:
            continue
        if spec is not None and e is FRICTION and spec.kind == "square":
            continue
        if spec is not None and e is DIMENSION and spec.kind == "cylinder":
            continue
        out.append(e)
    return out
