"""The particle specimen: its state arrays, its critical time step, stepping, and its file.

``Specimen`` holds every array of one run of the bonded-particle model
(Cundall & Strack 1979; Potyondy & Cundall 2004), advances it with
:func:`dem.kernels.run_steps`, and saves it to one ``.npz`` to resume from
(``docs/dem.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from atomicfiles import atomic_path

from . import kernels as K
from . import kernels_parallel as KP
from .errors import Diverged, TimeStepError
from .params import PAPER_TIME_STEP_S, DemConfig
from .threads import set_threads
from .version import MODEL_VERSION

SQRT2 = math.sqrt(2.0)
MAX_CONTACTS = 6
"""Contacts (disks and walls) of the lightest disk the critical step allows for (equal disks: six)."""

BOX_MARGIN = 10.0
"""A disk farther than this many specimen sizes (max of width and height) from the specimen is debris thrown off by
the failure: no contact reaches it there, and it is held still where it is (``Specimen.hold_debris``)."""

PAIRS_PER_PARTICLE = 8
"""Capacity of the pair list per particle (2-D disks have at most about 6 neighbours within the skin)."""


def critical_time_step(config: DemConfig, r_min: float) -> float:
    """Critical step of the damped explicit scheme for the lightest disk: a bound, for any packing of at most
    six contacts per disk, on both bond models and with walls.

    2 sqrt(m / ((1 + alpha) k)) with k = 6 c, c the largest per-contact bound of the mass-scaled stiffness of
    translation and rotation together (``contact_stiffness_bound``; the derivation is in ``docs/dem.md``,
    "The time step").

    Parameters
    ----------
    config : DemConfig
        Stiffnesses, density, thickness, bond model and local damping.
    r_min : float
        Radius of the smallest disk (m).

    Returns
    -------
    float
        The critical time step (s).
    """
    return _root_two_critical(config, r_min) / SQRT2


def default_time_step(config: DemConfig, r_min: float) -> float:
    """The step used where none is given: ``dt_safety`` x :func:`critical_time_step`.

    Computed as (dt_safety / sqrt 2) x (sqrt 2 x critical), so that with the default ``dt_safety`` (0.4 sqrt 2)
    it is, to the last bit, the step 0.4 x 2 sqrt(m / ((1 + alpha) 6 K_n)) of the earlier bound wherever the
    normal stiffness dominates, as in the paper's configuration: the measured DEM results stay valid.

    Parameters
    ----------
    config : DemConfig
    r_min : float
        Radius of the smallest disk (m).

    Returns
    -------
    float
        The time step (s).
    """
    return config.dt_safety / SQRT2 * _root_two_critical(config, r_min)


def _root_two_critical(config: DemConfig, r_min: float) -> float:
    """sqrt 2 x the critical step (s): 2 sqrt(m / ((1 + alpha) 3 c)) with c the per-contact bound."""
    m_min = config.density_kg_m3 * math.pi * r_min**2 * config.thickness_m
    k_half = (MAX_CONTACTS / 2) * contact_stiffness_bound(config, r_min)
    return 2.0 * math.sqrt(m_min / ((1.0 + config.local_damping) * k_half))


def contact_stiffness_bound(config: DemConfig, r_min: float) -> float:
    """The largest stiffness (N/m) one contact adds to a disk's share of the stiffness energy, in translation
    or rotation (rotation measured by psi = r theta / sqrt 2, whose mass is the disk's mass m).

    A disk-disk contact of normal, shear and bending stiffness K_n, K_s, K_b bounds at
    max(2 K_n, min over gamma of max(K_s (2 + 4 / gamma), K_s (2 gamma + 4) + 4 K_b / r^2)), a wall
    contact at max(W_n, 3 W_s) (Cauchy-Schwarz on the relative displacements, ``docs/dem.md``).

    Parameters
    ----------
    config : DemConfig
        Stiffnesses, thickness and bond model.
    r_min : float
        Radius of the smallest disk (m): the parallel bond's beam scales with it.

    Returns
    -------
    float
        The bound (N/m).
    """
    c = config
    t = c.thickness_m
    parallel = c.bond_model == "parallel"
    beam_area = 2 * c.pb_radius_multiplier * r_min * t if parallel else 0.0
    beam_inertia = 2 / 3 * (c.pb_radius_multiplier * r_min) ** 3 * t if parallel else 0.0
    k_n = c.kn_N_m * t + c.pb_kn_Pa_m * beam_area
    k_s = c.ks_N_m * t + c.pb_ks_Pa_m * beam_area
    bending = 4.0 * c.pb_kn_Pa_m * beam_inertia / r_min**2
    if k_s > 0.0:  # the weight gamma that balances the shear's translation and rotation shares
        b = bending / k_s
        gamma = (math.sqrt((2.0 + b) ** 2 + 32.0) - (2.0 + b)) / 4.0
        shear = k_s * (2.0 + 4.0 / gamma)
    else:
        shear = bending
    wall = max(c.wall_kn_N_m * t, 3.0 * c.wall_ks_N_m * t)
    return max(2.0 * k_n, shear, wall)


def time_step_error(dt: float, critical: float) -> TimeStepError:
    """The refusal of a step above critical, with both numbers.

    Parameters
    ----------
    dt, critical : float
        The step asked for and the critical step (s).

    Returns
    -------
    TimeStepError
        The error to raise; its message names the paper's step where that was the one asked for.
    """
    paper = (" (the paper's 1e-5 s is above critical for its own stiffness and mm-size disks)"
             if dt == PAPER_TIME_STEP_S else "")
    return TimeStepError(f"dt_s = {dt:g} s is above the critical time step {critical:.4g} s{paper}; "
                         f"use dt_s <= {critical:.4g} s or leave it unset (dt_safety x critical)")


@dataclass
class Specimen:
    """All state of one DEM run (SI units); the kernels' groups are built from these arrays."""

    pos: np.ndarray  # (n, 2) m
    radius: np.ndarray  # (n,) m
    config: DemConfig = field(repr=False)
    dt: float = 0.0
    step: int = 0
    vel: np.ndarray = None  # (n, 2) m/s
    omega: np.ndarray = None  # (n,) rad/s
    n_pairs: int = 0
    pi: np.ndarray = None
    pj: np.ndarray = None
    state: np.ndarray = None  # UNBONDED / BONDED per pair
    shear: np.ndarray = None  # N, shear force on j along t
    normal: np.ndarray = None  # N, normal force, compression positive
    pb: np.ndarray = None  # (capacity, 3) parallel-bond normal force N, shear force N, moment N m
    ref_pos: np.ndarray = None
    wall_pos: np.ndarray = None  # bottom y, top y, left x, right x (m)
    wall_vel: np.ndarray = None  # rates of wall_pos (m/s)
    wall_active: np.ndarray = None
    wall_shear: np.ndarray = None  # (n, 4) N
    wall_bonded: np.ndarray = None  # (n, 4) 1 where a particle is bonded to a platen
    wall_normal_force: np.ndarray = None  # (n, 4) N
    cracks: np.ndarray = None  # (capacity, 5): step, x m, y m, mode, normal angle rad
    n_cracks: int = 0
    broken: np.ndarray = None  # (2,) tensile, shear
    strength: np.ndarray = None  # (n,) bond-strength multiplier per disk; a bond takes the smaller of its two
    friction: float = 0.0  # inter-particle Coulomb coefficient in force (genesis uses 0)
    platen_friction: float = 0.0
    rebuilds: int = 0  # neighbour-list rebuilds so far

    SAVED = ("pos", "radius", "vel", "omega", "pi", "pj", "state", "shear", "normal", "pb", "ref_pos",
             "wall_pos", "wall_vel", "wall_active", "wall_shear", "wall_bonded", "wall_normal_force",
             "cracks", "broken", "strength")
    SCALARS = ("dt", "step", "n_pairs", "n_cracks", "friction", "platen_friction", "rebuilds")

    def __post_init__(self):
        n = len(self.radius)
        cap = PAIRS_PER_PARTICLE * n
        zeros = {
            "vel": (n, 2), "omega": (n,), "shear": (cap,), "normal": (cap,), "pb": (cap, 3),
            "wall_shear": (n, 4), "wall_normal_force": (n, 4), "cracks": (cap, 5),
        }
        for name, shape in zeros.items():
            if getattr(self, name) is None:
                setattr(self, name, np.zeros(shape))
        if self.pi is None:
            self.pi = np.zeros(cap, dtype=np.int64)
            self.pj = np.zeros(cap, dtype=np.int64)
            self.state = np.zeros(cap, dtype=np.int8)
        if self.ref_pos is None:
            self.ref_pos = np.full((n, 2), 1e300)  # forces a first build (finite: the kernels use fastmath)
        if self.wall_pos is None:
            self.wall_pos = np.zeros(4)
            self.wall_vel = np.zeros(4)
            self.wall_active = np.zeros(4, dtype=np.bool_)
        if self.wall_bonded is None:
            self.wall_bonded = np.zeros((n, 4), dtype=np.int8)
        if self.broken is None:
            self.broken = np.zeros(2, dtype=np.int64)
        if self.strength is None:
            self.strength = np.ones(n)
        self.update_mass()
        self.fixed = np.zeros(n, dtype=np.bool_)
        self.force = np.zeros((n, 2))
        self.moment = np.zeros(n)
        self._scratch = {  # the neighbour search's working arrays (kernels.Neighbours)
            "cell_head": np.zeros(4 * n + 64, dtype=np.int64), "cell_next": np.zeros(n, dtype=np.int64),
            "cand_i": np.zeros(cap, dtype=np.int64), "cand_j": np.zeros(cap, dtype=np.int64),
            "merged": K.Pairs(i=np.zeros(cap, dtype=np.int64), j=np.zeros(cap, dtype=np.int64),
                              state=np.zeros(cap, dtype=np.int8), shear=np.zeros(cap), normal=np.zeros(cap),
                              pb=np.zeros((cap, 3))),
            "wall_near": np.zeros((n, 4), dtype=np.int8), "wall_ref": np.zeros(4),
        }
        self.wall_force = np.zeros((4, 2))
        self._gather = None  # stage 2's per-pair scratch (kernels.Gather), made at the first run
        self._chunk_scratch = None  # the parallel path's per-range scratch (kernels_parallel.ChunkScratch)

    def update_mass(self) -> None:
        """Masses (kg) and moments of inertia (kg m^2) of the disks from their current radii."""
        c = self.config
        self.mass = c.density_kg_m3 * math.pi * self.radius**2 * c.thickness_m
        self.inertia = 0.5 * self.mass * self.radius**2

    # ------------------------------------------------------------------ geometry
    @property
    def n(self) -> int:
        """Number of disks."""
        return len(self.radius)

    @property
    def skin(self) -> float:
        """Verlet skin (m): a quarter of the smallest radius."""
        return 0.25 * float(self.radius.min())

    @property
    def dt_critical(self) -> float:
        """Critical time step (s) of the current disks (:func:`critical_time_step`)."""
        return critical_time_step(self.config, float(self.radius.min()))

    def set_time_step(self, dt: float | None) -> None:
        """Set the time step.

        Parameters
        ----------
        dt : float or None
            The step (s); None: ``dt_safety`` x the critical step.

        Raises
        ------
        TimeStepError
            If ``dt`` is above the critical step.
        """
        critical = self.dt_critical
        if dt is None:
            dt = default_time_step(self.config, float(self.radius.min()))
        elif dt > critical:
            raise time_step_error(dt, critical)
        self.dt = float(dt)

    # ------------------------------------------------------------------ stepping
    def run(self, nsteps: int, record_every: int, band: tuple[float, float] | None = None,
            rebuild_first: bool = True) -> np.ndarray:
        """Advance the specimen by explicit steps: :func:`dem.kernels.run_steps`, or with ``config.threads`` > 1
        :func:`dem.kernels_parallel.run_steps` on that many numba threads (the same bits).

        Parameters
        ----------
        nsteps : int
            Steps to take.
        record_every : int
            Steps between recorder rows.
        band : (float, float), optional
            y range (m) of the lateral-width measure; default: all particles.
        rebuild_first : bool
            Rebuild the neighbour list before the first step.

        Returns
        -------
        ndarray, shape (k, kernels.N_REC)
            The recorder rows (columns ``kernels.REC_*``: step, time s, platen positions m, platen
            reactions N, width m, tensile and shear breaks).
        """
        self.hold_debris()  # also after a resume: held is a function of the saved positions
        records = np.zeros((nsteps // record_every + 1, K.N_REC))
        band = np.array(band if band is not None else (-np.inf, np.inf), dtype=float)
        groups = {
            "stepping": K.Stepping(dt=float(self.dt), first_step=int(self.step), n_steps=int(nsteps),
                                   rebuild_first=bool(rebuild_first)),
            "particles": self._particles(), "pairs": self._pairs(), "n_pairs": int(self.n_pairs),
            "neighbours": self._neighbours(), "walls": self._walls(), "contact_law": self._contact_law(),
            "bond_law": self._bond_law(),
            "recorders": K.Recorders(every=int(record_every), band=band, rows=records, cracks=self.cracks,
                                     broken=self.broken),
            "n_cracks": int(self.n_cracks),
        }
        if self._gather is None or self._gather.force.shape[0] != len(self.pi) or len(self._gather.adj_start) != self.n + 1:
            self._gather = K.make_gather(self.n, len(self.pi))
        threads = self.config.threads
        if threads == 1:
            out = K.run_steps(**groups, gather=self._gather)
        else:  # the parallel path (dem.kernels_parallel): the same bits on numba's threads
            set_threads(threads)
            n_chunks = KP.chunks(threads)
            scratch = self._chunk_scratch
            if scratch is None or scratch.per_chunk.shape[0] < n_chunks or scratch.wall_touch.shape[1] != self.n:
                self._chunk_scratch = scratch = KP.make_chunk_scratch(self.n, n_chunks)
            out = KP.run_steps(**groups, gather=self._gather, scratch=scratch, chunks=n_chunks)
        self.rebuilds += int(out.rebuilds)
        if out.n_pairs == K.DIVERGED:
            raise Diverged(f"the DEM state diverged within steps {self.step}-{self.step + nsteps}: a disk position is "
                           f"not finite or beyond {K.POSITION_LIMIT:g} m (dt = {self.dt:.4g} s, critical "
                           f"{self.dt_critical:.4g} s)")
        if out.n_pairs < 0:
            raise RuntimeError(f"pair list overflow: more than {PAIRS_PER_PARTICLE} pairs per particle")
        self.n_pairs, self.n_cracks = int(out.n_pairs), int(out.n_cracks)
        self.step += nsteps
        why = self.divergence()
        if why:
            raise Diverged(f"the DEM state diverged by step {self.step}: {why} (dt = {self.dt:.4g} s, critical "
                           f"{self.dt_critical:.4g} s)")
        self.hold_debris()
        return records[: out.n_records]

    def remove_wall(self, wall: int) -> None:
        """Take wall ``wall`` (``kernels.BOTTOM`` ... ``RIGHT``) out of the test: inactive, its contacts cleared
        (shear and normal force, N; bonds). The kernels pass over an inactive wall without touching its slots, so a
        wall is removed here, not by clearing ``wall_active`` alone."""
        self.wall_active[wall] = False
        self.wall_shear[:, wall] = 0.0
        self.wall_normal_force[:, wall] = 0.0
        self.wall_bonded[:, wall] = 0

    def outside_box(self) -> np.ndarray:
        """Which disks lie outside the box of ``BOX_MARGIN`` specimen sizes around the specimen (bool, (n,))."""
        c = self.config
        margin = BOX_MARGIN * max(c.width_m, c.height_m)
        low, high = np.array([-margin, -margin]), np.array([c.width_m + margin, c.height_m + margin])
        return ((self.pos < low) | (self.pos > high)).any(axis=1)

    def hold_debris(self) -> int:
        """Hold still, where they are, the disks with a finite state, not ``too_fast``, that have left the box of
        ``BOX_MARGIN`` specimen sizes: fragments thrown off by the failure at a few m/s (a free disk feels no
        damping, so it flies on). No contact reaches them there; they stay in the arrays (counted by ``debris``), and being a
        function of the positions, the same disks are held after a resume.

        Returns
        -------
        int
            The disks held now for the first time.
        """
        finite = (np.isfinite(self.pos).all(axis=1) & (np.abs(self.pos) <= K.POSITION_LIMIT).all(axis=1)
                  & np.isfinite(self.vel).all(axis=1) & np.isfinite(self.omega))
        new = self.outside_box() & finite & ~self.too_fast() & ~self.fixed
        if new.any():
            self.fixed[new] = True
            self.vel[new] = 0.0
            self.omega[new] = 0.0
        return int(new.sum())

    @property
    def debris(self) -> int:
        """Disks held still as debris outside the box (``hold_debris``)."""
        return int(self.fixed.sum())

    def divergence(self) -> str | None:
        """What shows that the explicit scheme has diverged, or None: the cheap check after every run of steps.

        A position, velocity or spin that is not finite; a disk whose kinetic energy exceeds 1/2 m (r / dt)^2, the
        energy of moving its own radius in one step (translation and rotation together). (A disk beyond the box
        of ``BOX_MARGIN`` specimen sizes is debris, held by ``hold_debris``, not a divergence; one beyond
        ``kernels.POSITION_LIMIT`` is caught by the kernels.)

        Returns
        -------
        str or None
            The reason, naming the first disk concerned.
        """
        bad = ~(np.isfinite(self.pos).all(axis=1) & np.isfinite(self.vel).all(axis=1) & np.isfinite(self.omega))
        if bad.any():
            return f"{int(bad.sum())} disks have a position or velocity that is not finite (disk {int(np.argmax(bad))})"
        fast = self.too_fast()
        if fast.any():
            k = int(np.argmax(fast))
            energy = self._speed_squared()[k]
            return (f"disk {k} moves {math.sqrt(energy) * self.dt / self.radius[k]:.3g} x its radius per step "
                    f"(kinetic energy {0.5 * self.mass[k] * energy:.3g} J)")
        return None

    def _speed_squared(self) -> np.ndarray:
        """2 E_kin / m of each disk, translation and rotation (m^2/s^2)."""
        return self.vel[:, 0] ** 2 + self.vel[:, 1] ** 2 + (self.inertia / self.mass) * self.omega**2

    def too_fast(self) -> np.ndarray:
        """Which disks have a kinetic energy above 1/2 m (r / dt)^2, that of moving their own radius in one step
        (bool, (n,)): the sign of a diverged scheme."""
        if self.dt <= 0:
            return np.zeros(self.n, dtype=bool)
        return self._speed_squared() > (self.radius / self.dt) ** 2

    # the kernels' groups, built from the current arrays at every run (views, nothing copied), so that an
    # array replaced on the specimen (update_mass, a test's edit) is the one the kernels see
    def _particles(self) -> K.Particles:
        return K.Particles(pos=self.pos, vel=self.vel, omega=self.omega, radius=self.radius, mass=self.mass,
                           inertia=self.inertia, fixed=self.fixed, force=self.force, moment=self.moment,
                           strength=self.strength)

    def _pairs(self) -> K.Pairs:
        return K.Pairs(i=self.pi, j=self.pj, state=self.state, shear=self.shear, normal=self.normal, pb=self.pb)

    def _neighbours(self) -> K.Neighbours:
        return K.Neighbours(skin=self.skin, ref_pos=self.ref_pos, **self._scratch)

    def _walls(self) -> K.Walls:
        return K.Walls(pos=self.wall_pos, vel=self.wall_vel, active=self.wall_active, shear=self.wall_shear,
                       bonded=self.wall_bonded, normal_force=self.wall_normal_force, force=self.wall_force)

    def _contact_law(self) -> K.ContactLaw:
        c = self.config
        t = c.thickness_m  # stiffnesses are per metre of thickness
        return K.ContactLaw(kn=float(c.kn_N_m * t), ks=float(c.ks_N_m * t), friction=float(self.friction),
                            local_damping=float(c.local_damping), viscous_damping=float(c.viscous_damping),
                            wall_kn=float(c.wall_kn_N_m * t), wall_ks=float(c.wall_ks_N_m * t),
                            platen_friction=float(self.platen_friction))

    def _bond_law(self) -> K.BondLaw:
        c = self.config
        t = c.thickness_m  # contact-bond strengths are per metre of thickness
        return K.BondLaw(model=1 if c.bond_model == "parallel" else 0, normal_strength=float(c.bond_normal_N * t),
                         shear_strength=float(c.bond_shear_N * t),
                         pb_radius_multiplier=float(c.pb_radius_multiplier), pb_kn=float(c.pb_kn_Pa_m),
                         pb_ks=float(c.pb_ks_Pa_m), pb_tensile=float(c.pb_tensile_Pa),
                         pb_shear=float(c.pb_shear_Pa), thickness=float(c.thickness_m))

    def unbalanced_ratio(self) -> float:
        """Mean unbalanced force over mean contact force after the last step (1), PFC's equilibrium measure."""
        return float(K.unbalanced_ratio(self.force, self.n_pairs, self.normal[: self.n_pairs]))

    # ------------------------------------------------------------------ derived quantities
    @property
    def n_bonds(self) -> int:
        """Number of intact bonds."""
        return int((self.state[: self.n_pairs] == K.BONDED).sum())

    def contacts(self) -> np.ndarray:
        """Indices (into the pair list) of the pairs that touch or are bonded.

        Returns
        -------
        ndarray of int
        """
        i, j = self.pi[: self.n_pairs], self.pj[: self.n_pairs]
        d = np.linalg.norm(self.pos[j] - self.pos[i], axis=1)
        touching = d < self.radius[i] + self.radius[j]
        return np.flatnonzero(touching | (self.state[: self.n_pairs] == K.BONDED))

    def porosity(self, box: tuple[float, float, float, float]) -> float:
        """Porosity 1 - (disk area - contact lens overlaps) / box area.

        Parameters
        ----------
        box : (float, float, float, float)
            x0, x1, y0, y1 (m).

        Returns
        -------
        float
            The porosity (1).
        """
        x0, x1, y0, y1 = box
        area = math.pi * float((self.radius**2).sum())
        c = self.contacts()
        i, j = self.pi[c], self.pj[c]
        d = np.linalg.norm(self.pos[j] - self.pos[i], axis=1)
        area -= float(lens_area(self.radius[i], self.radius[j], d).sum())
        return 1.0 - area / ((x1 - x0) * (y1 - y0))

    # ------------------------------------------------------------------ files
    def arrays(self, prefix: str = "") -> dict:
        """The whole state as named arrays, with the configuration and the model version.

        Parameters
        ----------
        prefix : str
            Put before every name (several states in one file).

        Returns
        -------
        dict
            Name -> ndarray, as :meth:`from_arrays` reads them.
        """
        arrays = {name: getattr(self, name) for name in self.SAVED}
        arrays.update({name: np.array(getattr(self, name)) for name in self.SCALARS})
        arrays["config_json"] = np.array(self.config.model_dump_json())
        arrays["model_version"] = np.array(MODEL_VERSION)
        return {prefix + name: value for name, value in arrays.items()}

    @classmethod
    def from_arrays(cls, data, prefix: str = "") -> Specimen:
        """The state named ``prefix`` + name in ``data`` (an open ``.npz`` or a dict), as :meth:`arrays` wrote it.

        Parameters
        ----------
        data : mapping
            Name -> array.
        prefix : str
            The state's prefix.

        Returns
        -------
        Specimen

        Raises
        ------
        KeyError
            A part of the state is missing.
        """
        config = DemConfig.model_validate_json(str(data[prefix + "config_json"]))
        kwargs = {name: np.array(data[prefix + name]) for name in cls.SAVED
                  if prefix + name in data}  # states without scatter
        scalars = {name: np.array(data[prefix + name]).item() for name in cls.SCALARS}
        return cls(config=config, **kwargs, **scalars)

    def save(self, path: Path) -> None:
        """Write the whole state to one ``.npz``, atomically (``atomicfiles.atomic_path``).

        Parameters
        ----------
        path : Path
            The ``.npz`` file.
        """
        save_arrays(path, self.arrays())

    @classmethod
    def load(cls, path: Path) -> Specimen:
        """Read a state written by :meth:`save`.

        Parameters
        ----------
        path : Path
            The ``.npz`` file.

        Returns
        -------
        Specimen
        """
        with np.load(path) as data:
            return cls.from_arrays(data)


def save_arrays(path: Path, arrays: dict) -> None:
    """Write named arrays to one ``.npz`` atomically: a killed write leaves the old file whole.

    Parameters
    ----------
    path : Path
        The ``.npz`` file (its folder is made).
    arrays : dict
        Name -> ndarray.
    """
    with atomic_path(Path(path)) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)


def lens_area(r1: np.ndarray, r2: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Area common to two overlapping disks.

    Parameters
    ----------
    r1, r2 : ndarray
        Radii (m).
    d : ndarray
        Centre distances (m).

    Returns
    -------
    ndarray
        Lens areas (m^2 per m of thickness); 0 where the disks do not overlap.
    """
    d = np.maximum(d, np.abs(r1 - r2) + 1e-300)
    a1 = r1**2 * np.arccos(np.clip((d**2 + r1**2 - r2**2) / (2 * d * r1), -1, 1))
    a2 = r2**2 * np.arccos(np.clip((d**2 + r2**2 - r1**2) / (2 * d * r2), -1, 1))
    k = 0.5 * np.sqrt(np.clip((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2), 0, None))
    return np.where(d < r1 + r2, a1 + a2 - k, 0.0)
