"""The report's section on the 3-D bonded-sphere cube (``DIR/dem3d``, written by ``cubestudy dem --dim 3`` or
``cubestudy reproduce``): its measures, its failure mechanism as bonded clusters, its pictures and files."""

from __future__ import annotations

from pathlib import Path

from dem.regions import VOLUME_FRACTION
from reports.html import command, escape, figure, missing, read_json, read_toml, si, table
from reports.interactive import dem3d_scene

CAPTIONS = {
    "broken_bond_slices": "Share of the bonds broken at the end of the test, in slices from the outer face to the "
                          "centre (the FEM slices' layout)",
    "clusters_3d": "The spheres coloured by bonded cluster (intact fragments) at the end of the test: the whole "
                   "cube and its half cut at mid-depth",
    "force_chains_mid": "Normal contact forces in the mid slice at the end of the test (compression blue, "
                        "tension red)",
}
"""The 3-D cube's pictures (``dem.spheres.pictures.FILES``) and their captions in the report."""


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
    pictures = s.get("pictures") or {}
    figures = "".join(figure(folder, f"dem3d/{pictures[key]['file']}", caption) for key, caption in CAPTIONS.items()
                      if isinstance(pictures.get(key), dict) and "file" in pictures[key])
    return dem3d_measures(s, config, rows, clusters, figures) + dem3d_scene(folder) + fem_dem3d_part(folder)


def fem_dem3d_part(folder: Path) -> str:
    """The 3-D DEM beside the 3-D FEM (``compare3d/fem_dem3d.json``): per platen condition the shape difference of
    sigma_zz before the first crack with its noise floor, the early cracks in the FEM's hot spots, the pictures;
    and the 2-D DEM beside the 3-D one."""
    r = read_json(folder / "compare3d" / "fem_dem3d.json")
    if r is None:
        return missing("The 3-D DEM beside the FEM (compare3d/fem_dem3d.json)",
                       command("cubestudy", "reproduce", "--out", folder))
    rows, figures = [], []
    for platen, c in r.get("conditions", {}).items():
        field, hot = c.get("field") or {}, c.get("hot_spots") or {}
        rows.append([escape(platen), escape(FEM_NAME.get(platen, "?")), si(field.get("shape_difference"), "", 1, 3),
                     si(field.get("noise_floor"), "", 1, 3),
                     si(None if hot.get("early_cracks_in_hot_spots") is None else 100 * hot["early_cracks_in_hot_spots"],
                        "%", 1, 3),
                     si(None if hot.get("bonds_in_hot_spots") is None else 100 * hot["bonds_in_hot_spots"], "%", 1, 3)])
        if c.get("picture"):
            figures.append(figure(folder, f"compare3d/fem_dem3d-{platen}.png",
                                  f"sigma_zz before the first crack, DEM ({platen}) beside FEM "
                                  f"({FEM_NAME.get(platen, '?')}), and the early cracks on the FEM hot spots"))
    dim_rows = [[escape(platen), si(d.get("E_2d_over_3d"), "", 1, 3), si(d.get("E_2d_over_3d_plane_strain"), "", 1, 3),
                 si(d.get("peak_2d_over_3d"), "", 1, 3)]
                for platen, d in (r.get("dimension") or {}).get("conditions", {}).items()]
    return ("<h3>Beside the 3-D FEM</h3><p>The same cube and platen conditions: the DEM's sigma_zz before its "
            "first crack (Love-Weber, over cells) against the FEM's, as a shape difference (each field over its "
            "mean; RMS over the cells) with the DEM's own sampling error as the noise floor, and the share of the "
            "early cracks in the FEM's hottest 10 % of the volume beside the share of the bonds there (what random "
            "cracks would give). <code>compare3d/fem_dem3d.json</code>.</p>"
            + table(["DEM platens", "FEM condition", "shape difference", "noise floor", "early cracks in hot spots",
                     "bonds in hot spots"], rows, {2, 3, 4, 5})
            + (f"<div class='row'>{''.join(figures)}</div>" if figures else "")
            + ("<p>The 2-D DEM with the cube's contact parameters per layer of spheres (the paper's dimension "
               "simplification): its E and peak over the 3-D cube's, and E after the plane-strain correction "
               "1 / (1 - nu^2).</p>" + table(["platens", "E 2-D / 3-D", "after plane strain", "peak 2-D / 3-D"],
                                              dim_rows, {1, 2, 3}) if dim_rows else ""))


FEM_NAME = {"bonded": "fixed", "frictional": "Coulomb mu", "frictionless": "both-frictionless"}
"""The FEM condition set beside each DEM platen condition (``compare.studies.fem_dem3d.FEM_OF_DEM``)."""


def dem3d_measures(s: dict, config: dict, rows: list, clusters: dict, figures: str) -> str:
    """The cube's own part of the section: what it is, its measures, its clusters and pictures."""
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
            + "<p>Where the cracks sit (<code>dem.regions</code>: the platen pyramids, the lateral skins beyond a "
              "quarter of the width from the axis, the core; relative density 1 = as uniform as the region's share "
              "of the volume, with its counting standard error; the broken share of the region's own bonds over the "
              "cube's). The paper's picture would read below 1, above 1 and below 1:</p>"
            + table(["region", "volume share", "cracks", "relative density", "broken bonds / cube's", "paper"],
                    region_rows(s.get("crack_regions") or {}), {1, 2, 3, 4})
            + (f"<div class='row'>{figures}</div>" if figures else ""))


PAPER_READING = {"cones": "intact", "skins": "peel off", "core": "intact, carries the load"}
"""The paper's word for each region (``dem.regions.PAPER_DESCRIPTION``)."""


def region_rows(regions: dict) -> list[list[str]]:
    """Rows of the cracks by region of ``summary.json`` ``crack_regions``: volume share, cracks, relative density
    with its standard error, relative broken share of the region's bonds, the paper's reading."""
    rows, nan = [], float("nan")
    for name, volume in VOLUME_FRACTION.items():
        r = regions.get(name)
        if not isinstance(r, dict):
            continue
        rows.append([name, f"{volume:.3f}", f"{r.get('count', '-')}",
                     f"{r.get('relative_density', nan):.2f} ± {r.get('relative_density_se', nan):.2f}",
                     f"{r.get('relative_broken_share', nan):.2f}", PAPER_READING[name]])
    return rows
