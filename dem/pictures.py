"""Pictures of a DEM specimen: the crack profile and the contact-force chains, as PNG.

The paper's Figures 10b and 11 (Yu, Tung & Weng 2008), drawn with
matplotlib; what they show is described in ``docs/dem.md``, "Outputs".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.lines import Line2D

from atomicfiles import atomic_path
from plotting import pyplot

from . import kernels as K

plt = pyplot()

TENSILE_COLOR = "#d62728"
SHEAR_COLOR = "#1f5fd0"
COMPRESSION_COLOR = "black"
TENSION_COLOR = "#e00000"
DISK_COLOR = "0.86"
PLATEN_COLOR = "0.45"
FIGSIZE_IN = (6.0, 6.4)  # crack profile: 900 x 960 px
FORCE_FIGSIZE_IN = (6.0, 6.8)  # force chains (taller legend): 900 x 1020 px
DPI = 150
MAX_LINE_PX = 3.0
MM = 1e3


def _px_to_pt(px: float, dpi: float = DPI) -> float:
    return px * 72.0 / dpi


def _extent(spec, margin: float) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) in m: the particles and the active walls, with a margin."""
    lo = (spec.pos - spec.radius[:, None]).min(axis=0)
    hi = (spec.pos + spec.radius[:, None]).max(axis=0)
    x0, x1, y0, y1 = lo[0], hi[0], lo[1], hi[1]
    if spec.wall_active[K.BOTTOM]:
        y0 = min(y0, spec.wall_pos[K.BOTTOM])
    if spec.wall_active[K.TOP]:
        y1 = max(y1, spec.wall_pos[K.TOP])
    if spec.wall_active[K.LEFT]:
        x0 = min(x0, spec.wall_pos[K.LEFT])
    if spec.wall_active[K.RIGHT]:
        x1 = max(x1, spec.wall_pos[K.RIGHT])
    return x0 - margin, x1 + margin, y0 - margin, y1 + margin


def _new_axes(title: str, figsize: tuple[float, float] = FIGSIZE_IN):
    fig = plt.figure(figsize=figsize, dpi=DPI, layout="constrained")
    ax = fig.add_subplot()
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title:
        ax.set_title(title, fontsize=10)
    return fig, ax


def _draw_disks(ax, spec, color: str = DISK_COLOR, edge: str | None = None) -> None:
    d = 2.0 * spec.radius * MM
    ax.add_collection(EllipseCollection(
        d, d, np.zeros(spec.n), units="xy", offsets=spec.pos * MM, offset_transform=ax.transData,
        facecolors=color, edgecolors=edge or "none", linewidths=0.3 if edge else 0.0, zorder=1,
    ))


def _draw_walls(ax, spec, x_range: tuple[float, float], y_range: tuple[float, float]) -> None:
    """Platens: thick grey lines; active side walls: thin dashed grey lines (all in mm)."""
    segments, widths, styles = [], [], []
    for w in range(4):
        if not spec.wall_active[w]:
            continue
        v = spec.wall_pos[w] * MM
        if w <= K.TOP:
            segments.append([(x_range[0], v), (x_range[1], v)])
            widths.append(_px_to_pt(6.0))
            styles.append("solid")
        else:
            segments.append([(v, y_range[0]), (v, y_range[1])])
            widths.append(_px_to_pt(1.5))
            styles.append("dashed")
    if segments:
        ax.add_collection(LineCollection(segments, colors=PLATEN_COLOR, linewidths=widths, linestyles=styles,
                                         capstyle="butt", zorder=2))


def _save(fig, ax, path) -> tuple[str, list[int]]:
    """Write the PNG atomically; return its path and the axes box [row0, row1, col0, col1] in its pixels."""
    path = Path(path)
    fig.canvas.draw()  # runs the layout; savefig at the same dpi keeps it
    bb = ax.get_window_extent()
    height = fig.bbox.height
    box = [int(round(height - bb.y1)), int(round(height - bb.y0)), int(round(bb.x0)), int(round(bb.x1))]
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    plt.close(fig)
    return str(path), box


def crack_segments(spec, length: float | None = None) -> np.ndarray:
    """End points of the crack segments: centred on each break, along the crack face.

    Parameters
    ----------
    spec : Specimen
        Its crack log.
    length : float, optional
        Segment length (m); default the mean particle diameter.

    Returns
    -------
    ndarray, shape (k, 2, 2)
        Two end points (m) per break, perpendicular to the recorded bond normal.
    """
    cracks = spec.cracks[: min(spec.n_cracks, len(spec.cracks))]
    if length is None:
        length = 2.0 * float(spec.radius.mean())
    theta = cracks[:, 4]
    face = np.column_stack([-np.sin(theta), np.cos(theta)])
    centre = cracks[:, 1:3]
    return np.stack([centre - 0.5 * length * face, centre + 0.5 * length * face], axis=1)


def plot_cracks(spec, path, *, title: str = "") -> dict:
    """Crack profile (the paper's Fig. 10b) as PNG: disks, platens, a segment per broken bond.

    Parameters
    ----------
    spec : Specimen
    path : Path
        The PNG, written atomically.
    title : str
        Default: the number of breaks and the step.

    Returns
    -------
    dict
        "path"; "tensile", "shear" (counts drawn); "axes_px", the plot area in
        the PNG as [row0, row1, col0, col1] pixels; "view_m", the (x0, x1, y0,
        y1) it shows (m).
    """
    cracks = spec.cracks[: min(spec.n_cracks, len(spec.cracks))]
    mode = cracks[:, 3].astype(int)
    tensile = mode == K.TENSILE
    shear = mode == K.SHEAR
    margin = 2.0 * float(spec.radius.max())
    x0, x1, y0, y1 = _extent(spec, margin)
    fig, ax = _new_axes(title or f"Crack profile: {len(cracks)} broken bonds at step {spec.step}")
    _draw_disks(ax, spec)
    _draw_walls(ax, spec, (x0 * MM, x1 * MM), (y0 * MM, y1 * MM))
    segments = crack_segments(spec) * MM
    if len(segments):
        colors = np.where(tensile, TENSILE_COLOR, SHEAR_COLOR)
        ax.add_collection(LineCollection(segments, colors=list(colors), linewidths=_px_to_pt(2.2),
                                         capstyle="round", zorder=3))
    ax.set_xlim(x0 * MM, x1 * MM)
    ax.set_ylim(y0 * MM, y1 * MM)
    handles = [
        Line2D([], [], color=TENSILE_COLOR, lw=_px_to_pt(3), label=f"tensile break ({int(tensile.sum())})"),
        Line2D([], [], color=SHEAR_COLOR, lw=_px_to_pt(3), label=f"shear break ({int(shear.sum())})"),
        Line2D([], [], color=PLATEN_COLOR, lw=_px_to_pt(6), label="platen"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    out, box = _save(fig, ax, path)
    return {"path": out, "tensile": int(tensile.sum()), "shear": int(shear.sum()), "axes_px": box,
            "view_m": [float(x0), float(x1), float(y0), float(y1)]}


def _nice_below(value: float) -> float:
    """The largest 1-2-5 number not above ``value``."""
    if value <= 0:
        return 0.0
    exp = 10.0 ** np.floor(np.log10(value))
    for m in (5.0, 2.0, 1.0):
        if m * exp <= value:
            return m * exp
    return exp


def plot_force_chains(spec, path, *, title: str = "", window: tuple[float, float, float, float] | None = None,
                      max_width_px: float = MAX_LINE_PX) -> dict:
    """Contact-force chains (the paper's Fig. 11) as PNG.

    Every contact (touching or bonded pair) whose midpoint lies in the view
    is a line between the two centres: compression black, tension red, width
    proportional to |normal force|.

    Parameters
    ----------
    spec : Specimen
    path : Path
        The PNG, written atomically.
    title : str
        Default: the step and the counts drawn.
    window : (float, float, float, float), optional
        x0, x1, y0, y1 (m) of a local area to zoom to; default the whole specimen.
    max_width_px : float
        Line width (px) of the largest force drawn.

    Returns
    -------
    dict
        "path"; "compression_max_N", "tension_max_N" (positive magnitudes, 0
        if none), "n_compression", "n_tension" for the contacts drawn;
        "axes_px", the plot area as [row0, row1, col0, col1] pixels;
        "view_m", the (x0, x1, y0, y1) shown (m).

    Raises
    ------
    ValueError
        If ``window`` is not a box with x1 > x0 and y1 > y0.
    """
    c = spec.contacts()
    i, j = spec.pi[c], spec.pj[c]
    force = np.asarray(spec.normal[c], dtype=float)
    mid = 0.5 * (spec.pos[i] + spec.pos[j])
    if window is None:
        margin = 2.0 * float(spec.radius.max())
        x0, x1, y0, y1 = (float(v) for v in _extent(spec, margin))
    else:
        x0, x1, y0, y1 = (float(v) for v in window)
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"window = {window} m must be (x0, x1, y0, y1) with x1 > x0 and y1 > y0")
    inside = (mid[:, 0] >= x0) & (mid[:, 0] <= x1) & (mid[:, 1] >= y0) & (mid[:, 1] <= y1)
    comp = inside & (force > 0.0)
    tens = inside & (force < 0.0)
    comp_max = float(force[comp].max()) if comp.any() else 0.0
    tens_max = float(-force[tens].min()) if tens.any() else 0.0
    scale = max(comp_max, tens_max)

    zoom = window is not None
    default = (f"Contact forces, step {spec.step}" + (" (local area)" if zoom else "")
               + f": {int(comp.sum())} compressive, {int(tens.sum())} tensile")
    fig, ax = _new_axes(title or default, FORCE_FIGSIZE_IN)
    _draw_disks(ax, spec, color="0.95", edge="0.8" if zoom else None)
    _draw_walls(ax, spec, (x0 * MM, x1 * MM), (y0 * MM, y1 * MM))
    width_per_N = _px_to_pt(max_width_px) / scale if scale > 0 else 0.0
    ends = np.stack([spec.pos[i], spec.pos[j]], axis=1) * MM
    for sel, color, z in ((comp, COMPRESSION_COLOR, 3), (tens, TENSION_COLOR, 4)):
        if sel.any():
            ax.add_collection(LineCollection(ends[sel], colors=color, linewidths=np.abs(force[sel]) * width_per_N,
                                             capstyle="round", zorder=z))
    ax.set_xlim(x0 * MM, x1 * MM)
    ax.set_ylim(y0 * MM, y1 * MM)
    handles = [
        Line2D([], [], color=COMPRESSION_COLOR, lw=_px_to_pt(max_width_px),
               label=f"compression ({int(comp.sum())}, max {comp_max:.3g} N)"),
        Line2D([], [], color=TENSION_COLOR, lw=_px_to_pt(max_width_px),
               label=f"tension ({int(tens.sum())}, max {tens_max:.3g} N)"),
    ]
    if scale > 0:
        big = _nice_below(scale)
        for value in (big, _nice_below(big / 4)):
            handles.append(Line2D([], [], color="0.3", lw=value * width_per_N, label=f"|F| = {value:.3g} N"))
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=8, frameon=False,
               title=f"line width proportional to |normal force|, {max_width_px:g} px = {scale:.3g} N",
               title_fontsize=8)
    out, box = _save(fig, ax, path)
    return {"path": out, "compression_max_N": comp_max, "tension_max_N": tens_max,
            "n_compression": int(comp.sum()), "n_tension": int(tens.sum()), "axes_px": box,
            "view_m": [x0, x1, y0, y1]}
