"""Typed, validated parameters of the FEM cube study: the elastic cube's ``FemConfig`` and the failure criterion.

Every parameter records its unit and range, so a bad value is reported as "parameter, value, allowed range,
unit" before any computation (``compare.cli.inputs.describe``); solver settings sit in a ``solver`` table apart from
the material's. Types are strict (a TOML ``true`` is no number, ``4.0`` no integer; an integer is a float) and
numbers finite. Defaults are the paper's (Yu, Tung & Weng 2008, section 4.1): 5 cm cube, 20^3 elements,
E = 3.269 GPa from the lab test.
"""

from __future__ import annotations

import math
from typing import Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

PlatenCondition = Literal["fixed", "top-frictionless", "both-frictionless", "coulomb"]
PLATEN_CONDITIONS = get_args(PlatenCondition)
"""Platen conditions the solver knows; ``all`` on the command line means the paper's three."""

PAPER_CONDITIONS = ("fixed", "top-frictionless", "both-frictionless")

NU_NOT_IN_PAPER = (
    "Poisson's ratio is not given by the paper (Yu, Tung & Weng 2008); "
    "the value used here is this workbench's assumption."
)


# The Coulomb platens' stick spring (fem.supports.Supports.stick_stiffness): one definition, a default per solver.
STICK_PENALTY_DAMAGE = 1e3
"""Stick-spring stiffness of the damage solver's Coulomb platens, in units of the mean stiffness-matrix diagonal at
the contact dofs (``DamageSolverSettings.friction_penalty``). Its secant iteration needs a stiff spring for a stuck
point to stay put: below the onset of damage (4^3 cube, mu = 0.3) the platen force is 9e-5 below the ADMM solution
of ``fem.platens.solve_coulomb`` at 1e3, 1.7e-3 below at 10 (where the test suite asks for 1e-3)."""

STICK_PENALTY_PLASTIC = 10.0
"""Stick-spring stiffness of the plastic solver's Coulomb platens, in the same units (``PlasticSolver``,
``PlasticSolverSettings.friction_penalty``). Its Newton iteration, with the slip's exact tangent, needs fewer
iterations with a softer spring, and the limit load hardly depends on it: 4^3 cube, mu = 0.1, limit 1.1234659 f_c
at 10 against 1.1234666 f_c at 1e3, 17 against 21 Newton iterations."""


def param(default, unit: str, description: str, **bounds):
    """A pydantic field that records its unit for error messages and docs.

    Parameters
    ----------
    default
        The default value (``...``: required).
    unit : str
        The unit, ``"1"`` for dimensionless, ``"-"`` for none.
    description : str
        What the parameter is.
    **bounds
        pydantic constraints (``gt``, ``ge``, ``lt``, ``le``, ``strict``).

    Returns
    -------
    pydantic.fields.FieldInfo
        The field.
    """
    return Field(default, description=description, json_schema_extra={"unit": unit}, **bounds)


def settings_table(description: str, factory):
    """A pydantic field holding a nested settings model (a TOML table).

    Parameters
    ----------
    description : str
        What the settings are.
    factory : type
        The settings model, built with its defaults where the table is not given.

    Returns
    -------
    pydantic.fields.FieldInfo
        The field.
    """
    return Field(default_factory=factory, description=description)


def nest_flat_settings(data, table: str, names, renames: dict | None = None):
    """Move solver settings given at the top level (the layout before the ``solver`` table) into that table.

    Parameters
    ----------
    data
        The raw input of a config model (a dict; anything else is returned as it is).
    table : str
        The nested table's field name (``"solver"``).
    names : iterable of str
        Field names of the nested model.
    renames : dict, optional
        Old top-level name -> field name in the table (e.g. ``solver_tol`` -> ``tol``).

    Returns
    -------
    The input with those keys moved; where a setting is given in both places, the table's value stands (a
    command-line flag writes into the table, over a config file of the flat layout).
    """
    if not isinstance(data, dict):
        return data
    renames = renames or {}
    moved = {renames.get(k, k): k for k in data if k in renames or (k in names and k != table)}
    if not moved:
        return data
    nested = data.get(table, {})
    if not isinstance(nested, dict):
        return data  # not a table: the model reports it
    rest = {k: v for k, v in data.items() if k not in moved.values()}
    return {**rest, table: {**{new: data[old] for new, old in moved.items()}, **nested}}


def nest_fem_solver_settings(data):
    """:func:`nest_flat_settings` for ``FemConfig``'s flat layout.

    A string ``solver`` becomes ``solver.method``, ``solver_tol`` ``solver.tol``, and the ``contact_*`` settings
    move into ``solver``.

    Parameters
    ----------
    data
        Raw ``FemConfig`` input (a dict; anything else is returned as it is).

    Returns
    -------
    The input in the layout with the ``solver`` table.
    """
    if isinstance(data, dict) and isinstance(data.get("solver"), str):
        data = {**{k: v for k, v in data.items() if k != "solver"}, "solver": {"method": data["solver"]}}
    return nest_flat_settings(data, "solver", ("contact_tol", "contact_max_iter", "contact_load_steps"),
                              FEM_SOLVER_RENAMES)


class FailureCriterion(BaseModel):
    """Mohr–Coulomb shear criterion with a Rankine tension cut-off (paper eq. 1, section 2.1).

    Defaults: friction angle 30 deg (a common value for mortar and concrete);
    cohesion chosen so that the uniaxial compressive strength
    2 c cos(phi) / (1 - sin(phi)) equals the lab strength of 33 MPa, i.e.
    c = 9.526 MPa; tensile strength 3.3 MPa = 0.1 x 33 MPa (the usual
    tension/compression ratio of concrete). The paper gives none of the three.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    cohesion_Pa: float = param(9.526e6, "Pa", "Mohr-Coulomb cohesion c", gt=0, le=1e10)
    friction_angle_deg: float = param(30.0, "deg", "Mohr-Coulomb internal friction angle phi", ge=0, lt=90)
    tensile_strength_Pa: float = param(3.3e6, "Pa", "Rankine tension cut-off T", gt=0, le=1e10)

    @property
    def uniaxial_compressive_strength_Pa(self) -> float:
        phi = math.radians(self.friction_angle_deg)
        return 2 * self.cohesion_Pa * math.cos(phi) / (1 - math.sin(phi))


class FemSolverSettings(BaseModel):
    """How the elastic cube is solved: the linear solver and the Coulomb contact iteration (``fem.platens``)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    method: Literal["auto", "direct", "cg", "amg"] = param(
        "auto", "-", "linear solver: direct (SuperLU), cg (Jacobi-CG), amg (pyamg-CG); auto picks by size"
    )
    tol: float = param(1e-10, "1", "relative residual of the iterative solver", gt=0, lt=1e-3)
    contact_tol: float = param(1e-9, "1", "relative tolerance of the Coulomb contact iteration", gt=0, lt=1e-2)
    contact_max_iter: int = param(2000, "1", "iteration limit of the Coulomb contact iteration per load step",
                                  ge=1, le=100000)
    contact_load_steps: int = param(1, "1", "equal increments of the platen travel for Coulomb friction",
                                    ge=1, le=1000)


FEM_SOLVER_RENAMES = {"solver_tol": "tol"}
"""Top-level names of the flat layout (before the ``[solver]`` table) that have another name in it; a string
``solver`` there is ``solver.method``."""


class FemConfig(BaseModel):
    """Inputs of one FEM cube run (one platen condition): specimen, material, loading, pictures, and the solver's
    settings in ``solver``."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    side_m: float = param(0.05, "m", "cube side L", gt=0, le=10)
    cells: int = param(20, "1", "elements along each edge (cells^3 hexahedra; 64^3 needs about 8 GB)", ge=2, le=64, strict=True)
    order: Literal[1, 2] = param(1, "1", "element order: 1 trilinear Hex8, 2 triquadratic Hex27")
    E_Pa: float = param(3.269e9, "Pa", "Young's modulus (paper's lab value)", gt=0, le=1e13)
    nu: float = param(0.2, "1", "Poisson's ratio (not given by the paper)", gt=-1, lt=0.5)
    strain: float = param(1e-3, "1", "nominal axial strain: top platen moves down by strain*L", gt=0, le=0.05)
    bc: PlatenCondition = param("fixed", "-", "platen condition")
    mu: float = param(0.0, "1", "Coulomb friction coefficient of both platens (bc = coulomb)", ge=0, le=1e6)
    slices: int = param(5, "1", "number of slices from the outer face to the centre", ge=2, le=32)
    palette: Literal["continuous", "paper"] = param(
        "continuous", "-", "colour map: continuous, or the paper's 7 discrete colours"
    )
    failure: FailureCriterion = Field(default_factory=FailureCriterion)
    solver: FemSolverSettings = settings_table("linear solver and Coulomb contact iteration", FemSolverSettings)

    @field_validator("order", mode="before")
    @classmethod
    def _order_is_an_integer(cls, value):
        """A boolean is not an order (``True == 1`` would pass the literal otherwise)."""
        if isinstance(value, bool):
            raise PydanticCustomError("int_type", "Input should be a valid integer")
        return value

    @model_validator(mode="before")
    @classmethod
    def _flat_solver_settings(cls, data):
        """Solver settings at the top level (the flat layout of earlier config.toml files) go into ``solver``."""
        return nest_fem_solver_settings(data)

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
