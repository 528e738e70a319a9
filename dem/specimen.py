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

from . import kernels as K
from .errors import TimeStepError
from .params import PAPER_TIME_STEP_S, DemConfig
from .version import MODEL_VERSION

PAIRS_PER_PARTICLE = 8
"""Capacity of the pair list per particle (2-D disks have at most about 6 neighbours within the skin)."""


def critical_time_step(config: DemConfig, r_min: float) -> float:
    """Critical step of the damped explicit scheme for the lightest disk.

    2 sqrt(m / ((1 + alpha) k)) with k six times the stiffest contact term
    (the derivation is in ``docs/dem.md``, "The time step").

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
    c = config
    t = c.thickness_m
    m_min = c.density_kg_m3 * math.pi * r_min**2 * t
    beam_area = 2 * c.pb_radius_multiplier * r_min * t if c.bond_model == "parallel" else 0.0
    beam_inertia = 2 / 3 * (c.pb_radius_multiplier * r_min) ** 3 * t if c.bond_model == "parallel" else 0.0
    k = 6.0 * max(
        c.kn_N_m * t + c.pb_kn_Pa_m * beam_area,
        c.wall_kn_N_m * t,
        2.0 * (c.ks_N_m * t + c.pb_ks_Pa_m * beam_area) + 2.0 * c.pb_kn_Pa_m * beam_inertia / r_min**2,
    )
    return 2.0 * math.sqrt(m_min / ((1.0 + c.local_damping) * k))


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
        }
        self.wall_force = np.zeros((4, 2))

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
            dt = self.config.dt_safety * critical
        elif dt > critical:
            raise time_step_error(dt, critical)
        self.dt = float(dt)

    # ------------------------------------------------------------------ stepping
    def run(self, nsteps: int, record_every: int, band: tuple[float, float] | None = None,
            rebuild_first: bool = True) -> np.ndarray:
        """Advance the specimen by explicit steps (:func:`dem.kernels.run_steps`).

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
        records = np.zeros((nsteps // record_every + 1, K.N_REC))
        band = np.array(band if band is not None else (-np.inf, np.inf), dtype=float)
        out = K.run_steps(
            stepping=K.Stepping(dt=float(self.dt), first_step=int(self.step), n_steps=int(nsteps),
                                rebuild_first=bool(rebuild_first)),
            particles=self._particles(), pairs=self._pairs(), n_pairs=int(self.n_pairs),
            neighbours=self._neighbours(), walls=self._walls(), contact_law=self._contact_law(),
            bond_law=self._bond_law(),
            recorders=K.Recorders(every=int(record_every), band=band, rows=records, cracks=self.cracks,
                                  broken=self.broken),
            n_cracks=int(self.n_cracks),
        )
        self.rebuilds += int(out.rebuilds)
        if out.n_pairs < 0:
            raise RuntimeError(f"pair list overflow: more than {PAIRS_PER_PARTICLE} pairs per particle")
        self.n_pairs, self.n_cracks = int(out.n_pairs), int(out.n_cracks)
        self.step += nsteps
        return records[: out.n_records]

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
    def save(self, path: Path) -> None:
        """Write the whole state atomically, with the configuration and the model version.

        Parameters
        ----------
        path : Path
            The ``.npz`` file.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.stem}.partial.npz")
        arrays = {name: getattr(self, name) for name in self.SAVED}
        arrays.update({name: np.array(getattr(self, name)) for name in self.SCALARS})
        arrays["config_json"] = np.array(self.config.model_dump_json())
        arrays["model_version"] = np.array(MODEL_VERSION)
        np.savez(tmp, **arrays)
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path) -> "Specimen":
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
            config = DemConfig.model_validate_json(str(data["config_json"]))
            kwargs = {name: data[name].copy() for name in cls.SAVED if name in data}  # states without scatter
            scalars = {name: data[name].item() for name in cls.SCALARS}
        return cls(config=config, **kwargs, **scalars)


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
