"""Displacement-controlled damage analysis of a specimen between platens, past the peak.

Secant iterations with Aitken relaxation (Irons & Tuck 1969) per load step, cut-backs, snap-back detection and the
energy balance, on the shared Gauss-point operators, supports and load-step driver; platens fixed, frictionless or
Coulomb (a penalty stick spring). The method and its limits are in docs/damage.md, "The solver".
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .damage import (
    SHEAR,
    TENSION,
    DamageConfig,
    DamageInputError,
    damage,
    loading_index,
)
from .elasticity import ElasticSystem, elastic_stress
from .gauss_points import ElementOrderError, GaussPointOperator
from .linsolve import SolverError, resolve_method, solve_once
from .load_steps import LoadSteps, onset_step
from .supports import supports


def cg_max_iterations(n: int) -> int:
    """CG iteration limit of one secant correction: 50 sqrt(n) + 500.

    The damage solver's own; ``fem.linsolve.default_max_iterations`` (20 n^(1/3) + 200) serves the elastic solves.

    Parameters
    ----------
    n : int
        Free dofs.

    Returns
    -------
    int
        The limit.
    """
    return 50 * int(math.sqrt(n)) + 500


class DamageNotConverged(RuntimeError):
    """A load step did not reach equilibrium after all cutbacks (``on_nonconverged = 'raise'``)."""


@dataclass
class DamageState:
    """A converged (or recorded) state: displacement (m), history and damage per Gauss point."""

    u: np.ndarray
    kappa: np.ndarray  # (nelems, nq) history of the loading index (1), starts at 1
    mode: np.ndarray  # (nelems, nq) TENSION or SHEAR
    d: np.ndarray  # (nelems, nq) damage (1)
    slip: np.ndarray | None = None  # (npts, 2) Coulomb slip of the contact points (m)
    release: np.ndarray | None = None  # (nelems, nq) damage energy release rate Y = 1/2 eps : C : eps (J/m^3)
    traction: np.ndarray | None = None  # (npts, 2) Coulomb tangential force of the contact points (N)
    sliding: np.ndarray | None = None  # (npts,) the point slid in the step that reached this state

    def copy(self) -> DamageState:
        """A deep copy.

        Returns
        -------
        DamageState
            The copy (every array copied).
        """
        def c(a):
            return None if a is None else a.copy()
        return DamageState(self.u.copy(), self.kappa.copy(), self.mode.copy(), self.d.copy(), c(self.slip),
                           c(self.release), c(self.traction), c(self.sliding))


@dataclass(frozen=True)
class StepRecord:
    """One load step: platen shortening (m), platen force (N, compression positive) and how it was solved."""

    step: int
    displacement_m: float
    force_N: float
    iterations: int  # secant iterations of the accepted attempt
    converged: bool
    residual: float  # final |r_free| / |reactions|
    cutbacks: int
    iterations_all_attempts: int  # including the attempts that were cut back
    linear_iterations: int  # CG iterations (1 per direct solve) of all attempts
    damaged_points: int
    max_damage: float
    work_J: float  # external work up to this step (trapezoidal in the steps)
    stored_J: float  # elastic energy 1/2 u . K(d) u of the continuum
    wall_s: float
    material_dissipation_J: float = 0.0  # sum over steps and points of w Y dd (Y trapezoidal in the step)
    friction_work_J: float = 0.0  # Coulomb: sum over steps of t . d(slip)
    penalty_stored_J: float = 0.0  # Coulomb: energy in the stick springs, 1/2 |t|^2 / penalty
    balance_residual_J: float = 0.0  # work - stored - penalty_stored - material dissipation - friction work
    step_balance_residual_J: float = 0.0  # the same, of this step alone
    force_drop: float = 0.0  # (|F| of the previous step - |F|) / |peak F so far|
    snap_back: bool = False  # converged, but reached by a jump (force drop / energy residual) at the smallest step
    after_nonconverged: bool = False  # a step before it did not converge and its state was carried on
    error: str = ""  # linear-solver failure of the accepted attempt, if any


@dataclass
class DamageRun:
    """The result of :meth:`DamageSolver.run`."""

    records: list[StepRecord]
    peak: StepRecord
    peak_state: DamageState
    final_state: DamageState
    elastic_state: DamageState  # step 1: the elastic solution at the onset of damage (or at the largest travel)
    first_damage_state: DamageState | None  # the first step with damaged points
    onset_displacement_m: float
    onset_point: tuple[int, int]  # (element, Gauss point) where the loading index first reached 1
    stop_reason: str
    friction: dict = field(default_factory=dict)
    failed: StepRecord | None = None  # the attempt that did not converge and stopped the run (on_nonconverged 'stop')

    @property
    def nonconverged_steps(self) -> list[int]:
        return [r.step for r in self.records if not r.converged] + ([self.failed.step] if self.failed else [])

    @property
    def snap_back_steps(self) -> list[int]:
        return [r.step for r in self.records if r.snap_back]

    @property
    def first_nonconverged_step(self) -> int | None:
        bad = self.nonconverged_steps
        return min(bad) if bad else None

    @property
    def reliable_after_step(self) -> int:
        """The last step whose state follows from converged steps only (all later ones: ``after_nonconverged``)."""
        first = self.first_nonconverged_step
        return self.records[-1].step if first is None else first - 1

    @property
    def dissipated_J(self) -> float:
        """External work minus the stored elastic energy at the end (J): damage dissipation, friction work, and
        what jumps (snap-backs) and the step discretisation lose; see ``material_dissipation_J``."""
        return self.records[-1].work_J - self.records[-1].stored_J - self.records[-1].penalty_stored_J

    @property
    def material_dissipation_J(self) -> float:
        return self.records[-1].material_dissipation_J

    @property
    def balance_residual_J(self) -> float:
        return self.records[-1].balance_residual_J


class DamageSolver:
    """Incremental secant solution of one specimen, platen condition and damage law.

    Parameters
    ----------
    system : ElasticSystem
        The assembled specimen (trilinear hexahedra).
    bc : str
        Platen condition, one of ``fem.params.PLATEN_CONDITIONS``.
    material : DamageConfig
        The damage law and the solver's settings (``material.solver``).
    mu : float
        Coulomb coefficient of ``bc = 'coulomb'`` (1), > 0 there.
    method : str
        Linear solver of ``fem.linsolve`` (``auto``, ``direct``, ``cg``, ``amg``).
    strength_scale : float or ndarray
        Factor on the strengths, per element (nelems,) or per point (nelems, nq) (1).

    Raises
    ------
    DamageInputError
        For mu <= 0 with Coulomb platens, elements that are not trilinear, an unknown ``bc`` or a band that would
        snap back.
    """

    def __init__(self, system: ElasticSystem, bc: str, material: DamageConfig, *, mu: float = 0.0,
                 method: str = "auto", strength_scale: np.ndarray | float = 1.0):
        if bc == "coulomb" and mu <= 0:
            raise DamageInputError(f"mu = {mu} must be > 0 for bc = 'coulomb' in the damage solver (unit: "
                             "dimensionless); use bc = 'both-frictionless' for mu = 0")
        try:
            self.op = GaussPointOperator.of(system)
        except ElementOrderError as e:
            raise DamageInputError(f"the damage solver {e}") from e
        self.system, self.bc, self.material, self.mu = system, bc, material, mu
        try:
            self.sup = supports(self.op, bc)
        except ValueError as e:  # an unknown platen condition
            raise DamageInputError(str(e)) from e
        shape = (self.op.nelems, self.op.npoints)
        self.scale = np.broadcast_to(np.asarray(strength_scale, dtype=float).reshape(-1, 1)
                                     if np.ndim(strength_scale) == 1 else strength_scale, shape)
        self.band_m = material.band_width_m(self.op.element_size_m)
        self.kappa_f = material.softening_length(system.E_Pa, self.band_m, self.scale)
        near_null = system.rigid_body_modes[self.sup.free] if method == "amg" else None
        self.linear_method = resolve_method(method, self.sup.free.size)
        # solve_linear(K_ff, b) -> (x, iterations): one solve with the current secant matrix
        self.solve_linear = functools.partial(solve_once, method=self.linear_method, tol=material.solver.linear_rtol,
                                              near_null=near_null,
                                              max_iterations=cg_max_iterations(self.sup.free.size))
        if bc == "coulomb":
            self.penalty = self.sup.stick_stiffness(system, material.solver.friction_penalty)

    @property
    def height_m(self) -> float:
        """Specimen height along the loading axis z (m)."""
        return float(self.system.cube.height_m)

    def initial_state(self) -> DamageState:
        """The unloaded state.

        Returns
        -------
        DamageState
            Zero displacement, kappa = 1, no damage (and no slip between Coulomb platens).
        """
        shape = (self.op.nelems, self.op.npoints)
        slip = None if self.sup.friction_dofs is None else np.zeros(self.sup.friction_dofs.shape)
        traction = None if slip is None else np.zeros_like(slip)
        return DamageState(np.zeros(self.op.K.shape[0]), np.ones(shape), np.full(shape, TENSION, np.int8),
                           np.zeros(shape), slip, np.zeros(shape), traction)

    def trial(self, u: np.ndarray, conv: DamageState) -> DamageState:
        """History, mode and damage of a displacement, loading from a converged state.

        Parameters
        ----------
        u : ndarray (ndofs,)
            Displacement (m).
        conv : DamageState
            The last converged state (its history never decreases).

        Returns
        -------
        DamageState
            The trial state, with the energy release rate Y (J/m^3) at every point.
        """
        strain = self.op.strain(u)
        stress = elastic_stress(strain, self.system.E_Pa, self.system.nu)
        F, mode = loading_index(stress, self.material, self.scale)
        grow = F > conv.kappa
        kappa = np.where(grow, F, conv.kappa)
        mode = np.where(grow, mode, conv.mode)
        d = np.maximum(conv.d, damage(kappa, mode, self.kappa_f, self.material))
        release = 0.5 * np.einsum("...ij,...ij->...", strain, stress)
        return DamageState(u, kappa, mode, d, conv.slip, release)

    def element_fields(self, state: DamageState) -> dict[str, np.ndarray]:
        """Per-element means over the Gauss points.

        Parameters
        ----------
        state : DamageState
            The state.

        Returns
        -------
        dict
            ``damage`` and ``damage_max`` (1), ``shear_mode_fraction`` (1), ``strain`` (nelems, 3, 3) (1) and
            ``stress_Pa`` (nelems, 3, 3), the nominal stress (Pa).
        """
        strain = self.op.strain(state.u)
        stress = (1.0 - state.d)[..., None, None] * elastic_stress(strain, self.system.E_Pa, self.system.nu)
        return {
            "damage": state.d.mean(axis=1),
            "damage_max": state.d.max(axis=1),
            "shear_mode_fraction": ((state.mode == SHEAR) & (state.d > 0)).mean(axis=1),
            "strain": strain.mean(axis=1),
            "stress_Pa": stress.mean(axis=1),
        }

    def loading_index_of(self, u: np.ndarray) -> np.ndarray:
        """Loading index of the undamaged material.

        Parameters
        ----------
        u : ndarray (ndofs,)
            Displacement (m).

        Returns
        -------
        ndarray (nelems, nq)
            F (1).
        """
        stress = elastic_stress(self.op.strain(u), self.system.E_Pa, self.system.nu)
        return loading_index(stress, self.material, self.scale)[0]

    def _forces(self, state: DamageState) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Internal force K(d) u (N), plus Coulomb tangential forces and secant spring stiffnesses (N/m)."""
        K = self.op.assemble(1.0 - state.d)
        f = K @ state.u
        if self.sup.friction_dofs is None:
            return f, None, None
        normal = self.sup.normal_sign * f[self.sup.friction_normal_dofs]
        rel = state.u[self.sup.friction_dofs] - state.slip
        size = np.linalg.norm(rel, axis=1)
        limit = self.mu * np.maximum(normal, 0.0)
        k_eff = self.penalty * np.minimum(1.0, limit / np.maximum(self.penalty * size, 1e-300))
        t = k_eff[:, None] * rel
        return f, t, k_eff

    def equilibrate(self, conv: DamageState, guess: np.ndarray, delta_m: float) -> tuple[DamageState, dict]:
        """Secant iterations at one platen shortening.

        Parameters
        ----------
        conv : DamageState
            The last converged state.
        guess : ndarray (ndofs,)
            Starting displacement (m).
        delta_m : float
            Platen shortening (m; negative: extension).

        Returns
        -------
        state : DamageState
            The last iterate.
        info : dict
            ``iterations``, ``converged``, ``residual`` (1), ``linear_iterations``, ``force_N`` (compression positive),
            ``stored_J`` and ``error`` (a linear-solver failure, or "").
        """
        sup, cfg = self.sup, self.material.solver
        u = guess.copy()
        u[sup.prescribed] = sup.values(delta_m)
        linear = 0
        residual = math.inf
        previous, omega = None, 1.0
        error = ""
        for iteration in range(cfg.max_iter + 1):
            state = self.trial(u, conv)
            f, t, k_eff = self._forces(state)
            full = f.copy()
            if t is not None:
                np.add.at(full, sup.friction_dofs, t)
            r = full[sup.free]
            residual = float(np.linalg.norm(r) / max(np.linalg.norm(full[sup.prescribed]), 1e-300))
            if residual <= cfg.tol:
                break
            if iteration == cfg.max_iter:
                break
            sup.Kff.data[:] = self.op.K.data[sup.ff_slots]
            if k_eff is not None:
                np.add.at(sup.Kff.data, sup.friction_diag, np.repeat(k_eff[:, None], 2, axis=1))
            try:
                du, its = self.solve_linear(sup.Kff, -r)
            except SolverError as err:  # a failed attempt like any other: cut back
                error = str(err)
                break
            linear += its
            if previous is not None:  # Aitken's dynamic relaxation of the secant correction
                change = du - previous
                omega = float(np.clip(-omega * (previous @ change) / max(change @ change, 1e-300), 0.2, 5.0))
            previous = du
            u = u.copy()
            u[sup.free] += omega * du
        if t is not None:
            state.slip = state.u[sup.friction_dofs] - t / self.penalty
            state.traction = t
            state.sliding = k_eff < self.penalty * (1 - 1e-9)
        info = {"iterations": iteration, "converged": residual <= cfg.tol and not error, "residual": residual,
                "linear_iterations": linear, "force_N": -float(f[sup.top_z].sum()),
                "stored_J": 0.5 * float(state.u @ f), "error": error}
        return state, info

    def _spring_J(self, state: DamageState) -> float:
        """Energy (J) in the Coulomb stick springs, 1/2 |t|^2 / penalty."""
        if state.traction is None:
            return 0.0
        return 0.5 * float(np.sum(state.traction**2)) / self.penalty

    def _step_energy(self, conv: DamageState, state: DamageState, info: dict, last: StepRecord, ddelta: float,
                     peak_force: float) -> dict:
        """Energy increments of a step from ``conv`` (recorded as ``last``) to ``state`` and its jump measures."""
        dissipation = float(np.sum(self.op.weights * 0.5 * (conv.release + state.release) * (state.d - conv.d)))
        friction = 0.0 if state.slip is None else float(np.sum(state.traction * (state.slip - conv.slip)))
        work = 0.5 * (info["force_N"] + last.force_N) * ddelta
        spring = self._spring_J(state)
        residual = work - (info["stored_J"] + spring - last.stored_J - last.penalty_stored_J) - dissipation - friction
        drop = (abs(last.force_N) - abs(info["force_N"])) / max(abs(peak_force), 1e-300)
        cfg = self.material.solver
        scale = max(abs(last.work_J + work), 1e-300)
        jump = bool(drop > cfg.jump_force_drop or abs(residual) > cfg.jump_energy_tol * scale)
        return {"work": work, "dissipation": dissipation, "friction": friction, "spring": spring,
                "residual": residual, "drop": drop, "jump": jump}

    def _nonconverged(self, step: int, delta: float, info: dict, cutbacks: int, progress) -> str:
        """Warn about (or raise for) a step that did not converge; returns the message."""
        cfg = self.material.solver
        message = (f"step {step} at {delta * 1e3:.4g} mm did NOT converge after {cutbacks} cutbacks "
                   f"({info['iterations']} iterations, residual {info['residual']:.2e} > tol {cfg.tol:g}"
                   + (f"; linear solver: {info['error']}" if info.get("error") else "") + ")")
        if cfg.on_nonconverged == "raise":
            raise DamageNotConverged(message)
        if cfg.on_nonconverged == "stop":
            progress("WARNING: " + message + "; run stopped (stop_reason 'not_converged'): the last converged "
                     "step is the end")
        else:
            progress("WARNING: " + message + "; its state is carried on, every later step is flagged "
                     "after_nonconverged")
        return message

    def run(self, max_displacement_m: float | None = None, progress: Callable[[str], None] = print,
            on_step: Callable[[StepRecord, DamageState], None] | None = None) -> DamageRun:
        """Load by platen shortening until ``stop_fraction`` post-peak or the largest travel.

        Parameters
        ----------
        max_displacement_m : float, optional
            Largest platen shortening (m; negative: extension); default ``solver.max_strain`` x height.
        progress : callable
            Receives one line per step and every warning.
        on_step : callable, optional
            ``on_step(record, state)`` for every recorded step.

        Returns
        -------
        DamageRun
            The steps, the peak, the states at the peak, first damage and the end, and why the run stopped.

        Raises
        ------
        DamageNotConverged
            With ``on_nonconverged = 'raise'``, for a step that does not converge.
        """
        cfg = self.material.solver
        H = self.height_m
        target = cfg.max_strain * H if max_displacement_m is None else max_displacement_m
        sign = 1.0 if target > 0 else -1.0
        start = time.perf_counter()
        conv, first, info, onset, onset_point = self._onset(target)
        # proportional loading from zero: the work, and the friction work of points sliding with a growing
        # normal force, are half the final force times the travel
        work = 0.5 * info["force_N"] * first
        friction = 0.0 if conv.slip is None else 0.5 * float(np.sum(conv.traction * conv.slip))
        spring = self._spring_J(conv)
        dissipation = float(np.sum(self.op.weights * 0.5 * conv.release * conv.d))  # 0 unless the probe damaged
        residual = work - info["stored_J"] - spring - friction - dissipation
        tainted = False
        stop_reason = ""
        if not info["converged"]:
            self._nonconverged(1, first, info, 0, progress)
            tainted = True
            if cfg.on_nonconverged == "stop":
                stop_reason = "not_converged"
        records = [self._record(1, first, info, 0, conv, work, start, material_dissipation_J=dissipation,
                                friction_work_J=friction, penalty_stored_J=spring, balance_residual_J=residual,
                                step_balance_residual_J=residual)]
        peak = records[0] if records[0].converged else None  # the peak is an equilibrium state
        peak_state, elastic_state = conv.copy(), conv.copy()
        first_damage = conv.copy() if records[0].damaged_points else None
        if on_step:
            on_step(records[0], conv)
        progress(f"step 1: elastic to {first * 1e3:.4g} mm (onset of damage at {onset * 1e3:.4g} mm), "
                 f"force {records[0].force_N / 1e3:.4g} kN")
        prev_u, prev_delta, delta = np.zeros_like(conv.u), 0.0, first
        first_step = cfg.step_strain * H
        steps = LoadSteps(first_step, cfg.max_cutbacks, growth=1.5, fast_iterations=cfg.max_iter // 6,
                          max_size=cfg.max_step_strain * H, min_size=first_step / 2**cfg.max_cutbacks,
                          slow_iterations=cfg.max_iter // 2, shrink=0.7, sliver=1.25)
        failed = None
        if not stop_reason and abs(first) >= abs(target) * (1 - 1e-12):
            stop_reason = "max_strain"
        while not stop_reason:
            peak_force = (peak or records[0]).force_N

            def solve(size: float, cutbacks: int):
                new = delta + sign * size
                guess = conv.u + (new - delta) / (delta - prev_delta) * (conv.u - prev_u)
                state, info = self.equilibrate(conv, guess, new)
                energy = self._step_energy(conv, state, info, records[-1], new - delta, peak_force)
                return (new, state, info, energy), info["converged"] and not energy["jump"]

            attempts = steps.attempt(steps.next_size(abs(target - delta)), solve)
            chosen = attempts[-1]
            if not chosen.accepted and not chosen.result[2]["converged"]:
                jumped = [a for a in attempts if a.result[2]["converged"]]  # converged, but a jump
                if jumped:  # the smaller steps find no equilibrium near the path: the jump stands (a snap-back)
                    chosen = jumped[-1]
            new, state, info, energy = chosen.result
            size, cutbacks = chosen.size, chosen.cutbacks
            jump_cut = any(a.result[2]["converged"] for a in attempts[:-1])  # halved for a jump
            info = {**info, "iterations_all_attempts": sum(a.result[2]["iterations"] for a in attempts),
                    "linear_iterations": sum(a.result[2]["linear_iterations"] for a in attempts)}
            number = len(records) + 1
            snap = bool(info["converged"] and energy["jump"])
            if not info["converged"]:
                self._nonconverged(number, new, info, cutbacks, progress)
                if cfg.on_nonconverged == "stop":
                    failed = self._record(number, new, info, cutbacks, state, records[-1].work_J + energy["work"],
                                          start, step_balance_residual_J=energy["residual"],
                                          force_drop=energy["drop"], after_nonconverged=tainted,
                                          error=info.get("error", ""))
                    stop_reason = "not_converged"
                    break
            if snap:
                progress(f"WARNING: step {number} at {new * 1e3:.4g} mm is a SNAP-BACK: converged, but the force "
                         f"fell from {records[-1].force_N / 1e3:.4g} to {info['force_N'] / 1e3:.4g} kN "
                         f"({energy['drop']:.0%} of the peak) and the energy balance of the step is off by "
                         f"{energy['residual']:.3g} J after {cutbacks} cutbacks: an equilibrium state reached by "
                         f"an untraced jump (snap_back = true)")
            work += energy["work"]
            dissipation += energy["dissipation"]
            friction += energy["friction"]
            residual += energy["residual"]
            prev_u, prev_delta, conv, delta = conv.u, delta, state, new
            record = self._record(number, new, info, cutbacks, conv, work, start,
                                  material_dissipation_J=dissipation, friction_work_J=friction,
                                  penalty_stored_J=energy["spring"], balance_residual_J=residual,
                                  step_balance_residual_J=energy["residual"], force_drop=energy["drop"],
                                  snap_back=snap, after_nonconverged=tainted, error=info.get("error", ""))
            tainted = tainted or not record.converged
            records.append(record)
            if record.converged and (peak is None or abs(record.force_N) > abs(peak.force_N)):
                peak, peak_state = record, conv.copy()
            if first_damage is None and record.damaged_points:
                first_damage = conv.copy()
            if on_step:
                on_step(record, conv)
            reference = (peak or records[0]).force_N
            progress(f"step {record.step}: {new * 1e3:.4g} mm, {record.force_N / 1e3:.4g} kN "
                     f"({record.force_N / reference:.0%} of peak), {record.iterations} iterations"
                     + (f", {cutbacks} cutbacks" if cutbacks else "") + f", {record.damaged_points} damaged points")
            if (record.converged and peak is not None and peak.step < record.step
                    and abs(record.force_N) < cfg.stop_fraction * abs(peak.force_N)):
                stop_reason = "post_peak"
            elif abs(new) >= abs(target) * (1 - 1e-12):
                stop_reason = "max_strain"
            elif len(records) >= cfg.max_steps:
                stop_reason = "max_steps"
            if jump_cut:  # the step was halved for a jump: do not grow it straight back
                steps.hold(size)
            else:
                steps.grow(size, record.iterations, record.converged)
        if peak is None:  # no step converged: the first one stands in (flagged converged = false)
            peak, peak_state = records[0], elastic_state.copy()
        return DamageRun(records, peak, peak_state, conv, elastic_state, first_damage, float(onset), onset_point,
                         stop_reason, self._friction_summary(conv), failed)

    def _onset(self, target: float) -> tuple[DamageState, float, dict, float, tuple[int, int]]:
        """Solve a small travel, scale it to the onset of damage (or to ``target`` if nearer).

        Below the onset the problem is linear (and, with Coulomb friction, positively homogeneous under this
        proportional loading), so scaling is exact. Returns the state, its travel (m), its solve info, the
        onset travel (m) and the (element, Gauss point) that reaches the loading index 1 first.
        """
        cfg = self.material.solver
        probe = math.copysign(min(cfg.step_strain * self.height_m, abs(target)), target)
        zero = self.initial_state()
        state, info = self.equilibrate(zero, zero.u, probe)
        index = self.loading_index_of(state.u)
        point = np.unravel_index(int(np.argmax(index)), index.shape)
        peak_index = float(index.max())
        onset = probe / peak_index if peak_index > 0 else math.inf
        if peak_index >= 1.0:  # already damaging at the probe: keep it as the first step
            return state, probe, info, onset, (int(point[0]), int(point[1]))
        first, factor = onset_step(probe, onset, target)
        def scaled(a, power=1):
            return None if a is None else a * factor**power
        state = DamageState(state.u * factor, np.maximum(1.0, index * factor), zero.mode, zero.d,
                            scaled(state.slip), scaled(state.release, 2), scaled(state.traction), state.sliding)
        info = {**info, "force_N": info["force_N"] * factor, "stored_J": info["stored_J"] * factor**2}
        return state, first, info, onset, (int(point[0]), int(point[1]))

    def _record(self, step: int, delta: float, info: dict, cutbacks: int, state: DamageState, work: float,
                start: float, **extra) -> StepRecord:
        return StepRecord(step, float(delta), info["force_N"], info["iterations"], bool(info["converged"]),
                          info["residual"], cutbacks, info.get("iterations_all_attempts", info["iterations"]),
                          info["linear_iterations"], int((state.d > 0).sum()),
                          float(state.d.max()), float(work), info["stored_J"], time.perf_counter() - start, **extra)

    def _friction_summary(self, state: DamageState) -> dict:
        if state.slip is None:
            return {}
        # sliding in the last step: the return mapping cut the stick spring (k_eff < penalty); slipped at all:
        # a slip above 1e-6 of the largest tangential displacement of the contact points (not round-off)
        sliding = np.zeros(len(state.slip), dtype=bool) if state.sliding is None else state.sliding
        tangential = float(np.abs(state.u[self.sup.friction_dofs]).max())
        slipped = np.linalg.norm(state.slip, axis=1) > 1e-6 * max(tangential, 1e-300)
        bottom = self.sup.normal_sign > 0
        return {"mu": self.mu, "penalty_N_per_m": self.penalty,
                "slip_fraction_bottom": float(sliding[bottom].mean()),
                "slip_fraction_top": float(sliding[~bottom].mean()),
                "slipped_fraction_bottom": float(slipped[bottom].mean()),
                "slipped_fraction_top": float(slipped[~bottom].mean()),
                "slip_rule": "slip_fraction: points sliding in the last step (return mapping active, k_eff < "
                             "penalty); slipped_fraction: points whose accumulated slip exceeds 1e-6 of the largest "
                             "tangential contact displacement",
                "method": "penalty stick spring per contact point, Coulomb return mapping, inside the secant iteration"}
