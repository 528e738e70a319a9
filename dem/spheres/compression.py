"""Step (7) of the 3-D cube, the platen test: both platens move toward each other at constant speed until the
stress falls to a fraction of the peak past it; the curve with the lateral strains of the free faces.

The measures are in ``docs/dem3d.md``, "The test".
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from curves import peak

from . import groups as G
from .assembly import Assembly
from .genesis import extent
from .params import CubeConfig

CURVE_COLUMNS = (
    "step", "time_s", "platen_displacement_m", "axial_strain", "axial_stress_Pa", "axial_force_N",
    "lateral_strain_x", "lateral_strain_y", "bonds_broken_tensile", "bonds_broken_shear",
)
"""Columns of ``curve.csv``: loading step, time (s), platen closure (m), axial strain (1, shortening positive),
axial stress (Pa) and force (N, compression positive), lateral strains along x and y (1, extension positive),
bonds broken so far in tension and in shear."""

SKINS = ("x_low", "x_high", "y_low", "y_high")


@dataclass
class Loading:
    """Reference geometry of the test, the skins of the lateral measure and the curve so far (SI)."""

    start_step: int
    height0_m: float
    width0_m: tuple  # the spheres' extent along x and y when loading starts
    skins: dict  # name (SKINS) -> indices of the spheres of that face's skin
    skin_ref_m: tuple  # their mean x (x skins) or y (y skins) when loading starts
    pos0_m: np.ndarray  # (n, 3) sphere centres when loading starts (the displacements of particles.vtu)
    bonded0: np.ndarray  # pair keys i n + j (i < j) of the bonds intact when loading starts (broken ones later)
    rows: list = field(default_factory=list)

    @property
    def area0_m2(self) -> float:
        """Cross-section of the cube when loading starts (m^2)."""
        return float(self.width0_m[0] * self.width0_m[1])

    @property
    def curve(self) -> np.ndarray:
        """The curve so far, (rows, len(CURVE_COLUMNS)), SI."""
        return np.array(self.rows, dtype=float).reshape(-1, len(CURVE_COLUMNS))


def skin_means(a: Assembly, skins: dict) -> tuple:
    """Mean x of the x skins and mean y of the y skins (m), in ``SKINS`` order."""
    pos = a.spheres.pos
    return tuple(float(pos[skins[name], 0 if name[0] == "x" else 1].mean()) for name in SKINS)


def start_loading(a: Assembly, config: CubeConfig) -> Loading:
    """Start the test: set the platen speeds, take the reference geometry and the skins.

    The skin of a side face: the spheres in the middle half of the height whose surface lies within r_max of
    that face of the spheres' extent. Their mean displacement normal to the face, opposite face against face,
    over the width, is the lateral strain: it needs no side wall and averages over the face, so one sphere
    spalling off moves it by 1 / (spheres of the skin) of its own move.

    Parameters
    ----------
    a : Assembly
        The cube from genesis; its platen speeds are set.
    config : CubeConfig

    Returns
    -------
    Loading
    """
    w = a.walls
    w.vel[G.BOTTOM], w.vel[G.TOP] = config.platen_speed_m_s, -config.platen_speed_m_s
    height = float(w.pos[G.TOP] - w.pos[G.BOTTOM])
    box = extent(a)
    pos, r = a.spheres.pos, a.spheres.radius
    centre = 0.5 * float(w.pos[G.TOP] + w.pos[G.BOTTOM])
    middle = np.abs(pos[:, 2] - centre) <= height / 4
    reach = float(r.max())
    skins = {}
    for axis, (low, high) in enumerate((("x_low", "x_high"), ("y_low", "y_high"))):
        skins[low] = np.flatnonzero(middle & (pos[:, axis] - r <= box[axis, 0] + reach))
        skins[high] = np.flatnonzero(middle & (pos[:, axis] + r >= box[axis, 1] - reach))
    p = a.pairs
    bonded = p.state[: a.n_pairs] == G.BONDED
    return Loading(a.step, height, (float(box[0, 1] - box[0, 0]), float(box[1, 1] - box[1, 0])), skins,
                   skin_means(a, skins), pos.copy(), pair_keys(p.i[: a.n_pairs][bonded], p.j[: a.n_pairs][bonded], a.n))


def pair_keys(i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """One int64 key per pair, i n + j, for ``n`` spheres (i < j: ascending in the pair list's (i, j) order)."""
    return np.asarray(i, dtype=np.int64) * n + np.asarray(j, dtype=np.int64)


def record_now(a: Assembly) -> np.ndarray:
    """The recorder row (``groups.REC_*``, as ``step.record`` writes it) of the state after the last step.

    The kernels' recorder writes at global steps that are multiples of its interval; a row taken here belongs to
    the end of each chunk wherever the loading started (a genesis of 13 540 steps put the kernels' rows 40 steps
    before each chunk's end, so the curve's last row missed the last breaks)."""
    w = a.walls
    row = np.zeros(G.N_REC)
    row[G.REC_STEP], row[G.REC_TIME] = a.step, a.step * a.dt
    row[G.REC_BOTTOM], row[G.REC_TOP] = w.pos[G.BOTTOM], w.pos[G.TOP]
    row[G.REC_FBOTTOM], row[G.REC_FTOP] = w.force[G.BOTTOM, 2], w.force[G.TOP, 2]
    row[G.REC_TENSILE], row[G.REC_SHEAR] = a.broken
    return row


def curve_row(record: np.ndarray, loading: Loading, a: Assembly) -> list:
    """The curve row (``CURVE_COLUMNS``) of a recorder row (``groups.REC_*``) taken now."""
    step = record[G.REC_STEP] - loading.start_step
    disp = loading.height0_m - (record[G.REC_TOP] - record[G.REC_BOTTOM])
    force = 0.5 * (record[G.REC_FTOP] - record[G.REC_FBOTTOM])
    now, ref = skin_means(a, loading.skins), loading.skin_ref_m
    lateral = [((now[1] - now[0]) - (ref[1] - ref[0])) / loading.width0_m[0],
               ((now[3] - now[2]) - (ref[3] - ref[2])) / loading.width0_m[1]]
    return [step, step * a.dt, disp, disp / loading.height0_m, force / loading.area0_m2, force, *lateral,
            record[G.REC_TENSILE], record[G.REC_SHEAR]]


def finished(loading: Loading, config: CubeConfig) -> str | None:
    """Why the test is over (the stress past the peak below ``stop_fraction`` of it, or ``max_strain``
    reached), or None."""
    curve = loading.curve
    if not len(curve):
        return None
    top, _, k = peak(curve[:, 3], curve[:, 4])
    if top > 0 and k < len(curve) - 1 and curve[-1, 4] < config.stop_fraction * top:
        return f"stress fell below {config.stop_fraction:g} x peak"
    if curve[-1, 3] >= config.max_strain:
        return f"reached max_strain {config.max_strain:g}"
    return None


def compress(a: Assembly, loading: Loading, config: CubeConfig,
             checkpoint: Callable[[Assembly, Loading], None] | None = None,
             progress: Callable[[str], None] = lambda _: None) -> str:
    """Run the platen test until ``finished``, one curve row every ``record_every`` steps.

    Parameters
    ----------
    a : Assembly
        Stepped in place.
    loading : Loading
        Its curve is extended.
    config : CubeConfig
    checkpoint : callable, optional
        ``checkpoint(a, loading)`` every ``checkpoint_every`` loading steps and at the end.
    progress : callable
        Called with a line of text every checkpoint interval.

    Returns
    -------
    str
        Why the test stopped.
    """
    reason = finished(loading, config)
    while reason is None:
        a.run(config.record_every, threads=config.threads)
        record = record_now(a)
        loading.rows.append(curve_row(record, loading, a))
        reason = finished(loading, config)
        steps = a.step - loading.start_step
        if steps % config.checkpoint_every == 0 or reason:
            last = loading.rows[-1]
            if checkpoint is not None:
                checkpoint(a, loading)
            progress(f"loading: step {steps}, strain {last[3]:.4%}, stress {last[4] / 1e6:.3f} MPa, cracks "
                     f"{int(last[8])} tensile / {int(last[9])} shear" + (", checkpoint" if checkpoint else ""))
    return reason


def loading_arrays(loading: Loading) -> dict:
    """The loading record as named arrays (prefix ``loading.``), stored with the assembly in a checkpoint."""
    arrays = {"start_step": np.array(loading.start_step), "height0_m": np.array(loading.height0_m),
              "width0_m": np.array(loading.width0_m), "skin_ref_m": np.array(loading.skin_ref_m),
              "pos0_m": loading.pos0_m, "bonded0": loading.bonded0, "curve": loading.curve}
    arrays.update({f"skin.{name}": loading.skins[name] for name in SKINS})
    return {f"loading.{name}": value for name, value in arrays.items()}


def loading_from(data) -> Loading:
    """The loading record stored by :func:`loading_arrays` in ``data`` (a dict or an open ``.npz``).

    Raises
    ------
    KeyError
        ``data`` holds no loading record.
    """
    p = "loading."
    curve = np.array(data[p + "curve"], dtype=float).reshape(-1, len(CURVE_COLUMNS))
    return Loading(int(data[p + "start_step"]), float(data[p + "height0_m"]),
                   tuple(float(v) for v in data[p + "width0_m"]),
                   {name: np.array(data[f"{p}skin.{name}"]) for name in SKINS},
                   tuple(float(v) for v in data[p + "skin_ref_m"]), np.array(data[p + "pos0_m"], dtype=float),
                   np.array(data[p + "bonded0"], dtype=np.int64), curve.tolist())
