"""The lab records' pictures: every curve of a mix, strength tests and E-modulus cycles (``plot_mix``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from atomicfiles import atomic_path
from curves import loading_start, toe_corrected_strain
from plotting import pyplot

if TYPE_CHECKING:
    from compare.lab.processing import SpecimenResult

plt = pyplot()


def _strength_curve(ax, r: SpecimenResult, colour) -> None:
    rec = r.record
    start, end = loading_start(rec.force_N), int(np.argmax(rec.force_N)) + 1
    strain = toe_corrected_strain(rec.displacement_m, r.toe_m or 0.0, rec.height_m)[start:end]
    style = {"color": "0.6", "ls": ":"} if r.flags else {"color": colour}
    label = f"{r.group} {rec.specimen}" if not r.flags else f"{rec.source.stem} ({', '.join(r.flags)})"
    ax.plot(strain * 1e3, rec.force_N[start:end] / rec.area_m2 / 1e6, lw=1.2, label=label, **style)


def _emod_curves(ax, r: SpecimenResult, colour) -> None:
    rec = r.record
    start = loading_start(rec.force_N)
    stress = rec.force_N[start:] / rec.area_m2 / 1e6
    colour = "0.6" if r.flags else colour
    name = f"{rec.specimen} {rec.test_run}" if not r.flags else f"{rec.source.stem} ({', '.join(r.flags)})"
    if rec.extensometers_m is not None and rec.gauge_length_m:
        strain = rec.extensometers_m.mean(axis=0)[start:] / rec.gauge_length_m
        ax.plot(strain * 1e3, stress, color=colour, lw=1.0, label=f"{name}: extensometers")
    ax.plot(rec.displacement_m[start:] / rec.height_m * 1e3, stress, color=colour, lw=1.0, ls="--",
            label=f"{name}: crosshead")


def plot_mix(mix: str, results: list[SpecimenResult], path: Path) -> tuple[Path, list[dict]]:
    """Stress (MPa) against strain of every record of a mix: strength tests to their peak (crosshead strain, toe
    removed; the load drops to zero after it) and E-modulus runs (extensometers and crosshead). A record that
    cannot be drawn is left out and reported; records flagged ``not_processed`` are not drawn.

    Parameters
    ----------
    mix : str
        The mix label, for the titles.
    results : list of SpecimenResult
        The mix's records; flagged ones are drawn in grey.
    path : Path
        The PNG file (written atomically).

    Returns
    -------
    path : Path
        ``path``.
    failed : list of dict
        ``file``, ``line`` (None), ``step`` ('plotting') and ``error`` of each record that could not be drawn.
    """
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    colours = plt.get_cmap("tab10")
    drawn = [r for r in results if "not_processed" not in r.flags and r.record.area_m2 and r.record.height_m]
    failed = []
    for ax, draw, group in ((left, _strength_curve, [r for r in drawn if r.record.kind != "emod"]),
                            (right, _emod_curves, [r for r in drawn if r.record.kind == "emod"])):
        for i, r in enumerate(group):
            try:
                draw(ax, r, colours(i % 10))
            except Exception as e:  # noqa: BLE001 - one record that cannot be drawn must not stop the batch
                failed.append({"file": r.file, "line": None, "step": "plotting",
                               "error": f"{r.file}: not drawn in {Path(path).name} ({type(e).__name__}: {e})"})
    left.set_title(f"{mix}: strength tests up to the peak (crosshead, toe removed)", fontsize=10)
    right.set_title(f"{mix}: E-modulus cycles (EN 12390-13)", fontsize=10)
    for ax, xlabel in ((left, "strain = (crosshead displacement - toe) / height (mm/m)"),
                       (right, "strain: extensometers / gauge length, crosshead / length (mm/m)")):
        ax.set_xlabel(xlabel)
        ax.set_ylabel("stress = force / area (MPa)")
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7)
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return Path(path), failed
