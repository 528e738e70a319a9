"""Limit load of a specimen between platens with the Drucker-Prager perfectly plastic law (:mod:`fem.plasticity`).

B-bar trilinear hexahedra (Hughes 1980) on the shared Gauss-point operators, Newton's method with the consistent
tangent and a line search per load step (the shared load-step driver), platens fixed, frictionless or Coulomb (a
penalty stick spring with the slip's exact tangent), stopped at the plateau. See docs/plasticity.md, "The solver".
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu

from .elasticity import ElasticSystem, deviator
from .gauss_points import ElementOrderError, GaussPointOperator, point_strains
from .load_steps import LoadSteps, onset_step
from .plasticity import DruckerPrager, PlasticityInputError, return_map, tangent_coefficients
from .params import STICK_PENALTY_PLASTIC
from .supports import supports
from .tension_cutoff import VOIGT, NoReturn, cutoff_return_map, first_yield_scale


LINE_SEARCH = 6
"""Halvings of a Newton correction tried for a fall of the out-of-balance norm."""


@dataclass
class PlasticStep:
    """One converged load step (step 0: first yield)."""

    step: int
    delta_m: float  # platen shortening (m)
    force_N: float  # compressive platen force (N)
    iterations: int  # Newton iterations of the attempt that converged
    residual: float  # out-of-balance norm over the reactions' (1)
    plastic_fraction: float  # share of the Gauss points on the yield surface (1)
    sliding_fraction: float | None  # share of the Coulomb contact points sliding (1); None without friction
    secant_ratio: float  # (force rise over the step / its travel) / elastic stiffness (1)


@dataclass
class PlasticRun:
    steps: list[PlasticStep]
    limit_force_N: float  # largest converged force (N): the limit load if reached_plateau
    reached_plateau: bool
    stop_reason: str  # 'plateau', 'max_strain' or 'not_converged'
    run_time_s: float
    plastic_strain: np.ndarray = field(repr=False)  # (nelems, nq, 3, 3) at the last converged step (1)
    u: np.ndarray = field(repr=False)  # displacement (m)
    slip: np.ndarray | None = field(default=None, repr=False)  # (npts, 2) Coulomb slip of the contact points (m)
    stress: np.ndarray | None = field(default=None, repr=False)  # (nelems, nq, 3, 3) at the last converged step (Pa)
    mode: np.ndarray | None = field(default=None, repr=False)  # (nelems, nq) fem.tension_cutoff's modes, same step
    sliding: np.ndarray | None = field(default=None, repr=False)  # (npts,) contact point sliding, same step


class BarStrain:
    """Strain of the element dofs at the Gauss points, optionally B-bar, and the tangent's dof products."""

    def __init__(self, op: GaussPointOperator, bbar: bool):
        eps = op.strain_of_dof  # ([ne,] 24, nq, 3, 3)
        w = op.weights  # ([ne,] nq)
        tr = np.trace(eps, axis1=-2, axis2=-1)  # ([ne,] 24, nq)
        if bbar:
            mean = np.einsum("...aq,...q->...a", tr, w) / w.sum(axis=-1)[..., None]
            eps = eps + ((mean[..., None] - tr) / 3.0)[..., None, None] * np.eye(3)
            tr = np.broadcast_to(mean[..., None], tr.shape).copy()
        self.op, self.eps, self.tr, self.w = op, eps, tr, w
        dev = deviator(eps)
        self.dev_products = np.einsum("...aqij,...bqij->...qab", dev, dev, optimize=True)  # ([ne,] nq, 24, 24)
        self.voigt = np.stack([eps[..., i, j] * (1.0 if i == j else 2.0) for i, j in VOIGT], axis=-1)

    def strain(self, u: np.ndarray) -> np.ndarray:
        """Strain at every Gauss point (B-bar where set).

        Parameters
        ----------
        u : ndarray (ndofs,)
            Displacement (m).

        Returns
        -------
        ndarray (nelems, nq, 3, 3)
            Strain (1).
        """
        return point_strains(self.eps, self.op.dofs, u)

    def internal_force(self, stress: np.ndarray, N: int) -> np.ndarray:
        """Internal force sum over points of w eps_a : sigma, scattered to the dofs.

        Parameters
        ----------
        stress : ndarray (nelems, nq, 3, 3)
            Stress (Pa).
        N : int
            Number of dofs.

        Returns
        -------
        ndarray (N,)
            Force (N).
        """
        if self.op.uniform:
            fe = np.einsum("aqij,eqij,q->ae", self.eps, stress, self.w, optimize=True)
        else:
            fe = np.einsum("eaqij,eqij,eq->ae", self.eps, stress, self.w, optimize=True)
        return np.bincount(self.op.dofs.ravel(), weights=fe.ravel(), minlength=N)

    def stiffness_values(self, c: dict[str, np.ndarray], n: np.ndarray) -> np.ndarray:
        """Element tangent entries from the coefficients of ``fem.plasticity.tangent_coefficients``.

        Parameters
        ----------
        c : dict
            ``dev``, ``nn``, ``nt``, ``tn``, ``tt`` per point (Pa).
        n : ndarray (nelems, nq, 3, 3)
            The unit deviatoric trial direction (1).

        Returns
        -------
        ndarray (576, nelems)
            Entries (N/m) in the layout of ``GaussPointOperator.slot``.
        """
        sub = "aq" if self.op.uniform else "eaq"
        N_a = np.einsum(f"{sub}ij,eqij->eqa", self.eps, n, optimize=True)  # n : eps_a
        T = self.tr.transpose(1, 0) if self.op.uniform else self.tr.transpose(0, 2, 1)  # ([ne,] nq, 24)
        T = np.broadcast_to(T, N_a.shape)
        w = np.broadcast_to(self.w, c["dev"].shape)
        Dv = self.dev_products
        Ke = (np.einsum("eq,qab->eab" if self.op.uniform else "eq,eqab->eab", w * c["dev"], Dv, optimize=True)
              + np.einsum("eq,eqa,eqb->eab", w * c["nn"], N_a, N_a, optimize=True)
              + np.einsum("eq,eqa,eqb->eab", w * c["nt"], N_a, T, optimize=True)
              + np.einsum("eq,eqa,eqb->eab", w * c["tn"], T, N_a, optimize=True)
              + np.einsum("eq,eqa,eqb->eab", w * c["tt"], T, T, optimize=True))
        return Ke.reshape(len(Ke), -1).T

    def stiffness_values_voigt(self, D: np.ndarray) -> np.ndarray:
        """Element tangent entries of a general tangent.

        Parameters
        ----------
        D : ndarray (nelems, nq, 6, 6)
            Tangent (Pa, Voigt with engineering shear strains).

        Returns
        -------
        ndarray (576, nelems)
            Entries (N/m) in the layout of ``GaussPointOperator.slot``.
        """
        wD = self.w[..., None, None] * D
        a, b = ("aqi", "bqj") if self.op.uniform else ("eaqi", "ebqj")
        Ke = np.einsum(f"{a},eqij,{b}->eab", self.voigt, wD, self.voigt, optimize=True)
        return Ke.reshape(len(Ke), -1).T


class PlasticSolver:
    """Incremental Newton solution of one specimen, platen condition and Drucker-Prager material."""

    def __init__(self, system: ElasticSystem, bc: str, material: DruckerPrager, *, mu: float = 0.0,
                 bbar: bool = True, tol: float = 1e-6, max_iter: int = 30, max_cutbacks: int = 6,
                 friction_penalty: float = STICK_PENALTY_PLASTIC):
        """Set up the operators and dof sets.

        Parameters
        ----------
        system : ElasticSystem
            The assembled specimen (trilinear hexahedra).
        bc : str
            Platen condition, one of ``fem.params.PLATEN_CONDITIONS``.
        material : DruckerPrager
            The material.
        mu : float
            Coulomb coefficient of ``bc = 'coulomb'`` (1), > 0 there.
        bbar : bool
            B-bar strains (True) or plain ones.
        tol : float
            Newton's out-of-balance norm over the reactions' norm (1).
        max_iter, max_cutbacks : int
            Newton iterations per attempt; halvings of a step.
        friction_penalty : float
            The stick spring's stiffness over the mean diagonal of K at the contact dofs (1;
            ``fem.params.STICK_PENALTY_PLASTIC``).

        Raises
        ------
        PlasticityInputError
            For mu <= 0 with Coulomb platens, elements that are not trilinear or an unknown ``bc``.
        """
        if bc == "coulomb" and not mu > 0:
            raise PlasticityInputError(f"mu = {mu} must be > 0 for bc = 'coulomb' (unit: dimensionless); use "
                                       "bc = 'both-frictionless' for mu = 0")
        try:
            self.op = GaussPointOperator.of(system)
        except ElementOrderError as e:
            raise PlasticityInputError(f"the plastic solver {e}") from e
        self.system, self.bc, self.material, self.mu = system, bc, material, mu
        self.bar = BarStrain(self.op, bbar)
        try:
            self.sup = supports(self.op, bc)
        except ValueError as e:  # an unknown platen condition
            raise PlasticityInputError(str(e)) from e
        self.tol, self.max_iter, self.max_cutbacks = tol, max_iter, max_cutbacks
        if bc == "coulomb":
            self.penalty = self.sup.stick_stiffness(system, friction_penalty)
            self._free_position = np.full(system.K.shape[0], -1)
            self._free_position[self.sup.free] = np.arange(self.sup.free.size)

    @property
    def height_m(self) -> float:
        return float(self.system.cube.height_m)

    def _map(self, u: np.ndarray, plastic: np.ndarray) -> dict[str, np.ndarray]:
        """``fem.plasticity.return_map`` at every Gauss point of displacement u (m) from plastic strain (1)."""
        return return_map(self.bar.strain(u), plastic, self.material, self.system.E_Pa, self.system.nu)

    def _friction(self, u: np.ndarray, f: np.ndarray, slip: np.ndarray) -> dict[str, np.ndarray]:
        """Tangential spring forces ``t`` (N) of the contact points (stick: penalty x (u_t - slip); slip: mu N along
        it, N the point's compressive normal reaction), with what the tangent needs: ``sliding``, the unit slip
        direction ``e`` and ``mu_N / |u_t - slip|`` (N/m)."""
        sup = self.sup
        normal = np.maximum(sup.normal_sign * f[sup.friction_normal_dofs], 0.0)
        rel = u[sup.friction_dofs] - slip
        size = np.maximum(np.linalg.norm(rel, axis=1), 1e-300)
        sliding = self.penalty * size > self.mu * normal
        t = np.where(sliding[:, None], (self.mu * normal / size)[:, None] * rel, self.penalty * rel)
        return {"t": t, "sliding": sliding, "pressed": normal > 0.0, "e": rel / size[:, None],
                "mu_N_per_size": self.mu * normal / size}

    def _friction_tangent(self, fr: dict[str, np.ndarray]) -> sparse.csr_matrix:
        """d t / d u_free (N/m) on the free dofs: the stick penalty, the sliding points' (mu N / |rel|)(I - e e)
        and mu e (d N / d u), d N / d u the normal dof's row of the material tangent (Newton's, not a secant)."""
        sup = self.sup
        position = self._free_position
        rows_t = position[sup.friction_dofs]  # (npts, 2)
        stick = ~fr["sliding"]
        k = np.where(stick, self.penalty, fr["mu_N_per_size"])
        e = fr["e"]
        ee = np.where(stick, 0.0, 1.0)[:, None, None] * np.einsum("pi,pj->pij", e, e)
        block = k[:, None, None] * (np.eye(2) - ee)
        r = np.repeat(rows_t, 2, axis=1).ravel()
        c = np.tile(rows_t, (1, 2)).ravel()
        parts = [sparse.csr_matrix((block.ravel(), (r, c)), shape=(sup.free.size,) * 2)]
        slide = np.flatnonzero(fr["sliding"] & fr["pressed"])  # a separated point (N clipped to 0) has t = 0
        if slide.size:
            normal_rows = self.op.K[sup.friction_normal_dofs[slide]][:, sup.free]  # d f_z / d u_free
            scale = self.mu * sup.normal_sign[slide][:, None] * e[slide]  # (nslide, 2)
            for comp in range(2):
                pick = sparse.csr_matrix((scale[:, comp], (rows_t[slide, comp], np.arange(slide.size))),
                                         shape=(sup.free.size, slide.size))
                parts.append(pick @ normal_rows)
        return sum(parts[1:], parts[0])

    def _state(self, u: np.ndarray, plastic: np.ndarray, slip: np.ndarray | None) -> dict:
        """Stresses, internal force f, out-of-balance force (f plus the friction springs) and its relative norm."""
        sup = self.sup
        mapped = self._map(u, plastic)
        f = self.bar.internal_force(mapped["stress"], self.op.K.shape[0])
        full = f.copy()
        fr = None
        if slip is not None:
            fr = self._friction(u, f, slip)
            np.add.at(full, sup.friction_dofs, fr["t"])
        reaction = max(float(np.linalg.norm(full[sup.prescribed])), 1e-300)
        return {"u": u, "plastic_in": plastic, "mapped": mapped, "f": f, "full": full, "friction": fr,
                "residual": float(np.linalg.norm(full[sup.free])) / reaction}

    def _tangent(self, state: dict) -> sparse.csr_matrix:
        """Consistent tangent on the free dofs (N/m): the material's and the friction springs'."""
        mapped, sup = state["mapped"], self.sup
        if self.material.tensile_strength_Pa is None:
            c = tangent_coefficients(mapped, self.material, self.system.E_Pa, self.system.nu)
            values = self.bar.stiffness_values(c, mapped["n"])
        else:  # the cut-off's tangent by differences of its return (fem.tension_cutoff)
            D = cutoff_return_map(self.bar.strain(state["u"]), state["plastic_in"], self.material, self.system.E_Pa,
                                  self.system.nu, tangent=True)["tangent"]
            values = self.bar.stiffness_values_voigt(D)
        sup.Kff.data[:] = self.op.scatter(values).data[sup.ff_slots]
        return sup.Kff if state["friction"] is None else sup.Kff + self._friction_tangent(state["friction"])

    def _line_search(self, state: dict, du: np.ndarray, plastic: np.ndarray, slip: np.ndarray | None) -> dict:
        """The first of du, du / 2, ... (``LINE_SEARCH`` halvings) that lowers the out-of-balance norm; else du."""
        tried = []
        for halving in range(LINE_SEARCH + 1):
            trial = state["u"].copy()
            trial[self.sup.free] += 0.5**halving * du
            tried.append(self._state(trial, plastic, slip))
            if tried[-1]["residual"] < state["residual"]:
                return tried[-1]
        return tried[0]

    def equilibrate(self, u0: np.ndarray, plastic: np.ndarray, slip: np.ndarray | None, delta_m: float) -> dict:
        """Newton iterations at one platen shortening from the converged plastic strain and slip.

        An iterate with no return at some point (``fem.tension_cutoff.NoReturn``) is a failed attempt (cut back).

        Parameters
        ----------
        u0 : ndarray (ndofs,)
            Starting displacement (m).
        plastic : ndarray (nelems, nq, 3, 3)
            Converged plastic strain (1).
        slip : ndarray (npts, 2) or None
            Converged Coulomb slip (m).
        delta_m : float
            Platen shortening (m).

        Returns
        -------
        dict
            ``converged``, ``residual`` (1) and, where a solve was made, ``u`` (m), ``plastic`` (1), ``slip`` (m),
            ``stress`` (Pa), ``mode``, ``sliding``, ``force_N`` (compression positive), ``iterations``,
            ``plastic_fraction`` and ``sliding_fraction`` (1); ``error`` where a point had no return.
        """
        try:
            return self._newton(u0, plastic, slip, delta_m)
        except NoReturn as e:
            return {"converged": False, "residual": math.inf, "error": str(e)}

    def _newton(self, u0: np.ndarray, plastic: np.ndarray, slip: np.ndarray | None, delta_m: float) -> dict:
        sup = self.sup
        u = u0.copy()
        u[sup.prescribed] = sup.values(delta_m)
        state = self._state(u, plastic, slip)
        for iteration in range(self.max_iter + 1):
            if state["residual"] <= self.tol or iteration == self.max_iter or not math.isfinite(state["residual"]):
                break
            try:
                du = splu(self._tangent(state).tocsc()).solve(-state["full"][sup.free])
            except RuntimeError:  # a singular tangent: a failed attempt, cut back
                state["residual"] = math.inf
                break
            state = self._line_search(state, du, plastic, slip)
        fr = state["friction"]
        new_slip = None if fr is None else state["u"][sup.friction_dofs] - fr["t"] / self.penalty
        mapped = state["mapped"]
        return {"u": state["u"], "plastic": mapped["plastic_strain"], "slip": new_slip,
                "stress": mapped["stress"], "mode": mapped["mode"], "sliding": None if fr is None else fr["sliding"],
                "force_N": -float(state["f"][sup.top_z].sum()), "iterations": iteration,
                "converged": state["residual"] <= self.tol, "residual": state["residual"],
                "plastic_fraction": float((mapped["mode"] > 0).mean()),
                "sliding_fraction": None if fr is None else float(fr["sliding"].mean())}

    def run(self, max_strain: float = 0.02, growth: float = 1.5, first_increment: float = 0.2,
            plateau_fraction: float = 0.001, progress: Callable[[str], None] = print) -> PlasticRun:
        """Load to the limit.

        First yield is step 0 (the elastic state at ``max_strain`` if that comes first); then increments of
        ``first_increment`` x the travel to first yield, each ``growth`` times the last while Newton converges in at
        most 6 iterations (``fem.load_steps``); the run stops at the plateau (a step's secant stiffness below
        ``plateau_fraction`` of the elastic stiffness), at a travel of ``max_strain`` x the height, or where a step
        finds no equilibrium.

        Parameters
        ----------
        max_strain : float
            Largest nominal strain (1).
        growth : float
            Growth of the increment (1).
        first_increment : float
            First increment past first yield, over the travel to first yield (1).
        plateau_fraction : float
            The plateau's secant stiffness over the elastic one (1).
        progress : callable
            Receives one line per step.

        Returns
        -------
        PlasticRun
            The steps, the largest force (N), whether the plateau was reached and the last converged state.

        Raises
        ------
        RuntimeError
            Where the elastic probe does not converge or loads no point towards the yield surface.
        """
        start = time.perf_counter()
        H = self.height_m
        zero_p = np.zeros((self.op.nelems, self.op.npoints, 3, 3))
        zero_slip = None if self.sup.friction_dofs is None else np.zeros(self.sup.friction_dofs.shape)
        probe_delta = 1e-6 * H
        probe = self.equilibrate(np.zeros(self.op.K.shape[0]), zero_p, zero_slip, probe_delta)
        if not probe.get("converged"):
            raise RuntimeError(f"the elastic probe at {probe_delta:g} m did not converge "
                               f"(residual {probe['residual']:.3g})")
        stress = self._map(probe["u"], zero_p)["stress"]
        scale = float(first_yield_scale(stress, self.material).min())
        if not math.isfinite(scale):
            raise RuntimeError("the platen shortening loads no point towards the yield surface")
        yield_delta = probe_delta * scale
        # a travel cap before first yield ends the run elastic
        first_delta, factor = onset_step(probe_delta, yield_delta, max_strain * H)
        stiffness = probe["force_N"] / probe_delta
        u = probe["u"] * factor
        slip = None if zero_slip is None else probe["slip"] * factor
        plastic = zero_p
        last = {"stress": self._map(u, zero_p)["stress"], "mode": np.zeros(zero_p.shape[:2], dtype=int),
                "sliding": probe["sliding"]}
        steps = [PlasticStep(0, first_delta, probe["force_N"] * factor, probe["iterations"], probe["residual"], 0.0,
                             probe["sliding_fraction"], 1.0)]
        delta = first_delta
        increments = LoadSteps(first_increment * yield_delta, self.max_cutbacks, growth=growth, fast_iterations=6)
        limit = steps[0].force_N
        stop_reason, plateau = "max_strain", False
        while delta < max_strain * H:

            def solve(size: float, cutbacks: int):
                target = min(delta + size, max_strain * H)
                guess = u.copy()
                guess[self.sup.free] += (u[self.sup.free] / max(delta, 1e-300)) * (target - delta)
                result = self.equilibrate(guess, plastic, slip, target)
                return (target, result), result["converged"]

            attempt = increments.attempt(increments.size, solve)[-1]
            target, result = attempt.result
            if not result["converged"]:
                stop_reason = "not_converged"
                why = f"; {result['error']}" if "error" in result else ""
                progress(f"plastic run: no equilibrium at {target:.4g} m after {self.max_cutbacks} cutbacks "
                         f"(residual {result['residual']:.3g}{why}); the run ends at the last converged step, "
                         "no limit")
                break
            ratio = (result["force_N"] - steps[-1].force_N) / (target - delta) / stiffness
            steps.append(PlasticStep(len(steps), target, result["force_N"], result["iterations"], result["residual"],
                                     result["plastic_fraction"], result["sliding_fraction"], ratio))
            u, plastic, slip, delta, last = result["u"], result["plastic"], result["slip"], target, result
            limit = max(limit, result["force_N"])
            progress(f"plastic run: step {len(steps) - 1}, travel {delta:.4g} m, force {result['force_N']:.5g} N, "
                     f"secant {ratio:.3g} of elastic, {result['iterations']} iterations")
            if abs(ratio) < plateau_fraction:
                stop_reason, plateau = "plateau", True
                break
            increments.grow(attempt.size, result["iterations"], True)
        return PlasticRun(steps, limit, plateau, stop_reason, time.perf_counter() - start, plastic, u, slip,
                          last["stress"], last["mode"], last["sliding"])
