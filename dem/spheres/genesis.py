"""Genesis of the 3-D cube: the paper's seven steps in a box, from an empty box to a bonded cube between seated
platens, seeded and deterministic.

Yu, Tung & Weng (2008), section 4.2, in 3-D; the locked-in stress released by an isotropic servo before
bonding as Potyondy & Cundall (2004) do. The steps and their controls are in ``docs/dem3d.md``, "Genesis".
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import RelaxationNotConverged
from . import groups as G
from .assembly import Assembly
from .packing import PLACEMENT_TRIES, cell_order, porosity_in_box, random_fill, sample_radii
from .params import CubeConfig

FILL_FRACTION = 0.5
"""Spheres are placed at this fraction of their radius (step 1) and grown to it (step 2)."""
EXPANSION_STEPS = 3000
EXPANSION_STAGES = 20
RELAX_CHUNK = 500
PACKED_RELAX_STEPS = 5000
"""Step limit of the relaxation after the expansion (step 3)."""
SERVO_CHUNK = 10
"""Steps between two updates of the servo's wall speeds."""
SERVO_GAIN = 1.0
"""PFC's servo factor alpha: per chunk a wall moves by alpha x its stress error over the stiffness of its own
contacts (their number x the wall's kn, over the area), the move that would close the whole error if those
springs were the only compliance; the packing behind them makes the real closure smaller (measured 0.1-0.15 of
it). 2 oscillates (measured on the quick cube)."""
SERVO_INTEGRAL_CROSSINGS = 1.5
"""Integral time of the servo, in wave crossings of the specimen (``crossing_steps``): the error summed over
it is added to the error, so a packing that creeps under the walls (frictionless spheres compact on) is held at
the target instead of an offset below it (11 % on the default cube without it)."""
SERVO_INTEGRAL_BAND = 0.5
"""The error is summed only while within this fraction of the target, and the sum is bounded by it (no wind-up
while a locked-in stress many times the target is released)."""
SERVO_MAX_MOVE = 0.01
"""Largest move of a servo wall per chunk, over the smallest radius."""
SERVO_TOL = 0.05
"""A wall pair is within target when its stress is within this fraction of it."""
SERVO_SETTLE_CROSSINGS = 5
"""Settled: every pair within target for this many wave crossings of the specimen running, and the contacts steady
over them (``SERVO_CONTACT_CHANGE``)."""
SERVO_CONTACT_CHANGE = 0.01
"""The contact network is steady when the number of contacts changed by less than this fraction over the settle
window: the frictionless packing goes on making contacts at the target stress (the quick cube's coordination rose
from 3.7 to 4.5 in the 3000 steps after its stress first came within 5 %), and the bonds are installed on them."""
SERVO_MAX_CROSSINGS = 150
"""Unsettled after this many wave crossings."""
PAIRS = ((G.X_LOW, G.X_HIGH), (G.Y_LOW, G.Y_HIGH), (G.BOTTOM, G.TOP))
"""The wall pairs along x, y and z."""
PACKING_STIFFNESS = {"kn_N_m": 1e7, "ks_N_m": 2.083e6, "wall_kn_N_m": 1e7, "wall_ks_N_m": 2.083e6, "dt_s": None}
"""Contact law of genesis steps (1)-(4), whatever the cube's own (the defaults: issue 18's kn = 1e7 N/m,
ks = 0.2083 kn, walls alike; the step dt_safety x its critical one), as the 2-D genesis's: one seed makes one
packing for every kn, so that the runs of a calibration or a sweep differ by their parameters, not by their
packings. The cube's own law, walls and step hold from the bonding (5) on."""


@dataclass
class GenesisReport:
    """What genesis made and how it got there (SI units)."""

    n_spheres: int
    n_bonds: int  # installed in step (5); genesis_cracks of them broke before the test
    r_min_m: float
    r_max_m: float
    porosity_target: float
    porosity: float  # in the box of the six walls after the isotropic servo, when the bonds are installed
    porosity_expanded: float  # in the original box after the expansion and the relaxation (step 3)
    isotropic_stress_Pa: list  # the servo's final stress on the x, y and z wall pairs
    isotropic_settled: bool
    box_m: list  # the walls' box at bonding, [[x0, x1], [y0, y1], [z0, z1]]
    coordination: float  # mean contacts per sphere at bonding (2 bonds / spheres)
    seating_stress_Pa: float
    seating_settled: bool
    standing_after_side_walls: bool
    unbalanced_ratio: float
    steps: int
    stage_steps: dict  # steps of each stage: expansion, relax, isotropic, side_walls_removed, seating
    genesis_cracks: int
    dt_s: float
    dt_critical_s: float


def relax(a: Assembly, config: CubeConfig, max_steps: int | None = None, required: bool = True) -> tuple[int, bool]:
    """Cycle in chunks of ``RELAX_CHUNK`` until the unbalanced-force ratio is below ``config.unbalanced_ratio``.

    Parameters
    ----------
    a : Assembly
        Stepped in place.
    config : CubeConfig
        The target ratio, ``relax_max_steps`` and the threads.
    max_steps : int, optional
        Step limit instead of ``config.relax_max_steps``.
    required : bool
        Raise if the limit is reached first.

    Returns
    -------
    steps : int
    converged : bool

    Raises
    ------
    RelaxationNotConverged
        A required relaxation that reached its limit.
    """
    limit = config.relax_max_steps if max_steps is None else max_steps
    steps = 0
    while steps < limit:
        a.run(RELAX_CHUNK, threads=config.threads)
        steps += RELAX_CHUNK
        if a.unbalanced_ratio() < config.unbalanced_ratio:
            return steps, True
    if required:
        raise RelaxationNotConverged(
            f"relaxation did not reach unbalanced ratio {config.unbalanced_ratio:g} in {steps} steps (now "
            f"{a.unbalanced_ratio():.3g}); raise relax_max_steps or unbalanced_ratio")
    return steps, False


def extent(a: Assembly) -> np.ndarray:
    """The spheres' bounding box, [[x0, x1], [y0, y1], [z0, z1]] (m)."""
    s = a.spheres
    return np.column_stack([(s.pos - s.radius[:, None]).min(axis=0), (s.pos + s.radius[:, None]).max(axis=0)])


def wall_box(a: Assembly) -> np.ndarray:
    """The box of the walls, [[x0, x1], [y0, y1], [z0, z1]] (m); an inactive pair by the spheres' extent."""
    box = extent(a)
    for axis, (low, high) in enumerate(PAIRS):
        if a.walls.active[low]:
            box[axis] = a.walls.pos[low], a.walls.pos[high]
    return box


def wall_stress(a: Assembly, axis: int) -> float:
    """Mean stress (Pa, compression positive) on the wall pair along ``axis`` (0 x, 1 y, 2 z), over the cross
    section of the walls' box (``wall_box``)."""
    low, high = PAIRS[axis]
    box = wall_box(a)
    spans = box[:, 1] - box[:, 0]
    area = float(np.prod(np.delete(spans, axis)))
    return float(0.5 * (a.walls.force[high, axis] - a.walls.force[low, axis]) / area)


def crossing_steps(a: Assembly, side: float) -> int:
    """Steps (1) a compression wave takes to cross ``side`` (m): a chain of mean spheres, spacing 2 r_mean, mass
    m_mean and springs kn, carries it at 2 r_mean sqrt(kn / m_mean) (the long-wave speed of a mass-spring chain).
    The time scale of the servo's settle window and limits, so that they grow with the specimen."""
    s = a.spheres
    speed = 2.0 * float(s.radius.mean()) * np.sqrt(a.law.kn / float(s.mass.mean()))
    return max(1, int(np.ceil(side / (speed * a.dt))))


def wall_stiffness(a: Assembly, axis: int) -> float:
    """Normal stiffness per area (Pa/m) of the contacts of one wall of the pair along ``axis``: the mean number
    of spheres touching the two walls (at least one) x the wall's kn, over the cross section of ``wall_stress``.
    PFC's servo gain (Itasca, PFC3D manual, "servo-control of walls") divides by it."""
    low, high = PAIRS[axis]
    w = a.walls
    contacts = 0.5 * float(np.count_nonzero(w.normal_force[:, low] > 0) + np.count_nonzero(w.normal_force[:, high] > 0))
    spans = np.diff(wall_box(a), axis=1)[:, 0]
    return max(contacts, 1.0) * float(w.kn[low]) / float(np.prod(np.delete(spans, axis)))


def mean_stress(a: Assembly) -> float:
    """Mean of the active wall pairs' stresses (Pa, ``wall_stress``)."""
    return float(np.mean([wall_stress(a, axis) for axis, (low, _) in enumerate(PAIRS) if a.walls.active[low]]))


def servo(a: Assembly, config: CubeConfig, target: float, axes: tuple[int, ...]) -> tuple[int, bool]:
    """Servo the wall pairs along ``axes`` to the stress ``target`` (Pa), both walls of a pair symmetrically.

    A PFC-style servo with an integral term: every ``SERVO_CHUNK`` steps each pair gets the speed
    alpha (e + I) / (k_w chunk dt), e its stress error, k_w its walls' contact stiffness per area
    (``wall_stiffness``, measured each chunk), alpha = ``SERVO_GAIN``, I the error summed over the integral time
    (``SERVO_INTEGRAL_CROSSINGS`` wave crossings, within ``SERVO_INTEGRAL_BAND``), at most ``SERVO_MAX_MOVE`` r_min
    per chunk. Settled: every pair within ``SERVO_TOL`` of the target for ``SERVO_SETTLE_CROSSINGS`` wave
    crossings of the specimen running (``crossing_steps``) and the number of contacts (pairs in compression)
    changed by less than ``SERVO_CONTACT_CHANGE`` over them; unsettled after ``SERVO_MAX_CROSSINGS``.

    Returns
    -------
    steps : int
    settled : bool
    """
    w = a.walls
    cross = crossing_steps(a, config.cube_side_m)
    settle, limit = SERVO_SETTLE_CROSSINGS * cross, SERVO_MAX_CROSSINGS * cross
    integral_chunks = max(1.0, SERVO_INTEGRAL_CROSSINGS * cross / SERVO_CHUNK)
    band = SERVO_INTEGRAL_BAND * abs(target)
    max_speed = SERVO_MAX_MOVE * float(a.spheres.radius.min()) / (SERVO_CHUNK * a.dt)
    integral = np.zeros(3)
    steps, since, window_contacts, settled = 0, None, 0, False
    while steps < limit:
        within = True
        for axis in axes:
            low, high = PAIRS[axis]
            error = wall_stress(a, axis) - target
            if abs(error) < band:
                integral[axis] = np.clip(integral[axis] + error / integral_chunks, -band, band)
            speed = SERVO_GAIN * (error + integral[axis]) / (wall_stiffness(a, axis) * SERVO_CHUNK * a.dt)
            speed = float(np.clip(speed, -max_speed, max_speed))
            w.vel[low], w.vel[high] = -G.WALL_SIGN[low] * speed, -G.WALL_SIGN[high] * speed
            within &= abs(error) <= SERVO_TOL * abs(target)
        contacts = int(np.count_nonzero(a.pairs.normal[: a.n_pairs] > 0.0))
        if not within:
            since = None
        elif since is None:
            since, window_contacts = steps, contacts
        elif steps - since >= settle:
            if abs(contacts - window_contacts) <= SERVO_CONTACT_CHANGE * window_contacts:
                settled = True
                break
            since, window_contacts = steps, contacts  # the network still changing: a new window
        a.run(SERVO_CHUNK, threads=config.threads)
        steps += SERVO_CHUNK
    w.vel[:] = 0.0
    return steps, settled


def new_assembly(config: CubeConfig) -> tuple[Assembly, np.ndarray]:
    """Step (1): spheres at random non-overlapping centres in the box of six frictionless walls, placed at
    ``FILL_FRACTION`` of their radius, then numbered in cell order (:func:`packing.cell_order`, cells of the
    largest final diameter).

    Returns
    -------
    Assembly
        Radii at ``FILL_FRACTION`` of their final value, masses and inertias at the final ones (so that the
        step of the final spheres holds throughout), the time step set.
    ndarray
        The final radii (m).
    """
    rng = np.random.default_rng(config.seed)
    L = config.cube_side_m
    final = sample_radii(L, config.porosity, config.r_min, config.radius_ratio, rng)
    pos = random_fill(FILL_FRACTION * final, L, int(rng.integers(2**31 - 1)), PLACEMENT_TRIES)
    if np.isnan(pos).any():
        raise RuntimeError(f"random fill found no room for sphere {int(np.isnan(pos[:, 0]).argmax())} of {len(final)}")
    order = cell_order(pos, 2.0 * float(final.max()))
    pos, final = pos[order], final[order]
    a = Assembly(pos, final, config.density_kg_m3, config.law(friction=0.0), config.bond())
    for wall, position in zip(range(G.N_WALLS), (0.0, L, 0.0, L, 0.0, L)):
        a.set_wall(wall, position, config.wall_kn_N_m, config.wall_ks_N_m, friction=0.0)
    a.set_time_step(config.dt_s, config.dt_safety)  # of the final spheres
    a.spheres.radius[:] = FILL_FRACTION * final
    return a, final


def make_cube(config: CubeConfig, progress: Callable[[str], None] = lambda _: None) -> tuple[Assembly, GenesisReport]:
    """The seven steps: fill, expand, relax, isotropic servo, bond, remove the side walls and relax, seat the
    platens (and install the platen condition).

    Parameters
    ----------
    config : CubeConfig
    progress : callable
        Called with a line of text after each stage.

    Returns
    -------
    Assembly
        The bonded cube between the seated platens, crack counts reset, step counter running on.
    GenesisReport
    """
    start = time.perf_counter()
    stage = {}  # steps of each stage

    def done(name: str, n: int, line: str) -> None:
        stage[name] = n
        progress(f"genesis: {line}, {n} steps ({time.perf_counter() - start:.1f} s so far)")

    packing = config.model_copy(update=PACKING_STIFFNESS)
    a, final = new_assembly(packing)
    progress(f"genesis: {a.n} spheres, r = {final.min() * 1e3:.3f}-{final.max() * 1e3:.3f} mm, dt = {a.dt:.3g} s")
    # (2) expand the radii to the target porosity
    for k in range(1, EXPANSION_STAGES + 1):
        a.spheres.radius[:] = final * (FILL_FRACTION + (1 - FILL_FRACTION) * k / EXPANSION_STAGES)
        a.run(EXPANSION_STEPS // EXPANSION_STAGES, threads=config.threads)
    done("expansion", EXPANSION_STEPS, f"radii expanded, locked-in stress {mean_stress(a) / 1e6:.3g} MPa, a wave "
         f"crosses the cube in {crossing_steps(a, config.cube_side_m)} steps")
    # (3) relax (bounded: a packing at its jamming point creeps on; the servo brings it to rest)
    n = relax(a, packing, max_steps=min(config.relax_max_steps, PACKED_RELAX_STEPS), required=False)[0]
    expanded = porosity(a)
    done("relax", n, f"relaxed, porosity {expanded:.4f} (target {config.porosity}), stress "
         f"{mean_stress(a) / 1e6:.3g} MPa, unbalanced ratio {a.unbalanced_ratio():.3g}")
    # (4) isotropic servo on the six walls to release the locked-in stress
    n, settled = servo(a, packing, config.isotropic_stress_Pa, axes=(0, 1, 2))
    stresses = [wall_stress(a, axis) for axis in range(3)]
    reached = porosity(a)
    box = wall_box(a)
    done("isotropic", n, f"isotropic {np.mean(stresses) / 1e6:.3f} MPa ({'settled' if settled else 'NOT settled'}), "
         f"porosity {reached:.4f}")
    # (5) bond the contacts; the cube's own law (with the spheres' friction), walls and step from here on
    n_bonds = a.bond_touching(config.bond_gap_tol)
    a.law = config.law()
    a.walls.kn[:] = config.wall_kn_N_m
    a.walls.ks[:] = config.wall_ks_N_m
    a.set_time_step(config.dt_s, config.dt_safety)
    progress(f"genesis: {n_bonds} bonds")
    # (6) remove the four side walls and relax (bounded: a weak cube may slump)
    for wall in (G.X_LOW, G.X_HIGH, G.Y_LOW, G.Y_HIGH):
        a.remove_wall(wall)
    n, standing = relax(a, config, max_steps=config.relax_max_steps, required=False)
    done("side_walls_removed", n, f"side walls removed and relaxed ({'standing' if standing else 'NOT relaxed'}), "
         f"{a.n_cracks} bonds broke")
    # (7) seat the platens, install the platen condition
    n, seated = servo(a, config, config.seating_stress_Pa, axes=(2,))
    install_platens(a, config)
    done("seating", n, f"platens seated at {wall_stress(a, 2) / 1e6:.3f} MPa ({'settled' if seated else 'NOT settled'})")
    report = GenesisReport(
        n_spheres=a.n, n_bonds=n_bonds, r_min_m=float(final.min()), r_max_m=float(final.max()),
        porosity_target=config.porosity, porosity=reached, porosity_expanded=expanded,
        isotropic_stress_Pa=stresses, isotropic_settled=settled, box_m=box.tolist(),
        coordination=2.0 * n_bonds / a.n, seating_stress_Pa=wall_stress(a, 2), seating_settled=seated,
        standing_after_side_walls=standing, unbalanced_ratio=a.unbalanced_ratio(), steps=sum(stage.values()),
        stage_steps=stage, genesis_cracks=a.n_cracks, dt_s=a.dt, dt_critical_s=a.dt_critical)
    progress(f"genesis: {report.genesis_cracks} bonds broke before the test, {report.steps} steps")
    a.n_cracks = 0
    a.broken[:] = 0
    return a, report


def porosity(a: Assembly) -> float:
    """Porosity (1) of the spheres in the box of the walls (``packing.porosity_in_box``)."""
    c = slice(0, a.n_pairs)
    return porosity_in_box(a.spheres.pos, a.spheres.radius, a.pairs.i[c], a.pairs.j[c], wall_box(a))


def install_platens(a: Assembly, config: CubeConfig) -> None:
    """The platen condition of ``config.platen`` on both platens: ``bonded`` sticks the spheres touching them
    (the others rub with the spheres' friction), ``frictional`` and ``frictionless`` set the platens' Coulomb
    coefficient (``CubeConfig.wall_friction``)."""
    for wall in (G.BOTTOM, G.TOP):
        a.walls.friction[wall] = config.wall_friction
        if config.platen == "bonded":
            a.bond_to_wall(wall)
