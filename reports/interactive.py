"""Interactive 3-D scenes of the report: the FEM fields and the 3-D DEM cube, rotatable in a browser, offline.

Each scene is one self-contained HTML page beside the report (``DIR/interactive/``): the vtk.js viewer
(Kitware's ``OfflineLocalView``, BSD-3-Clause, shipped as ``static_viewer.html`` in the Python package
``trame-vtk``) with the scene embedded in it as a base64 zip, so the page opens from the disk with nothing
fetched from the network. The scene is the state of a VTK renderer (actors, mappers, colour maps, data
arrays) as trame-vtk's serializer writes it for vtk.js (the one its own HTML export uses); its geometry is built
here from the VTU arrays with numpy. Nothing is rendered in Python and no render window is made, so a
machine without OpenGL writes the same scenes; the reader's browser draws them with WebGL, and where it has
none, the page says so in place of the scene.

Scenes:

- FEM, one page per platen condition: the half of the cube behind its mid-plane y = L/2 (the outer face
  y = 0 and the centre slice, the paper's outer and inner slices, and the four other faces) coloured by
  sigma_zz and, beside it, by the failure index, on colour scales common to the three conditions.
- DEM: every sphere of ``particles.vtu`` at its centre and radius, coloured by its bonded cluster
  (``cluster_id``: 0 the largest; the ten largest in distinct colours, the rest grey).
"""

from __future__ import annotations

import base64
import importlib.util
import io
import json
import re
import zipfile
from pathlib import Path

import matplotlib as mpl
import meshio
import numpy as np

from atomicfiles import write_text
from fem.slice_layout import CONTINUOUS_CMAP, colour_limits
from reports.html import escape, href, note

SCENE_FOLDER = "interactive"
VIEWER_PACKAGE = "trame_vtk"
VIEWER_FILE = ("tools", "static_viewer.html")
FAVICON_URL = "https://kitware.github.io/vtk-js/icon/favicon-${t}x${t}.png"
"""The one network address the viewer loads (its favicons): replaced by an empty data URL on copying."""

FEM_FIELDS = {"sigma_zz_Pa": ("-sigma_zz, compression positive", -1e6, "MPa"),
              "failure_index": ("Mohr-Coulomb / Rankine failure index", 1.0, "(1)")}
"""Point arrays of ``field.vtu`` drawn side by side (left to right on the screen): label, display scale (the
display unit in SI units; negative: the sign turned, as the static slice pictures draw -sigma_zz), display unit.
The scene stores the VTU's values as they are; a turned sign reverses the colour map instead."""
FEM_GAP = 0.5
"""Gap between the two half cubes, in cube sides (1)."""
COLOUR_NODES = 32
"""Samples of the matplotlib colour map in a scene's colour transfer function and in the page's legend."""

CLUSTER_PALETTE = "tab10"
DISTINCT_CLUSTERS = 10
"""Clusters 0 .. 9 (the largest) in the palette's colours, the others in OTHER_CLUSTER_RGB."""
OTHER_CLUSTER_RGB = (215, 215, 215)
AMBIENT = 0.3
"""Share of ambient light on every surface (1), so that faces seen edge-on keep their colour."""
SPHERE_RESOLUTION = (10, 6)
"""vtkSphereSource theta and phi resolution of each sphere (1)."""


class SceneUnavailable(RuntimeError):
    """A scene cannot be made here; the message says why, in one line."""


def viewer_html() -> str:
    """The vtk.js viewer page of ``trame-vtk``, with its favicon links emptied so that it fetches nothing.

    Returns
    -------
    str
        The HTML text.

    Raises
    ------
    SceneUnavailable
        ``trame-vtk`` is not installed, or its viewer still names a network address after the copy.
    """
    spec = importlib.util.find_spec(VIEWER_PACKAGE)  # locates the package without importing it
    if spec is None or not spec.submodule_search_locations:
        raise SceneUnavailable("the vtk.js viewer is not installed (Python package trame-vtk: pip install trame-vtk)")
    path = Path(spec.submodule_search_locations[0]).joinpath(*VIEWER_FILE)
    if not path.is_file():
        raise SceneUnavailable(f"the vtk.js viewer {path} is missing from the installed trame-vtk")
    text = path.read_text(encoding="utf-8").replace(FAVICON_URL, "data:,")
    if "kitware.github.io/vtk-js/icon" in text:
        raise SceneUnavailable(f"the vtk.js viewer {path} loads icons from the network in a way not removed here")
    return text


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
    colours = mpl.colormaps[cmap](np.linspace(1.0, 0.0, COLOUR_NODES) if reverse else np.linspace(0.0, 1.0, COLOUR_NODES))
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


def polydata(points: np.ndarray, polys: np.ndarray, arrays: dict[str, np.ndarray], normals: np.ndarray | None = None):
    """A vtkPolyData of ``points`` and polygons ``polys`` (all with the same number of corners) and point arrays.

    Parameters
    ----------
    points : ndarray, shape (p, 3)
        Coordinates (m), stored as float32.
    polys : ndarray of int, shape (m, k)
        Corner indices.
    arrays : dict of str to ndarray
        Point arrays (float arrays as float32, uint8 RGB as they are); the first is the scalars.
    normals : ndarray, shape (p, 3), optional
        Point normals (smooth shading).

    Returns
    -------
    vtkPolyData
    """
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData

    data = vtkPolyData()
    vtk_points = vtkPoints()
    vtk_points.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=np.float32), deep=True))
    data.SetPoints(vtk_points)
    cells = vtkCellArray()
    offsets = np.arange(0, polys.size + 1, polys.shape[1], dtype=np.int64)
    cells.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True),
                  numpy_to_vtkIdTypeArray(np.ascontiguousarray(polys, dtype=np.int64).ravel(), deep=True))
    data.SetPolys(cells)
    for i, (name, values) in enumerate(arrays.items()):
        values = np.ascontiguousarray(values if values.dtype == np.uint8 else values.astype(np.float32))
        array = numpy_to_vtk(values, deep=True)
        array.SetName(name)
        if i == 0:
            data.GetPointData().SetScalars(array)
        else:
            data.GetPointData().AddArray(array)
    if normals is not None:
        array = numpy_to_vtk(np.ascontiguousarray(normals, dtype=np.float32), deep=True)
        array.SetName("Normals")
        data.GetPointData().SetNormals(array)
    return data


def actor(data, nodes: list[tuple] | None = None, position=(0.0, 0.0, 0.0)):
    """An actor of ``data`` coloured by its scalars: through the colour nodes, or as RGB where ``nodes`` is None.

    Parameters
    ----------
    data : vtkPolyData
    nodes : list of tuple or None
        ``colour_nodes``; None: the scalars are uint8 RGB drawn as they are.
    position : tuple of float
        Where the actor is moved (m).

    Returns
    -------
    vtkActor
    """
    from vtkmodules.vtkRenderingCore import vtkActor, vtkColorTransferFunction, vtkPolyDataMapper

    mapper = vtkPolyDataMapper()
    mapper.SetInputData(data)
    mapper.SetScalarModeToUsePointData()
    if nodes is None:
        mapper.SetColorModeToDirectScalars()
    else:
        ctf = vtkColorTransferFunction()
        for node in nodes:
            ctf.AddRGBPoint(*node)
        mapper.SetLookupTable(ctf)
        mapper.SetScalarRange(nodes[0][0], nodes[-1][0])
        mapper.SetColorModeToMapScalars()
    prop = vtkActor()
    prop.SetMapper(mapper)
    prop.GetProperty().SetAmbient(AMBIENT)
    prop.GetProperty().SetDiffuse(1.0 - AMBIENT)
    prop.SetPosition(*position)
    return prop


def scene_state(actors: list, focal_point, position, view_up=(0.0, 0.0, 1.0)) -> dict:
    """The vtk.js state of a render window holding one renderer with ``actors`` and its camera, with the data
    arrays: ``{"scene": ..., "hashes": {hash: {..., "content": base64}}}`` (the OfflineLocalView format).

    Parameters
    ----------
    actors : list of vtkActor
    focal_point, position, view_up : tuple of float
        The camera (m).

    Returns
    -------
    dict
        The state, as JSON-ready data.
    """
    from vtkmodules.vtkRenderingCore import vtkRenderer

    try:
        from trame_vtk.modules.vtk import serializers
    except ImportError as error:
        raise SceneUnavailable(f"the vtk.js serializer of trame-vtk cannot be imported ({error}): "
                               "pip install trame-vtk") from error
    renderer = vtkRenderer()
    renderer.SetBackground(1.0, 1.0, 1.0)
    for a in actors:
        renderer.AddActor(a)
    camera = renderer.GetActiveCamera()
    camera.SetFocalPoint(*focal_point)
    camera.SetPosition(*position)
    camera.SetViewUp(*view_up)
    renderer.ResetCameraClippingRange()
    serializers.initialize_serializers()
    context = serializers.SynchronizationContext()
    renderer_id = serializers.reference_id(renderer)
    state = serializers.serialize(None, renderer, renderer_id, context, 1)
    if state is None:
        raise SceneUnavailable("the vtk.js serializer wrote an empty scene")
    state["parent"] = "window"
    window = {"parent": "0x0", "id": "window", "type": "vtkRenderWindow", "properties": {"numberOfLayers": 1},
              "dependencies": [state], "calls": [["addRenderer", [f"instance:${{{renderer_id}}}"]]]}
    hashes = {e["hash"]: dict(**e, content=context.get_cached_data_array(e["hash"], False))
              for e in serializers.extract_array_hash(window)}
    return {"scene": window, "hashes": hashes}


def scene_bytes(state: dict) -> bytes:
    """The state as the viewer reads it: a zip holding ``index.json``.

    Parameters
    ----------
    state : dict
        ``scene_state``.

    Returns
    -------
    bytes
        The zip file.
    """
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("index.json", json.dumps(state))
    return buffer.getvalue()


def read_scene(page: Path) -> dict:
    """The state embedded in a scene page (the inverse of ``write_page``), for checks.

    Parameters
    ----------
    page : Path
        A page ``write_page`` wrote.

    Returns
    -------
    dict
        The state, with each array's content decoded to a flat numpy array of its ``dataType``.
    """
    text = Path(page).read_text(encoding="utf-8")
    start = text.rindex(SCENE_MARK) + len(SCENE_MARK)
    payload = base64.b64decode(text[start:text.index('"', start)])
    with zipfile.ZipFile(io.BytesIO(payload)) as zf:
        state = json.loads(zf.read("index.json"))
    for entry in state["hashes"].values():
        dtype = JS_ARRAY_TYPES[entry["type"]]
        entry["content"] = np.frombuffer(base64.b64decode(entry["content"]), dtype=dtype)
    return state


JS_ARRAY_TYPES = {"Int8Array": np.int8, "Uint8Array": np.uint8, "Int16Array": np.int16, "Uint16Array": np.uint16,
                  "Int32Array": np.int32, "Uint32Array": np.uint32, "Float32Array": np.float32,
                  "Float64Array": np.float64}
"""numpy type of each JavaScript typed array a scene's arrays are stored as."""
SCENE_MARK = 'const base64Str = "'
PAGE_STYLE = """
#about{position:absolute;top:0;left:0;right:0;height:10em;overflow:auto;padding:.4em 1em;box-sizing:border-box;
font:14px system-ui,sans-serif;color:#222;border-bottom:1px solid #ccc}
#view{position:absolute;top:10em;left:0;right:0;bottom:0}
#about h1{font-size:1.1em;margin:.1em 0} #about p{margin:.2em 0}
.legend{display:inline-flex;gap:.5em;align-items:center;margin-right:2em}
.legend .bar{display:inline-block;width:14em;height:.9em;border:1px solid #888}
#nowebgl{display:none;position:absolute;top:45%;left:10%;right:10%;z-index:3;background:#fff6e0;
border-left:4px solid #e0a800;padding:.6em 1em;font:15px system-ui,sans-serif}
"""
LOADER = """
<script>
function loadDataSet() {
  const probe = document.createElement('canvas');
  if (!(probe.getContext('webgl2') || probe.getContext('webgl'))) {
    document.getElementById('nowebgl').style.display = 'block';
    document.body.dataset.scene = 'no-webgl';
    return;
  }
  const container = document.getElementById('view');
  %s%s";
  OfflineLocalView.load(container, { base64Str });
  document.body.dataset.scene = 'loaded';
}
</script>
"""


def write_page(path: Path, title: str, about: str, state: dict) -> Path:
    """Write a scene page: the viewer, a caption bar (``about``: title, legend, how to move) and the scene.

    Parameters
    ----------
    path : Path
        The page to write.
    title : str
        Plain text (escaped here).
    about : str
        HTML of the caption bar under the title.
    state : dict
        ``scene_state``.

    Returns
    -------
    Path
        ``path``.
    """
    payload = base64.b64encode(scene_bytes(state)).decode("ascii")
    html = viewer_html()
    if "</body>" not in html or "<title>" not in html:
        raise SceneUnavailable("the vtk.js viewer page has no <title> or </body> to add the scene to")
    head, tail = html.rsplit("</body>", 1)
    caption = (f"<div id='about'><h1>{escape(title)}</h1>{about}<p>Drag to rotate, wheel to zoom, shift-drag to "
               "pan, ctrl-drag to spin. Drawn in this browser by vtk.js (WebGL), from files in this folder; "
               "nothing is fetched from the network.</p></div><div id='nowebgl'>This browser offers no WebGL, "
               "so the 3-D scene cannot be drawn here. The static pictures of the report show the same fields; "
               "the VTU files open in ParaView.</div><div id='view'></div>"
               "<div class='content' style='display:none !important'></div>")  # where the viewer's own file-drop page goes, unseen
    head = re.sub(r"<title>.*?</title>", lambda _: f"<title>{escape(title)}</title>", head, count=1, flags=re.DOTALL)
    page = (head.replace("</head>", f"<style>{PAGE_STYLE}</style></head>", 1) + caption
            + LOADER % (SCENE_MARK, payload) + "</body>" + tail)
    return write_text(Path(path), page)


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


def cluster_colours(cluster_id: np.ndarray) -> np.ndarray:
    """RGB (uint8) of each sphere by its cluster: the ten largest (ids 0 .. 9) in the palette, the others grey.

    Parameters
    ----------
    cluster_id : ndarray of int
        Cluster per sphere (0 the largest).

    Returns
    -------
    ndarray of uint8, shape (n, 3)
    """
    palette = np.round(255 * np.asarray(mpl.colormaps[CLUSTER_PALETTE].colors)[:DISTINCT_CLUSTERS, :3]).astype(np.uint8)
    rgb = np.tile(np.asarray(OTHER_CLUSTER_RGB, dtype=np.uint8), (len(cluster_id), 1))
    distinct = (cluster_id >= 0) & (cluster_id < DISTINCT_CLUSTERS)
    rgb[distinct] = palette[cluster_id[distinct]]
    return rgb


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
    rgb = np.repeat(cluster_colours(cluster), k, axis=0)
    data = polydata(points, polys, {"cluster_colour": rgb}, normals=np.tile(unit, (len(centres), 1)))
    lo, hi = centres.min(axis=0), centres.max(axis=0)
    centre, side = (lo + hi) / 2, float(np.max(hi - lo))
    state = scene_state([actor(data)], centre, centre + side * np.array([1.6, -2.6, 1.3]))
    ids, counts = np.unique(cluster[(cluster >= 0) & (cluster < DISTINCT_CLUSTERS)], return_counts=True)
    others = cluster[(cluster < 0) | (cluster >= DISTINCT_CLUSTERS)]
    swatches = "".join(
        f"<span class='legend'><span class='bar' style='width:1.2em;background:rgb{tuple(int(c) for c in colour)}'>"
        f"</span>cluster {i} ({n} spheres)</span>" for i, n, colour in zip(ids, counts, cluster_colours(ids)))
    about = (f"<p>The {len(centres)} spheres of the 3-D DEM cube after the test, at their centres and radii, "
             "coloured by bonded cluster (connected components of the intact bonds; 0 the largest): the ten largest "
             f"in colour, the {len(others)} spheres of the {len(np.unique(others))} other clusters light grey. From "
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
    return scene_links(folder, pages, "sigma_zz and the failure index") if pages else ""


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
