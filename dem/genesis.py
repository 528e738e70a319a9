"""Specimen genesis: the paper's steps (1)-(6), from an empty box to a bonded specimen between platens.

Yu, Tung & Weng (2008), section 4.2; the locked-in stress released before
bonding as Potyondy & Cundall (2004) do. The steps, the seating servo and the
bond-strength scatter are described in ``docs/dem.md``, "Genesis".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import kernels as K
from .errors import RelaxationNotConverged
from .params import DemConfig
from .specimen import Specimen

EXPANSION_START = 0.6
"""Disks are placed at this fraction of their final radius and grown to it."""
EXPANSION_STEPS = 4000
RELAX_CHUNK = 500
POROSITY_TOL = 0.002
MAX_POROSITY_ROUNDS = 8
PACKING_STIFFNESS = {"kn_N_m": 1e9, "ks_N_m": 2.083e8, "wall_kn_N_m": 1e9, "wall_ks_N_m": 2.083e8,
                     "local_damping": 0.7, "viscous_damping": 0.0, "dt_s": None}
"""Contact law of genesis steps (1)-(4): the paper's kn = 1e6 kN/m and ks = 2.083e5 kN/m."""
SEATING_CHUNKS = 200
FREE_RELAX_STEPS = 50_000
"""Step limit of the relaxation after the side walls are removed (step 6)."""


@dataclass
class GenesisReport:
    """What genesis made and how it got there (SI units)."""

    n_particles: int
    n_bonds: int  # installed in step (4); genesis_cracks of them broke before the test
    porosity: float  # after radius expansion and relaxation, at the locked-in stress
    porosity_target: float
    porosity_at_bonding: float  # after the locked-in stress was released, in the box of the walls
    seating_stress_Pa: float
    seating_settled: bool
    standing_after_side_walls: bool  # step (6) reached equilibrium (a weak specimen slumps instead)
    unbalanced_ratio: float
    relax_steps: int
    genesis_cracks: int
    dt_s: float
    dt_critical_s: float


def sample_radii(config: DemConfig, rng: np.random.Generator) -> np.ndarray:
    """Radii for the box: uniform in [r_min, r_max], scaled so that the disks fill (1 - porosity) of it exactly.

    Parameters
    ----------
    config : DemConfig
        Box size, radii and porosity.
    rng : numpy.random.Generator
        The packing's generator.

    Returns
    -------
    ndarray
        Radii (m).
    """
    target = (1.0 - config.porosity) * config.width_m * config.height_m
    mean_area = math.pi * config.r_min_m**2 * (1 + config.radius_ratio + config.radius_ratio**2) / 3
    radii = rng.uniform(config.r_min_m, config.r_max_m, size=int(1.5 * target / mean_area) + 10)
    n = int(np.searchsorted(np.cumsum(math.pi * radii**2), target)) + 1
    radii = radii[:n]
    return radii * math.sqrt(target / (math.pi * float((radii**2).sum())))


def new_specimen(config: DemConfig) -> Specimen:
    """Step (1): disks at random centres in the walled box.

    Parameters
    ----------
    config : DemConfig
        The specimen; its seed gives the draws.

    Returns
    -------
    Specimen
        Radii at their final value, centres at least ``EXPANSION_START`` x radius from the
        walls (``make_specimen`` grows the radii from that fraction), all four walls
        active, frictionless disks, the time step set; numbered as drawn, or by height
        (``config.numbering``).
    """
    rng = np.random.default_rng(config.seed)
    radii = sample_radii(config, rng)
    W, H = config.width_m, config.height_m
    margin = radii * EXPANSION_START
    pos = np.column_stack([rng.uniform(margin, W - margin), rng.uniform(margin, H - margin)])
    if config.numbering == "height":  # by y, then x: a thread's range of disks is a band of the specimen
        order = np.lexsort((pos[:, 0], pos[:, 1]))
        pos, radii = pos[order], radii[order]
    spec = Specimen(pos=pos, radius=radii.copy(), config=config)
    spec.wall_pos[:] = (0.0, H, 0.0, W)
    spec.wall_active[:] = True
    spec.friction = 0.0  # frictionless genesis packs densely (PFC practice)
    spec.set_time_step(config.dt_s)
    return spec


def relax(spec: Specimen, config: DemConfig, max_steps: int | None = None, required: bool = True) -> tuple[int, bool]:
    """Cycle until the unbalanced-force ratio is below ``config.unbalanced_ratio``.

    Parameters
    ----------
    spec : Specimen
        Stepped in place, in chunks of ``RELAX_CHUNK`` steps.
    config : DemConfig
        The target ratio and ``relax_max_steps``.
    max_steps : int, optional
        Step limit instead of ``config.relax_max_steps``.
    required : bool
        Raise if the limit is reached first.

    Returns
    -------
    steps : int
        Steps taken.
    converged : bool
        Whether the ratio was reached.

    Raises
    ------
    RelaxationNotConverged
        A required relaxation that reached its limit.
    """
    limit = config.relax_max_steps if max_steps is None else max_steps
    steps = 0
    while steps < limit:
        spec.run(RELAX_CHUNK, RELAX_CHUNK)
        steps += RELAX_CHUNK
        if spec.unbalanced_ratio() < config.unbalanced_ratio:
            return steps, True
    if required:
        raise RelaxationNotConverged(
            f"relaxation did not reach unbalanced ratio {config.unbalanced_ratio:g} in {steps} steps "
            f"(now {spec.unbalanced_ratio():.3g}); raise relax_max_steps or unbalanced_ratio"
        )
    return steps, False


def make_specimen(config: DemConfig, progress: Callable[[str], None] = lambda _: None) -> tuple[Specimen, GenesisReport]:
    """Steps (1)-(6): a relaxed, bonded specimen standing between the seated platens.

    Parameters
    ----------
    config : DemConfig
        The specimen, its contact and bond laws and its genesis controls.
    progress : callable
        Called with a line of text after each stage.

    Returns
    -------
    spec : Specimen
        Ready for the platen test (crack counts reset).
    report : GenesisReport
    """
    packing = config.model_copy(update=PACKING_STIFFNESS)
    spec = new_specimen(packing)
    final = spec.radius.copy()
    progress(f"genesis: {spec.n} disks, r = {final.min() * 1e3:.3f}-{final.max() * 1e3:.3f} mm, dt = {spec.dt:.3g} s")
    # (2) expand radii to the target porosity
    stages = 20
    for k in range(1, stages + 1):
        spec.radius[:] = final * (EXPANSION_START + (1 - EXPANSION_START) * k / stages)
        spec.run(EXPANSION_STEPS // stages, EXPANSION_STEPS)
    box = (0.0, config.width_m, 0.0, config.height_m)
    steps, _ = relax(spec, packing)
    # (3) relax; overlaps hide area, so grow the radii until the measured porosity meets the target
    for _ in range(MAX_POROSITY_ROUNDS):
        n_now = spec.porosity(box)
        if abs(n_now - config.porosity) <= POROSITY_TOL:
            break
        spec.radius[:] *= math.sqrt((1 - config.porosity) / (1 - n_now))
        spec.update_mass()
        steps += relax(spec, packing)[0]
    porosity = spec.porosity(box)
    progress(f"genesis: packed, porosity {porosity:.4f} (target {config.porosity}), {steps} steps")
    # release the stress locked in by the expansion (isotropic, all four walls) before bonding, as
    # Potyondy & Cundall (2004) do, so that parallel bonds do not start pre-stressed
    released_steps, _ = servo_walls(spec, packing, axes=(0, 1))
    steps += released_steps
    wall_box = (spec.wall_pos[K.LEFT], spec.wall_pos[K.RIGHT], spec.wall_pos[K.BOTTOM], spec.wall_pos[K.TOP])
    porosity_released = spec.porosity(tuple(float(v) for v in wall_box))
    # (4) bonds on contacts within the gap tolerance
    i, j = spec.pi[: spec.n_pairs], spec.pj[: spec.n_pairs]
    gap = np.linalg.norm(spec.pos[j] - spec.pos[i], axis=1) - spec.radius[i] - spec.radius[j]
    spec.state[: spec.n_pairs] = np.where(gap <= config.bond_gap_tol * spec.radius.mean(), K.BONDED, K.UNBONDED)
    installed = spec.n_bonds
    spec.strength[:] = bond_multipliers(config, spec.n)
    spec.friction = config.friction
    spec.config = config  # the configured contact law from here on
    spec.set_time_step(config.dt_s)
    # (5) remove the side walls, (6) relax again and seat the platens
    spec.remove_wall(K.LEFT)
    spec.remove_wall(K.RIGHT)
    # a weakly bonded specimen without side walls slumps and may never come to rest: bounded, not required
    free_steps, standing = relax(spec, config, max_steps=min(config.relax_max_steps, FREE_RELAX_STEPS), required=False)
    steps += free_steps
    seated_steps, seated = servo_walls(spec, config, axes=(1,))
    steps += seated_steps
    install_platens(spec, config)
    report = GenesisReport(
        n_particles=spec.n, n_bonds=installed, porosity=porosity, porosity_target=config.porosity,
        porosity_at_bonding=porosity_released,
        seating_stress_Pa=platen_stress(spec), seating_settled=seated, standing_after_side_walls=standing,
        unbalanced_ratio=spec.unbalanced_ratio(), relax_steps=steps, genesis_cracks=spec.n_cracks,
        dt_s=spec.dt, dt_critical_s=spec.dt_critical,
    )
    progress(f"genesis: {report.n_bonds} bonds, {report.genesis_cracks} broke while the side walls came off; "
             f"platens seated at {report.seating_stress_Pa / 1e6:.3f} MPa"
             + ("" if seated else f" (did not settle at {config.seating_stress_Pa / 1e6:g} MPa: the specimen cannot carry it)"))
    spec.n_cracks = 0
    spec.broken[:] = 0
    return spec, report


def weibull_modulus(cov: float) -> float:
    """The Weibull modulus with a given coefficient of variation (bisection on log k).

    Parameters
    ----------
    cov : float
        Coefficient of variation sqrt(G(1 + 2/k) / G(1 + 1/k)^2 - 1) (1), 0 < cov <= 1.

    Returns
    -------
    float
        The modulus k (1).
    """
    def cv(k: float) -> float:
        return math.sqrt(math.gamma(1 + 2 / k) / math.gamma(1 + 1 / k) ** 2 - 1)

    lo, hi = 0.0, math.log(1e4)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cv(math.exp(mid)) > cov else (lo, mid)
    return math.exp(0.5 * (lo + hi))


def bond_multipliers(config: DemConfig, n: int) -> np.ndarray:
    """Bond-strength multipliers of the disks; a bond takes the smaller of its two disks'.

    Weibull, so that the minimum of two has mean 1 and the configured
    coefficient of variation; all 1 without scatter (``docs/dem.md``,
    "Bond-strength scatter"; Weibull 1951).

    Parameters
    ----------
    config : DemConfig
        ``bond_strength_cov`` and ``seed`` (the draws use the generator (seed, 1)).
    n : int
        Number of disks.

    Returns
    -------
    ndarray
        Multipliers (1), one per disk.
    """
    if config.bond_strength_cov == 0:
        return np.ones(n)
    k = weibull_modulus(config.bond_strength_cov)
    u = np.random.default_rng([config.seed, 1]).uniform(size=n)
    return 2 ** (1 / k) / math.gamma(1 + 1 / k) * (-np.log1p(-u)) ** (1 / k)


def wall_stress(spec: Specimen, axis: int) -> float:
    """Mean stress on a pair of walls, compression positive.

    The platen stress is taken on the side-wall gap while the side walls
    stand, else on the nominal width; the side-wall stress on the platen gap.

    Parameters
    ----------
    spec : Specimen
    axis : int
        1: the platens, 0: the side walls.

    Returns
    -------
    float
        Stress (Pa).
    """
    low, high = (K.BOTTOM, K.TOP) if axis == 1 else (K.LEFT, K.RIGHT)
    force = 0.5 * (spec.wall_force[high, axis] - spec.wall_force[low, axis])
    if axis == 0:
        length = spec.wall_pos[K.TOP] - spec.wall_pos[K.BOTTOM]
    elif spec.wall_active[K.LEFT]:
        length = spec.wall_pos[K.RIGHT] - spec.wall_pos[K.LEFT]
    else:
        length = spec.config.width_m
    return float(force / (length * spec.config.thickness_m))


def platen_stress(spec: Specimen) -> float:
    """Mean vertical stress (Pa) on the two platens, compression positive (``wall_stress`` with axis 1)."""
    return wall_stress(spec, 1)


def servo_walls(spec: Specimen, config: DemConfig, axes: tuple[int, ...]) -> tuple[int, bool]:
    """Servo wall pairs to ``seating_stress_Pa`` (within 20 %, three chunks running, in equilibrium).

    Each chunk a pair moves at the speed that would close half of its stress
    error in that chunk (``docs/dem.md``, "Genesis"); a specimen that cannot
    carry the stress ends unsettled after ``SEATING_CHUNKS`` chunks.

    Parameters
    ----------
    spec : Specimen
        Stepped in place; its wall speeds are zero again at the end.
    config : DemConfig
        The target stress, kn and the equilibrium ratio.
    axes : tuple of int
        1: the platens, 0: the side walls.

    Returns
    -------
    steps : int
        Steps taken.
    settled : bool
        Whether the stress settled.
    """
    target = config.seating_stress_Pa
    modulus = config.kn_N_m
    chunk_time = RELAX_CHUNK * spec.dt
    settled = 0
    for chunk in range(1, SEATING_CHUNKS + 1):
        within = True
        for axis in axes:
            low, high = (K.BOTTOM, K.TOP) if axis == 1 else (K.LEFT, K.RIGHT)
            error = wall_stress(spec, axis) - target
            span = spec.wall_pos[high] - spec.wall_pos[low]
            speed = 0.5 * error / modulus * (span / 2) / chunk_time
            spec.wall_vel[low], spec.wall_vel[high] = -speed, speed
            within &= abs(error) <= 0.2 * target
        spec.run(RELAX_CHUNK, RELAX_CHUNK)
        settled = settled + 1 if within else 0
        if settled >= 3 and spec.unbalanced_ratio() < config.unbalanced_ratio:
            break
    spec.wall_vel[:] = 0.0
    return chunk * RELAX_CHUNK, settled >= 3


def install_platens(spec: Specimen, config: DemConfig) -> None:
    """Install the platen condition of ``config.platen`` on the specimen.

    Parameters
    ----------
    spec : Specimen
        Changed in place: ``bonded`` sticks the particles touching a platen
        (the others rub with the particle friction), ``frictional`` sets
        Coulomb ``platen_friction``, ``frictionless`` none.
    config : DemConfig
    """
    if config.platen == "bonded":
        touching = spec.wall_normal_force[:, (K.BOTTOM, K.TOP)] > 0.0
        spec.wall_bonded[:, K.BOTTOM] = touching[:, 0]
        spec.wall_bonded[:, K.TOP] = touching[:, 1]
        spec.platen_friction = config.friction
    else:
        spec.platen_friction = config.platen_friction if config.platen == "frictional" else 0.0
