"""Hexahedral tensor mesh of the cube and its named node sets.

The cube occupies [0, L]^3 with z the loading axis; the bottom platen touches
z = 0 and the top platen z = L (DESIGN.md conventions). Other specimens
(``fem.specimens``) follow the same :class:`SpecimenGeometry` protocol, which
is all that assembly and the platen conditions need.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from skfem import MeshHex


class SpecimenGeometry(Protocol):
    """A hexahedral specimen mesh loaded along z between the planes z = 0 and z = ``height_m`` (m)."""

    mesh: MeshHex

    @property
    def height_m(self) -> float: ...

    @property
    def axis_m(self) -> tuple[float, float]:
        """(x, y) of the loading axis (m): the centre of the contact faces."""
        ...


@dataclass(frozen=True)
class CubeMesh:
    """A cells^3 hexahedral mesh of a cube of side ``side_m`` (m)."""

    mesh: MeshHex
    side_m: float
    cells: int

    @property
    def height_m(self) -> float:
        return self.side_m

    @property
    def axis_m(self) -> tuple[float, float]:
        return (self.side_m / 2, self.side_m / 2)

    @property
    def spacing_m(self) -> float:
        return self.side_m / self.cells

    @property
    def grid_index(self) -> np.ndarray:
        """(3, nnodes) integer lattice index (i, j, k) of every mesh vertex."""
        return np.rint(self.mesh.p / self.spacing_m).astype(np.int64)

    def nodes_on_plane(self, axis: int, index: int) -> np.ndarray:
        """Vertices on a lattice plane.

        Parameters
        ----------
        axis : int
            0, 1 or 2 (x, y, z).
        index : int
            The plane x_axis = index h.

        Returns
        -------
        ndarray of int
            Vertex numbers.
        """
        return np.flatnonzero(self.grid_index[axis] == index)

    def nearest_node(self, point_m) -> int:
        """The vertex nearest to a point.

        Parameters
        ----------
        point_m : array_like (3,)
            The point (m).

        Returns
        -------
        int
            Its vertex number.
        """
        d = np.linalg.norm(self.mesh.p - np.asarray(point_m, dtype=float)[:, None], axis=0)
        return int(np.argmin(d))

    def to_lattice(self, nodal: np.ndarray) -> np.ndarray:
        """Rearrange a nodal array onto the lattice.

        Parameters
        ----------
        nodal : ndarray (..., nnodes)
            Values at the vertices, in any unit.

        Returns
        -------
        ndarray (..., n+1, n+1, n+1)
            The values indexed [i, j, k].
        """
        n1 = self.cells + 1
        i, j, k = self.grid_index
        out = np.empty(nodal.shape[:-1] + (n1, n1, n1), dtype=nodal.dtype)
        out[..., i, j, k] = nodal
        return out


def cube_mesh(side_m: float, cells: int) -> CubeMesh:
    """Uniform hexahedral mesh of [0, side_m]^3.

    Parameters
    ----------
    side_m : float
        Cube side (m).
    cells : int
        Elements per edge (>= 1).

    Returns
    -------
    CubeMesh
        The mesh, cells^3 elements.
    """
    if cells < 1:
        raise ValueError(f"cells = {cells} must be >= 1")
    x = np.linspace(0.0, side_m, cells + 1)
    return CubeMesh(MeshHex.init_tensor(x, x, x), side_m, cells)


def nodal_average(vertex: np.ndarray, cell_values: np.ndarray, nvertices: int) -> np.ndarray:
    """Mean of the values of the elements sharing each vertex.

    Parameters
    ----------
    vertex : ndarray of int (8, nelems)
        Vertices of each element (``mesh.t``).
    cell_values : ndarray (nelems,)
        One value per element, in any unit.
    nvertices : int
        Number of mesh vertices.

    Returns
    -------
    ndarray (nvertices,)
        The nodal means, in the unit of ``cell_values``.
    """
    total = np.bincount(vertex.ravel(), weights=np.tile(cell_values, vertex.shape[0]), minlength=nvertices)
    return total / np.bincount(vertex.ravel(), minlength=nvertices)
