"""Drucker-Prager elastic-perfectly plastic concrete: material, parameters, return mapping and consistent tangent.

The cone through Mohr-Coulomb's compressive meridian, non-associated flow, return to the cone or its apex and the
consistent tangent of de Souza Neto, Peric & Owen (2008, *Computational Methods for Plasticity*, section 6.4.4 and
Box 8.9); a Rankine tension cut-off is :mod:`fem.tension_cutoff`'s. The formulas are in docs/plasticity.md.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .elasticity import deviator, elastic_moduli
from .params import STICK_PENALTY_PLASTIC, nest_flat_settings, param, settings_table

SQRT2 = math.sqrt(2.0)
APEX_STIFFNESS = 1e-6
"""Fraction of the elastic tangent kept at an apex return (1)."""


class PlasticityInputError(ValueError):
    """A Drucker-Prager parameter out of its range (the message names it, its range and unit)."""


class DruckerPrager(BaseModel):
    """Drucker-Prager concrete matched to Mohr-Coulomb in compression (SI units)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    compressive_strength_Pa: float = Field(gt=0, description="uniaxial compressive strength f_c (Pa)")
    friction_angle_deg: float = Field(gt=0, lt=60, description="friction angle phi (deg), 0 < phi < 60")
    dilation_angle_deg: float = Field(ge=0, lt=60, description="dilation angle psi (deg), 0 <= psi <= phi")
    tensile_strength_Pa: float | None = Field(default=None, gt=0, description="Rankine tension cut-off f_t (Pa); "
                                              "None: none (the cone's own uniaxial tensile strength)")

    @model_validator(mode="after")
    def _check(self) -> DruckerPrager:
        if self.dilation_angle_deg > self.friction_angle_deg:
            raise PlasticityInputError(
                f"dilation_angle_deg = {self.dilation_angle_deg:g} is not allowed: it must lie between 0 and the "
                f"friction angle {self.friction_angle_deg:g} [unit: deg]")
        if self.tensile_strength_Pa is not None and not self.tensile_strength_Pa < self.tensile_strength_limit_Pa:
            raise PlasticityInputError(
                f"tensile_strength_Pa = {self.tensile_strength_Pa:g} is not allowed: a tension cut-off must lie "
                f"between 0 and {self.tensile_strength_limit_Pa:.6g}, the lower of the cone's own uniaxial tensile "
                f"strength ({self.cone_tensile_strength_Pa:.6g}) and its apex mean stress xi c / eta "
                f"({self.xi_c / self.eta:.6g}) [unit: Pa]")
        return self

    @staticmethod
    def _cone(angle_deg: float) -> tuple[float, float]:
        """(eta, xi) (1) of the cone through Mohr-Coulomb's compressive meridian at ``angle_deg`` (deg)."""
        s, c = math.sin(math.radians(angle_deg)), math.cos(math.radians(angle_deg))
        d = math.sqrt(3.0) * (3.0 - s)
        return 6.0 * s / d, 6.0 * c / d

    @property
    def eta(self) -> float:
        """Pressure coefficient of the yield function (1)."""
        return self._cone(self.friction_angle_deg)[0]

    @property
    def eta_bar(self) -> float:
        """Pressure coefficient of the flow potential (1), from the dilation angle."""
        return self._cone(self.dilation_angle_deg)[0]

    @property
    def cohesion_Pa(self) -> float:
        """Mohr-Coulomb cohesion c (Pa) of f_c: f_c (1 - sin phi) / (2 cos phi)."""
        phi = math.radians(self.friction_angle_deg)
        return self.compressive_strength_Pa * (1.0 - math.sin(phi)) / (2.0 * math.cos(phi))

    @property
    def xi_c(self) -> float:
        """xi c (Pa): sqrt(J2) at yield under zero mean stress."""
        return self._cone(self.friction_angle_deg)[1] * self.cohesion_Pa

    @property
    def cone_tensile_strength_Pa(self) -> float:
        """Uniaxial tensile strength of the cone alone (Pa): xi c / (1 / sqrt(3) + eta / 3)."""
        return self.xi_c / (1.0 / math.sqrt(3.0) + self.eta / 3.0)

    @property
    def tensile_strength_limit_Pa(self) -> float:
        """Largest tension cut-off (Pa, exclusive): the cone's uniaxial tensile strength, or its apex mean stress
        xi c / eta where that is lower (phi above 36.87 deg), beyond which f_t I would lie outside the cone."""
        return min(self.cone_tensile_strength_Pa, self.xi_c / self.eta)

    def yield_function(self, stress: np.ndarray) -> np.ndarray:
        """Phi = sqrt(J2) + eta p - xi c: negative inside the elastic domain.

        Parameters
        ----------
        stress : ndarray (..., 3, 3)
            Stress (Pa).

        Returns
        -------
        ndarray (...)
            Phi (Pa).
        """
        p = np.trace(stress, axis1=-2, axis2=-1) / 3.0
        s = deviator(stress)
        return np.sqrt(0.5 * np.einsum("...ij,...ij->...", s, s)) + self.eta * p - self.xi_c


class PlasticSolverSettings(BaseModel):
    """How a limit-load run is solved (:mod:`fem.plastic_solve`): B-bar strains, load steps to the plateau,
    Newton's iteration and its cut-backs, the Coulomb platens' stick spring."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    bbar: bool = param(True, "-", "B-bar strains (Hughes 1980): no volumetric locking of the trilinear element")
    max_strain: float = param(0.5, "1", "stop at this nominal strain (platen travel / height) without a plateau "
                               "(with a platen face held, the 5 cm cube meets it at 20-35 % strain)", gt=0, le=1.0)
    plateau_fraction: float = param(0.001, "1", "the limit is reached when a step's secant stiffness falls "
                                     "below this fraction of the elastic one", gt=0, lt=0.5)
    first_increment: float = param(0.2, "1", "first platen increment past first yield, in units of the "
                                    "travel to first yield", gt=0, le=10)
    growth: float = param(1.5, "1", "each increment this times the last while Newton converges in at most 6 "
                           "iterations", ge=1, le=10)
    tol: float = param(1e-6, "1", "Newton converged when |out-of-balance force| <= tol |reactions|",
                        gt=0, lt=0.01)
    max_iter: int = param(30, "1", "Newton iterations per step before a cutback", ge=2, le=1000, strict=True)
    max_cutbacks: int = param(6, "1", "halvings of a step that does not converge before the run stops",
                               ge=0, le=30, strict=True)
    friction_penalty: float = param(STICK_PENALTY_PLASTIC, "1", "Coulomb platens: tangential stick stiffness per "
                                    "contact point, in units of the mean stiffness-matrix diagonal there", gt=0, le=1e8)


class PlasticConfig(BaseModel):
    """Parameters of a limit-load run (SI): the Drucker-Prager material, and the solver's settings in ``solver``."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    compressive_strength_Pa: float = param(33e6, "Pa", "f_c: uniaxial compressive strength (the paper's lab "
                                            "cube strength, 33 MPa)", gt=0, le=1e10)
    friction_angle_deg: float = param(30.0, "deg", "phi of the Drucker-Prager cone through Mohr-Coulomb's "
                                       "compressive meridian", gt=0, lt=60)
    dilation_angle_deg: float = param(0.0, "deg", "psi of the plastic potential: 0 (no plastic volume change) "
                                       "up to phi (associated flow)", ge=0, lt=60)
    tensile_strength_Pa: float | None = param(None, "Pa", "Rankine tension cut-off f_t (fem.tension_cutoff), below "
                                               "the cone's own uniaxial tensile strength and its apex mean stress; "
                                               "None: none", gt=0, le=1e10)
    solver: PlasticSolverSettings = settings_table("element strains, load stepping, Newton iteration and Coulomb "
                                                   "platens of the plastic solver", PlasticSolverSettings)

    @model_validator(mode="before")
    @classmethod
    def _flat_solver_settings(cls, data):
        """Solver settings at the top level (the flat layout of earlier config.toml files) go into ``solver``."""
        return nest_flat_settings(data, "solver", PlasticSolverSettings.model_fields)

    @model_validator(mode="after")
    def _check(self) -> PlasticConfig:
        if self.dilation_angle_deg > self.friction_angle_deg:
            raise ValueError(f"dilation_angle_deg = {self.dilation_angle_deg:g} must lie between 0 and "
                             f"friction_angle_deg = {self.friction_angle_deg:g} [unit: deg]")
        self.material()  # the cut-off below the cone's own tensile strength
        return self

    def material(self) -> DruckerPrager:
        """The Drucker-Prager material of these parameters.

        Returns
        -------
        DruckerPrager
            The material.
        """
        return DruckerPrager(compressive_strength_Pa=self.compressive_strength_Pa,
                             friction_angle_deg=self.friction_angle_deg, dilation_angle_deg=self.dilation_angle_deg,
                             tensile_strength_Pa=self.tensile_strength_Pa)


def return_map(strain: np.ndarray, plastic_strain: np.ndarray, material: DruckerPrager, E_Pa: float,
               nu: float) -> dict[str, np.ndarray]:
    """Stress of total strains from the converged plastic strains, by the return mapping.

    A material with a tension cut-off is mapped by :func:`fem.tension_cutoff.cutoff_return_map` (modes 3 and 4 too;
    its tangent comes from that function with ``tangent=True``).

    Parameters
    ----------
    strain : ndarray (..., 3, 3)
        Total strain (1).
    plastic_strain : ndarray (..., 3, 3)
        Converged plastic strain (1).
    material : DruckerPrager
        The material.
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).

    Returns
    -------
    dict
        ``stress`` (Pa), ``plastic_strain`` (1), ``mode`` (0 elastic, 1 cone, 2 apex) and what the tangent needs:
        ``n`` (the unit deviatoric trial direction), ``dgamma`` (the plastic multiplier, 1) and ``s_norm`` (Pa).
    """
    if material.tensile_strength_Pa is not None:
        from .tension_cutoff import cutoff_return_map

        return cutoff_return_map(strain, plastic_strain, material, E_Pa, nu)
    G, K = elastic_moduli(E_Pa, nu)
    eta, eta_bar, xi_c = material.eta, material.eta_bar, material.xi_c
    elastic = strain - plastic_strain
    volumetric = np.trace(elastic, axis1=-2, axis2=-1)
    s_trial = 2.0 * G * deviator(elastic)
    p_trial = K * volumetric
    s_norm = np.sqrt(np.einsum("...ij,...ij->...", s_trial, s_trial))
    j2_root = s_norm / SQRT2
    phi_trial = j2_root + eta * p_trial - xi_c
    dgamma = np.where(phi_trial > 0.0, phi_trial / (G + K * eta * eta_bar), 0.0)
    apex = (phi_trial > 0.0) & (G * dgamma >= j2_root)
    cone = (phi_trial > 0.0) & ~apex
    n = s_trial / np.maximum(s_norm, 1e-300)[..., None, None]
    scale = np.where(cone, 1.0 - G * dgamma / np.maximum(j2_root, 1e-300), np.where(apex, 0.0, 1.0))
    p = np.where(cone, p_trial - K * eta_bar * dgamma, np.where(apex, xi_c / eta, p_trial))
    stress = scale[..., None, None] * s_trial + p[..., None, None] * np.eye(3)
    new_elastic = deviator(stress) / (2.0 * G) + (p / (3.0 * K))[..., None, None] * np.eye(3)
    mode = np.where(cone, 1, np.where(apex, 2, 0)).astype(np.int8)
    return {"stress": stress, "plastic_strain": strain - new_elastic, "mode": mode, "n": n,
            "dgamma": np.where(cone, dgamma, 0.0), "s_norm": s_norm}


def tangent_coefficients(mapped: dict[str, np.ndarray], material: DruckerPrager, E_Pa: float,
                         nu: float) -> dict[str, np.ndarray]:
    """Coefficients of the consistent tangent D at each point.

    ``eps_a : D : eps_b`` is written as c_dev (dev eps_a : dev eps_b) + c_nn (n:eps_a)(n:eps_b)
    + c_nt (n:eps_a) tr eps_b + c_tn tr eps_a (n:eps_b) + c_tt tr eps_a tr eps_b (docs/plasticity.md gives D).
    Elastic points: c_dev = 2G, c_tt = K, the rest 0.

    Parameters
    ----------
    mapped : dict
        :func:`return_map` of the points.
    material : DruckerPrager
        The material.
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).

    Returns
    -------
    dict
        ``dev``, ``nn``, ``nt``, ``tn``, ``tt`` per point (Pa).
    """
    G, K = elastic_moduli(E_Pa, nu)
    eta, eta_bar = material.eta, material.eta_bar
    mode, dgamma = mapped["mode"], mapped["dgamma"]
    cone = mode == 1
    h = G + K * eta * eta_bar
    a = np.where(cone, SQRT2 * G * dgamma / np.maximum(mapped["s_norm"], 1e-300), 0.0)
    alpha_n = np.where(cone, SQRT2 * G / h, 0.0)  # A = alpha_n n + alpha_t I
    alpha_t = np.where(cone, eta * K / h, 0.0)
    apex = np.where(mode == 2, APEX_STIFFNESS, 1.0)
    return {
        "dev": apex * 2.0 * G * (1.0 - a),
        "nn": 2.0 * G * a - SQRT2 * G * alpha_n,
        "nt": -SQRT2 * G * alpha_t,
        "tn": -K * eta_bar * alpha_n,
        "tt": apex * (K - np.where(cone, K * eta_bar * alpha_t, 0.0)),
    }


def tangent_apply(coefficients: dict[str, np.ndarray], n: np.ndarray, strain: np.ndarray) -> np.ndarray:
    """D : strain at each point from :func:`tangent_coefficients`.

    Parameters
    ----------
    coefficients : dict
        :func:`tangent_coefficients` (Pa).
    n : ndarray (..., 3, 3)
        The unit deviatoric trial direction (1).
    strain : ndarray (..., 3, 3)
        A strain (1).

    Returns
    -------
    ndarray (..., 3, 3)
        The stress (Pa).
    """
    c = coefficients
    n_eps = np.einsum("...ij,...ij->...", n, strain)
    tr = np.trace(strain, axis1=-2, axis2=-1)
    eye = np.eye(3)
    return (c["dev"][..., None, None] * deviator(strain)
            + (c["nn"] * n_eps + c["nt"] * tr)[..., None, None] * n
            + (c["tn"] * n_eps + c["tt"] * tr)[..., None, None] * eye)
