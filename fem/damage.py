"""Continuum damage for the cube past its peak: the law, its parameters and the readings of the paper's numbers.

An isotropic damage model in the spirit of LS-DYNA's MAT_BRITTLE_DAMAGE (MAT_096; Govindjee, Kay & Simo 1995), the
paper's "Brittle-Damage Model" re-run (Yu, Tung & Weng 2008, section 4.1): Rankine tension and Tresca/Mohr-Coulomb
shear onsets, exponential softening to the shear retention, crack-band regularised (Bazant & Oh 1983). The law, and
how the paper's four numbers are read, are in docs/damage.md.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, model_validator

from .params import STICK_PENALTY_DAMAGE, nest_flat_settings, param, settings_table


class DamageInputError(ValueError):
    """Damage parameters that cannot work with this mesh (found before the first step)."""

TENSION, SHEAR = 0, 1
"""Values of the ``mode`` field: which criterion governed a point's damage."""

PAPER_READINGS = {
    "tensile_limit_Pa": (
        "paper: 'tensile limit of 12MPa' = MAT_096 TLIMIT f_n, the principal tensile stress at which a smeared "
        "crack starts. Unit unambiguous. Here: onset of the tension (Rankine) mode, f_t = 12e6 Pa."
    ),
    "shear_limit_Pa": (
        "paper: 'shear limit of 10.5MPa' = MAT_096 SLIMIT f_s, the shear traction a smeared crack can carry at "
        "its onset. Unit unambiguous. Here (isotropic damage, no crack plane): also the onset of the shear mode, "
        "the Tresca (phi = 0) or Mohr-Coulomb cohesion of the uncracked material, f_s = 10.5e6 Pa. This shear onset is "
        "the workbench's addition, not MAT_096's: MAT_096 starts cracks in tension only (SLIMIT limits the shear "
        "traction across a crack; compression is a separate J2 yield). The paper variant's peak of about "
        "21 MPa = 2 f_s (uniaxial Tresca) comes from it."
    ),
    "fracture_energy_J_per_m2": (
        "paper: 'fracture toughness of 8MPa' = MAT_096 FTOUGH g_c, which MAT_096 uses as a fracture energy (force "
        "per length = energy per crack area) to set the softening modulus by the characteristic length. MPa cannot "
        "be its unit (units slip). Read as 8 in the N-mm-MPa system the paper's stresses imply: 8 N/mm = "
        "8000 J/m^2, about 50-100 times the usual fracture energy of concrete (70-150 J/m^2). Reading it as a "
        "toughness K_Ic = 8 MPa sqrt(m) would give K^2/E = 19.6 kJ/m^2 instead. Both make the cube very ductile."
    ),
    "shear_retention_Pa": (
        "paper: 'shear retention of 4.5MPa'; MAT_096 SRETEN beta is dimensionless (the fraction of f_s a fully "
        "opened crack keeps, typically a few per cent). Taken literally beta = 4.5 > 1 would make cracked concrete "
        "stronger in shear, so the stress is read as the retained shear strength tau_r = beta f_s = 4.5e6 Pa, "
        "beta = 4.5 / 10.5 = 0.43."
    ),
}


class DamageSolverSettings(BaseModel):
    """How a damage run is solved: load steps, the secant iteration and its cut-backs, the linear solves, the
    Coulomb platens' stick spring and what a step that does not converge does (:mod:`fem.damage_solve`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    step_strain: float = param(2.5e-4, "1", "first platen increment after the onset of damage, as nominal strain",
                                gt=0, le=0.01)
    max_step_strain: float = param(1e-3, "1", "largest platen increment (nominal strain)", gt=0, le=0.05)
    max_strain: float = param(0.05, "1", "stop at this nominal strain (platen travel / height) if not earlier",
                               gt=0, le=0.5)
    stop_fraction: float = param(0.5, "1", "stop once the force is below this fraction of the peak after the peak "
                                  "(0.5: 50 % post-peak)", gt=0, lt=1)
    tol: float = param(1e-4, "1", "secant iteration converged when |out-of-balance force| <= tol |reactions|",
                        gt=0, lt=0.1)
    max_iter: int = param(60, "1", "secant iterations per step before a cutback", ge=2, le=10000, strict=True)
    max_cutbacks: int = param(5, "1", "halvings of a step that does not converge before it is recorded as not "
                               "converged (no step becomes smaller than step_strain / 2^max_cutbacks)",
                               ge=0, le=30, strict=True)
    max_steps: int = param(1000, "1", "stop after this many load steps", ge=2, le=100000, strict=True)
    linear_rtol: float = param(1e-2, "1", "relative tolerance of each iterative linear solve (of the correction)",
                                gt=0, lt=1)
    friction_penalty: float = param(STICK_PENALTY_DAMAGE, "1", "Coulomb platens: tangential stick stiffness per "
                                    "contact point, in units of the mean stiffness-matrix diagonal there", gt=0, le=1e8)
    on_nonconverged: Literal["stop", "record", "raise"] = param(
        "stop", "-", "a step that does not converge even after all cutbacks: stop the run there (stop_reason "
        "'not_converged'; the last converged step is the end), record it and go on from its unbalanced state "
        "(every later step flagged after_nonconverged), or raise")
    jump_force_drop: float = param(0.10, "1", "a converged step whose force falls by more than this fraction of "
                                    "the peak is a jump: cut back, and a snap-back if it persists at the smallest "
                                    "step", gt=0, le=1)
    jump_energy_tol: float = param(0.02, "1", "a converged step whose energy balance (work - stored - material "
                                    "dissipation - friction work) is off by more than this fraction of the work so "
                                    "far is a jump (cut back; a snap-back at the smallest step)", gt=0, le=1)


class DamageConfig(BaseModel):
    """Parameters of a damage run (SI): the material law (docs/damage.md), the files' ``vtu_every``, and the
    solver's settings in ``solver``."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    tensile_limit_Pa: float = param(12e6, "Pa", "f_t: effective principal tension at damage onset (paper 12 MPa)",
                                     gt=0, le=1e10)
    shear_limit_Pa: float = param(10.5e6, "Pa", "f_s: effective shear stress (Tresca/Mohr-Coulomb) at damage onset "
                                   "(paper 10.5 MPa)", gt=0, le=1e10)
    fracture_energy_J_per_m2: float = param(8000.0, "J/m^2", "G_f: energy dissipated per unit crack area in tension "
                                             "(paper 'fracture toughness 8 MPa', read as 8 N/mm)", gt=0, le=1e7)
    shear_retention_Pa: float = param(4.5e6, "Pa", "tau_r = beta f_s: shear strength kept by fully damaged material "
                                       "(paper 4.5 MPa)", ge=0, le=1e10)
    friction_angle_deg: float = param(0.0, "deg", "phi of the workbench's shear-onset criterion (not in MAT_096, "
                                       "which starts cracks in tension only): 0 Tresca (pressure-insensitive), > 0 "
                                       "Mohr-Coulomb", ge=0, lt=90)
    regularise: bool = param(True, "-", "crack-band regularisation: h = element size (True) or reference_length_m")
    reference_length_m: float = param(2.5e-3, "m", "band width h of the unregularised law (regularise = False); "
                                       "default: the paper's element, 50 mm / 20", gt=0, le=10)
    max_damage: float = param(0.9999, "1", "cap on d: the residual stiffness (1 - d) E keeps the secant matrix "
                               "positive definite", gt=0, lt=1)
    solver: DamageSolverSettings = settings_table("load stepping, secant iteration and Coulomb platens of the damage "
                                                  "solver", DamageSolverSettings)
    vtu_every: int = param(1, "1", "write the damage field every this many steps (peak and last always)",
                            ge=1, le=100000, strict=True)

    @model_validator(mode="before")
    @classmethod
    def _flat_solver_settings(cls, data):
        """Solver settings at the top level (the flat layout of earlier config.toml files) go into ``solver``."""
        return nest_flat_settings(data, "solver", DamageSolverSettings.model_fields)

    @model_validator(mode="after")
    def _check(self) -> DamageConfig:
        if self.shear_retention_Pa >= self.shear_limit_Pa:
            raise ValueError(
                f"shear_retention_Pa = {self.shear_retention_Pa:g} must be below shear_limit_Pa = "
                f"{self.shear_limit_Pa:g} (range [0, shear_limit_Pa), unit Pa): it is the strength a fully damaged "
                "point keeps")
        if self.solver.step_strain > self.solver.max_step_strain:
            raise ValueError(f"solver.step_strain = {self.solver.step_strain:g} must not exceed solver.max_step_strain "
                             f"= {self.solver.max_step_strain:g} (unit: dimensionless strain)")
        return self

    @property
    def shear_retention_factor(self) -> float:
        """beta = tau_r / f_s (1)."""
        return self.shear_retention_Pa / self.shear_limit_Pa

    def band_width_m(self, element_size_m: float | np.ndarray) -> float | np.ndarray:
        """Crack-band width h: the element size if regularised, else the fixed reference length.

        Parameters
        ----------
        element_size_m : float or ndarray (nelems, 1)
            Element size (m), per element on a non-uniform mesh.

        Returns
        -------
        float or ndarray
            h (m).
        """
        return element_size_m if self.regularise else self.reference_length_m

    def max_band_width_m(self, E_Pa: float, strength_scale: float = 1.0) -> float:
        """Widest band 2 E G_f / f_t^2 whose softening does not snap back.

        Parameters
        ----------
        E_Pa : float
            Young's modulus (Pa).
        strength_scale : float
            Factor on f_t (1).

        Returns
        -------
        float
            The band width (m).
        """
        return 2 * E_Pa * self.fracture_energy_J_per_m2 / (strength_scale * self.tensile_limit_Pa) ** 2

    def softening_length(self, E_Pa: float, band_m: float | np.ndarray, strength_scale=1.0) -> np.ndarray:
        """Softening length kappa_f = E G_f / (h f_t^2) - 1/2 per point.

        Parameters
        ----------
        E_Pa : float
            Young's modulus (Pa).
        band_m : float or ndarray
            Crack-band width h (m), per element on a non-uniform mesh.
        strength_scale : float or ndarray
            Factor on f_t per point (1).

        Returns
        -------
        ndarray
            kappa_f (1).

        Raises
        ------
        DamageInputError
            Where a band is too wide (kappa_f <= 0: the softening would snap back).
        """
        ft = self.tensile_limit_Pa * np.asarray(strength_scale, dtype=float)
        kf = E_Pa * self.fracture_energy_J_per_m2 / (band_m * ft**2) - 0.5
        if np.any(kf <= 0):
            worst = float(np.max(ft))
            raise DamageInputError(
                f"crack band h = {float(np.max(band_m)):g} m is too wide for fracture_energy_J_per_m2 = "
                f"{self.fracture_energy_J_per_m2:g} J/m^2 and tensile_limit_Pa = {worst:g} Pa: the softening "
                f"would snap back (need h < 2 E G_f / f_t^2 = {2 * E_Pa * self.fracture_energy_J_per_m2 / worst**2:g} m); "
                "refine the mesh, raise the fracture energy or lower the reference length")
        return kf

    def meanings(self) -> dict:
        """Every parameter with its value, unit and description, plus the readings of the paper's numbers.

        Returns
        -------
        dict
            ``{name: {"value", "unit", "description"[, "paper_reading"]}}``, the material's and the solver's settings in
            one flat table, and ``shear_retention_factor``.
        """
        out = {}
        for name, field in type(self).model_fields.items():
            if name == "solver":  # the solver's settings, flat among the material's (their names differ)
                for key, setting in DamageSolverSettings.model_fields.items():
                    out[key] = {"value": getattr(self.solver, key), "unit": setting.json_schema_extra["unit"],
                                "description": setting.description}
                continue
            out[name] = {"value": getattr(self, name), "unit": field.json_schema_extra["unit"],
                         "description": field.description}
            if name in PAPER_READINGS:
                out[name]["paper_reading"] = PAPER_READINGS[name]
        out["shear_retention_factor"] = {"value": self.shear_retention_factor, "unit": "1",
                                         "description": "beta = tau_r / f_s"}
        return out


def principal_extremes(stress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest principal values of symmetric tensors, in closed form (Smith 1961).

    Parameters
    ----------
    stress : ndarray (..., 3, 3)
        Symmetric tensors (Pa, or any unit).

    Returns
    -------
    s1, s3 : ndarray (...)
        The largest and the smallest principal value, in the unit of ``stress``.
    """
    a = stress
    q = np.trace(a, axis1=-2, axis2=-1) / 3
    off = a[..., 0, 1] ** 2 + a[..., 0, 2] ** 2 + a[..., 1, 2] ** 2
    d0, d1, d2 = a[..., 0, 0] - q, a[..., 1, 1] - q, a[..., 2, 2] - q
    p = np.sqrt((d0**2 + d1**2 + d2**2 + 2 * off) / 6)
    safe = np.where(p > 0, p, 1.0)
    b01, b02, b12 = a[..., 0, 1] / safe, a[..., 0, 2] / safe, a[..., 1, 2] / safe
    b0, b1, b2 = d0 / safe, d1 / safe, d2 / safe
    det = b0 * (b1 * b2 - b12**2) - b01 * (b01 * b2 - b12 * b02) + b02 * (b01 * b12 - b1 * b02)
    angle = np.arccos(np.clip(det / 2, -1.0, 1.0)) / 3
    return q + 2 * p * np.cos(angle), q + 2 * p * np.cos(angle + 2 * np.pi / 3)


def loading_index(stress: np.ndarray, config: DamageConfig, strength_scale=1.0) -> tuple[np.ndarray, np.ndarray]:
    """Loading index F and governing mode of effective stresses.

    Parameters
    ----------
    stress : ndarray (..., 3, 3)
        Effective stresses C : eps (Pa).
    config : DamageConfig
        f_t, f_s and the friction angle of the shear onset.
    strength_scale : float or ndarray
        Factor on f_t, f_s and tau_r per point (1): a weaker or stronger point.

    Returns
    -------
    F : ndarray (...)
        max(<s1> / f_t, tau_eq / f_s) (1).
    mode : ndarray of int8 (...)
        TENSION or SHEAR: which criterion governs.
    """
    s1, s3 = principal_extremes(stress)
    phi = math.radians(config.friction_angle_deg)
    tau = ((s1 - s3) / 2 + (s1 + s3) / 2 * math.sin(phi)) / math.cos(phi)
    scale = np.asarray(strength_scale, dtype=float)
    tension = np.maximum(s1, 0.0) / (config.tensile_limit_Pa * scale)
    shear = tau / (config.shear_limit_Pa * scale)
    return np.maximum(tension, shear), np.where(tension >= shear, TENSION, SHEAR).astype(np.int8)


def damage(kappa: np.ndarray, mode: np.ndarray, kappa_f: np.ndarray, config: DamageConfig) -> np.ndarray:
    """Damage d = 1 - g(kappa) / kappa, capped at ``max_damage``.

    Parameters
    ----------
    kappa : ndarray
        History of the loading index (1, >= 1).
    mode : ndarray
        TENSION or SHEAR per point.
    kappa_f : ndarray
        Softening length (1).
    config : DamageConfig
        The shear retention and the cap.

    Returns
    -------
    ndarray
        d (1), in [0, max_damage].
    """
    r = np.where(mode == SHEAR, config.shear_retention_factor, 0.0)
    g = r + (1 - r) * np.exp(-(kappa - 1.0) / kappa_f)
    return np.clip(1.0 - g / kappa, 0.0, config.max_damage)
