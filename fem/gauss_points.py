"""Strains and secant stiffness at the Gauss points of trilinear hexahedra, for the damage and plastic solvers.

scikit-fem gives, once, the strain of each element dof at each 2x2x2 Gauss point and each point's elastic
stiffness contribution; a material state then only rescales them and scatters into a fixed sparse pattern, with no
per-iteration assembly loop (docs/fem.md, "The incremental solvers").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from skfem import Basis

from .elasticity import ElasticSystem, elastic_stress, translates_of_first

TRILINEAR_DOFS = 24
"""Dofs per trilinear hexahedron (8 vertices x 3 components)."""


class ElementOrderError(ValueError):
    """The system's elements are not trilinear hexahedra (``order = 1``), which the Gauss-point operators need."""

    def __init__(self, dofs_per_element: int):
        self.dofs_per_element = dofs_per_element
        super().__init__(f"needs trilinear hexahedra (order = 1, {TRILINEAR_DOFS} dofs per element); "
                         f"got {dofs_per_element} dofs per element")


@dataclass
class GaussPointOperator:
    """Strain and secant-stiffness operators of a hexahedral mesh at its Gauss points.

    On a uniform tensor mesh (every element a translate of element 0) the operators of element 0 serve all
    (``strain_of_dof`` (24, nq, 3, 3), ``point_stiffness`` (nq, 576), ``weights`` (nq,)); on any other mesh (the
    O-grid cylinder of ``fem.specimens``) each element has its own, with a leading element axis.
    """

    system: ElasticSystem
    strain_of_dof: np.ndarray  # ([nelems,] 24, nq, 3, 3): strain at each Gauss point of a unit value of each dof
    point_stiffness: np.ndarray  # ([nelems,] nq, 24 * 24): elastic stiffness contribution of each Gauss point (N/m)
    dofs: np.ndarray  # (24, nelems) global dofs of each element
    slot: np.ndarray  # csr data slot of each (local entry, element) pair
    K: sparse.csr_matrix  # the secant matrix, data overwritten by assemble
    weights: np.ndarray  # ([nelems,] nq) Gauss weight x det J of each point (m^3)

    @classmethod
    def of(cls, system: ElasticSystem) -> GaussPointOperator:
        """The operators of an assembled system.

        Parameters
        ----------
        system : ElasticSystem
            Mesh, basis and elastic constants (trilinear hexahedra, ``order = 1``).

        Returns
        -------
        GaussPointOperator
            Its operators, shared by all elements on a uniform tensor mesh (``translates_of_first``).

        Raises
        ------
        ElementOrderError
            Where the elements are not trilinear.
        """
        basis = system.basis
        if basis.Nbfun != TRILINEAR_DOFS:
            raise ElementOrderError(basis.Nbfun)
        uniform = translates_of_first(system.cube.mesh)
        elements = np.array([0]) if uniform else np.arange(system.cube.mesh.t.shape[1])
        own = Basis(system.cube.mesh, basis.elem, quadrature=(basis.X, basis.W), elements=elements)
        grads = np.stack([own.basis[a][0].grad for a in range(len(own.basis))])  # (24, 3, 3, nel, nq)
        strain = 0.5 * (grads + grads.transpose(0, 2, 1, 3, 4))
        strain = strain.transpose(3, 0, 4, 1, 2)  # (nel, 24, nq, 3, 3)
        dx = np.asarray(own.dx, dtype=float)  # (nel, nq) weight x det J (m^3)
        stress = elastic_stress(strain, system.E_Pa, system.nu)
        point_stiffness = np.einsum("eaqij,ebqij,eq->eqab", stress, strain, dx).reshape(*dx.shape, -1)
        dofs = basis.element_dofs
        n = dofs.shape[0]
        N = basis.N
        rows = np.repeat(dofs, n, axis=0).ravel()
        cols = np.tile(dofs, (n, 1)).ravel()
        keys, slot = np.unique(rows * N + cols, return_inverse=True)
        indptr = np.concatenate([[0], np.cumsum(np.bincount(keys // N, minlength=N))])
        K = sparse.csr_matrix((np.zeros(keys.size), (keys % N).astype(np.int32), indptr), shape=(N, N))
        if uniform:
            strain, point_stiffness, dx = strain[0], point_stiffness[0], dx[0]
        return cls(system, strain, point_stiffness, dofs, slot.reshape(rows.size), K, dx)

    @property
    def uniform(self) -> bool:
        """Whether one element's operators serve all (a uniform tensor mesh)."""
        return self.strain_of_dof.ndim == 4

    @property
    def element_size_m(self) -> float | np.ndarray:
        """Crack-band element size (m): the cube root of the element volume; on a non-uniform mesh (nelems, 1)."""
        volume = self.weights.sum(axis=-1)
        return float(volume) ** (1 / 3) if self.uniform else (volume ** (1 / 3))[:, None]

    @property
    def nelems(self) -> int:
        """Number of elements."""
        return self.dofs.shape[1]

    @property
    def npoints(self) -> int:
        """Gauss points per element."""
        return self.point_stiffness.shape[-2]

    def strain(self, u: np.ndarray) -> np.ndarray:
        """Small strain at every Gauss point.

        Parameters
        ----------
        u : ndarray (ndofs,)
            Displacement (m).

        Returns
        -------
        ndarray (nelems, nq, 3, 3)
            Strain (1).
        """
        return point_strains(self.strain_of_dof, self.dofs, u)

    def assemble(self, integrity: np.ndarray) -> sparse.csr_matrix:
        """Secant stiffness sum_q (1 - d_q) K_q.

        Parameters
        ----------
        integrity : ndarray (nelems, nq)
            1 - d at every Gauss point (1).

        Returns
        -------
        scipy.sparse.csr_matrix
            ``K`` (N/m), its data overwritten.
        """
        if self.uniform:
            values = self.point_stiffness.T @ integrity.T  # (24*24, nelems), the layout of ``slot``
        else:
            values = np.einsum("eqk,eq->ke", self.point_stiffness, integrity, optimize=True)
        return self.scatter(values)

    def scatter(self, values: np.ndarray) -> sparse.csr_matrix:
        """Element matrix entries summed into ``K``.

        Parameters
        ----------
        values : ndarray (576, nelems)
            Entries (N/m) in the layout of ``slot``.

        Returns
        -------
        scipy.sparse.csr_matrix
            ``K`` (N/m), its data overwritten.
        """
        self.K.data[:] = np.bincount(self.slot, weights=values.ravel(), minlength=self.K.data.size)
        return self.K


def point_strains(strain_of_dof: np.ndarray, dofs: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Strain at the Gauss points of a displacement, from the strain of each element dof.

    Parameters
    ----------
    strain_of_dof : ndarray (24, nq, 3, 3) or (nelems, 24, nq, 3, 3)
        Strain (1 per m of dof displacement) of each element dof, shared by every element of a uniform mesh or
        per element.
    dofs : ndarray (24, nelems)
        Global dofs of each element.
    u : ndarray (ndofs,)
        Displacement (m).

    Returns
    -------
    ndarray (nelems, nq, 3, 3)
        Strain (1).
    """
    if strain_of_dof.ndim == 5:
        return np.einsum("eaqij,ae->eqij", strain_of_dof, u[dofs], optimize=True)
    n, nq = strain_of_dof.shape[:2]
    eps = strain_of_dof.reshape(n, -1).T @ u[dofs]  # (nq*9, nelems)
    return eps.T.reshape(-1, nq, 3, 3)
