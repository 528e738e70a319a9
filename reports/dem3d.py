"""The report's section on the 3-D bonded-sphere cube (``DIR/dem3d``, written by ``cubestudy dem --dim 3`` or
``cubestudy reproduce``): its measures, its failure mechanism as bonded clusters, its pictures and files."""

from __future__ import annotations

from pathlib import Path

from reports.html import command, escape, figure, missing, read_json, read_toml, si, table
from reports.interactive import dem3d_scene


def cluster_rows(clusters: dict) -> list[list[str]]:
    """Rows of the two largest bonded clusters: spheres, share of the solid volume, the platens touched, the cone
    half-angles (deg) and height over base (1)."""
    rows = []
    for rank, c in enumerate(clusters.get("largest", []), start=1):
        touches = "+".join(side for side in ("bottom", "top") if c.get(f"touches_{side}")) or "neither platen"
        angles = " / ".join("-" if c.get(f"half_angle_{side}_deg") is None else f"{c[f'half_angle_{side}_deg']:.1f}"
                            for side in ("bottom", "top"))
        rows.append([f"cluster {rank}", f"{c.get('n_spheres')}", si(c.get("volume_share"), "", 1, 3),
                     escape(touches), angles, si(c.get("height_over_base"), "", 1, 3)])
    return rows


def dem3d_section(folder: Path) -> str:
    """The 3-D cube: spheres, bonds, E, peak, Poisson's ratio, cracks, the bonded clusters after the test and its
    pictures.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        The section's HTML, or a note of the command that makes the results.
    """
    s = read_json(folder / "dem3d" / "summary.json")
    if s is None:
        return missing("The 3-D cube (dem3d/)", command("cubestudy", "dem", "--dim", "3", "--size", "quick", "--out",
                                                        folder / "dem3d"))
    config = read_toml(folder / "dem3d" / "config.toml")
    cracks, clusters = s.get("cracks", {}), s.get("clusters", {})
    skin = clusters.get("skin", {})
    rows = [
        ["spheres", f"{s.get('n_spheres')}"],
        ["bonds at the start", f"{s.get('n_bonds', '-')}"],
        ["porosity (target)", f"{s.get('porosity', float('nan')):.3f} ({s.get('porosity_target', float('nan')):g})"],
        ["E (Etan50)", si(s.get("E_Pa"), "GPa", 1e9)],
        ["peak stress", si(s.get("peak_stress_Pa"), "MPa", 1e6)],
        ["strain at peak", si(s.get("strain_at_peak"), "(1)", 1, 3)],
        ["Poisson's ratio", si(s.get("poisson_ratio"), "(1)", 1, 3)],
        ["cracks (tensile / shear)", f"{cracks.get('tensile', '-')} / {cracks.get('shear', '-')}"],
        ["bonded clusters (at the start)",
         f"{clusters.get('n_clusters', '-')} ({clusters.get('n_clusters_at_loading_start', '-')})"],
        ["skin spheres detached", f"{skin.get('n_detached', '-')} of {skin.get('n_skin', '-')}"],
        ["stopped", escape(str(s.get("stop_reason", "-")))],
        ["time step (critical)", f"{si(s.get('dt_s'), 's')} ({si(s.get('dt_critical_s'), 's')})"],
    ]
    pictures = s.get("pictures", {})
    files = pictures.get("files", {}) if isinstance(pictures, dict) else {}
    figures = "".join(figure(folder, f"dem3d/{name}", caption) for name, caption in files.items())
    return (f"<p>The 3-D bonded-sphere cube of side {100 * config.get('cube_side_m', float('nan')):g} cm crushed "
            f"between {escape(str(s.get('platen', '?')))} platens at {config.get('platen_speed_m_s', float('nan')):g} "
            "m/s each, to half its peak past it (<code>docs/dem3d.md</code>). Its contact parameters are the issue's "
            "benchmark ones, not calibrated to the lab. Spheres for ParaView: <code>dem3d/particles.vtu</code>, "
            "contacts and bonds: <code>dem3d/contacts.vtu</code>, curve with the lateral strains: "
            "<code>dem3d/curve.csv</code>, clusters: <code>dem3d/clusters.csv</code>.</p>"
            + table(["measure", "value"], rows, {1})
            + "<p>The failure mechanism as bonded clusters (connected components of the intact bonds) after the "
              "test; the paper's picture is two cones held by the platens with the lateral skin spalled off:</p>"
            + table(["cluster", "spheres", "volume share", "touches", "cone half-angle bottom / top (deg)",
                     "height / base"], cluster_rows(clusters), {1, 2, 4, 5})
            + (f"<div class='row'>{figures}</div>" if figures else "") + dem3d_scene(folder))
