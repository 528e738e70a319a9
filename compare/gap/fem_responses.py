"""The linear-elastic FEM of a lab specimen up to its size (``FemSpec``: prism, cylinder or the 2-D square; its
slenderness, nu, platens and dimension) and what the diagnosis reads from it (``Response``: apparent modulus,
capacity and onset over the uniaxial values), solved once and kept; platen friction interpolated on a table of mu."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from scipy.interpolate import PchipInterpolator

FEM_CELLS = 8
"""Elements across the smallest lateral dimension of the 3-D FEM specimens of the response tables."""
PLANE_CELLS = 24
"""Elements along a side of the 2-D plane model."""
MU_GRID = tuple(round(0.0125 * i, 4) for i in range(29)) + (0.4, 0.5, 0.7, 1.0)
"""Platen friction coefficients of the FEM response table (1), interpolated monotonically (PCHIP) between: every
0.0125 up to 0.35, where the platens go from slip to stick and the onset has its kink. On the cube this spacing
keeps the table within 0.03 % of the exact solve in capacity (0.16 % at the spacing of 0.05 it replaced, which put
the fitted mu 0.003 high) and 0.09 % in onset."""
MODES = ("plane-stress", "plane-strain", "3d")


@dataclass(frozen=True)
class FemSpec:
    """A linear-elastic FEM specimen up to its size: shape, slenderness, nu, platens and dimension.

    ``kind``: prism (square section), cylinder, or square (the 2-D plane
    model of ``fem.plane``, whose ``mode`` is plane-stress or plane-strain).
    ``aspect`` = height / smallest lateral dimension (1).
    """

    kind: str
    aspect: float
    nu: float
    condition: str = "both-frictionless"
    mu: float = 0.0
    mode: str = "3d"

    def __post_init__(self):
        object.__setattr__(self, "aspect", round(float(self.aspect), 3))
        object.__setattr__(self, "nu", round(float(self.nu), 4))
        if self.kind not in ("prism", "cylinder", "square"):
            raise ValueError(f"kind = {self.kind!r} is not one of prism, cylinder, square")
        if (self.kind == "square") == (self.mode == "3d") or self.mode not in MODES:
            raise ValueError(f"mode = {self.mode!r} does not fit kind = {self.kind!r}: the square is 2-D "
                             "(plane-stress, plane-strain), prisms and cylinders are 3d")
        if self.condition != "coulomb" and self.mu != 0.0:
            raise ValueError(f"mu = {self.mu} [unit: dimensionless] is only used with condition = 'coulomb'")


@dataclass(frozen=True)
class Response:
    """Dimensionless response of a FEM specimen: apparent modulus / E, strengths / the material's UCS."""

    E_ratio: float
    capacity_ratio: float
    onset_ratio: float


def _element_mean(values: np.ndarray, cells: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Volume-weighted mean over elements of the mean of each element's vertex values."""
    per_element = values[cells].mean(axis=0)
    return float(np.average(per_element, weights=weights))


@lru_cache(maxsize=256)
def solve_spec(spec: FemSpec) -> Response:
    """The linear-elastic FEM of ``spec`` solved (cached): modulus, capacity and onset over the uniaxial values.

    Parameters
    ----------
    spec : FemSpec
        The specimen (solved at side or diameter 0.1 m, E = 1 GPa: the ratios do not depend on either).

    Returns
    -------
    Response
        The three ratios (1).

    Raises
    ------
    ValueError
        The 2-D square with platens other than fixed or frictionless, or an aspect other than 1.
    """
    from fem.failure import failure_index, principal_stresses
    from fem.params import FailureCriterion

    criterion = FailureCriterion()
    ucs = criterion.uniaxial_compressive_strength_Pa
    if spec.kind == "square":
        return _solve_plane(spec, criterion)
    from fem.specimens import SpecimenShape, element_jacobians, solve_specimen

    lateral = 0.1
    shape = (SpecimenShape.cylinder(lateral, spec.aspect * lateral) if spec.kind == "cylinder"
             else SpecimenShape.prism(lateral, lateral, spec.aspect * lateral))
    mu = spec.mu if spec.condition == "coulomb" else None
    s = solve_specimen(shape, 1e9, spec.nu, spec.condition, mu, cells_across=FEM_CELLS, method="direct")
    mesh = s.system.cube.mesh
    index, _ = failure_index(principal_stresses(s.stress_Pa), criterion)
    mean = _element_mean(index, mesh.t, element_jacobians(mesh)[:, 8:].mean(axis=1))
    return Response(s.apparent_modulus_Pa / 1e9, s.platen_stress_Pa / mean / ucs, s.onset_stress_Pa / ucs)


def _solve_plane(spec: FemSpec, criterion) -> Response:
    from fem.failure import failure_index, principal_stresses
    from fem.plane import solve_plane

    if spec.condition not in ("fixed", "both-frictionless"):
        raise ValueError(f"condition = {spec.condition!r}: the 2-D plane model has fixed or frictionless platens only")
    if spec.aspect != 1.0:
        raise ValueError(f"aspect = {spec.aspect:g}: the 2-D plane model is a square")
    side = 0.1
    platen = "fixed" if spec.condition == "fixed" else "frictionless"
    r = solve_plane(side, PLANE_CELLS, 1e9, spec.nu, spec.mode.removeprefix("plane-"), platen)
    index, _ = failure_index(principal_stresses(r.stress_Pa), criterion)
    from skfem import MeshQuad

    x = np.linspace(0.0, side, PLANE_CELLS + 1)
    cells = MeshQuad.init_tensor(x, x).t
    stress = -r.reaction_force_N / side
    p = r.points_m
    corner = np.isclose(p[1], 0.0) | np.isclose(p[1], side)
    corner &= np.isclose(p[0], 0.0) | np.isclose(p[0], side)
    regular = ~corner if platen == "fixed" else np.ones(len(index), bool)
    ucs = criterion.uniaxial_compressive_strength_Pa
    return Response(r.apparent_modulus_Pa / 1e9, stress / _element_mean(index, cells) / ucs,
                    stress / float(index[regular].max()) / ucs)


@lru_cache(maxsize=64)
def _mu_table(base: FemSpec) -> tuple[PchipInterpolator, ...]:
    """Monotone interpolants of the three responses over ``MU_GRID`` for the specimen of ``base``."""
    rows = [solve_spec(replace(base, condition="both-frictionless" if m == 0 else "coulomb", mu=m)) for m in MU_GRID]
    return tuple(PchipInterpolator(MU_GRID, [getattr(r, f) for r in rows])
                 for f in ("E_ratio", "capacity_ratio", "onset_ratio"))


def fem_response(spec: FemSpec, exact: bool = False) -> Response:
    """Response of ``spec``: solved (cached), or for Coulomb friction interpolated in the mu table unless ``exact``.

    Parameters
    ----------
    spec : FemSpec
        The specimen.
    exact : bool
        Solve Coulomb friction instead of interpolating (always solved for mu above ``MU_GRID[-1]``).

    Returns
    -------
    Response
        The three ratios (1).
    """
    if spec.condition == "coulomb" and not exact and spec.mu <= MU_GRID[-1]:
        table = _mu_table(replace(spec, condition="both-frictionless", mu=0.0))
        return Response(*(float(t(spec.mu)) for t in table))
    return solve_spec(spec)
