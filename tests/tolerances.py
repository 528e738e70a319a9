"""Named tolerances of the test suite: each says where it comes from.

Rule: a number from an iterative solve is compared within ``solved(tol)``, ``tol`` the stopping tolerance that
solve was run with; a closed form, or a finite sequence of float64 operations, within ``ROUND_OFF``. Nested
iterations use their own tolerance: the Coulomb ADMM ``solved(contact_tol)``, the damage secant iteration
``solved(DamageConfig().solver.tol)``, the plastic Newton iteration ``solved(PlasticConfig().solver.tol)`` (the default ``tol``
of ``PlasticSolver`` is the same 1e-6), the DEM relaxation ``solved(DemConfig().unbalanced_ratio)``, a fit by
``scipy.optimize.least_squares`` ``solved(1e-8)`` (its default ftol = xtol). Where ``solved`` would no longer
tell apart the effect an assert tests, the assert is left as it was and its comment says why.
"""

from fem.params import FemConfig

ROUND_OFF = 1e-12
"""Relative error of a closed form, or of a short sequence of float64 operations on well-scaled numbers
(geometry, unit conversions, a formula evaluated twice): a few thousand ulps of 2.2e-16."""

SOLVE_FACTOR = 100.0
"""How far a solved quantity may lie from the exact one, in units of the solve's stopping tolerance.

A solve stopped at relative residual r has a relative error of at most cond(K) r, which is far too loose to
test with; what occurs is much less. Measured error / tolerance on the suite's own cases (the error against
the exact answer, or against a run at a tolerance 1e4 times tighter):

- Jacobi-CG at solver_tol 1e-10: the 16-cell cylinder between frictionless platens (``test_fem_specimens``,
  5222 free dofs) 9.7 on sigma_zz, 7.6 on the off-diagonal stresses, 12 on onset / mid-height onset
  (1.19e-9) and 25 on onset / UCS (2.5e-9: the lateral stress error times the Mohr-Coulomb
  (1 + sin phi) / (1 - sin phi) = 3); the 10^3 cube 6.8 on sigma_zz and 20 on the lateral displacement;
  pyamg-CG on the 6^3 cube 16;
- Coulomb ADMM at contact_tol 1e-11: 3.8 on sigma_zz (cube, mu = 0), 18 on the stresses (100 x 300 mm cylinder,
  mu = 10 against fixed), 3.8 on u for five load steps against one;
- damage secant iteration at tol 1e-4: 0.06 on the peak force (4^3 cube, fixed), 0.4 on the dissipated energy
  (imperfect bar, 5 mm mesh);
- plastic Newton at tol 1e-6: 1.5e-3 on the limit load (4^3 cube, fixed, tension cut-off 0.01 f_c);
- DEM relaxation to an unbalanced ratio 1e-3: the Love-Weber identity and the mean platen stress
  (``test_dem_outputs_pictures``) are off by 5-11 times the ratio reached (1.2e-3 and 7.7e-4 at 1.3e-4; seeds
  1-3 and thresholds 1e-3 to 1e-2 alike), so by up to about 1e-2 at the threshold, 11 in units of it.

The worst, 25, is covered 4 times over. Direct solves (SuperLU, spsolve) are compared within the same
``solved(solver_tol)`` as CG: they are at least as accurate (measured 5e-16 to 4e-13 on the suite's meshes).
"""


def solved(tol: float) -> float:
    """Relative tolerance of a quantity from a solve stopped at ``tol``: ``SOLVE_FACTOR * tol``."""
    return SOLVE_FACTOR * tol


ELASTIC = solved(FemConfig().solver.tol)
"""1e-8: quantities of a linear elastic FEM solve, whichever solver ``auto`` picked (CG at solver_tol = 1e-10
above DIRECT_MAX_DOFS free dofs, SuperLU below), and of the direct 2-D plane solves."""
