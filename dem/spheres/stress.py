"""The average stress of a 3-D bonded-sphere assembly: per sphere (Love-Weber), over boxes of cells, and from
the boundary forces (Christoffersen, Mehrabadi & Nemat-Nasser 1981; Bagi 1996).

The Love-Weber stress of sphere p (Love 1927; Weber 1966), tension positive as the continuum's,

    sigma_p[a, b] = (1 / V_p) sum_c (x_c - x_p)[a] f_c[b],

sums over p's contacts with spheres and active walls the branch vector from its centre to the contact point
x_c times the force f_c on p there. A sphere-sphere contact's point is x_i + l_i n = x_j - l_j n (levers
l = r - overlap / 2, the kernels' conventions, ``docs/dem3d.md``), the same for both spheres, so the pair's
two terms sum to -(x_j - x_i) (x) f_j: summed over all spheres, the interior contacts leave the
centre-to-centre form, and with the wall contacts

    sum_p V_p sigma_p = sum_walls x_c (x) f_c - sum_p x_p (x) F_p,

F_p the net force on p. In equilibrium (F_p = 0) the volume average is the boundary average, exactly: the
identity is algebraic, so it holds to round-off for any state, and the second term measures how far the
state is from rest. V_p is the sphere's share of the box, its own volume over the solid fraction of the box
(v_p / (1 - n), n = 1 - sum v / V_box: the voids shared out in proportion to the spheres' volumes, overlaps
not subtracted), so the shares fill the box. Moments at the contacts (parallel bonds) make no part of the
Love-Weber stress. Used by ``compare.studies.fem_dem3d``; the method is in ``docs/studies.md``, "FEM beside
DEM in 3-D".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import groups as G
from .assembly import Assembly
from .laws import contact_outputs


def specimen_box(a: Assembly) -> np.ndarray:
    """The box of the cube between the platens, [[x0, x1], [y0, y1], [z0, z1]] (m): the spheres' extent along x
    and y, the platens along z (the spheres' extent where a platen is not active).

    Parameters
    ----------
    a : Assembly

    Returns
    -------
    ndarray, shape (3, 2)
    """
    s = a.spheres
    box = np.column_stack([(s.pos - s.radius[:, None]).min(axis=0), (s.pos + s.radius[:, None]).max(axis=0)])
    if a.walls.active[G.BOTTOM]:
        box[2, 0] = a.walls.pos[G.BOTTOM]
    if a.walls.active[G.TOP]:
        box[2, 1] = a.walls.pos[G.TOP]
    return box


def share_volumes(radius: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Each sphere's share V_p (m^3) of the box: v_p / (1 - n), v_p = 4/3 pi r^3, n = 1 - sum v / V_box.

    Parameters
    ----------
    radius : ndarray, shape (n,)
        Radii (m).
    box : ndarray, shape (3, 2)
        The box (m).

    Returns
    -------
    ndarray, shape (n,)
        The shares; they sum to the box's volume.
    """
    own = 4.0 / 3.0 * math.pi * np.asarray(radius, dtype=float) ** 3
    return own * (float(np.prod(box[:, 1] - box[:, 0])) / float(own.sum()))


def pair_terms(a: Assembly) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The sphere-sphere contacts of the last step: i, j, the force on j (N), the branch vectors of i and j (m).

    Pairs neither touching nor bonded carry zero force (the laws clear them), so all pairs of the list count.

    Returns
    -------
    i, j : ndarray of int
    force_on_j : ndarray, shape (m, 3)
        N; the force on i is its opposite.
    branch_i, branch_j : ndarray, shape (m, 3)
        x_c - x_i = l_i n and x_c - x_j = -l_j n (m).
    """
    k = a.n_pairs
    i, j = a.pairs.i[:k], a.pairs.j[:k]
    pos, r = a.spheres.pos, a.spheres.radius
    d = pos[j] - pos[i]
    dist = np.linalg.norm(d, axis=1)
    n = d / np.where(dist > 0.0, dist, 1.0)[:, None]
    overlap = r[i] + r[j] - dist
    return (i, j, contact_outputs(a.contacts, k)[0], (r[i] - 0.5 * overlap)[:, None] * n,
            -(r[j] - 0.5 * overlap)[:, None] * n)


def wall_terms(a: Assembly) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The sphere-wall contacts of the active walls: per wall (spheres, contact points on the plane (m), force
    on the sphere (N))."""
    w, pos = a.walls, a.spheres.pos
    out = []
    for wall in np.flatnonzero(w.active):
        axis, sign = int(G.WALL_AXIS[wall]), float(G.WALL_SIGN[wall])
        fn, fs = w.normal_force[:, wall], w.shear[:, wall]
        p = np.flatnonzero((fn != 0.0) | (fs != 0.0).any(axis=1))
        force = fs[p].copy()
        force[:, axis] += sign * fn[p]
        point = pos[p].copy()
        point[:, axis] = w.pos[wall]
        out.append((p, point, force))
    return out


def sphere_moments(a: Assembly) -> np.ndarray:
    """sum_c (x_c - x_p) (x) f_c of every sphere (N m; its Love-Weber stress times its volume).

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Indexed [sphere, branch component, force component].
    """
    out = np.zeros((a.n, 3, 3))
    i, j, f, bi, bj = pair_terms(a)
    np.add.at(out, i, bi[:, :, None] * -f[:, None, :])
    np.add.at(out, j, bj[:, :, None] * f[:, None, :])
    pos = a.spheres.pos
    for p, point, force in wall_terms(a):
        np.add.at(out, p, (point - pos[p])[:, :, None] * force[:, None, :])
    return out


def sphere_stress(a: Assembly, volume_m3: np.ndarray, symmetric: bool = True) -> np.ndarray:
    """The Love-Weber stress of every sphere (Pa, tension positive, compression negative).

    Parameters
    ----------
    a : Assembly
        Its contact and wall forces of the last step.
    volume_m3 : ndarray, shape (n,)
        Each sphere's volume V_p (m^3), e.g. :func:`share_volumes`.
    symmetric : bool
        The symmetric part (the continuum's stress) instead of the sum as it stands.

    Returns
    -------
    ndarray, shape (n, 3, 3)
    """
    s = sphere_moments(a) / np.asarray(volume_m3, dtype=float)[:, None, None]
    return 0.5 * (s + s.transpose(0, 2, 1)) if symmetric else s


def net_forces(a: Assembly) -> np.ndarray:
    """The net force on every sphere (N) from its contacts and walls of the last step (gravity-free model)."""
    out = np.zeros((a.n, 3))
    i, j, f, _, _ = pair_terms(a)
    np.add.at(out, i, -f)
    np.add.at(out, j, f)
    for p, _, force in wall_terms(a):
        np.add.at(out, p, force)
    return out


@dataclass(frozen=True)
class BoxStress:
    """The mean stress of a box of spheres three ways (Pa, tension positive, as summed: not symmetrised).

    volume: (1 / V) sum_p V_p sigma_p; boundary: (1 / V) sum_walls x_c (x) f_c; unbalanced:
    (1 / V) sum_p x_p (x) F_p, so that volume = boundary - unbalanced to round-off (the coordinates are taken
    from the box's centre). ``volume_m3`` is V.
    """

    volume: np.ndarray
    boundary: np.ndarray
    unbalanced: np.ndarray
    volume_m3: float


def box_stress(a: Assembly, box: np.ndarray) -> BoxStress:
    """The mean stress of all spheres over the box ``box`` (m), from the spheres, the walls and the net forces.

    Parameters
    ----------
    a : Assembly
    box : ndarray, shape (3, 2)
        The box the spheres fill (:func:`specimen_box`); its volume is V.

    Returns
    -------
    BoxStress
    """
    volume = float(np.prod(box[:, 1] - box[:, 0]))
    centre = box.mean(axis=1)
    boundary = np.zeros((3, 3))
    for _, point, force in wall_terms(a):
        boundary += (point - centre).T @ force
    unbalanced = (a.spheres.pos - centre).T @ net_forces(a)
    return BoxStress(sphere_moments(a).sum(axis=0) / volume, boundary / volume, unbalanced / volume, volume)


@dataclass(frozen=True)
class CellAverage:
    """Sphere values averaged over a grid of cells, indexed [i (x), j (y), k (z), ...].

    mean: the volume-weighted mean of the spheres whose centres lie in the cell, sum V_p s_p / sum V_p (a
    centre outside the box counts in the nearest cell); weight_m3: sum V_p of the cell; count: its spheres;
    std_error: the standard error of the mean from the spheres' scatter within the cell,
    sqrt(sum V_p^2 (s_p - mean)^2) / sum V_p (NaN below two spheres). sum over cells of mean x weight_m3 is
    sum_p V_p s_p: the total is kept.
    """

    mean: np.ndarray
    weight_m3: np.ndarray
    count: np.ndarray
    std_error: np.ndarray


def cell_index(pos: np.ndarray, box: np.ndarray, cells: tuple[int, int, int]) -> np.ndarray:
    """(n, 3) integer cell of each point in the grid of ``cells`` over ``box`` (m), clipped to the grid."""
    cells = np.asarray(cells)
    frac = (np.asarray(pos, dtype=float) - box[:, 0]) / (box[:, 1] - box[:, 0])
    return np.clip(np.floor(frac * cells).astype(np.int64), 0, cells - 1)


def cell_average(values: np.ndarray, volume_m3: np.ndarray, pos: np.ndarray, box: np.ndarray,
                 cells: tuple[int, int, int]) -> CellAverage:
    """Volume-weighted means of per-sphere values over a grid of cells, with their standard errors.

    Parameters
    ----------
    values : ndarray, shape (n, ...)
        One value (or tensor) per sphere, in any unit.
    volume_m3 : ndarray, shape (n,)
        The weights V_p (m^3).
    pos : ndarray, shape (n, 3)
        Sphere centres (m).
    box : ndarray, shape (3, 2)
        The grid's box (m).
    cells : tuple of int
        Cells along x, y, z.

    Returns
    -------
    CellAverage
        Empty cells have weight 0 and NaN means.
    """
    values = np.asarray(values, dtype=float)
    w = np.asarray(volume_m3, dtype=float)
    idx = cell_index(pos, box, cells)
    flat = np.ravel_multi_index(idx.T, cells)
    size = int(np.prod(cells))
    tail = values.shape[1:]
    wv = (w.reshape(-1, *([1] * len(tail))) * values).reshape(len(w), -1)
    weight = np.bincount(flat, weights=w, minlength=size)
    count = np.bincount(flat, minlength=size)
    total = np.zeros((size, wv.shape[1]))
    np.add.at(total, flat, wv)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / weight[:, None]
        dev = values.reshape(len(w), -1) - mean[flat]
        spread = np.zeros_like(total)
        np.add.at(spread, flat, (w[:, None] * dev) ** 2)
        error = np.where(count[:, None] >= 2, np.sqrt(spread) / weight[:, None], np.nan)
    shape = tuple(cells) + tail
    return CellAverage(mean.reshape(shape), weight.reshape(cells), count.reshape(cells), error.reshape(shape))
