"""``Assembly``: the arrays of one 3-D bonded-sphere model, the kernels' groups built on them, stepping, bonds,
walls and energies.

The arrays are allocated once, here; :func:`dem.spheres.step.run_steps` updates them in place
(``docs/dem3d.md``).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import Diverged, TimeStepError
from ..threads import set_threads
from . import groups as G
from .laws import pair_vectors, unbalanced_ratio
from .neighbours import rebuild_neighbours
from .step import run_steps
from .timestep import critical_time_step

PAIRS_PER_SPHERE = 16
"""Capacity of the pair list per sphere (a dense packing has 6 contacts per sphere counted once, more within
the skin and with unequal radii)."""

SKIN = 0.25
"""The Verlet skin over the smallest radius."""


def pair_capacity(n_spheres: int, pairs_per_sphere: int) -> int:
    """Entries of the pair list: ``pairs_per_sphere`` per sphere, rounded up to whole blocks of ``LANES``."""
    return -(-pairs_per_sphere * n_spheres // G.LANES) * G.LANES


def make_pairs(capacity: int) -> G.Pairs:
    """An empty pair list of ``capacity`` entries (a multiple of ``LANES``)."""
    if capacity % G.LANES:
        raise ValueError(f"capacity must be a multiple of LANES = {G.LANES} pairs, got {capacity}")
    return G.Pairs(i=np.zeros(capacity, dtype=np.int64), j=np.zeros(capacity, dtype=np.int64),
                   state=np.zeros(capacity, dtype=np.int8),
                   vectors=np.zeros((capacity // G.LANES, G.N_VECTORS * G.LANES)),
                   normal=np.zeros(capacity), pb_normal=np.zeros(capacity),
                   pb_shear=np.zeros((capacity, 3)), pb_twist=np.zeros(capacity), pb_bend=np.zeros((capacity, 3)))


class Assembly:
    """All state of one 3-D model (SI units) and the groups of arrays the kernels read and write.

    Parameters
    ----------
    pos : ndarray, shape (n, 3)
        Centres (m).
    radius : ndarray, shape (n,)
        Radii (m).
    density : float
        kg/m^3.
    law : groups.Law
        The linear contact and the local damping.
    bond : groups.Bond
        The bond model and its parameters.
    pairs_per_sphere : int
        Capacity of the pair list per sphere.
    """

    def __init__(self, pos, radius, density: float, law: G.Law, bond: G.Bond,
                 pairs_per_sphere: int = PAIRS_PER_SPHERE):
        pos = np.array(pos, dtype=float)
        radius = np.array(radius, dtype=float)
        n = len(radius)
        cap = pair_capacity(n, pairs_per_sphere)
        mass = 4.0 / 3.0 * math.pi * density * radius**3
        self.density = float(density)
        self.law = law
        self.bond = bond
        self.spheres = G.Spheres(pos=pos, vel=np.zeros((n, 3)), omega=np.zeros((n, 3)), radius=radius, mass=mass,
                                 inertia=0.4 * mass * radius**2, fixed=np.zeros(n, dtype=np.bool_),
                                 force=np.zeros((n, 3)), moment=np.zeros((n, 3)))
        self.pairs = make_pairs(cap)
        self.neighbours = G.Neighbours(
            skin=SKIN * float(radius.min()), ref_pos=np.full((n, 3), 1e300), cell_head=np.zeros(2 * n + 64, np.int64),
            cell_next=np.zeros(n, np.int64), cand_i=np.zeros(cap, np.int64), cand_j=np.zeros(cap, np.int64),
            merged=make_pairs(cap), pair_start=np.zeros(n + 1, np.int64), adj_start=np.zeros(n + 1, np.int64),
            adj_pair=np.zeros(cap, np.int64), wall_spheres=np.zeros((G.N_WALLS, n), np.int64),
            wall_count=np.zeros(G.N_WALLS, np.int64), wall_ref=np.zeros(G.N_WALLS), moved=np.zeros(G.CHUNKS, np.int8))
        self.contacts = G.Contacts(forces=np.zeros((cap // G.LANES, G.N_OUTPUTS * G.LANES)),
                                   broke=np.zeros(cap, dtype=np.int8),
                                   lanes=np.zeros((G.CHUNKS, G.N_LANE_ROWS * G.LANES)))
        self.walls = G.Walls(pos=np.zeros(G.N_WALLS), vel=np.zeros(G.N_WALLS),
                             active=np.zeros(G.N_WALLS, dtype=np.bool_), kn=np.zeros(G.N_WALLS),
                             ks=np.zeros(G.N_WALLS), friction=np.zeros(G.N_WALLS), shear=np.zeros((n, G.N_WALLS, 3)),
                             bonded=np.zeros((n, G.N_WALLS), dtype=np.int8),
                             normal_force=np.zeros((n, G.N_WALLS)), force=np.zeros((G.N_WALLS, 3)))
        self.cracks = np.zeros((cap, G.N_CRACK))
        self.broken = np.zeros(2, dtype=np.int64)
        self.n_pairs = 0
        self.n_cracks = 0
        self.step = 0
        self.rebuilds = 0
        self.dt = 0.0
        self.refresh_pairs()

    # ------------------------------------------------------------------ set-up
    @property
    def n(self) -> int:
        """Number of spheres."""
        return len(self.spheres.radius)

    def refresh_pairs(self) -> None:
        """Rebuild the pair list (and its adjacency) now, keeping the pairs' state."""
        out = rebuild_neighbours(self.spheres, self.pairs, self.n_pairs, self.neighbours)
        self.check(out, 0)
        self.n_pairs = int(out)

    def bond_touching(self, gap_tol: float = 1e-9) -> int:
        """Bond every pair whose gap is below ``gap_tol`` x the smaller radius (touching or overlapping).

        Parameters
        ----------
        gap_tol : float
            Relative gap (1).

        Returns
        -------
        int
            Number of bonds.
        """
        self.refresh_pairs()
        c = slice(0, self.n_pairs)
        i, j = self.pairs.i[c], self.pairs.j[c]
        pos, r = self.spheres.pos, self.spheres.radius
        gap = np.linalg.norm(pos[j] - pos[i], axis=1) - r[i] - r[j]
        touching = gap < gap_tol * np.minimum(r[i], r[j])
        self.pairs.state[c] = np.where(touching, G.BONDED, self.pairs.state[c])
        return int(touching.sum())

    def set_wall(self, wall: int, pos: float, kn: float, ks: float, friction: float = 0.0,
                 vel: float = 0.0) -> None:
        """Activate one of the six walls (``groups.BOTTOM`` ... ``groups.Y_HIGH``).

        Parameters
        ----------
        wall : int
            Which wall.
        pos : float
            Its position along its axis (m).
        kn, ks : float
            Its contact stiffnesses (N/m).
        friction : float
            Coulomb coefficient (1; 0: frictionless).
        vel : float
            Its constant speed along its axis (m/s).
        """
        w = self.walls
        w.pos[wall], w.kn[wall], w.ks[wall], w.friction[wall], w.vel[wall] = pos, kn, ks, friction, vel
        w.active[wall] = True

    def remove_wall(self, wall: int) -> None:
        """Deactivate one of the six walls: its contacts are cleared, and the step passes it over from now on."""
        w = self.walls
        w.active[wall] = False
        w.shear[:, wall] = 0.0
        w.normal_force[:, wall] = 0.0
        w.bonded[:, wall] = 0

    def bond_to_wall(self, wall: int) -> int:
        """The ``bonded`` platen condition: the spheres touching ``wall`` stick to it (no slip, tension).

        Returns
        -------
        int
            Number of spheres bonded to the wall.
        """
        a, sign = G.WALL_AXIS[wall], G.WALL_SIGN[wall]
        gap = sign * (self.spheres.pos[:, a] - self.walls.pos[wall]) - self.spheres.radius
        touching = gap <= 1e-9 * self.spheres.radius
        self.walls.bonded[:, wall] = touching
        return int(touching.sum())

    @property
    def dt_critical(self) -> float:
        """The critical step (s) of these spheres, contacts and walls (:func:`timestep.critical_time_step`)."""
        w = self.walls
        return critical_time_step(self.law, self.bond, float(w.kn.max()), float(w.ks.max()), self.density,
                                  float(self.spheres.radius.min()))

    def set_time_step(self, dt: float | None = None, safety: float = 0.5) -> None:
        """Set the step: ``dt`` (s), refused above critical, or ``safety`` x critical.

        Raises
        ------
        TimeStepError
            If ``dt`` is above the critical step.
        """
        critical = self.dt_critical
        if dt is None:
            dt = safety * critical
        elif dt > critical:
            raise TimeStepError(f"dt = {dt:g} s is above the critical time step {critical:.4g} s")
        self.dt = float(dt)

    # ------------------------------------------------------------------ stepping
    def run(self, n_steps: int, threads: int = 1, record_every: int | None = None,
            rebuild_first: bool = False) -> np.ndarray:
        """Advance by explicit steps (:func:`dem.spheres.step.run_steps`).

        Parameters
        ----------
        n_steps : int
            Steps to take.
        threads : int
            1: the serial path; more: the parallel path on that many numba threads (the same bits).
        record_every : int, optional
            Steps between recorder rows (default: one row at the end).
        rebuild_first : bool
            Rebuild the pair list before the first step.

        Returns
        -------
        ndarray, shape (k, groups.N_REC)
            The recorder rows (columns ``groups.REC_*``).

        Raises
        ------
        Diverged
            A position is not finite or beyond ``groups.POSITION_LIMIT``.
        """
        if threads > 1:
            set_threads(threads)
        every = max(int(record_every or n_steps), 1)
        rows = np.zeros((n_steps // every + 1, G.N_REC))
        out = run_steps(G.Stepping(dt=float(self.dt), first_step=int(self.step), n_steps=int(n_steps),
                                   rebuild_first=bool(rebuild_first), parallel=threads > 1),
                        self.spheres, self.pairs, int(self.n_pairs), self.neighbours, self.contacts, self.walls,
                        self.law, self.bond, G.Recorders(every=every, rows=rows, cracks=self.cracks,
                                                         broken=self.broken),
                        int(self.n_cracks), G.CHUNKS)
        self.rebuilds += int(out.rebuilds)
        self.check(out.n_pairs, n_steps)
        self.n_pairs, self.n_cracks = int(out.n_pairs), int(out.n_cracks)
        self.step += n_steps
        return rows[: out.n_records]

    def check(self, n_pairs: int, n_steps: int) -> None:
        """Raise for a return code of the kernels: ``Diverged`` for DIVERGED, RuntimeError for OVERFLOW."""
        if n_pairs == G.DIVERGED:
            raise Diverged(f"the 3-D DEM state diverged within steps {self.step}-{self.step + n_steps}: a sphere "
                           f"position is not finite or beyond {G.POSITION_LIMIT:g} m (dt = {self.dt:.4g} s)")
        if n_pairs == G.OVERFLOW:
            raise RuntimeError(f"pair list overflow: more than {self.pairs.i.shape[0] // self.n} pairs per sphere")

    def unbalanced_ratio(self) -> float:
        """Mean unbalanced force over mean contact force after the last step (1), PFC's equilibrium measure."""
        return float(unbalanced_ratio(self.spheres.force, self.n_pairs, self.pairs.normal[: self.n_pairs]))

    # ------------------------------------------------------------------ energies
    def kinetic_energy(self, vel: np.ndarray | None = None, omega: np.ndarray | None = None) -> float:
        """Kinetic energy (J) of translation and rotation, of the given velocities or the current ones."""
        s = self.spheres
        vel = s.vel if vel is None else vel
        omega = s.omega if omega is None else omega
        return float(0.5 * (s.mass * (vel**2).sum(axis=1)).sum() + 0.5 * (s.inertia * (omega**2).sum(axis=1)).sum())

    def potential_energy(self, pos: np.ndarray | None = None) -> float:
        """Energy (J) stored in the springs: the normal springs from the overlaps at ``pos`` (default: the
        current centres), the shear springs and the parallel bonds from their stored forces and moments
        (those of the last step's positions), the walls the same way. Exact for elastic states (no slip).
        """
        s, p, w, law, bond = self.spheres, self.pairs, self.walls, self.law, self.bond
        pos = s.pos if pos is None else pos
        c = slice(0, self.n_pairs)
        i, j = p.i[c], p.j[c]
        overlap = s.radius[i] + s.radius[j] - np.linalg.norm(pos[j] - pos[i], axis=1)
        # the linear spring carries tension only under a contact bond (a parallel bond carries it itself)
        carried = ((p.state[c] == G.BONDED) & (bond.model == G.CONTACT_BOND)) | (overlap > 0)
        energy = 0.5 * law.kn * float((overlap[carried] ** 2).sum())
        if law.ks > 0:
            energy += 0.5 / law.ks * float((pair_vectors(p, self.n_pairs)[1] ** 2).sum())
        if bond.model == G.PARALLEL_BOND:
            rb = bond.pb_radius_multiplier * np.minimum(s.radius[i], s.radius[j])
            area, inertia = math.pi * rb**2, 0.25 * math.pi * rb**4
            energy += 0.5 * float((p.pb_normal[c] ** 2 / (bond.pb_kn * area)).sum())
            energy += 0.5 * float(((p.pb_bend[c] ** 2).sum(axis=1) / (bond.pb_kn * inertia)).sum())
            if bond.pb_ks > 0:
                energy += 0.5 * float(((p.pb_shear[c] ** 2).sum(axis=1) / (bond.pb_ks * area)).sum())
                energy += 0.5 * float((p.pb_twist[c] ** 2 / (bond.pb_ks * 2 * inertia)).sum())
        for k in np.flatnonzero(w.active):
            energy += 0.5 * float((w.normal_force[:, k] ** 2).sum()) / w.kn[k]
            if w.ks[k] > 0:
                energy += 0.5 * float((w.shear[:, k] ** 2).sum()) / w.ks[k]
        return energy
