"""Typed, validated parameters of the 2-D bonded-particle compression test, with their units.

Defaults are the paper's (Yu, Tung & Weng 2008, section 4.2); stiffnesses and
bond forces are per metre of thickness, as PFC2D's. The defaults and the
reading of the paper's bond-strength unit are in ``docs/dem.md``.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

BOND_UNIT_READING = (
    "The paper's bond strength 'sigma_b = 32 kPa/m' is read as a contact-bond force of 32 kN per metre of "
    "thickness (3.2e4 N on the 1 m thick specimen), normal and shear alike."
)

MAX_PARTICLES = 200_000
"""Largest specimen accepted (about 10 s per 1000 steps on one core)."""

PAPER_TIME_STEP_S = 1e-5
"""The paper's time step (section 4.2): above the critical step of its own stiffness and disk size."""


DEFAULT_DT_SAFETY = 0.4 * math.sqrt(2.0)
"""The default dt_safety: the bound of ``critical_time_step`` is 1 / sqrt 2 of the earlier one where the normal
stiffness dominates, so 0.4 sqrt 2 x it is the step every measured DEM result was made with."""


def _param(default, unit: str, description: str, **bounds):
    """A model field that records its unit for error messages and docs."""
    return Field(default, description=description, json_schema_extra={"unit": unit}, **bounds)


class DemConfig(BaseModel):
    """Inputs of one DEM specimen and its compression test."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    # specimen and particles
    width_m: float = _param(0.05, "m", "specimen width W (x)", gt=0, le=10)
    height_m: float = _param(0.05, "m", "specimen height H (y, loading axis)", gt=0, le=10)
    thickness_m: float = _param(1.0, "m", "disk thickness t (the paper's model is 1 m thick)", gt=0, le=100)
    r_min_m: float = _param(0.36e-3, "m", "smallest disk radius", gt=0, le=1)
    radius_ratio: float = _param(1.66, "1", "r_max / r_min (uniform distribution of radii)", ge=1, le=10)
    density_kg_m3: float = _param(3500.0, "kg/m3", "disk density (paper: 3.5 g/cm3)", gt=0, le=1e5)
    porosity: float = _param(0.15, "1", "target porosity of the packing (paper's 'cavity ratio')", gt=0.08, lt=0.5)
    # contact law
    kn_N_m: float = _param(1e9, "N/m", "normal contact stiffness per metre of thickness (paper: 1e6 kN/m)", gt=0, le=1e15)
    ks_N_m: float = _param(2.083e8, "N/m", "shear contact stiffness per metre of thickness (paper: 2.083e5 kN/m)", ge=0, le=1e15)
    friction_deg: float = _param(20.0, "deg", "inter-particle friction angle", ge=0, lt=90)
    local_damping: float = _param(0.7, "1", "PFC local (non-viscous) damping coefficient", ge=0, lt=1)
    viscous_damping: float = _param(0.0, "1", "critical-damping ratio of optional viscous contact dashpots", ge=0, le=1)
    # bonds
    bond_model: Literal["contact", "parallel"] = _param("contact", "-", "bond model: PFC contact bond or parallel bond")
    bond_normal_N: float = _param(3.2e4, "N", "contact-bond normal (tensile) strength per metre of thickness", ge=0, le=1e12)
    bond_shear_N: float = _param(3.2e4, "N", "contact-bond shear strength per metre of thickness", ge=0, le=1e12)
    bond_gap_tol: float = _param(0.01, "1", "bond pairs whose gap is below this fraction of the mean radius", ge=0, le=1)
    pb_radius_multiplier: float = _param(1.0, "1", "parallel-bond radius / min(ri, rj)", gt=0, le=2)
    pb_kn_Pa_m: float = _param(1e12, "Pa/m", "parallel-bond normal stiffness per area", ge=0, le=1e18)
    pb_ks_Pa_m: float = _param(2.083e11, "Pa/m", "parallel-bond shear stiffness per area", ge=0, le=1e18)
    pb_tensile_Pa: float = _param(4e7, "Pa", "parallel-bond tensile strength", ge=0, le=1e12)
    pb_shear_Pa: float = _param(4e7, "Pa", "parallel-bond shear strength", ge=0, le=1e12)
    bond_strength_cov: float = _param(0.0, "1", "scatter of the bond strengths: coefficient of variation of their "
                                      "Weibull distribution (dem.genesis.bond_multipliers; 0: all bonds equal)",
                                      ge=0, le=1)
    # walls and platens
    platen: Literal["bonded", "frictional", "frictionless"] = _param(
        "bonded", "-", "platen condition: bonded (particles touching stick), frictional (platen_friction), frictionless"
    )
    platen_friction: float = _param(0.0, "1", "platen friction coefficient (platen = frictional)", ge=0, le=10)
    wall_kn_N_m: float = _param(1e9, "N/m", "normal stiffness of walls and platens", gt=0, le=1e15)
    wall_ks_N_m: float = _param(2.083e8, "N/m", "shear stiffness of walls and platens", ge=0, le=1e15)
    platen_speed_m_s: float = _param(0.05, "m/s", "speed of each platen toward the other (quasi-static: see summary quasi_static)", gt=0, le=10)
    # genesis and run control
    seed: int = _param(1, "1", "seed of the packing", ge=0, le=2**31 - 1)
    numbering: Literal["fill", "height"] = _param(
        "fill", "-", "disk numbering: 'fill' (the order the fill draws them) or 'height' (sorted by the height of "
        "their fill centre: neighbours near in memory, so the parallel path's threads pay; the same model, another "
        "packing from the same seed; docs/dem.md, Threads)")
    seating_stress_Pa: float = _param(1e5, "Pa", "platen stress left after genesis (locked-in stress released)", gt=0, le=1e8)
    unbalanced_ratio: float = _param(1e-3, "1", "relaxation ends when mean unbalanced force / mean contact force is below this", gt=0, le=0.5)
    relax_max_steps: int = _param(200_000, "1", "step limit of each relaxation stage", ge=500, le=10**8)
    dt_s: float | None = _param(None, "s", "time step; default: safety x critical step", gt=0, le=1)
    dt_safety: float = _param(DEFAULT_DT_SAFETY, "1", "time step = dt_safety x the critical step "
                              "(dem.specimen.critical_time_step); the default 0.4 sqrt 2 keeps the step of the "
                              "paper's configuration what it was, 0.4 x the earlier, too large bound", gt=0, le=1)
    stop_fraction: float = _param(0.5, "1", "stop when post-peak stress falls below this fraction of the peak", gt=0, lt=1)
    max_strain: float = _param(0.15, "1", "stop at this axial strain at the latest", gt=0, le=0.5)
    record_every: int = _param(100, "1", "steps between curve rows", ge=1, le=10**6)
    checkpoint_every: int = _param(20_000, "1", "loading steps between checkpoints (resume points)", ge=100, le=10**8)
    threads: int = _param(1, "1", "numba threads of the step (1: the serial path; more: the parallel path, the same bits)", ge=1, le=256)

    @model_validator(mode="after")
    def _check_combinations(self) -> DemConfig:
        if self.platen != "frictional" and self.platen_friction != 0.0:
            raise ValueError(f"platen_friction = {self.platen_friction} is only used with platen = 'frictional' "
                             f"(got '{self.platen}') [unit: dimensionless]")
        if self.estimated_particles > MAX_PARTICLES:
            raise ValueError(f"r_min_m = {self.r_min_m:g} gives about {self.estimated_particles:.3g} disks in a "
                             f"{self.width_m:g} x {self.height_m:g} m specimen; at most {MAX_PARTICLES:.0e} "
                             f"(raise r_min_m) [unit: m]")
        if 40 * self.r_max_m > min(self.width_m, self.height_m):
            raise ValueError(
                f"r_max = {self.r_max_m:g} m is too large for a {self.width_m:g} x {self.height_m:g} m specimen: "
                f"need at least 20 disks across (r_max <= {min(self.width_m, self.height_m) / 40:g} m)"
            )
        return self

    @property
    def estimated_particles(self) -> float:
        """Number of disks the packing will hold (uniform radii in [r_min, r_max]), before genesis."""
        mean_area = math.pi * self.r_min_m**2 * (1 + self.radius_ratio + self.radius_ratio**2) / 3
        return (1 - self.porosity) * self.width_m * self.height_m / mean_area

    @property
    def r_max_m(self) -> float:
        """Largest disk radius (m)."""
        return self.r_min_m * self.radius_ratio

    @property
    def friction(self) -> float:
        """Inter-particle Coulomb coefficient tan(friction_deg) (1)."""
        return math.tan(math.radians(self.friction_deg))
