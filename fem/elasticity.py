"""Isotropic linear elasticity: the moduli, the deviator, stiffness assembly and nodal stresses.

The one place for the elastic constants of E and nu (Lame, shear and bulk moduli, C : eps) and the deviator,
which the damage and plasticity laws build on; stiffness assembly by scikit-fem on any
:class:`~fem.mesh.SpecimenGeometry`; nodal stresses as CalculiX/Abaqus average them (docs/fem.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import sparse
from skfem import Basis, ElementHex1, ElementHex2, ElementVector, asm
from skfem.models.elasticity import lame_parameters, linear_elasticity

from .linsolve import rigid_body_modes
from .mesh import SpecimenGeometry


@dataclass
class ElasticSystem:
    """The assembled stiffness K (N/m) of one mesh, material and element order."""

    cube: SpecimenGeometry
    basis: Basis
    K: sparse.csr_matrix
    E_Pa: float
    nu: float

    @cached_property
    def component_dofs(self) -> np.ndarray:
        """(3, n) dof numbers of u_x, u_y, u_z at the boundary points (``get_dofs()`` takes the boundary
        facets), ordered like ``locations``."""
        return np.array([self.basis.get_dofs().all(f"u^{c + 1}") for c in range(3)])

    @cached_property
    def locations(self) -> np.ndarray:
        """(3, npoints) coordinates (m) of the boundary displacement points (vertices, mid-edges... for Hex27)."""
        locs = self.basis.doflocs[:, self.component_dofs]
        if not (np.allclose(locs[:, 0], locs[:, 1]) and np.allclose(locs[:, 0], locs[:, 2])):
            raise RuntimeError("component dofs of the vector basis are not aligned by location")
        return locs[:, 0]

    @cached_property
    def rigid_body_modes(self) -> np.ndarray:
        """(ndofs, 6) rigid translations and rotations of all dofs: the near-null space for AMG."""
        components = np.array(self.basis.split_indices())  # (3, npoints): u_x, u_y, u_z of every point
        locs = self.basis.doflocs[:, components]
        if not (np.allclose(locs[:, 0], locs[:, 1]) and np.allclose(locs[:, 0], locs[:, 2])):
            raise RuntimeError("component dofs of the vector basis are not aligned by location")
        return rigid_body_modes(locs[:, 0], components, self.K.shape[0])

    def dofs_on_plane(self, axis: int, value_m: float) -> np.ndarray:
        """Dofs of the displacement points on a coordinate plane.

        Parameters
        ----------
        axis : int
            0, 1 or 2 (x, y, z).
        value_m : float
            The plane x_axis = value_m (m).

        Returns
        -------
        ndarray of int (3, n)
            Their u_x, u_y and u_z dofs.
        """
        on = np.isclose(self.locations[axis], value_m, atol=1e-9 * self.cube.height_m)
        return self.component_dofs[:, on]

    def nodal_displacement(self, u: np.ndarray) -> np.ndarray:
        """Displacement at the mesh vertices.

        Parameters
        ----------
        u : ndarray (ndofs,)
            Displacement dofs (m).

        Returns
        -------
        ndarray (3, nvertices)
            Displacement (m).
        """
        return u[self.basis.nodal_dofs]


def lame_constants(E_Pa: float, nu: float) -> tuple[float, float]:
    """Lame constants of an isotropic material (scikit-fem's ``lame_parameters``).

    Parameters
    ----------
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).

    Returns
    -------
    lam, mu : float
        lambda = E nu / ((1 + nu)(1 - 2 nu)) and the shear modulus mu = E / (2 (1 + nu)) (Pa).
    """
    return lame_parameters(E_Pa, nu)


def elastic_moduli(E_Pa: float, nu: float) -> tuple[float, float]:
    """Shear and bulk modulus of an isotropic material.

    Parameters
    ----------
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).

    Returns
    -------
    G, K : float
        G = E / (2 (1 + nu)) and K = E / (3 (1 - 2 nu)) (Pa).
    """
    return E_Pa / (2.0 * (1.0 + nu)), E_Pa / (3.0 * (1.0 - 2.0 * nu))


def deviator(t: np.ndarray) -> np.ndarray:
    """Deviatoric part t - tr(t) I / 3 of tensors.

    Parameters
    ----------
    t : ndarray (..., 3, 3)
        Tensors, in any unit.

    Returns
    -------
    ndarray (..., 3, 3)
        Their deviators, in the unit of ``t``.
    """
    return t - (np.trace(t, axis1=-2, axis2=-1) / 3.0)[..., None, None] * np.eye(3)


def elastic_stress(strain: np.ndarray, E_Pa: float, nu: float) -> np.ndarray:
    """Stress C : eps of the isotropic elasticity C of E and nu.

    Parameters
    ----------
    strain : ndarray (..., 3, 3)
        Small-strain tensors (1).
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).

    Returns
    -------
    ndarray (..., 3, 3)
        2 mu eps + lambda tr(eps) I (Pa).
    """
    lam, mu = lame_constants(E_Pa, nu)
    trace = np.trace(strain, axis1=-2, axis2=-1)[..., None, None]
    return 2 * mu * strain + lam * trace * np.eye(3)


def assemble(cube: SpecimenGeometry, E_Pa: float, nu: float, order: int = 1) -> ElasticSystem:
    """Assemble the stiffness matrix of a specimen.

    Where every element is a translate of element 0 (a uniform tensor mesh: the cube, a prism), element 0 is
    assembled and its matrix scattered to all elements (about 20x faster than a full ``asm`` at 20^3; the tests check
    that both agree to round-off). Other meshes (the cylinder) get the full ``asm``.

    Parameters
    ----------
    cube : SpecimenGeometry
        The mesh.
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).
    order : int
        1 trilinear Hex8, 2 triquadratic Hex27.

    Returns
    -------
    ElasticSystem
        The basis and K (N/m).
    """
    basis = _basis(cube, order)
    lam, mu = lame_constants(E_Pa, nu)
    form = linear_elasticity(lam, mu)
    if not translates_of_first(cube.mesh):
        return ElasticSystem(cube, basis, asm(form, basis).tocsr(), E_Pa, nu)
    dofs = basis.element_dofs  # (ndofs per element, nelems)
    Ke = asm(form, Basis(cube.mesh, basis.elem, intorder=2 * order, elements=np.array([0])))
    Ke = Ke[dofs[:, 0]][:, dofs[:, 0]].toarray()
    rows = np.repeat(dofs, dofs.shape[0], axis=0)  # (n*n, nelems): row a*n+b -> dof a
    cols = np.tile(dofs, (dofs.shape[0], 1))
    data = np.broadcast_to(Ke.reshape(-1, 1), rows.shape)
    K = sparse.coo_matrix((data.ravel(), (rows.ravel(), cols.ravel())), shape=(basis.N, basis.N)).tocsr()
    return ElasticSystem(cube, basis, K, E_Pa, nu)


def translates_of_first(mesh) -> bool:
    """Whether every element of ``mesh`` is element 0 shifted by one vector (a uniform tensor mesh).

    Parameters
    ----------
    mesh : skfem.MeshHex
        The hexahedral mesh (vertex coordinates in m).

    Returns
    -------
    bool
        True where each element's vertices are those of element 0 plus one offset (to 1e-9 of the mesh size).
    """
    corners = mesh.p[:, mesh.t]  # (3, 8, nelems)
    offsets = corners - corners[:, :1]
    return bool(np.allclose(offsets, offsets[:, :, :1], rtol=0.0, atol=1e-9 * float(np.ptp(mesh.p))))


def assemble_reference(cube: SpecimenGeometry, E_Pa: float, nu: float, order: int = 1) -> sparse.csr_matrix:
    """Plain scikit-fem assembly over all elements: the check on :func:`assemble`.

    Parameters
    ----------
    cube : SpecimenGeometry
        The mesh.
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).
    order : int
        Element order.

    Returns
    -------
    scipy.sparse.csr_matrix
        K (N/m).
    """
    lam, mu = lame_constants(E_Pa, nu)
    return asm(linear_elasticity(lam, mu), _basis(cube, order)).tocsr()


def _basis(cube: SpecimenGeometry, order: int) -> Basis:
    element = {1: ElementHex1, 2: ElementHex2}[order]()
    return Basis(cube.mesh, ElementVector(element), intorder=2 * order)


def nodal_stress(system: ElasticSystem, u: np.ndarray) -> np.ndarray:
    """Cauchy stress at the vertices: element corner values averaged over the elements sharing each vertex.

    Parameters
    ----------
    system : ElasticSystem
        The assembled specimen.
    u : ndarray (ndofs,)
        Displacement (m).

    Returns
    -------
    ndarray (3, 3, nvertices)
        Stress (Pa).
    """
    mesh = system.cube.mesh
    corners = ElementHex1().doflocs.T  # reference coordinates of the 8 vertices, in mesh.t order
    corner_basis = Basis(mesh, system.basis.elem, quadrature=(corners, np.ones(corners.shape[1])))
    grad = corner_basis.interpolate(u).grad  # (3, 3, nelems, 8): du_i/dx_j at each element corner
    strain = 0.5 * (grad + grad.transpose(1, 0, 2, 3))
    lam, mu = lame_constants(system.E_Pa, system.nu)
    trace = np.einsum("ii...->...", strain)
    stress = 2 * mu * strain + lam * trace * np.eye(3)[:, :, None, None]
    vertex = mesh.t.T  # (nelems, 8) vertex of each corner, same order as the quadrature points
    count = np.bincount(vertex.ravel(), minlength=mesh.nvertices)
    out = np.empty((3, 3, mesh.nvertices))
    for i in range(3):
        for j in range(3):
            out[i, j] = np.bincount(vertex.ravel(), weights=stress[i, j].ravel(), minlength=mesh.nvertices)
    return out / count
