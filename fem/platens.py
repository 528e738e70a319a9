"""The elastic cube under a platen condition (Yu, Tung & Weng 2008, section 4.1): one linear solve, or Coulomb friction.

The held dofs come from :func:`fem.supports.held_dofs`; Coulomb friction on both platens is solved by ADMM (Glowinski
1984; Boyd et al. 2011, section 6.3). The conditions and the method are in docs/fem.md, "Platen conditions".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from .elasticity import ElasticSystem
from .linsolve import SolveInfo, make_solver, relative_residual, solve_with_prescribed
from .supports import ContactFaces, HeldDofs, held_dofs


class ContactNotConverged(RuntimeError):
    """The Coulomb stick/slip iteration reached its limit without converging."""


@dataclass
class PlatenSolution:
    """Displacement (m) of one platen condition and what it took to get it."""

    bc: str
    u: np.ndarray
    solves: list[SolveInfo]
    contact: dict = field(default_factory=dict)


def solve_condition(
    system: ElasticSystem,
    bc: str,
    delta_m: float,
    *,
    mu: float = 0.0,
    method: str = "auto",
    tol: float = 1e-10,
    contact_tol: float = 1e-9,
    contact_max_iter: int = 2000,
    load_steps: int = 1,
) -> PlatenSolution:
    """Displacement of the specimen under one platen condition.

    Parameters
    ----------
    system : ElasticSystem
        The assembled specimen.
    bc : str
        One of ``fem.params.PLATEN_CONDITIONS``; ``coulomb`` goes to :func:`solve_coulomb`.
    delta_m : float
        Platen travel (m).
    mu : float
        Coulomb coefficient (1), ``coulomb`` only.
    method : str
        Linear solver (``fem.linsolve.METHODS``).
    tol : float
        Relative residual of the iterative solvers (1).
    contact_tol : float
        Relative tolerance of the Coulomb iteration (1).
    contact_max_iter : int
        Its iteration limit per load step.
    load_steps : int
        Equal increments of the travel for Coulomb friction.

    Returns
    -------
    PlatenSolution
        Displacement (m), the solves and, for ``coulomb``, the contact record.
    """
    held = held_dofs(system, bc)
    if bc == "coulomb":
        return solve_coulomb(system, held, delta_m, mu, method, tol, contact_tol, contact_max_iter, load_steps)
    f = np.zeros(system.K.shape[0])
    near_null = system.rigid_body_modes if method == "amg" else None
    u, info = solve_with_prescribed(system.K, f, held.dofs, held.values(delta_m), method, tol, near_null=near_null)
    return PlatenSolution(bc, u, [info])


def solve_coulomb(
    system: ElasticSystem,
    held: HeldDofs,
    delta_m: float,
    mu: float,
    method: str,
    tol: float,
    contact_tol: float,
    max_iter: int,
    load_steps: int = 1,
) -> PlatenSolution:
    """Coulomb friction mu on both platens, by the alternating direction method of multipliers.

    Per load step, Tresca shrinkage per contact point with the bound mu N from the current normal force, against one
    linear solve with the fixed matrix K + rho P'P (docs/fem.md, "Coulomb friction").

    Parameters
    ----------
    system : ElasticSystem
        The assembled specimen.
    held : HeldDofs
        Its held dofs (``supports.held_dofs(system, 'coulomb')``; only ``normal`` is held here).
    delta_m : float
        Platen travel (m).
    mu : float
        Friction coefficient (1).
    method : str
        Linear solver (``fem.linsolve.METHODS``).
    tol : float
        Relative residual of the iterative solvers (1); the inner solves use at most 1e-2 x ``contact_tol``.
    contact_tol : float
        Consensus gap, change of the slip and of the friction bounds per iteration, relative to delta and max N (1).
    max_iter : int
        Iteration limit per load step.
    load_steps : int
        Equal increments of the travel.

    Returns
    -------
    PlatenSolution
        Displacement (m), the solve record and ``contact``: stick/slip, slip (m), tangential and normal forces (N)
        of every contact point, iterations and the convergence history.

    Raises
    ------
    ContactNotConverged
        Where a load step does not converge in ``max_iter`` iterations.
    """
    faces = held.faces
    pts = faces.both
    nb = len(faces.bottom)
    tdofs = pts[:, :2]
    K = system.K
    n = K.shape[0]
    nz = held.normal  # the tangential dofs are the ADMM's: ``held.lateral`` is not used
    free = np.setdiff1d(np.arange(n), nz)
    position = np.full(n, -1)
    position[free] = np.arange(free.size)
    tpos = position[tdofs]  # (npts, 2) position of the tangential dofs among the free dofs
    rho = 0.3 * float(K.diagonal()[tdofs].mean())  # penalty: a compromise between slip- and stick-dominated mu
    Kf = K[free]
    A = Kf[:, free].tocsr() + sparse.csr_matrix(
        (np.full(tpos.size, rho), (tpos.ravel(), tpos.ravel())), shape=(free.size, free.size)
    )
    inner_tol = min(tol, 1e-2 * contact_tol)
    solve, used = make_solver(A, method, inner_tol, system.rigid_body_modes[free] if method == "amg" else None)
    sign = np.where(np.arange(len(pts)) < nb, 1.0, -1.0)  # compressive normal force is +g_z at bottom, -g_z at top
    u = np.zeros(n)
    w = np.zeros((len(pts), 2))  # scaled multiplier: tangential force on the specimen = -rho w
    g = np.zeros(len(pts))
    slipping = np.zeros(len(pts), dtype=bool)
    x = None
    iterations, cg_iterations, history = [], 0, []
    for load_step in range(1, load_steps + 1):
        vz = held.normal_values(delta_m * load_step / load_steps)
        u[nz] = vz
        rhs_dirichlet = -(Kf[:, nz] @ vz)
        start = u[tdofs].copy()  # tangential displacement at the end of the previous step
        z = np.zeros((len(pts), 2))  # slip increment of this step
        for iteration in range(1, max_iter + 1):
            rhs = rhs_dirichlet.copy()
            np.add.at(rhs, tpos.ravel(), (rho * (start + z - w)).ravel())
            x, its = solve(rhs, x)
            cg_iterations += its
            u[free] = x
            increment = u[tdofs] - start
            v = increment + w
            size = np.linalg.norm(v, axis=1)
            normal = sign * (K[pts[:, 2]] @ u)
            g_new = mu * np.maximum(normal, 0.0)
            keep = np.maximum(0.0, 1.0 - g_new / (rho * np.where(size > 0, size, 1.0)))
            z_new = v * keep[:, None]
            w = v - z_new
            gap = float(np.abs(increment - z_new).max()) / delta_m
            step = float(np.abs(z_new - z).max()) / delta_m
            bound_change = float(np.abs(g_new - g).max()) / max(float(normal.max()), 1e-300)
            history.append(max(gap, step, bound_change))
            z, g = z_new, g_new
            if history[-1] <= contact_tol and iteration > 1:
                break
        else:
            raise ContactNotConverged(
                f"Coulomb contact (mu = {mu}) did not converge in {max_iter} iterations of load step {load_step} "
                f"(last relative change {history[-1]:.3e} > contact_tol {contact_tol:g}); "
                "raise contact_max_iter or loosen contact_tol"
            )
        iterations.append(iteration)
        slipping |= np.any(z != 0.0, axis=1)
    stick = ~slipping
    point = _point_index(system, pts[:, 2])
    contact = {
        "mu": mu,
        "method": "ADMM (Tresca shrinkage per point, Coulomb bound from the current normal force)",
        "penalty_rho_N_per_m": rho,
        "load_steps": load_steps,
        "iterations": int(sum(iterations)),
        "iterations_per_load_step": iterations,
        "linear_solver": used,
        "linear_iterations": cg_iterations,
        "relative_change_history": history,
        "stick": stick,
        "points_m": system.locations[:, point],
        "face": np.where(np.arange(len(pts)) < nb, "bottom", "top"),
        "tangential_force_N": -rho * w,
        "normal_force_N": normal,
        "slip_m": u[tdofs] * slipping[:, None],
        "slip_fraction_bottom": float(1 - stick[:nb].mean()),
        "slip_fraction_top": float(1 - stick[nb:].mean()),
        "tensile_contact_points": int((normal < 0).sum()),
    }
    info = SolveInfo(used, int(free.size), cg_iterations, relative_residual(A, x, rhs))
    return PlatenSolution("coulomb", u, [info], contact)


def _point_index(system: ElasticSystem, zdofs: np.ndarray) -> np.ndarray:
    """Displacement-point index of each z-dof."""
    lookup = np.empty(system.K.shape[0], dtype=np.int64)
    lookup[system.component_dofs[2]] = np.arange(system.component_dofs.shape[1])
    return lookup[zdofs]


def reactions(system: ElasticSystem, u: np.ndarray) -> dict[str, float]:
    """Platen reaction forces.

    Parameters
    ----------
    system : ElasticSystem
        The assembled specimen.
    u : ndarray (ndofs,)
        Displacement (m).

    Returns
    -------
    dict
        ``top_z_N`` and ``bottom_z_N`` (N; the top one negative in compression) and the top face's lateral resultants
        ``top_x_N``, ``top_y_N`` (N).
    """
    g = system.K @ u
    faces = ContactFaces.of(system)
    return {
        "top_z_N": float(g[faces.top[:, 2]].sum()),
        "bottom_z_N": float(g[faces.bottom[:, 2]].sum()),
        "top_x_N": float(g[faces.top[:, 0]].sum()),
        "top_y_N": float(g[faces.top[:, 1]].sum()),
    }
