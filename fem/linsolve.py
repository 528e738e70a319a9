"""Linear solves of K u = f with prescribed displacements.

Three methods, chosen by ``method``:

- ``direct``: SciPy's SuperLU, factorised once and reused for every right-hand side;
- ``cg``: conjugate gradients with a Jacobi (diagonal) preconditioner;
- ``amg``: conjugate gradients preconditioned by pyamg smoothed aggregation
  with the six rigid-body modes as near-null space.

Measured on the 2-core development machine for the fixed cube
(``python benchmarks/fem_solvers.py``): SuperLU takes 6.3 s at 20^3 and does
not finish at 40^3 (over 6 GB); Jacobi-CG solves 20^3 in 0.15 s (98
iterations) and 40^3 in 3.0 s (197 iterations); pyamg-CG takes 0.9 s and
10 s (its setup and Python-level cycles dominate at these sizes). ``auto``
therefore takes ``direct`` for small systems (exact, and factorised once for
the Coulomb iteration) and ``cg`` otherwise.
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
    """(ndofs, 6) translations and rotations of the displacement points (m)."""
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
    if method not in METHODS:
        raise ValueError(f"solver = '{method}' is not one of {', '.join(METHODS)}")
    if method == "auto":
        return "direct" if n <= DIRECT_MAX_DOFS else "cg"
    return method


def default_max_iterations(n: int) -> int:
    """CG iteration limit of :func:`make_solver` for ``n`` unknowns: 20 n^(1/3) + 200."""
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
    """Solve K u = f + reactions with u[prescribed] = values (m); return u and solver info."""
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
    return float(np.linalg.norm(A @ x - b) / (np.linalg.norm(b) or 1.0))
