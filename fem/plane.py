"""2-D plane-stress and plane-strain model of a square specimen (the DEM's geometry).

It isolates the paper's "dimension simplification" (Yu, Tung & Weng 2008, section 4): the same square, platens and
material as a thin plate (sigma_zz = 0) or an infinitely thick slab (eps_zz = 0), y the loading axis, platens fixed or
frictionless (docs/fem.md, "The 2-D plane model").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import spsolve
from skfem import Basis, ElementQuad1, ElementVector, MeshQuad, asm, condense
from skfem.models.elasticity import linear_elasticity

from .elasticity import lame_constants

PLANE_MODES = ("stress", "strain")
PLANE_PLATENS = ("fixed", "frictionless")


@dataclass
class PlaneResult:
    """Nodal fields (SI) of the plane model at the mesh vertices."""

    mode: str
    platen: str
    points_m: np.ndarray  # (2, n)
    displacement_m: np.ndarray  # (2, n)
    stress_Pa: np.ndarray  # (3, 3, n): in-plane components and sigma_zz (zero in plane stress)
    reaction_force_N: float  # top platen, per the thickness, negative in compression
    E_Pa: float
    nu: float

    @property
    def apparent_modulus_Pa(self) -> float:
        side = float(np.ptp(self.points_m[0]))
        strain = -float(self.displacement_m[1].min()) / side
        return -self.reaction_force_N / side / strain


def plane_lame(E: float, nu: float, mode: str) -> tuple[float, float]:
    """Lame parameters of the 2-D problem.

    Parameters
    ----------
    E : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).
    mode : str
        ``strain`` (the 3-D constants) or ``stress`` (lambda* = 2 lambda mu / (lambda + 2 mu)).

    Returns
    -------
    lam, mu : float
        The constants (Pa).
    """
    lam, mu = lame_constants(E, nu)
    if mode == "stress":
        lam = 2 * lam * mu / (lam + 2 * mu)
    elif mode != "strain":
        raise ValueError(f"mode = {mode!r} is not one of {PLANE_MODES}")
    return lam, mu


def solve_plane(side_m: float, cells: int, E_Pa: float, nu: float, mode: str, platen: str,
                strain: float = 1e-3, thickness_m: float = 1.0) -> PlaneResult:
    """Solve the square under displacement control.

    Parameters
    ----------
    side_m : float
        Side L of the square (m).
    cells : int
        Elements per side.
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).
    mode : str
        ``stress`` or ``strain`` (``PLANE_MODES``).
    platen : str
        ``fixed`` or ``frictionless`` (``PLANE_PLATENS``).
    strain : float
        Nominal strain: the top platen moves down by strain x L (1).
    thickness_m : float
        Thickness (m).

    Returns
    -------
    PlaneResult
        Nodal displacement (m), stress (Pa, element corners averaged at the vertices) and the top platen's
        reaction (N).
    """
    if platen not in PLANE_PLATENS:
        raise ValueError(f"platen = {platen!r} is not one of {PLANE_PLATENS}")
    x = np.linspace(0.0, side_m, cells + 1)
    mesh = MeshQuad.init_tensor(x, x)
    basis = Basis(mesh, ElementVector(ElementQuad1()))
    lam, mu = plane_lame(E_Pa, nu, mode)
    K = asm(linear_elasticity(lam, mu), basis) * thickness_m
    bottom = basis.get_dofs(lambda p: np.isclose(p[1], 0.0))
    top = basis.get_dofs(lambda p: np.isclose(p[1], side_m))
    u = np.zeros(basis.N)
    u[top.all("u^2")] = -strain * side_m
    held = [bottom.all("u^2"), top.all("u^2")]
    if platen == "fixed":
        held += [bottom.all("u^1"), top.all("u^1")]
    else:
        held.append(bottom.all("u^1")[:1])
    D = np.unique(np.concatenate(held))
    u = solve_condensed(K, u, D)
    stress = corner_stress(basis, u, lam, mu, nu if mode == "strain" else 0.0)
    reaction = float((K @ u)[top.all("u^2")].sum())
    return PlaneResult(mode, platen, mesh.p, u[basis.nodal_dofs], stress, reaction, E_Pa, nu)


def solve_condensed(K, u: np.ndarray, D: np.ndarray) -> np.ndarray:
    """The displacement with the free dofs solved for the prescribed ones (direct: the 2-D systems are small).

    Parameters
    ----------
    K : scipy.sparse matrix
        Stiffness (N/m).
    u : ndarray
        Displacement with the prescribed values set (m).
    D : ndarray of int
        Prescribed dofs.

    Returns
    -------
    ndarray
        The solved displacement (m).
    """
    A, b, x, I = condense(K, np.zeros(K.shape[0]), x=u, D=D)
    out = u.copy()
    out[I] = spsolve(A.tocsc(), b)
    return out


def corner_stress(basis: Basis, u: np.ndarray, lam: float, mu: float, nu_zz: float) -> np.ndarray:
    """Stress at the vertices: element corner values averaged; sigma_zz = nu_zz (sxx + syy).

    Parameters
    ----------
    basis : skfem.Basis
        The 2-D vector basis.
    u : ndarray
        Displacement (m).
    lam, mu : float
        Lame constants of the 2-D problem (Pa).
    nu_zz : float
        nu in plane strain, 0 in plane stress (1).

    Returns
    -------
    ndarray (3, 3, nvertices)
        Stress (Pa).
    """
    mesh = basis.mesh
    corners = ElementQuad1().doflocs.T
    grad = Basis(mesh, basis.elem, quadrature=(corners, np.ones(corners.shape[1]))).interpolate(u).grad
    eps = 0.5 * (grad + grad.transpose(1, 0, 2, 3))
    trace = eps[0, 0] + eps[1, 1]
    s2 = 2 * mu * eps + lam * trace * np.eye(2)[:, :, None, None]
    vertex = mesh.t.T.ravel()
    count = np.bincount(vertex, minlength=mesh.nvertices)
    out = np.zeros((3, 3, mesh.nvertices))
    for i in range(2):
        for j in range(2):
            out[i, j] = np.bincount(vertex, s2[i, j].ravel(), minlength=mesh.nvertices) / count
    out[2, 2] = nu_zz * (out[0, 0] + out[1, 1])
    return out
