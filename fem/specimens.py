"""Specimens of real labs: prisms (cubes) and O-grid cylinders of any size, linear elastic, under the platen conditions.

Meshes of the lab's specimens (e.g. BAM series 7188, EN 12390-3) and :func:`solve_specimen`, which reports the platen
force, the apparent modulus and the platen stress at which the failure index first reaches 1 (docs/fem.md, "Lab
specimens").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, model_validator
from scipy.spatial import cKDTree
from skfem import ElementHex1, MeshHex

from .elasticity import ElasticSystem, assemble, nodal_stress
from .failure import failure_index, principal_stresses
from .params import PLATEN_CONDITIONS, FailureCriterion, param
from .platens import PlatenSolution, reactions, solve_condition

CORE_HALF_WIDTH = 0.5
"""Half-width of the cylinder's square core as a fraction of the radius (1): core and ring cells of one size."""


class SpecimenShape(BaseModel):
    """A lab specimen: prism W x D x H (a cube when all equal) or cylinder of diameter D and height H (m)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["prism", "cylinder"] = param(..., "-", "specimen shape")
    height_m: float = param(..., "m", "height H along the loading axis z", gt=0, le=10)
    width_m: float | None = param(None, "m", "prism side W along x", gt=0, le=10)
    depth_m: float | None = param(None, "m", "prism side D along y", gt=0, le=10)
    diameter_m: float | None = param(None, "m", "cylinder diameter D", gt=0, le=10)

    @model_validator(mode="after")
    def _dimensions_of_the_kind(self) -> SpecimenShape:
        need = {"prism": ("width_m", "depth_m"), "cylinder": ("diameter_m",)}[self.kind]
        extra = {"prism": ("diameter_m",), "cylinder": ("width_m", "depth_m")}[self.kind]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"a {self.kind} needs {' and '.join(missing)} [unit: m]")
        given = [k for k in extra if getattr(self, k) is not None]
        if given:
            raise ValueError(f"{', '.join(given)} is not a dimension of a {self.kind}")
        return self

    @classmethod
    def cube(cls, side_m: float) -> SpecimenShape:
        """A cube.

        Parameters
        ----------
        side_m : float
            Side (m).

        Returns
        -------
        SpecimenShape
            The prism W = D = H = side.
        """
        return cls(kind="prism", width_m=side_m, depth_m=side_m, height_m=side_m)

    @classmethod
    def prism(cls, width_m: float, depth_m: float, height_m: float) -> SpecimenShape:
        """A prism W x D x H.

        Parameters
        ----------
        width_m, depth_m, height_m : float
            Sides along x, y and z (m).

        Returns
        -------
        SpecimenShape
            The prism.
        """
        return cls(kind="prism", width_m=width_m, depth_m=depth_m, height_m=height_m)

    @classmethod
    def cylinder(cls, diameter_m: float, height_m: float) -> SpecimenShape:
        """A cylinder.

        Parameters
        ----------
        diameter_m, height_m : float
            Diameter and height (m).

        Returns
        -------
        SpecimenShape
            The cylinder.
        """
        return cls(kind="cylinder", diameter_m=diameter_m, height_m=height_m)

    @classmethod
    def from_lab(cls, shape: str, *, side_m: float | None = None, diameter_m: float | None = None,
                 height_m: float | None = None) -> SpecimenShape:
        """The shape of a lab record's fields.

        Parameters
        ----------
        shape : str
            ``cube`` (side; height defaults to it), ``prism`` (square side, height) or ``cylinder``.
        side_m, diameter_m, height_m : float, optional
            Dimensions (m).

        Returns
        -------
        SpecimenShape
            The shape.
        """
        if shape == "cube":
            return cls.prism(side_m, side_m, height_m or side_m)
        if shape == "prism":
            return cls.prism(side_m, side_m, height_m)
        if shape == "cylinder":
            return cls.cylinder(diameter_m, height_m)
        raise ValueError(f"shape = '{shape}' is not one of cube, prism, cylinder")

    @property
    def lateral_min_m(self) -> float:
        """Smallest lateral dimension (m): min(W, D) or the diameter."""
        return self.diameter_m if self.kind == "cylinder" else min(self.width_m, self.depth_m)

    @property
    def slenderness(self) -> float:
        """H over the smallest lateral dimension (1)."""
        return self.height_m / self.lateral_min_m

    @property
    def nominal_area_m2(self) -> float:
        """Loaded cross-section as a lab computes it (m2): W D, or pi D^2 / 4."""
        return math.pi * self.diameter_m**2 / 4 if self.kind == "cylinder" else self.width_m * self.depth_m


@dataclass(frozen=True)
class SpecimenMesh:
    """A hexahedral specimen mesh (:class:`fem.mesh.SpecimenGeometry`) and its discretised section area (m2)."""

    mesh: MeshHex
    shape: SpecimenShape
    axis_m: tuple[float, float]
    section_area_m2: float
    cells: dict

    @property
    def height_m(self) -> float:
        return self.shape.height_m

    @property
    def volume_m3(self) -> float:
        return self.section_area_m2 * self.height_m


def _tensor_vertex_offsets() -> tuple[np.ndarray, float]:
    """Lattice offsets (8, 3) of the vertices of an element of ``MeshHex.init_tensor`` and the sign of its
    Jacobian determinant: the vertex order and orientation every mesh here follows."""
    unit = np.array([0.0, 1.0])
    m = MeshHex.init_tensor(unit, unit, unit)
    sign = float(np.sign(m.mapping().detDF(ElementHex1().doflocs.T)[0, 0]))
    return np.rint(m.p[:, m.t[:, 0]].T).astype(int), sign


_OFFSETS, _TENSOR_SIGN = _tensor_vertex_offsets()


def element_jacobians(mesh: MeshHex) -> np.ndarray:
    """det(dx/dxi) at the 8 corners and the 2x2x2 Gauss points of every element.

    Parameters
    ----------
    mesh : skfem.MeshHex
        The mesh (m).

    Returns
    -------
    ndarray (nelems, 16)
        Jacobians (m^3 per unit reference volume), signed so that a valid element of ``MeshHex.init_tensor`` is
        positive.
    """
    g = 0.5 + 0.5 / math.sqrt(3) * np.array([-1.0, 1.0])
    gauss = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1)
    points = np.hstack([ElementHex1().doflocs.T, gauss])
    return _TENSOR_SIGN * mesh.mapping().detDF(points)


def _checked(mesh: MeshHex) -> MeshHex:
    worst = float(element_jacobians(mesh).min())
    if worst <= 0.0:
        raise RuntimeError(f"mesh has an inverted or degenerate element (min Jacobian {worst:.3e} m3)")
    return mesh


def prism_mesh(width_m: float, depth_m: float, height_m: float, cells_x: int, cells_y: int, cells_z: int) -> SpecimenMesh:
    """Uniform tensor mesh of the prism [0, W] x [0, D] x [0, H].

    Parameters
    ----------
    width_m, depth_m, height_m : float
        Sides (m).
    cells_x, cells_y, cells_z : int
        Elements along each side (>= 1).

    Returns
    -------
    SpecimenMesh
        The mesh and its section area W D (m^2).
    """
    shape = SpecimenShape.prism(width_m, depth_m, height_m)
    for name, value in (("cells_x", cells_x), ("cells_y", cells_y), ("cells_z", cells_z)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} = {value!r} is not allowed: an integer >= 1 [unit: dimensionless]")
    axes = [np.linspace(0.0, s, n + 1) for s, n in ((width_m, cells_x), (depth_m, cells_y), (height_m, cells_z))]
    mesh = _checked(MeshHex.init_tensor(*axes))
    cells = {"x": int(cells_x), "y": int(cells_y), "z": int(cells_z)}
    return SpecimenMesh(mesh, shape, (width_m / 2, depth_m / 2), width_m * depth_m, cells)


def disk_quads(radius_m: float, cells_core: int, cells_ring: int) -> tuple[np.ndarray, np.ndarray]:
    """O-grid of the disk: a square core and four ring blocks whose outer nodes lie on the circle.

    The core [-s, s]^2, s = ``CORE_HALF_WIDTH`` R, has cells_core^2 cells; each ring block joins a core edge to a
    quarter of the circle with cells_ring radial cells, the outer nodes at equal angles.

    Parameters
    ----------
    radius_m : float
        Radius R (m).
    cells_core : int
        Cells per side of the core.
    cells_ring : int
        Radial cells of the ring.

    Returns
    -------
    points : ndarray (2, n)
        Node coordinates (m).
    quads : ndarray of int (nquads, 4)
        Counter-clockwise quadrilaterals.
    """
    s = CORE_HALF_WIDTH * radius_m
    g = np.linspace(-s, s, cells_core + 1)
    blocks = [np.array(np.meshgrid(g, g, indexing="ij"))]  # (2, i along x, j along y)
    t = np.linspace(-1.0, 1.0, cells_core + 1)
    inner = np.array([np.full_like(t, s), s * t])
    outer = radius_m * np.array([np.cos(t * np.pi / 4), np.sin(t * np.pi / 4)])
    r = np.linspace(0.0, 1.0, cells_ring + 1)
    ring = inner[:, None, :] + (outer - inner)[:, None, :] * r[None, :, None]  # (2, i radial, j counter-clockwise)
    quarter = np.array([[0.0, -1.0], [1.0, 0.0]])
    for k in range(4):
        blocks.append(np.einsum("ab,bij->aij", np.linalg.matrix_power(quarter, k), ring))
    points, quads, start = [], [], 0
    for b in blocks:
        ni, nj = b.shape[1:]
        index = start + np.arange(ni * nj).reshape(ni, nj)
        quads.append(np.stack([index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:]], axis=-1).reshape(-1, 4))
        points.append(b.reshape(2, -1))
        start += ni * nj
    points, quads = np.hstack(points), np.vstack(quads)
    # merge the nodes the blocks share
    first = np.array([min(n) for n in cKDTree(points.T).query_ball_point(points.T, 1e-9 * radius_m)])
    keep, new = np.unique(first, return_inverse=True)
    return points[:, keep], new[quads]


def quad_areas(points: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Signed areas of straight-edged quadrilaterals (shoelace); positive when counter-clockwise.

    Parameters
    ----------
    points : ndarray (2, n)
        Node coordinates (m).
    quads : ndarray of int (nquads, 4)
        The quadrilaterals.

    Returns
    -------
    ndarray (nquads,)
        Areas (m^2).
    """
    x, y = points[0, quads], points[1, quads]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)


def cylinder_mesh(diameter_m: float, height_m: float, cells_core: int = 8, cells_ring: int | None = None,
                  cells_height: int | None = None) -> SpecimenMesh:
    """Hexahedral cylinder, axis x = y = 0, bottom at z = 0.

    Parameters
    ----------
    diameter_m, height_m : float
        Diameter D and height H (m).
    cells_core : int
        Cells per side of the square core (even, >= 2); 4 cells_core around the circumference.
    cells_ring : int, optional
        Radial cells of the ring (default cells_core / 2: cells of the core's size).
    cells_height : int, optional
        Layers (default: elements as tall as a core cell is wide, R / cells_core).

    Returns
    -------
    SpecimenMesh
        The mesh and the area of its inscribed polygon section (m^2).
    """
    shape = SpecimenShape.cylinder(diameter_m, height_m)
    if not isinstance(cells_core, (int, np.integer)) or cells_core < 2 or cells_core % 2:
        raise ValueError(f"cells_core = {cells_core!r} is not allowed: an even integer >= 2 [unit: dimensionless]")
    cells_ring = cells_core // 2 if cells_ring is None else cells_ring
    radius = diameter_m / 2
    if cells_height is None:
        cells_height = max(1, round(height_m / (2 * CORE_HALF_WIDTH * radius / cells_core)))
    for name, value in (("cells_ring", cells_ring), ("cells_height", cells_height)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} = {value!r} is not allowed: an integer >= 1 [unit: dimensionless]")
    points, quads = disk_quads(radius, cells_core, cells_ring)
    areas = quad_areas(points, quads)
    if areas.min() <= 0:
        raise RuntimeError("disk O-grid has a clockwise or degenerate quadrilateral")
    z = np.linspace(0.0, height_m, cells_height + 1)
    n2 = points.shape[1]
    p = np.vstack([np.tile(points, cells_height + 1), np.repeat(z, n2)])
    corner = {(0, 0): 0, (1, 0): 1, (1, 1): 2, (0, 1): 3}  # quad vertex at lattice offset (a, b)
    layers = np.arange(cells_height)
    t = np.array([
        (quads[:, corner[(a, b)]][:, None] + (layers + c)[None, :] * n2).ravel() for a, b, c in _OFFSETS
    ])
    mesh = _checked(MeshHex(p, t))
    cells = {"core": int(cells_core), "ring": int(cells_ring), "height": int(cells_height),
             "around": 4 * int(cells_core), "across": int(cells_core + 2 * cells_ring)}
    return SpecimenMesh(mesh, shape, (0.0, 0.0), float(areas.sum()), cells)


def specimen_mesh(shape: SpecimenShape, cells_across: int = 8) -> SpecimenMesh:
    """Mesh of a shape with ``cells_across`` elements of size h across its smallest lateral dimension.

    Prism: cells along each side = round(side / h), at least 1. Cylinder: cells_core = 2 ceil(cells_across / 4),
    ring cells_core / 2, so the diameter has 4 ceil(cells_across / 4) cells; layers of height h.

    Parameters
    ----------
    shape : SpecimenShape
        The specimen.
    cells_across : int
        Elements across (>= 1).

    Returns
    -------
    SpecimenMesh
        The mesh.
    """
    if not isinstance(cells_across, (int, np.integer)) or cells_across < 1:
        raise ValueError(f"cells_across = {cells_across!r} is not allowed: an integer >= 1 [unit: dimensionless]")
    h = shape.lateral_min_m / cells_across
    if shape.kind == "prism":
        n = [max(1, round(s / h)) for s in (shape.width_m, shape.depth_m, shape.height_m)]
        return prism_mesh(shape.width_m, shape.depth_m, shape.height_m, *n)
    core = 2 * math.ceil(cells_across / 4)
    h = shape.diameter_m / (2 * core)
    return cylinder_mesh(shape.diameter_m, shape.height_m, core, core // 2, max(1, round(shape.height_m / h)))


def lateral_vertices(specimen: SpecimenMesh) -> np.ndarray:
    """Vertices on the side surface (boundary facets that are not in a contact plane).

    Parameters
    ----------
    specimen : SpecimenMesh
        The mesh.

    Returns
    -------
    ndarray of bool (nvertices,)
        True on the side surface.
    """
    mesh = specimen.mesh
    facets = mesh.facets[:, mesh.boundary_facets()]
    z = mesh.p[2, facets]
    side = np.ptp(z, axis=0) > 1e-9 * specimen.height_m
    out = np.zeros(mesh.nvertices, dtype=bool)
    out[facets[:, side].ravel()] = True
    return out


def singular_vertices(specimen: SpecimenMesh, condition: str, mu: float | None) -> np.ndarray:
    """Contact-face perimeter vertices of a laterally restrained face, where the elastic stress is singular.

    As ``fem.study.singular_vertices`` for the cube: fixed faces, and Coulomb faces with mu > 0.

    Parameters
    ----------
    specimen : SpecimenMesh
        The mesh.
    condition : str
        The platen condition.
    mu : float or None
        The Coulomb coefficient (1).

    Returns
    -------
    ndarray of bool (nvertices,)
        True where singular.
    """
    z = specimen.mesh.p[2]
    bottom = np.isclose(z, 0.0, atol=1e-9 * specimen.height_m)
    top = np.isclose(z, specimen.height_m, atol=1e-9 * specimen.height_m)
    restrained = {
        "fixed": (True, True),
        "top-frictionless": (True, False),
        "both-frictionless": (False, False),
        "coulomb": (bool(mu and mu > 0),) * 2,
    }[condition]
    return lateral_vertices(specimen) & ((bottom & restrained[0]) | (top & restrained[1]))


@dataclass
class SpecimenSolution:
    """One specimen under one platen condition (SI; forces and platen stresses positive in compression).

    Nodal arrays are per mesh vertex (``system.cube.mesh.p``). The onset
    stresses are the platen stress / max failure index (the elastic index
    scales with the load): over all vertices off the singular edges, and over
    the mid-height section (the layer of vertices nearest z = H/2).
    """

    shape: SpecimenShape
    condition: str
    mu: float | None
    strain: float
    system: ElasticSystem
    solution: PlatenSolution
    reaction_N: float
    area_m2: float
    nominal_area_m2: float
    stress_Pa: np.ndarray
    failure_index: np.ndarray
    singular: np.ndarray
    onset_stress_Pa: float
    onset_point_m: np.ndarray
    mid_height_onset_stress_Pa: float
    contact_iterations: int
    linear_iterations: int
    timings_s: dict = field(default_factory=dict)

    @property
    def platen_displacement_m(self) -> float:
        return self.strain * self.shape.height_m

    @property
    def platen_stress_Pa(self) -> float:
        """Reaction over the discretised section area (Pa)."""
        return self.reaction_N / self.area_m2

    @property
    def apparent_modulus_Pa(self) -> float:
        """(reaction / area) / (platen travel / height) (Pa); E itself for frictionless platens."""
        return self.platen_stress_Pa / self.strain

    def summary(self) -> dict:
        """Scalars of the run, keys with units (JSON-ready).

        Returns
        -------
        dict
            Shape, condition, material, platen force (N), areas (m^2), stresses (Pa), the apparent modulus (Pa) and
            its ratio to E, iterations and timings (s).
        """
        return {
            "shape": self.shape.model_dump(), "condition": self.condition, "mu": self.mu,
            "E_Pa": self.system.E_Pa, "nu": self.system.nu, "strain": self.strain,
            "platen_displacement_m": self.platen_displacement_m, "cells": self.system.cube.cells,
            "elements": int(self.system.cube.mesh.nelements), "reaction_N": self.reaction_N,
            "area_m2": self.area_m2, "nominal_area_m2": self.nominal_area_m2,
            "platen_stress_Pa": self.platen_stress_Pa, "apparent_modulus_Pa": self.apparent_modulus_Pa,
            "apparent_modulus_over_E": self.apparent_modulus_Pa / self.system.E_Pa,
            "onset_stress_Pa": self.onset_stress_Pa, "onset_point_m": self.onset_point_m.tolist(),
            "mid_height_onset_stress_Pa": self.mid_height_onset_stress_Pa,
            "contact_iterations": self.contact_iterations, "linear_iterations": self.linear_iterations,
            "timings_s": dict(self.timings_s),
        }


@lru_cache(maxsize=4)
def _system(shape: SpecimenShape, cells_across: int, E_Pa: float, nu: float) -> tuple[ElasticSystem, float]:
    start = time.perf_counter()
    system = assemble(specimen_mesh(shape, cells_across), E_Pa, nu)
    return system, time.perf_counter() - start


def solve_specimen(
    shape: SpecimenShape,
    E_Pa: float,
    nu: float,
    condition: str,
    mu: float | None = None,
    *,
    cells_across: int = 8,
    strain: float = 1e-3,
    failure: FailureCriterion | None = None,
    method: str = "auto",
    contact_tol: float = 1e-9,
    contact_max_iter: int = 2000,
) -> SpecimenSolution:
    """Solve a linear-elastic specimen for a platen travel strain x H under one platen condition.

    The stiffness of the last four (shape, cells_across, E, nu) is kept, so sweeps over conditions and mu assemble
    once.

    Parameters
    ----------
    shape : SpecimenShape
        The specimen.
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).
    condition : str
        One of ``fem.params.PLATEN_CONDITIONS``.
    mu : float, optional
        Coulomb coefficient (1), required for and only used by ``coulomb``.
    cells_across : int
        Elements across (:func:`specimen_mesh`).
    strain : float
        Platen travel over the height (1).
    failure : FailureCriterion, optional
        Default ``FailureCriterion()`` (UCS 33 MPa, phi 30 deg).
    method : str
        Linear solver (``direct`` pays off for Coulomb friction: factorised once for all iterations).
    contact_tol : float
        Relative tolerance of the Coulomb iteration (1).
    contact_max_iter : int
        Its iteration limit.

    Returns
    -------
    SpecimenSolution
        Stresses (Pa), the platen force (N), the failure index and the onset stresses (Pa).
    """
    if condition not in PLATEN_CONDITIONS:
        raise ValueError(f"condition = '{condition}' is not one of {', '.join(PLATEN_CONDITIONS)}")
    if (condition == "coulomb") != (mu is not None):
        raise ValueError(f"mu = {mu} [unit: dimensionless] is required for and only used by condition = 'coulomb' "
                         f"(got condition = '{condition}')")
    checks = [("E_Pa", E_Pa, E_Pa > 0, "0 < E_Pa", "Pa"), ("nu", nu, -1 < nu < 0.5, "-1 < nu < 0.5", "dimensionless"),
              ("strain", strain, 0 < strain <= 0.05, "0 < strain <= 0.05", "dimensionless"),
              ("mu", mu, mu is None or 0 <= mu <= 1e6, "0 <= mu <= 1e+06", "dimensionless")]
    for name, value, ok, allowed, unit in checks:
        if not ok:
            raise ValueError(f"{name} = {value!r} is not allowed: {allowed} [unit: {unit}]")
    failure = failure or FailureCriterion()
    misses = _system.cache_info().misses
    system, t_assembly = _system(shape, int(cells_across), float(E_Pa), float(nu))
    reused = _system.cache_info().misses == misses
    specimen = system.cube
    start = time.perf_counter()
    solution = solve_condition(system, condition, strain * shape.height_m, mu=mu or 0.0, method=method,
                               contact_tol=contact_tol, contact_max_iter=contact_max_iter)
    t_solve = time.perf_counter() - start
    start = time.perf_counter()
    reaction = -reactions(system, solution.u)["top_z_N"]
    stress = nodal_stress(system, solution.u)
    index, _ = failure_index(principal_stresses(stress), failure)
    singular = singular_vertices(specimen, condition, mu)
    platen_stress = reaction / specimen.section_area_m2
    regular = np.flatnonzero(~singular)
    hottest = regular[np.argmax(index[regular])]
    dz = np.abs(specimen.mesh.p[2] - shape.height_m / 2)
    middle = np.flatnonzero(dz <= dz.min() + 1e-9 * shape.height_m)
    t_post = time.perf_counter() - start
    return SpecimenSolution(
        shape=shape, condition=condition, mu=mu, strain=strain, system=system, solution=solution,
        reaction_N=reaction, area_m2=specimen.section_area_m2, nominal_area_m2=shape.nominal_area_m2,
        stress_Pa=stress, failure_index=index, singular=singular,
        onset_stress_Pa=platen_stress / float(index[hottest]), onset_point_m=specimen.mesh.p[:, hottest].copy(),
        mid_height_onset_stress_Pa=platen_stress / float(index[middle].max()),
        contact_iterations=int(solution.contact.get("iterations", 0)),
        linear_iterations=int(sum(s.iterations for s in solution.solves)),
        timings_s={"assembly": 0.0 if reused else t_assembly, "solve": t_solve, "post": t_post},
    )
