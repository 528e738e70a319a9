"""Step (7), the platen test: both platens move toward each other at constant speed until past the peak.

Yu, Tung & Weng (2008), section 4.2. Chunks, checkpoints and the curve's
measures are described in ``docs/dem.md``, "The test".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import kernels as K
from curves import peak
from .specimen import Specimen

CHUNK = 2000
"""Steps between stop checks (and neighbour-list rebuilds)."""

CURVE_COLUMNS = (
    "step", "time_s", "platen_displacement_m", "axial_strain", "axial_stress_Pa", "axial_force_N",
    "lateral_strain", "bonds_broken_tensile", "bonds_broken_shear",
)


@dataclass
class Loading:
    """Reference geometry of the test and the curve so far."""

    start_step: int
    height0_m: float
    width0_m: float
    box_m: tuple  # (x0, x1, y0, y1) of the specimen when loading starts
    rows: list = field(default_factory=list)  # curve rows, CURVE_COLUMNS order

    @property
    def curve(self) -> np.ndarray:
        """The curve so far, (rows, len(CURVE_COLUMNS)), SI."""
        return np.array(self.rows, dtype=float).reshape(-1, len(CURVE_COLUMNS))

    def peak(self) -> tuple[float, int]:
        """Highest stress so far (Pa) and its row (0, 0 before the first row)."""
        if not self.rows:
            return 0.0, 0
        top, _, k = peak(self.curve[:, 3], self.curve[:, 4])
        return top, k


def start_loading(spec: Specimen) -> Loading:
    """Start the test: set the platen speeds and take the reference geometry.

    Parameters
    ----------
    spec : Specimen
        A specimen from genesis; its wall speeds are set.

    Returns
    -------
    Loading
        Start step, height and middle-band width (m) and the specimen box (m).
    """
    c = spec.config
    spec.wall_vel[K.BOTTOM] = c.platen_speed_m_s
    spec.wall_vel[K.TOP] = -c.platen_speed_m_s
    height = float(spec.wall_pos[K.TOP] - spec.wall_pos[K.BOTTOM])
    low, high = middle_band(spec, height)
    width = float(K.middle_width(spec.pos, spec.radius, low, high))
    x_mid = 0.5 * float((spec.pos[:, 0] - spec.radius).min() + (spec.pos[:, 0] + spec.radius).max())
    box = (x_mid - width / 2, x_mid + width / 2, float(spec.wall_pos[K.BOTTOM]), float(spec.wall_pos[K.TOP]))
    return Loading(spec.step, height, width, box)


def middle_band(spec: Specimen, height: float) -> tuple[float, float]:
    """The band of the middle half of the height, where the lateral strain is measured.

    Parameters
    ----------
    spec : Specimen
    height : float
        Reference height (m).

    Returns
    -------
    (float, float)
        y_low, y_high (m), centred between the platens.
    """
    centre = 0.5 * (spec.wall_pos[K.BOTTOM] + spec.wall_pos[K.TOP])
    return centre - height / 4, centre + height / 4


def curve_rows(records: np.ndarray, loading: Loading, spec: Specimen) -> list[list[float]]:
    """Curve rows from recorder rows.

    Parameters
    ----------
    records : ndarray
        Rows of ``kernels.REC_*`` columns.
    loading : Loading
        The reference geometry.
    spec : Specimen
        For the time step and the thickness.

    Returns
    -------
    list of list of float
        Rows in ``CURVE_COLUMNS`` order (SI, compression positive).
    """
    c = spec.config
    rows = []
    for r in records:
        height = r[K.REC_TOP] - r[K.REC_BOTTOM]
        disp = loading.height0_m - height
        force = 0.5 * (r[K.REC_FTOP] - r[K.REC_FBOTTOM])
        rows.append([
            r[K.REC_STEP] - loading.start_step, (r[K.REC_STEP] - loading.start_step) * spec.dt, disp,
            disp / loading.height0_m, force / (loading.width0_m * c.thickness_m), force,
            (r[K.REC_WIDTH] - loading.width0_m) / loading.width0_m, r[K.REC_TENSILE], r[K.REC_SHEAR],
        ])
    return rows


def finished(loading: Loading, stop_fraction: float, max_strain: float) -> str | None:
    """Why the test is over, if it is.

    Parameters
    ----------
    loading : Loading
        The curve so far.
    stop_fraction : float
        Past the peak, stop below this fraction of it (1).
    max_strain : float
        Stop at this axial strain (1).

    Returns
    -------
    str or None
        The reason, or None while the test goes on.
    """
    curve = loading.curve
    if not len(curve):
        return None
    peak, k = loading.peak()
    if peak > 0 and k < len(curve) - 1 and curve[-1, 4] < stop_fraction * peak:
        return f"stress fell below {stop_fraction:g} x peak"
    if curve[-1, 3] >= max_strain:
        return f"reached max_strain {max_strain:g}"
    return None


def compress(spec: Specimen, loading: Loading, checkpoint: Callable[[Specimen, Loading], None] | None = None,
             progress: Callable[[str], None] = lambda _: None,
             on_peak: Callable[[Specimen], None] | None = None,
             after_chunk: Callable[[Specimen], None] | None = None) -> str:
    """Run the platen test until ``finished``, in chunks of ``CHUNK`` steps.

    Parameters
    ----------
    spec : Specimen
        Stepped in place.
    loading : Loading
        Its curve is extended.
    checkpoint : callable, optional
        ``checkpoint(spec, loading)`` every ``checkpoint_every`` steps and at the end.
    progress : callable
        Called with a line of text after each chunk.
    on_peak : callable, optional
        ``on_peak(spec)`` after every chunk that ends at a new highest stress, so the
        caller can keep the state at (within one chunk of) the peak.
    after_chunk : callable, optional
        ``after_chunk(spec)`` after every chunk.

    Returns
    -------
    str
        Why the test stopped.
    """
    c = spec.config
    since_checkpoint = 0
    reason = finished(loading, c.stop_fraction, c.max_strain)
    if reason:  # a finished test resumed from its last checkpoint: nothing left to do
        return reason
    while True:
        band = middle_band(spec, loading.height0_m)
        records = spec.run(CHUNK, c.record_every, band=band)
        loading.rows.extend(curve_rows(records, loading, spec))
        since_checkpoint += CHUNK
        reason = finished(loading, c.stop_fraction, c.max_strain)
        last = loading.curve[-1]
        peak, _ = loading.peak()
        if on_peak is not None and last[4] >= peak:
            on_peak(spec)
        if after_chunk is not None:
            after_chunk(spec)
        progress(
            f"loading: step {int(last[0])}, strain {last[3]:.4%}, stress {last[4] / 1e6:.2f} MPa "
            f"(peak {peak / 1e6:.2f}), cracks {int(last[7])} tensile / {int(last[8])} shear"
        )
        if checkpoint is not None and (since_checkpoint >= c.checkpoint_every or reason):
            checkpoint(spec, loading)
            since_checkpoint = 0
        if reason:
            return reason


LOADING_PREFIX = "loading."
"""Names of the loading record's arrays in a checkpoint (``dem.checkpoint``)."""


def loading_arrays(loading: Loading) -> dict:
    """The loading record as named arrays (``LOADING_PREFIX`` + name), to store with the specimen's state.

    Parameters
    ----------
    loading : Loading

    Returns
    -------
    dict
        Name -> ndarray: start step, reference height and width (m), box (m) and curve (SI).
    """
    arrays = {"start_step": np.array(loading.start_step), "height0_m": np.array(loading.height0_m),
              "width0_m": np.array(loading.width0_m), "box_m": np.array(loading.box_m), "curve": loading.curve}
    return {LOADING_PREFIX + name: value for name, value in arrays.items()}


def loading_from(data) -> Loading:
    """The loading record stored by :func:`loading_arrays` in ``data`` (an open ``.npz`` or a dict).

    Raises
    ------
    KeyError
        ``data`` holds no loading record.
    """
    p = LOADING_PREFIX
    curve = np.array(data[p + "curve"], dtype=float).reshape(-1, len(CURVE_COLUMNS))
    return Loading(int(data[p + "start_step"]), float(data[p + "height0_m"]), float(data[p + "width0_m"]),
                   tuple(float(v) for v in data[p + "box_m"]), curve.tolist())


def load_loading(path: Path) -> Loading:
    """The loading record of a DEM run's checkpoint (``path``: its ``checkpoint.npz``)."""
    with np.load(path) as data:
        return loading_from(data)
