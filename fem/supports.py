"""The platen conditions as held dofs, for every solver (Yu, Tung & Weng 2008, section 4.1).

:func:`held_dofs` is the one place that turns a platen condition (``fixed``, ``top-frictionless``,
``both-frictionless``, ``coulomb``) into the dofs the platens hold and their values; the elastic solver
(:mod:`fem.platens`) and the damage and plastic solvers (through :func:`supports`) all use it. The Coulomb platens'
stick spring and its two defaults are here too. The conditions are described in docs/fem.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from .elasticity import ElasticSystem
from .gauss_points import GaussPointOperator
from .params import PLATEN_CONDITIONS

@dataclass(frozen=True)
class ContactFaces:
    """Displacement points on the two contact faces and their dofs (columns x, y, z)."""

    bottom: np.ndarray  # (npts, 3) dofs
    top: np.ndarray

    @classmethod
    def of(cls, system: ElasticSystem) -> ContactFaces:
        """The displacement points of a system on the planes z = 0 and z = height.

        Parameters
        ----------
        system : ElasticSystem
            The assembled specimen.

        Returns
        -------
        ContactFaces
            Their dofs (npts, 3) per face.
        """
        return cls(system.dofs_on_plane(2, 0.0).T, system.dofs_on_plane(2, system.cube.height_m).T)

    @property
    def both(self) -> np.ndarray:
        """(npts, 3) dofs of the bottom face's points, then the top face's."""
        return np.vstack([self.bottom, self.top])


def normal_prescription(faces: ContactFaces, delta_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The z-dofs of both contact faces and their prescribed values.

    Parameters
    ----------
    faces : ContactFaces
        The contact faces.
    delta_m : float
        Platen shortening (m); negative: extension.

    Returns
    -------
    dofs : ndarray of int
        z-dofs of the bottom face, then of the top face.
    values : ndarray
        0 at the bottom, -delta at the top (m).
    """
    dofs = np.concatenate([faces.bottom[:, 2], faces.top[:, 2]])
    values = np.concatenate([np.zeros(len(faces.bottom)), np.full(len(faces.top), -delta_m)])
    return dofs, values


def rigid_mode_support(system: ElasticSystem) -> np.ndarray:
    """Three dofs that remove the in-plane rigid modes without carrying load.

    x and y at the bottom point nearest the loading axis, y at its nearest +x neighbour on the same line
    y = const: a statically determinate support on any mesh.

    Parameters
    ----------
    system : ElasticSystem
        The assembled specimen.

    Returns
    -------
    ndarray of int (3,)
        The three dofs.
    """
    L = system.cube.height_m
    pts = system.locations
    on_bottom = np.flatnonzero(np.isclose(pts[2], 0.0, atol=1e-9 * L))
    centre = np.array([*system.cube.axis_m, 0.0])
    d = np.linalg.norm(pts[:, on_bottom] - centre[:, None], axis=0)
    a = on_bottom[np.argmin(d)]
    along_x = on_bottom[(np.abs(pts[1, on_bottom] - pts[1, a]) < 1e-9 * L) & (pts[0, on_bottom] > pts[0, a] + 1e-9 * L)]
    b = along_x[np.argmin(pts[0, along_x])]
    dofs = system.component_dofs
    return np.array([dofs[0, a], dofs[1, a], dofs[1, b]])


@dataclass(frozen=True)
class HeldDofs:
    """The dofs a platen condition holds: the z-dofs of both faces, then the lateral ones held at zero."""

    bc: str
    faces: ContactFaces
    normal: np.ndarray  # z-dofs of the bottom face, then of the top face
    lateral: np.ndarray  # in-plane dofs held at zero

    @property
    def dofs(self) -> np.ndarray:
        """All held dofs: ``normal``, then ``lateral``."""
        return np.concatenate([self.normal, self.lateral])

    def normal_values(self, delta_m: float) -> np.ndarray:
        """Values of ``normal``: 0 at the bottom, -delta at the top.

        Parameters
        ----------
        delta_m : float
            Platen shortening (m; negative: extension).

        Returns
        -------
        ndarray
            Displacements (m).
        """
        return normal_prescription(self.faces, delta_m)[1]

    def values(self, delta_m: float) -> np.ndarray:
        """Values of ``dofs``: the normal ones, then zeros for the lateral ones.

        Parameters
        ----------
        delta_m : float
            Platen shortening (m; negative: extension).

        Returns
        -------
        ndarray
            Displacements (m).
        """
        return np.concatenate([self.normal_values(delta_m), np.zeros(self.lateral.size)])


def held_dofs(system: ElasticSystem, bc: str) -> HeldDofs:
    """The dofs platen condition ``bc`` holds.

    Both platens hold the z-dofs of their face (the bottom at 0, the top at -delta). Laterally: ``fixed`` holds x
    and y of both faces, ``top-frictionless`` those of the bottom face, ``both-frictionless`` and ``coulomb`` the
    three dofs of :func:`rigid_mode_support` (the Coulomb platens' friction acts on top of them: a stick spring per
    point in the damage and plastic solvers; the ADMM of :func:`fem.platens.solve_coulomb` holds only ``normal``).

    Parameters
    ----------
    system : ElasticSystem
        The assembled specimen.
    bc : str
        One of ``fem.params.PLATEN_CONDITIONS``.

    Returns
    -------
    HeldDofs
        The held dofs and, through ``values``, their values (m).

    Raises
    ------
    ValueError
        For an unknown ``bc``.
    """
    faces = ContactFaces.of(system)
    if bc == "fixed":
        lateral = np.concatenate([faces.bottom[:, :2].ravel(), faces.top[:, :2].ravel()])
    elif bc == "top-frictionless":
        lateral = faces.bottom[:, :2].ravel()
    elif bc in ("both-frictionless", "coulomb"):
        lateral = rigid_mode_support(system)
    else:
        raise ValueError(f"bc = '{bc}' is not one of {', '.join(PLATEN_CONDITIONS)}")
    normal, _ = normal_prescription(faces, 0.0)
    return HeldDofs(bc, faces, normal, lateral)


@dataclass
class Supports:
    """Held dofs of a platen condition, the free-dof part of a Gauss-point operator's K, and the Coulomb points."""

    held: HeldDofs
    prescribed: np.ndarray  # held.dofs
    top_z: np.ndarray
    bottom_z: np.ndarray
    free: np.ndarray
    Kff: sparse.csr_matrix
    ff_slots: np.ndarray  # slots of K.data that make Kff.data
    faces: ContactFaces
    friction_dofs: np.ndarray | None = None  # (npts, 2) tangential dofs with a stick spring (coulomb)
    friction_normal_dofs: np.ndarray | None = None  # (npts,) their z dofs
    friction_diag: np.ndarray | None = None  # (npts, 2) position of the tangential dofs' diagonal in Kff.data
    normal_sign: np.ndarray | None = None  # +1 bottom, -1 top: compressive normal force = sign * reaction_z

    def values(self, delta_m: float) -> np.ndarray:
        """Values of ``prescribed`` (:meth:`HeldDofs.values`).

        Parameters
        ----------
        delta_m : float
            Platen shortening (m; negative: extension).

        Returns
        -------
        ndarray
            Displacements (m).
        """
        return self.held.values(delta_m)

    def stick_stiffness(self, system: ElasticSystem, factor: float) -> float:
        """The Coulomb points' stick-spring stiffness.

        Parameters
        ----------
        system : ElasticSystem
            The assembled specimen (its elastic K).
        factor : float
            Stiffness in units of the mean diagonal of K at the tangential contact dofs (1):
            ``fem.params.STICK_PENALTY_DAMAGE`` or ``STICK_PENALTY_PLASTIC`` by default.

        Returns
        -------
        float
            The spring stiffness (N/m).
        """
        return factor * float(system.K.diagonal()[self.friction_dofs].mean())


def supports(op: GaussPointOperator, bc: str) -> Supports:
    """Held and free dofs of platen condition ``bc`` (:func:`held_dofs`) on the pattern of ``op.K``.

    Parameters
    ----------
    op : GaussPointOperator
        The operators whose secant matrix pattern is split.
    bc : str
        One of ``fem.params.PLATEN_CONDITIONS``.

    Returns
    -------
    Supports
        The dof sets, the free-free block ``Kff`` with the slots of ``op.K`` that fill it, and for ``coulomb`` the
        contact points' tangential dofs (those not held by the rigid-mode support) with their z-dofs.
    """
    system = op.system
    held = held_dofs(system, bc)
    faces = held.faces
    prescribed = held.dofs
    N = op.K.shape[0]
    is_free = np.ones(N, dtype=bool)
    is_free[prescribed] = False
    free = np.flatnonzero(is_free)
    position = np.full(N, -1)
    position[free] = np.arange(free.size)
    rows = np.repeat(np.arange(N), np.diff(op.K.indptr))
    cols = op.K.indices
    ff = is_free[rows] & is_free[cols]
    indptr = np.concatenate([[0], np.cumsum(np.bincount(position[rows[ff]], minlength=free.size))])
    Kff = sparse.csr_matrix((np.zeros(ff.sum()), position[cols[ff]].astype(np.int32), indptr),
                            shape=(free.size, free.size))
    out = Supports(held, prescribed, faces.top[:, 2], faces.bottom[:, 2], free, Kff, np.flatnonzero(ff), faces)
    if bc == "coulomb":
        pts = faces.both
        keep = np.all(is_free[pts[:, :2]], axis=1)  # the support's points are held anyway
        out.friction_dofs = pts[keep][:, :2]
        p = position[out.friction_dofs]
        diag = np.empty(p.shape, dtype=np.int64)
        for idx in np.ndindex(p.shape):
            r = p[idx]
            start, stop = Kff.indptr[r], Kff.indptr[r + 1]
            diag[idx] = start + np.flatnonzero(Kff.indices[start:stop] == r)[0]
        out.friction_diag = diag
        out.normal_sign = np.where(np.arange(len(pts))[keep] < len(faces.bottom), 1.0, -1.0)
        out.friction_normal_dofs = pts[keep][:, 2]
    return out
