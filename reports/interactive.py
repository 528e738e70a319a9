"""The report's interactive 3-D scenes: the FEM fields and the 3-D DEM cube, rotatable in a browser, offline.

Each scene is a self-contained page in ``DIR/interactive/`` (``reports.vtkjs``: the vtk.js viewer with the
scene embedded, nothing fetched from the network, nothing rendered in Python, so a machine without OpenGL
writes the same pages). The geometry is built here with numpy from the VTU arrays, which the scene holds as
they are:

- FEM, one page per platen condition: the half of the cube behind its mid-plane y = L/2 (the outer face
  y = 0 and the centre slice, the paper's outer and inner slices, and the four other faces) coloured by
  -sigma_zz and, beside it, by the failure index, on colour scales common to the three conditions.
- DEM: every sphere of ``particles.vtu`` at its centre and radius, coloured by its bonded cluster
  (``cluster_id``: 0 the largest), in the colours of ``clusters-3d.png`` and by its rule.

Where a scene cannot be made (trame-vtk missing, a VTU without the fields), the report's line says why.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import meshio
import numpy as np

from dem.spheres import pictures_clusters
from dem.spheres.clusters import MIN_SPHERES
from fem.slice_layout import CONTINUOUS_CMAP, colour_limits
from reports.html import escape, href, note
from reports.vtkjs import SceneUnavailable, actor, polydata, scene_state, write_page

SCENE_FOLDER = "interactive"
FEM_FIELDS = {"sigma_zz_Pa": ("-sigma_zz, compression positive", -1e6, "MPa"),
              "failure_index": ("Mohr-Coulomb / Rankine failure index", 1.0, "(1)")}
"""Point arrays of ``field.vtu`` drawn side by side (left to right on the screen): label, display scale (the
display unit in SI units; negative: the sign turned, as the static slice pictures draw -sigma_zz), display unit.
The scene stores the VTU's values as they are; a turned sign reverses the colour map instead."""
FEM_GAP = 0.5
"""Gap between the two half cubes, in cube sides (1)."""
COLOUR_NODES = 32
"""Samples of the matplotlib colour map in a scene's colour transfer function and in the page's legend."""

SPHERE_RESOLUTION = (10, 6)
"""vtkSphereSource theta and phi resolution of each sphere (1)."""



def boundary_quads(hexes: np.ndarray) -> np.ndarray:
    """The faces of a set of hexahedra (VTK node order) that belong to one of them only: its boundary.

    Parameters
    ----------
    hexes : ndarray of int, shape (n, 8)
        Node indices of each hexahedron.

    Returns
    -------
    ndarray of int, shape (m, 4)
        Node indices of each boundary quadrilateral, ordered as in its hexahedron (outward for a
        right-handed one).
    """
    faces = np.array([(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)])
    quads = hexes[:, faces].reshape(-1, 4)
    _, first, counts = np.unique(np.sort(quads, axis=1), axis=0, return_index=True, return_counts=True)
    return quads[np.sort(first[counts == 1])]


def half_cube(mesh: meshio.Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The boundary of the hexahedra behind the mid-plane y = (y_min + y_max) / 2 of ``mesh``.

    Parameters
    ----------
    mesh : meshio.Mesh
        A hexahedral mesh (``field.vtu``).

    Returns
    -------
    points : ndarray, shape (p, 3)
        The nodes the surface uses (m).
    quads : ndarray of int, shape (m, 4)
        Its quadrilaterals, indexing ``points``.
    nodes : ndarray of int, shape (p,)
        Index in ``mesh.points`` of each of ``points`` (the field values are ``point_data[...][nodes]``).
    """
    hexes = np.concatenate([c.data for c in mesh.cells if c.type == "hexahedron"])
    y = mesh.points[:, 1]
    centres = mesh.points[hexes, 1].mean(axis=1)
    quads = boundary_quads(hexes[centres <= 0.5 * (y.min() + y.max())])
    nodes, local = np.unique(quads, return_inverse=True)
    return mesh.points[nodes], local.reshape(quads.shape), nodes


def colour_nodes(cmap: str, low: float, high: float, reverse: bool = False) -> list[tuple[float, float, float, float]]:
    """``COLOUR_NODES`` samples of the matplotlib map ``cmap`` over [low, high]: (value, r, g, b), rgb in [0, 1].

    Parameters
    ----------
    cmap : str
        A matplotlib colour map's name.
    low, high : float
        The range the map spans (the data's unit), low < high.
    reverse : bool
        Run the map from ``high`` down to ``low`` (for a field shown with its sign turned).

    Returns
    -------
    list of tuple
        The nodes, by increasing value.
    """
    t = np.linspace(0.0, 1.0, COLOUR_NODES)
    colours = mpl.colormaps[cmap](1.0 - t if reverse else t)
    return [(float(v), *map(float, c[:3])) for v, c in zip(np.linspace(low, high, COLOUR_NODES), colours)]


def legend(label: str, unit: str, scale: float, nodes: list[tuple]) -> str:
    """A colour bar in HTML: the map as a CSS gradient from the lowest displayed value to the highest.

    Parameters
    ----------
    label, unit : str
        What is drawn and its display unit.
    scale : float
        The display unit in SI units (negative: the displayed value is the field's with its sign turned).
    nodes : list of tuple
        ``colour_nodes`` of the scene.

    Returns
    -------
    str
        The HTML.
    """
    shown = nodes if scale > 0 else nodes[::-1]
    stops = ",".join(f"rgb({255 * r:.0f},{255 * g:.0f},{255 * b:.0f})" for _, r, g, b in shown)
    return (f"<div class='legend'><span>{escape(label)}, {escape(unit)}:</span><span>{shown[0][0] / scale:.4g}"
            f"</span><span class='bar' style='background:linear-gradient(to right,{stops})'></span>"
            f"<span>{shown[-1][0] / scale:.4g}</span></div>")


def fem_pages(folder: Path, conditions: tuple[str, ...]) -> dict[str, Path]:
    """One scene page per platen condition whose ``fem/<bc>/field.vtu`` exists: ``interactive/fem-<bc>.html``.

    Parameters
    ----------
    folder : Path
        The results folder.
    conditions : tuple of str
        The conditions, in the report's order.

    Returns
    -------
    dict of str to Path
        The pages written, by condition.
    """
    meshes = {bc: meshio.read(folder / "fem" / bc / "field.vtu") for bc in conditions
              if (folder / "fem" / bc / "field.vtu").exists()}
    if not meshes:
        return {}
    missing_fields = [f"{bc}: {key}" for bc, m in meshes.items() for key in FEM_FIELDS if key not in m.point_data]
    if missing_fields:
        raise SceneUnavailable(f"field.vtu lacks the point arrays {', '.join(missing_fields)}")
    nodes = {key: colour_nodes(CONTINUOUS_CMAP, *colour_limits(np.concatenate(
        [m.point_data[key].ravel() for m in meshes.values()])), reverse=scale < 0)
        for key, (_, scale, _) in FEM_FIELDS.items()}
    pages = {}
    for bc, mesh in meshes.items():
        points, quads, used = half_cube(mesh)
        side = float(np.ptp(points[:, 0]))
        actors = [actor(polydata(points, quads, {key: mesh.point_data[key][used].ravel()}), nodes[key],
                        (-i * (1 + FEM_GAP) * side, 0.0, 0.0)) for i, key in enumerate(FEM_FIELDS)]
        # seen from +y (the cut face) with z up, +x runs to the left of the screen: the next field at lower x
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre = np.array([(lo[0] + hi[0] - (1 + FEM_GAP) * side) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2])
        state = scene_state(actors, centre, centre + side * np.array([-0.8, 3.0, 1.3]))
        about = ("<p>The elastic cube under <b>" + escape(bc) + "</b> platens, cut at its mid-plane y = L/2: the "
                 "outer face y = 0 and the centre slice (the paper's outer and inner slices) with the four other "
                 "faces; facing you the centre slice, behind it the outer face. Left: "
                 + escape(FEM_FIELDS["sigma_zz_Pa"][0]) + ", right: "
                 + escape(FEM_FIELDS["failure_index"][0]) + "; each on one colour scale for the three platen "
                 "conditions. From <code>fem/" + escape(bc) + "/field.vtu</code>.</p><p>"
                 + "".join(legend(label, unit, scale, nodes[key]) for key, (label, scale, unit) in FEM_FIELDS.items())
                 + "</p>")
        pages[bc] = write_page(folder / SCENE_FOLDER / f"fem-{bc}.html", f"FEM, {bc} platens: 3-D fields", about,
                               state)
    return pages


def cluster_colours(cluster_id: np.ndarray) -> tuple[np.ndarray, list[dict]]:
    """RGB (uint8) of each sphere by its cluster and the legend, as ``clusters-3d.png`` draws them
    (:func:`dem.spheres.pictures_clusters.cluster_colours`: the largest clusters of at least
    ``clusters.MIN_SPHERES`` spheres in tab10 without its grey, the others grey).

    Parameters
    ----------
    cluster_id : ndarray of int
        Cluster per sphere (0 the largest).

    Returns
    -------
    rgb : ndarray of uint8, shape (n, 3)
    legend : list of dict
        cluster_id (None for the grey ones), n_spheres and rgb (in [0, 1]) of each colour drawn.

    Raises
    ------
    SceneUnavailable
        For a negative cluster id.
    """
    cluster_id = np.asarray(cluster_id, dtype=np.int64)
    if len(cluster_id) and cluster_id.min() < 0:
        raise SceneUnavailable(f"cluster_id must be 0 or more (0 the largest cluster), got {cluster_id.min()}")
    rgb, legend = pictures_clusters.cluster_colours(cluster_id)
    return np.round(255 * rgb).astype(np.uint8), legend


def sphere_template() -> tuple[np.ndarray, np.ndarray]:
    """A unit sphere as triangles (vtkSphereSource, ``SPHERE_RESOLUTION``): its points and triangle corners.

    Returns
    -------
    points : ndarray, shape (p, 3)
        On the unit sphere (1).
    triangles : ndarray of int, shape (t, 3)
    """
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersSources import vtkSphereSource

    source = vtkSphereSource()
    source.SetRadius(1.0)
    source.SetThetaResolution(SPHERE_RESOLUTION[0])
    source.SetPhiResolution(SPHERE_RESOLUTION[1])
    source.Update()
    out = source.GetOutput()
    points = vtk_to_numpy(out.GetPoints().GetData()).astype(float)
    triangles = vtk_to_numpy(out.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    return points, triangles


def dem_page(folder: Path) -> Path | None:
    """The 3-D DEM cube after the test, ``interactive/dem3d.html``, from ``dem3d/particles.vtu``; None without it.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    Path or None
        The page.
    """
    source = folder / "dem3d" / "particles.vtu"
    if not source.exists():
        return None
    particles = meshio.read(source)
    for key in ("radius_m", "cluster_id"):
        if key not in particles.point_data:
            raise SceneUnavailable(f"{source} lacks the point array {key}")
    centres = particles.points
    radius = particles.point_data["radius_m"].ravel()
    cluster = particles.point_data["cluster_id"].ravel().astype(np.int64)
    unit, triangles = sphere_template()
    k = len(unit)
    points = (centres[:, None, :] + radius[:, None, None] * unit[None]).reshape(-1, 3)
    polys = (triangles[None] + k * np.arange(len(centres))[:, None, None]).reshape(-1, 3)
    colours, legend = cluster_colours(cluster)
    rgb = np.repeat(colours, k, axis=0)
    data = polydata(points, polys, {"cluster_colour": rgb}, normals=np.tile(unit, (len(centres), 1)))
    lo, hi = centres.min(axis=0), centres.max(axis=0)
    centre, side = (lo + hi) / 2, float(np.max(hi - lo))
    state = scene_state([actor(data)], centre, centre + side * np.array([1.6, -2.6, 1.3]))
    swatches = "".join(
        "<span class='legend'><span class='bar' style='width:1.2em;background:rgb"
        f"{tuple(round(255 * c) for c in entry['rgb'])}'></span>"
        f"{escape(pictures_clusters.legend_text(entry))}</span>" for entry in legend)
    about = (f"<p>The {len(centres)} spheres of the 3-D DEM cube after the test, at their centres and radii, "
             "coloured by bonded cluster (connected components of the intact bonds; 0 the largest) as in "
             f"<code>clusters-3d.png</code>: the {pictures_clusters.N_COLOURED} largest clusters of at least "
             f"{MIN_SPHERES} spheres in colour, the others grey. From "
             f"<code>dem3d/particles.vtu</code>.</p><p>{swatches}</p>")
    return write_page(folder / SCENE_FOLDER / "dem3d.html", "3-D DEM cube after the test: bonded clusters", about,
                      state)


def scene_links(folder: Path, pages: dict[str, Path], what: str) -> str:
    """The report's line that opens the scenes: one link per page.

    Parameters
    ----------
    folder : Path
        The results folder (the links are relative to it).
    pages : dict of str to Path
        Link text to page.
    what : str
        What the scenes show (plain text).

    Returns
    -------
    str
        The HTML paragraph.
    """
    links = " · ".join(f'<a href="{href(p.relative_to(folder).as_posix())}">{escape(name)}</a>'
                       for name, p in pages.items())
    return (f"<p class='interactive'>Open the 3-D scene of {escape(what)} (rotatable in the browser, offline): "
            f"{links}</p>")


def fem_scenes(folder: Path, conditions: tuple[str, ...]) -> str:
    """The FEM section's line to the interactive scenes, or a note, in place, of why they could not be made.

    Parameters
    ----------
    folder : Path
        The results folder.
    conditions : tuple of str
        The platen conditions, in the report's order.

    Returns
    -------
    str
        HTML ('' where no condition has a field.vtu).
    """
    try:
        pages = fem_pages(folder, conditions)
    except (SceneUnavailable, OSError, ValueError, KeyError) as error:
        return note(f"The interactive 3-D scenes of the FEM fields could not be made: {error}")
    return scene_links(folder, pages, "-sigma_zz and the failure index, one page per condition") if pages else ""


def dem3d_scene(folder: Path) -> str:
    """The 3-D DEM section's line to the interactive scene, or a note, in place, of why it could not be made.

    Parameters
    ----------
    folder : Path
        The results folder.

    Returns
    -------
    str
        HTML ('' where there is no particles.vtu).
    """
    try:
        page = dem_page(folder)
    except (SceneUnavailable, OSError, ValueError, KeyError) as error:
        return note(f"The interactive 3-D scene of the DEM cube could not be made: {error}")
    return scene_links(folder, {"the cube after the test, by bonded cluster": page}, "the spheres") if page else ""
