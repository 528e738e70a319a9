"""Platen conditions of the compression test (Yu, Tung & Weng 2008, section 4.1).

Both platens are rigid; the top one moves down by ``delta`` (m), the bottom one
is held in z. Laterally:

- ``fixed``: both contact faces held in x and y (full adhesion);
- ``top-frictionless``: bottom held in x, y; top free to slide;
- ``both-frictionless``: both free to slide; the three in-plane rigid-body
  modes (two translations, rotation about z) are removed by a statically
  determinate support of three dofs at the bottom-face centre, which carries
  no load, so the exact answer sigma_zz = -E * strain is uniform;
- ``coulomb``: Coulomb friction mu on both platens, solved per contact point
  (see :func:`solve_coulomb`); mu = 0 is both-frictionless, large mu fixed.

The reaction force is the z-component of K u summed over the top contact
points: negative in compression (the platen pushes the specimen down).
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
    """Displacement of the cube under platen condition ``bc`` for a platen travel of ``delta_m`` (m)."""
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

    Per contact point p the platen's tangential force t_p (N) obeys
    Coulomb's law against the normal force N_p (N): stick while
    |t_p| <= mu N_p, else slip with t_p opposite to the slip increment and
    |t_p| = mu N_p. Within a load step, for given bounds g_p = mu N_p
    (Tresca friction), the displacement minimises
    1/2 u'Ku + sum_p g_p |u_t,p - u_t,p(previous step)|, a convex problem
    that ADMM splits into a linear solve with the fixed matrix K + rho P'P
    (factorised or preconditioned once) and a closed-form shrinkage per
    point (Glowinski 1984; Boyd et al. 2011, section 6.3). The bounds follow
    N_p from the current iterate (the usual fixed point from Tresca to
    Coulomb). The platen travel is applied in ``load_steps`` equal
    increments. Because the normal displacement is prescribed (no lift-off),
    the platens do not move sideways and the law is positively homogeneous,
    the proportional answer of one step is also the incremental one (given
    uniqueness); the test suite checks one step against five.

    A step has converged when the consensus gap |u_t - z| and the change of
    z per iteration are below ``contact_tol`` x delta and the friction bounds
    mu N_p change by less than ``contact_tol`` x max N_p. The inner linear
    solves are kept 100 times tighter than that.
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
    """Platen reaction forces (N): z at top and bottom, and the lateral resultants."""
    g = system.K @ u
    faces = ContactFaces.of(system)
    return {
        "top_z_N": float(g[faces.top[:, 2]].sum()),
        "bottom_z_N": float(g[faces.bottom[:, 2]].sum()),
        "top_x_N": float(g[faces.top[:, 0]].sum()),
        "top_y_N": float(g[faces.top[:, 1]].sum()),
    }
