"""Stick/slip map of the two platen faces under Coulomb friction (matplotlib)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .files import atomic_path  # noqa: E402


def plot_stick_slip(contact: dict, path: Path, title: str = "") -> dict:
    """Plot stick (grey) and slip (red, arrow = slip direction) points of both faces; return a record."""
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.8), constrained_layout=True)
    for ax, face in zip(axes, ("bottom", "top")):
        on = contact["face"] == face
        x, y = contact["points_m"][0, on] * 1e3, contact["points_m"][1, on] * 1e3
        stick = contact["stick"][on]
        slip = contact["slip_m"][on]
        ax.scatter(x[stick], y[stick], s=14, c="0.55", label=f"stick ({stick.sum()})")
        ax.scatter(x[~stick], y[~stick], s=14, c="tab:red", label=f"slip ({(~stick).sum()})")
        if (~stick).any():
            length = np.abs(slip[~stick]).max() or 1.0
            ax.quiver(x[~stick], y[~stick], slip[~stick, 0] / length, slip[~stick, 1] / length,
                      color="tab:red", angles="xy", scale_units="xy", scale=0.5, width=0.003)
        ax.set_title(f"{face} platen (z = {contact['points_m'][2, on][0] * 1e3:g} mm)")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_aspect("equal")
        ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    fig.suptitle(f"Coulomb stick/slip map, mu = {contact['mu']:g}: {title}", fontsize=10)
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return {"path": str(path), "slip_fraction_bottom": contact["slip_fraction_bottom"],
            "slip_fraction_top": contact["slip_fraction_top"]}
