"""Typed, validated parameters of the FEM cube study.

Every parameter carries its unit and allowed range in its field metadata, so a
bad value is reported as "parameter, value, allowed range, unit" before any
computation starts (see ``compare.cli``). Defaults are the paper's
(Yu, Tung & Weng 2008, section 4.1): 5 cm cube, 20^3 = 8000 eight-node
elements, E = 3.269 GPa from the lab test.
"""

from __future__ import annotations

import math
from typing import Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, model_validator

PlatenCondition = Literal["fixed", "top-frictionless", "both-frictionless", "coulomb"]
PLATEN_CONDITIONS = get_args(PlatenCondition)
"""Platen conditions the solver knows; ``all`` on the command line means the paper's three."""

PAPER_CONDITIONS = ("fixed", "top-frictionless", "both-frictionless")

NU_NOT_IN_PAPER = (
    "Poisson's ratio is not given by the paper (Yu, Tung & Weng 2008); "
    "the value used here is this workbench's assumption."
)


def _param(default, unit: str, description: str, **bounds):
    """A model field that records its unit for error messages and docs."""
    return Field(default, description=description, json_schema_extra={"unit": unit}, **bounds)


class FailureCriterion(BaseModel):
    """Mohr–Coulomb shear criterion with a Rankine tension cut-off (paper eq. 1, section 2.1).

    Defaults: friction angle 30 deg (a common value for mortar and concrete);
    cohesion chosen so that the uniaxial compressive strength
    2 c cos(phi) / (1 - sin(phi)) equals the lab strength of 33 MPa, i.e.
    c = 9.526 MPa; tensile strength 3.3 MPa = 0.1 x 33 MPa (the usual
    tension/compression ratio of concrete). The paper gives none of the three.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    cohesion_Pa: float = _param(9.526e6, "Pa", "Mohr-Coulomb cohesion c", gt=0, le=1e10)
    friction_angle_deg: float = _param(30.0, "deg", "Mohr-Coulomb internal friction angle phi", ge=0, lt=90)
    tensile_strength_Pa: float = _param(3.3e6, "Pa", "Rankine tension cut-off T", gt=0, le=1e10)

    @property
    def uniaxial_compressive_strength_Pa(self) -> float:
        phi = math.radians(self.friction_angle_deg)
        return 2 * self.cohesion_Pa * math.cos(phi) / (1 - math.sin(phi))


class FemConfig(BaseModel):
    """Inputs of one FEM cube run (one platen condition)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    side_m: float = _param(0.05, "m", "cube side L", gt=0, le=10)
    cells: int = _param(20, "1", "elements along each edge (cells^3 hexahedra; 64^3 needs about 8 GB)", ge=2, le=64, strict=True)
    order: Literal[1, 2] = _param(1, "1", "element order: 1 trilinear Hex8, 2 triquadratic Hex27")
    E_Pa: float = _param(3.269e9, "Pa", "Young's modulus (paper's lab value)", gt=0, le=1e13)
    nu: float = _param(0.2, "1", "Poisson's ratio (not given by the paper)", gt=-1, lt=0.5)
    strain: float = _param(1e-3, "1", "nominal axial strain: top platen moves down by strain*L", gt=0, le=0.05)
    bc: PlatenCondition = _param("fixed", "-", "platen condition")
    mu: float = _param(0.0, "1", "Coulomb friction coefficient of both platens (bc = coulomb)", ge=0, le=1e6)
    contact_tol: float = _param(1e-9, "1", "relative tolerance of the Coulomb contact iteration", gt=0, lt=1e-2)
    contact_max_iter: int = _param(2000, "1", "iteration limit of the Coulomb contact iteration per load step", ge=1, le=100000)
    contact_load_steps: int = _param(1, "1", "equal increments of the platen travel for Coulomb friction", ge=1, le=1000)
    solver: Literal["auto", "direct", "cg", "amg"] = _param(
        "auto", "-", "linear solver: direct (SuperLU), cg (Jacobi-CG), amg (pyamg-CG); auto picks by size"
    )
    solver_tol: float = _param(1e-10, "1", "relative residual of the iterative solver", gt=0, lt=1e-3)
    slices: int = _param(5, "1", "number of slices from the outer face to the centre", ge=2, le=32)
    palette: Literal["continuous", "paper"] = _param(
        "continuous", "-", "colour map: continuous, or the paper's 7 discrete colours"
    )
    failure: FailureCriterion = Field(default_factory=FailureCriterion)

    @model_validator(mode="before")
    @classmethod
    def _default_slices_fit_the_mesh(cls, data):
        """Without an explicit ``slices``, show 5 slices or as many distinct planes as a coarse mesh has."""
        if isinstance(data, dict) and "slices" not in data and isinstance(data.get("cells"), int):
            data = {**data, "slices": max(2, min(5, data["cells"] // 2 + 1))}
        return data

    @model_validator(mode="after")
    def _check_combinations(self) -> "FemConfig":
        if self.bc != "coulomb" and self.mu != 0.0:
            raise ValueError(f"mu = {self.mu} is only used with bc = 'coulomb' (got bc = '{self.bc}') [unit: dimensionless]")
        if self.slices > self.cells // 2 + 1:
            raise ValueError(
                f"slices = {self.slices} needs distinct lattice planes from the outer face to the centre: "
                f"at most cells//2 + 1 = {self.cells // 2 + 1} for cells = {self.cells}"
            )
        return self

    @property
    def platen_displacement_m(self) -> float:
        """Downward displacement of the top platen (m)."""
        return self.strain * self.side_m
