"""A 3-D scene as a self-contained HTML page that a browser draws with vtk.js, offline.

The page is the vtk.js viewer ``OfflineLocalView`` (Kitware, BSD-3-Clause) as the Python package
``trame-vtk`` ships it (``trame_vtk/tools/static_viewer.html``, about 1 MB), with the scene embedded as a
base64 zip of ``index.json``: the state of a VTK renderer (actors, mappers, colour maps, camera, data arrays)
as trame-vtk's serializer writes it for vtk.js, the format of trame's own HTML export. The viewer's one
network address (its favicons) is emptied on copying, so the page fetches nothing. No VTK object here is
rendered and no render window is made: the scene is written without OpenGL. Where the browser has no WebGL,
the page shows a note in place of the scene.
"""

from __future__ import annotations

import base64
import importlib.util
import io
import json
import re
import zipfile
from pathlib import Path

import numpy as np

from atomicfiles import write_text
from reports.html import escape

VIEWER_PACKAGE = "trame_vtk"
VIEWER_FILE = ("tools", "static_viewer.html")
FAVICON_URL = "https://kitware.github.io/vtk-js/icon/favicon-${t}x${t}.png"
"""The one network address the viewer loads (its favicons): replaced by an empty data URL on copying."""
AMBIENT = 0.3
"""Share of ambient light on every surface (1), so that faces seen edge-on keep their colour."""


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
#about{position:absolute;top:0;left:0;right:0;height:10.5em;overflow:auto;padding:.4em 1em;box-sizing:border-box;
font:14px system-ui,sans-serif;color:#222;border-bottom:1px solid #ccc}
#view{position:absolute;top:10.5em;left:0;right:0;bottom:0}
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
               "pan, ctrl-drag to spin. Drawn here by vtk.js (WebGL) from this page alone: nothing is fetched "
               "from the network.</p></div><div id='nowebgl'>This browser offers no WebGL, "
               "so the 3-D scene cannot be drawn here. The static pictures of the report show the same fields; "
               "the VTU files open in ParaView.</div><div id='view'></div>"
               "<div class='content' style='display:none !important'></div>")  # the viewer's file-drop page, unseen
    head = re.sub(r"<title>.*?</title>", lambda _: f"<title>{escape(title)}</title>", head, count=1, flags=re.DOTALL)
    page = (head.replace("</head>", f"<style>{PAGE_STYLE}</style></head>", 1) + caption
            + LOADER % (SCENE_MARK, payload) + "</body>" + tail)
    return write_text(Path(path), page)
