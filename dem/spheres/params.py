"""Typed, validated parameters of the 3-D bonded-sphere cube and its platen test, with their units.

As ``dem.params.DemConfig`` for the 2-D model: every field has its unit, bounds and description, strict
types, and bad combinations are refused in one line naming the parameter, its value, the allowed range and
the unit, before anything runs. The defaults are the issue's benchmark specimen (issue 18: kn = 1e7 N/m,
ks = 0.2083 kn, friction 20 deg, contact bonds of 40 N, 0.1 MPa before bonding, platens at 0.02 m/s); the
porosity and the sizes are in ``docs/dem3d.md``, "The cube".
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_serializer, model_validator

from .groups import CONTACT_BOND, PARALLEL_BOND, Bond, Law
from .timestep import critical_time_step

SIZES = {"quick": 2000, "default": 8000}
"""Spheres of each ``size`` preset (the radii follow from the cube, the porosity and the radius ratio)."""

MIN_ACROSS = 8.0
"""The cube must be at least this many mean sphere diameters across."""

POROSITY_RANGE = (0.39, 0.41)
"""Porosities this genesis reaches (``docs/dem3d.md``, "Genesis"): its frictionless radius expansion jams the
spheres at a porosity of 0.400 (measured); a denser target is pushed back there by the isotropic servo that
releases the locked-in stress (0.36 gave 0.396), a looser one compacted to it. The random close packing of
these radii, about 0.36, needs a slower protocol than this genesis."""

DEFAULT_POROSITY = 0.40
"""The issue's benchmark porosity, and what the genesis reaches (0.400 measured on the quick cube)."""


def _param(default, unit: str, description: str, **bounds):
    """A model field that records its unit for error messages and docs."""
    return Field(default, description=description, json_schema_extra={"unit": unit}, **bounds)


def mean_cube(ratio: float) -> float:
    """Mean of r^3 / r_min^3 for radii uniform in [r_min, ratio r_min]: (1 + a)(1 + a^2) / 4 (1)."""
    return (1.0 + ratio) * (1.0 + ratio**2) / 4.0


class CubeConfig(BaseModel):
    """Inputs of one 3-D bonded-sphere cube and its platen test (SI units; z is the loading axis)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    # specimen and spheres
    size: Literal["quick", "default"] = _param(
        "default", "-", "specimen preset: 'quick' (about 2000 spheres) or 'default' (about 8000); sets r_min_m "
        "where that is not given")
    cube_side_m: float = _param(0.05, "m", "side L of the cube (the box genesis fills)", gt=0, le=1)
    r_min_m: float | None = _param(None, "m", "smallest sphere radius; default: from the size preset", gt=0, le=0.1)
    radius_ratio: float = _param(1.66, "1", "r_max / r_min (radii uniform in [r_min, r_max])", ge=1, le=3)
    density_kg_m3: float = _param(2500.0, "kg/m3", "sphere density", gt=0, le=1e5)
    porosity: float = _param(DEFAULT_POROSITY, "1", "target porosity of the packing in the box",
                             ge=POROSITY_RANGE[0], le=POROSITY_RANGE[1])
    # contact law
    kn_N_m: float = _param(1e7, "N/m", "normal contact stiffness per contact", gt=0, le=1e13)
    ks_N_m: float = _param(2.083e6, "N/m", "shear contact stiffness per contact", ge=0, le=1e13)
    friction_deg: float = _param(20.0, "deg", "sphere-sphere friction angle", ge=0, lt=90)
    local_damping: float = _param(0.7, "1", "PFC local (non-viscous) damping coefficient", ge=0, lt=1)
    # bonds
    bond_model: Literal["contact", "parallel"] = _param("contact", "-", "bond model: PFC contact bond or parallel bond")
    bond_normal_N: float = _param(40.0, "N", "contact-bond normal (tensile) strength", ge=0, le=1e9)
    bond_shear_N: float = _param(40.0, "N", "contact-bond shear strength", ge=0, le=1e9)
    bond_gap_tol: float = _param(0.0, "1", "bond the pairs whose gap is below this fraction of the smaller "
                                 "radius (0: the overlapping pairs, the contacts)", ge=0, le=0.5)
    pb_radius_multiplier: float = _param(1.0, "1", "parallel-bond radius / min(ri, rj)", gt=0, le=2)
    pb_kn_Pa_m: float = _param(1e12, "Pa/m", "parallel-bond normal stiffness per area", ge=0, le=1e18)
    pb_ks_Pa_m: float = _param(2.083e11, "Pa/m", "parallel-bond shear stiffness per area", ge=0, le=1e18)
    pb_tensile_Pa: float = _param(1e7, "Pa", "parallel-bond tensile strength", ge=0, le=1e12)
    pb_shear_Pa: float = _param(1e7, "Pa", "parallel-bond shear strength", ge=0, le=1e12)
    # walls and platens
    wall_kn_N_m: float = _param(1e7, "N/m", "normal stiffness of walls and platens per contact", gt=0, le=1e13)
    wall_ks_N_m: float = _param(2.083e6, "N/m", "shear stiffness of walls and platens per contact", ge=0, le=1e13)
    platen: Literal["bonded", "frictional", "frictionless"] = _param(
        "frictional", "-", "platen condition: bonded (spheres touching stick), frictional (platen_friction), "
        "frictionless")
    platen_friction: float = _param(round(math.tan(math.radians(20.0)), 6), "1",
                                    "platen Coulomb coefficient (platen = frictional; default tan 20 deg)", ge=0, le=10)
    platen_speed_m_s: float = _param(0.02, "m/s", "speed of each platen toward the other", gt=0, le=10)
    # genesis
    isotropic_stress_Pa: float = _param(1e5, "Pa", "stress of the isotropic servo on the six walls before "
                                        "bonding (locked-in stress released)", gt=0, le=1e8)
    seating_stress_Pa: float = _param(1e5, "Pa", "platen stress after genesis (the platens seated)", gt=0, le=1e8)
    unbalanced_ratio: float = _param(1e-2, "1", "a relaxation ends when mean unbalanced force / mean contact "
                                     "force is below this", gt=0, le=0.5)
    relax_max_steps: int = _param(100_000, "1", "step limit of each relaxation stage", ge=500, le=10**8)
    seed: int = _param(1, "1", "seed of the packing", ge=0, le=2**31 - 1)
    # run control
    dt_s: float | None = _param(None, "s", "time step; default: dt_safety x the critical step", gt=0, le=1)
    dt_safety: float = _param(0.7, "1", "time step = dt_safety x the critical step "
                              "(dem.spheres.timestep.critical_time_step, 35-45 % below the measured limits)",
                              gt=0, le=1)
    stop_fraction: float = _param(0.5, "1", "stop when the stress past the peak falls below this fraction of it",
                                  gt=0, lt=1)
    max_strain: float = _param(0.05, "1", "stop at this axial strain at the latest", gt=0, le=0.5)
    record_every: int = _param(50, "1", "steps between curve rows", ge=1, le=10**6)
    checkpoint_every: int = _param(5000, "1", "loading steps between checkpoints (a multiple of record_every)",
                                   ge=1, le=10**8)
    threads: int = _param(1, "1", "numba threads of the step (the same bits on any number)", ge=1, le=256)

    @model_validator(mode="after")
    def _check_combinations(self) -> CubeConfig:
        if self.platen != "frictional" and self.platen_friction != 0.0 and "platen_friction" in self.model_fields_set:
            raise ValueError(f"platen_friction = {self.platen_friction} is only used with platen = 'frictional' "
                             f"(got '{self.platen}') [unit: dimensionless]")
        across = self.cube_side_m / (self.r_min * (1.0 + self.radius_ratio))
        if across < MIN_ACROSS:
            largest = self.cube_side_m / (MIN_ACROSS * (1.0 + self.radius_ratio))
            raise ValueError(f"r_min_m = {self.r_min:g} is too large for a cube of side cube_side_m = "
                             f"{self.cube_side_m:g}: {across:.3g} mean diameters across, need at least "
                             f"{MIN_ACROSS:g} (0 < r_min_m <= {largest:.4g}) [unit: m]")
        if self.checkpoint_every % self.record_every:
            raise ValueError(f"checkpoint_every = {self.checkpoint_every} is no multiple of record_every = "
                             f"{self.record_every} [unit: dimensionless]")
        if self.dt_s is not None and self.dt_s > self.dt_critical_s:
            raise ValueError(f"dt_s = {self.dt_s:g} is above the critical time step {self.dt_critical_s:.4g} s of "
                             f"these spheres and contacts: 0 < dt_s <= {self.dt_critical_s:.4g} [unit: s]")
        return self

    @model_serializer(mode="wrap")
    def _dump_used(self, handler) -> dict:
        # platen_friction only where it is used: a dump of a bonded or frictionless cube (config.toml, the
        # checkpoint's configuration) validates again, to an equal configuration
        data = handler(self)
        if self.platen != "frictional":
            data.pop("platen_friction", None)
        return data

    @property
    def r_min(self) -> float:
        """Smallest radius (m): ``r_min_m``, or the one that gives the preset's sphere count."""
        if self.r_min_m is not None:
            return self.r_min_m
        solid = (1.0 - self.porosity) * self.cube_side_m**3
        return (solid / (SIZES[self.size] * 4.0 / 3.0 * math.pi * mean_cube(self.radius_ratio))) ** (1.0 / 3.0)

    @property
    def r_max(self) -> float:
        """Largest radius (m)."""
        return self.r_min * self.radius_ratio

    @property
    def estimated_spheres(self) -> float:
        """Spheres the box will hold at the target porosity (1)."""
        one = 4.0 / 3.0 * math.pi * self.r_min**3 * mean_cube(self.radius_ratio)
        return (1.0 - self.porosity) * self.cube_side_m**3 / one

    @property
    def friction(self) -> float:
        """Sphere-sphere Coulomb coefficient tan(friction_deg) (1)."""
        return math.tan(math.radians(self.friction_deg))

    @property
    def wall_friction(self) -> float:
        """Coulomb coefficient of the platens in the test (1): the spheres' for ``bonded`` (the spheres that
        do not stick rub with it), ``platen_friction`` for ``frictional``, 0 for ``frictionless``."""
        return {"bonded": self.friction, "frictional": self.platen_friction, "frictionless": 0.0}[self.platen]

    def law(self, friction: float | None = None) -> Law:
        """The linear contact of the kernels (``friction``: the Coulomb coefficient, default the spheres')."""
        return Law(kn=self.kn_N_m, ks=self.ks_N_m, friction=self.friction if friction is None else friction,
                   local_damping=self.local_damping)

    def bond(self) -> Bond:
        """The bond model of the kernels."""
        return Bond(model=CONTACT_BOND if self.bond_model == "contact" else PARALLEL_BOND,
                    normal_strength=self.bond_normal_N, shear_strength=self.bond_shear_N,
                    pb_radius_multiplier=self.pb_radius_multiplier, pb_kn=self.pb_kn_Pa_m, pb_ks=self.pb_ks_Pa_m,
                    pb_tensile=self.pb_tensile_Pa, pb_shear=self.pb_shear_Pa)

    @property
    def dt_critical_s(self) -> float:
        """The critical step (s) of the smallest sphere with these contacts and walls (rotation included)."""
        return critical_time_step(self.law(), self.bond(), self.wall_kn_N_m, self.wall_ks_N_m, self.density_kg_m3,
                                  self.r_min)

    @property
    def dt(self) -> float:
        """The time step of the run (s): ``dt_s`` or ``dt_safety`` x the critical step."""
        return self.dt_s if self.dt_s is not None else self.dt_safety * self.dt_critical_s
