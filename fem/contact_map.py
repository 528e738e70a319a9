"""Stick/slip map of the two platen faces under Coulomb friction (matplotlib; docs/fem.md, "Coulomb friction")."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from atomicfiles import atomic_path
from plotting import pyplot


def plot_stick_slip(contact: dict, path: Path, title: str = "") -> dict:
    """Plot stick (grey) and slip (red, arrow = slip direction) points of both faces as a PNG.

    Parameters
    ----------
    contact : dict
        ``PlatenSolution.contact`` of :func:`fem.platens.solve_coulomb` (points in m, slip in m).
    path : Path
        The PNG file (written atomically).
    title : str
        The run's description for the title.

    Returns
    -------
    dict
        ``path`` and the slip fractions of both faces (1).
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.4), constrained_layout=True)
    for ax, face in zip(axes, ("bottom", "top")):
        on = contact["face"] == face
        x, y = contact["points_m"][0, on] * 1e3, contact["points_m"][1, on] * 1e3
        stick = contact["stick"][on]
        slip = contact["slip_m"][on]
        ax.scatter(x[stick], y[stick], s=14, c="0.55")
        ax.scatter(x[~stick], y[~stick], s=14, c="tab:red")
        if (~stick).any():
            length = np.abs(slip[~stick]).max() or 1.0
            ax.quiver(x[~stick], y[~stick], slip[~stick, 0] / length, slip[~stick, 1] / length,
                      color="tab:red", angles="xy", scale_units="xy", scale=0.5, width=0.003)
        ax.set_title(f"{face} platen (z = {contact['points_m'][2, on][0] * 1e3:g} mm): "
                     f"{stick.sum()} stick (grey), {(~stick).sum()} slip (red)", fontsize=10)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_aspect("equal")
    fig.suptitle(f"Stick/slip map: {title}\narrows: slip direction, length proportional to slip "
                 f"(longest {1e6 * np.abs(contact['slip_m']).max():.3g} um)", fontsize=10)
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return {"path": str(path), "slip_fraction_bottom": contact["slip_fraction_bottom"],
            "slip_fraction_top": contact["slip_fraction_top"]}
