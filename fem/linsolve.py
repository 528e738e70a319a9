"""Linear solves of K u = f with prescribed displacements: SuperLU, Jacobi-CG or pyamg-CG.

One factory (:func:`make_solver`) for the elastic, contact and damage solvers; ``auto`` picks the direct solver for
small systems. The methods and the measurements behind ``auto`` are in docs/fem.md, "Linear solvers".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pyamg
from scipy import sparse
from scipy.sparse.linalg import LinearOperator, cg, splu

DIRECT_MAX_DOFS = 5_000
"""``auto`` switches from the direct solver to Jacobi-CG above this many free dofs."""

METHODS = ("auto", "direct", "cg", "amg")


class SolverError(RuntimeError):
    """The linear solver did not reach its tolerance."""


@dataclass(frozen=True)
class SolveInfo:
    method: str
    free_dofs: int
    iterations: int
    relative_residual: float


Solve = Callable[[np.ndarray, "np.ndarray | None"], tuple[np.ndarray, int]]


def rigid_body_modes(points_m: np.ndarray, component_dofs: np.ndarray, ndofs: int) -> np.ndarray:
    """Translations and rotations of the displacement points: the near-null space for AMG.

    Parameters
    ----------
    points_m : ndarray (3, npoints)
        Coordinates of the displacement points (m).
    component_dofs : ndarray of int (3, npoints)
        Their u_x, u_y, u_z dofs.
    ndofs : int
        Number of dofs.

    Returns
    -------
    ndarray (ndofs, 6)
        Three translations (1) and three rotations about the centroid (m).
    """
    x, y, z = points_m - points_m.mean(axis=1, keepdims=True)
    ones, zeros = np.ones_like(x), np.zeros_like(x)
    modes = [
        (ones, zeros, zeros), (zeros, ones, zeros), (zeros, zeros, ones),
        (zeros, -z, y), (z, zeros, -x), (-y, x, zeros),
    ]
    B = np.zeros((ndofs, 6))
    for m, mode in enumerate(modes):
        for c in range(3):
            B[component_dofs[c], m] = mode[c]
    return B


def resolve_method(method: str, n: int) -> str:
    """The method ``auto`` stands for, or ``method`` itself.

    Parameters
    ----------
    method : str
        One of ``METHODS``.
    n : int
        Unknowns of the system.

    Returns
    -------
    str
        ``direct`` up to ``DIRECT_MAX_DOFS`` unknowns, else ``cg`` (for ``auto``).

    Raises
    ------
    ValueError
        For an unknown method.
    """
    if method not in METHODS:
        raise ValueError(f"solver = '{method}' is not one of {', '.join(METHODS)}")
    if method == "auto":
        return "direct" if n <= DIRECT_MAX_DOFS else "cg"
    return method


def default_max_iterations(n: int) -> int:
    """CG iteration limit of :func:`make_solver`: 20 n^(1/3) + 200.

    Parameters
    ----------
    n : int
        Unknowns.

    Returns
    -------
    int
        The limit.
    """
    return int(20 * n ** (1 / 3)) + 200


def make_solver(A: sparse.csr_matrix, method: str, tol: float, near_null: np.ndarray | None = None,
                max_iterations: int | None = None) -> tuple[Solve, str]:
    """Prepare repeated solves with the SPD matrix A.

    Parameters
    ----------
    A : scipy.sparse.csr_matrix (n, n)
        The matrix (N/m).
    method : str
        One of ``METHODS`` (``auto`` picks by size, :func:`resolve_method`).
    tol : float
        Relative residual of the iterative methods (1).
    near_null : ndarray (n, 6), optional
        Rigid-body modes for ``amg``.
    max_iterations : int, optional
        CG iteration limit; default :func:`default_max_iterations`.

    Returns
    -------
    solve : callable
        ``solve(b, x0) -> (x, iterations)`` (x in m for b in N; 1 iteration per direct solve); raises
        :class:`SolverError` where CG does not reach ``tol``.
    method : str
        The method used.
    """
    method = resolve_method(method, A.shape[0])
    maxiter = default_max_iterations(A.shape[0]) if max_iterations is None else max_iterations
    if method == "direct":
        lu = splu(A.tocsc())
        return (lambda b, x0=None: (lu.solve(b), 1)), method
    if method == "cg":
        inv_diag = 1.0 / A.diagonal()
        M = LinearOperator(A.shape, matvec=lambda r: inv_diag * r, dtype=float)
    else:
        ml = pyamg.smoothed_aggregation_solver(A, B=near_null, symmetry="symmetric", max_coarse=500, coarse_solver="splu")
        M = ml.aspreconditioner()

    def solve(b: np.ndarray, x0: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        count = [0]

        def tick(_):
            count[0] += 1

        x, status = cg(A, b, x0=x0, rtol=tol, atol=0.0, M=M, maxiter=maxiter, callback=tick)
        if status != 0:
            raise SolverError(f"{method} did not reach relative residual {tol:g} in {count[0]} iterations")
        return x, count[0]

    return solve, method


def solve_once(A: sparse.csr_matrix, b: np.ndarray, method: str, tol: float, near_null: np.ndarray | None = None,
               max_iterations: int | None = None) -> tuple[np.ndarray, int]:
    """One solve A x = b with a fresh :func:`make_solver` (for a matrix that changes between solves).

    Parameters
    ----------
    A, method, tol, near_null, max_iterations
        As for :func:`make_solver`.
    b : ndarray (n,)
        Right-hand side (N).

    Returns
    -------
    x : ndarray (n,)
        The solution (m).
    iterations : int
        CG iterations (1 for a direct solve).
    """
    solve, _ = make_solver(A, method, tol, near_null, max_iterations)
    return solve(b, None)


def solve_with_prescribed(
    K: sparse.csr_matrix,
    f: np.ndarray,
    prescribed: np.ndarray,
    values: np.ndarray,
    method: str,
    tol: float,
    near_null: np.ndarray | None = None,
) -> tuple[np.ndarray, SolveInfo]:
    """Solve K u = f + reactions with u[prescribed] = values.

    Parameters
    ----------
    K : scipy.sparse.csr_matrix
        Stiffness (N/m).
    f : ndarray (ndofs,)
        External forces (N).
    prescribed : ndarray of int
        Held dofs.
    values : ndarray
        Their displacements (m).
    method, tol, near_null
        As for :func:`make_solver` (``near_null`` for all dofs).

    Returns
    -------
    u : ndarray (ndofs,)
        Displacement (m).
    info : SolveInfo
        Method, free dofs, iterations and relative residual.
    """
    n = K.shape[0]
    u = np.zeros(n)
    u[prescribed] = values
    free = np.setdiff1d(np.arange(n), prescribed)
    Kf = K[free]
    Kff = Kf[:, free].tocsr()
    rhs = f[free] - Kf[:, prescribed] @ values
    solve, used = make_solver(Kff, method, tol, None if near_null is None else near_null[free])
    u[free], iterations = solve(rhs, None)
    return u, SolveInfo(used, int(free.size), iterations, relative_residual(Kff, u[free], rhs))


def relative_residual(A: sparse.csr_matrix, x: np.ndarray, b: np.ndarray) -> float:
    """|A x - b| / |b| (1 where b = 0).

    Parameters
    ----------
    A : scipy.sparse matrix
        The matrix (N/m).
    x : ndarray
        A solution (m).
    b : ndarray
        The right-hand side (N).

    Returns
    -------
    float
        The relative residual (1).
    """
    return float(np.linalg.norm(A @ x - b) / (np.linalg.norm(b) or 1.0))
