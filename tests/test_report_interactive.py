"""The report's interactive 3-D scenes (reports/interactive.py, reports/vtkjs.py): the FEM fields of the three
platen conditions and the 3-D DEM cube as vtk.js pages beside the report, holding the VTU's own values, fetching
nothing from the network, written without OpenGL, drawn and turned by a real browser (headless Chromium with
software WebGL)."""

import importlib.util
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import matplotlib as mpl
import meshio
import numpy as np
import pytest
from browser import CHROMIUM_FLAGS
from PIL import Image
from system_libs import chromium_binaries

from compare.cli import main
from dem.spheres.pictures_clusters import DEBRIS_COLOUR
from reports import interactive, vtkjs
from reports.main import build_report
from reports.sections import FEM_CONDITIONS

CELLS = 6
SIDE_M = 0.05
WEBGL_FLAGS = ("--enable-unsafe-swiftshader", "--use-angle=swiftshader")
"""Software WebGL (SwiftShader) in headless Chromium, opted into, so that it logs no deprecation warning."""
CLUSTER_SIZES = {0: 12, 1: 10, 8: 10, 3: 4, 12: 1}
"""Spheres per cluster id of the hand-made particles.vtu: clusters 0, 1 and 8 of at least MIN_SPHERES (10) spheres,
in colour; cluster 3 below it and cluster 12 of one sphere, grey (as clusters-3d.png draws them)."""


def hand_made_spheres() -> dict:
    """Centre (m), radius (m) and cluster id of each sphere: ``CLUSTER_SIZES`` on a 12 mm grid in the 5 cm cube."""
    cluster_id = np.repeat(list(CLUSTER_SIZES), list(CLUSTER_SIZES.values()))
    n = len(cluster_id)
    grid = np.stack(np.unravel_index(np.arange(n), (4, 4, 3)), axis=1)
    return {"points": 0.006 + 0.012 * grid, "radius_m": 2.0e-3 + 0.5e-3 * (np.arange(n) % 3),
            "cluster_id": cluster_id}


SPHERES = hand_made_spheres()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A results folder with the FEM of the three conditions on 6^3 cells and a hand-made dem3d/particles.vtu
    (with a summary of its sphere count only)."""
    out = tmp_path_factory.mktemp("interactive")
    assert main(["fem", "--cells", str(CELLS), "--slices", "3", "--out", str(out / "fem")]) == 0
    write_particles(out / "dem3d" / "particles.vtu")
    n = len(SPHERES["cluster_id"])
    (out / "dem3d" / "summary.json").write_text(f'{{"n_spheres": {n}}}')  # the section is drawn where a summary is
    return out


def write_particles(path: Path) -> None:
    """``SPHERES`` as particles.vtu, as dem/spheres/vtu.py lays it out: one vertex per sphere, point data."""
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(SPHERES["points"])
    meshio.Mesh(np.array(SPHERES["points"]), [("vertex", np.arange(n).reshape(-1, 1))],
                point_data={"radius_m": np.array(SPHERES["radius_m"]),
                            "cluster_id": np.array(SPHERES["cluster_id"], dtype=np.int64)}).write(path)


def nodes_of(state: dict, kind: str) -> list[dict]:
    """Every instance of ``kind`` in a scene, depth first."""
    found, stack = [], [state["scene"]]
    while stack:
        node = stack.pop(0)
        found += [node] if node["type"] == kind else []
        stack = node.get("dependencies", []) + stack
    return found


def polydata_arrays(state: dict, poly: dict) -> tuple[np.ndarray, np.ndarray, dict]:
    """Points (p, 3), polygons (m, k) and point arrays by name of one vtkPolyData instance of a scene."""
    content = {h: e["content"] for h, e in state["hashes"].items()}
    props = poly["properties"]
    points = content[props["points"]["hash"]].reshape(-1, 3)
    legacy = content[props["polys"]["hash"]]
    corners = int(legacy[0])
    polys = legacy.reshape(-1, corners + 1)
    assert (polys[:, 0] == corners).all()
    fields = {f["name"]: content[f["hash"]].reshape(-1, f["numberOfComponents"]).squeeze() for f in props["fields"]}
    return points, polys[:, 1:], fields


def test_fem_scenes_hold_the_half_cube_with_the_vtus_own_values(folder):
    pages = interactive.fem_pages(folder, FEM_CONDITIONS)
    assert list(pages) == list(FEM_CONDITIONS)
    meshes = {bc: meshio.read(folder / "fem" / bc / "field.vtu") for bc in FEM_CONDITIONS}
    for bc, page in pages.items():
        assert page == folder / "interactive" / f"fem-{bc}.html"
        state = vtkjs.read_scene(page)
        polys = nodes_of(state, "vtkPolyData")
        assert len(polys) == len(interactive.FEM_FIELDS)
        mesh = meshes[bc]
        for poly, key in zip(polys, interactive.FEM_FIELDS):
            points, quads, fields = polydata_arrays(state, poly)
            # the boundary of 6 x 3 x 6 cells: two x faces and two z faces of 6 x 3 quads, two y faces of 6 x 6
            assert quads.shape == (4 * CELLS * CELLS // 2 + 2 * CELLS * CELLS, 4)
            assert points[:, 1].min() == 0.0 and points[:, 1].max() == pytest.approx(SIDE_M / 2, rel=1e-6)
            for y in (0.0, SIDE_M / 2):  # the outer face and the centre slice, every node of each
                assert np.isclose(points[:, 1], y, rtol=0, atol=1e-9).sum() == (CELLS + 1) ** 2
            assert list(fields) == [key]
            # each scene point is a node of the VTU, and carries that node's value (stored as float32)
            distance, index = nearest(mesh.points, points)
            assert distance.max() < 1e-8
            np.testing.assert_allclose(fields[key], mesh.point_data[key][index].astype(np.float32), rtol=0, atol=0)
        luts = nodes_of(state, "vtkColorTransferFunction") + nodes_of(state, "vtkLookupTable")
        assert len(luts) == len(interactive.FEM_FIELDS)
        viridis = mpl.colormaps["viridis"]
        for lut, top in zip(luts, (0.0, 1.0)):  # -sigma_zz as the slice pictures draw it: most compressive yellow
            first = lut["properties"]["nodes"][0]
            np.testing.assert_allclose(first[1:4], viridis(1.0 - top)[:3], atol=1e-6)
    for key, mapper_range in zip(interactive.FEM_FIELDS, zip(*[
            [m["properties"]["scalarRange"] for m in nodes_of(vtkjs.read_scene(p), "vtkMapper")]
            for p in pages.values()])):
        every = np.concatenate([m.point_data[key] for m in meshes.values()])
        for low, high in mapper_range:  # one colour scale for the three conditions: their common min and max
            assert (low, high) == pytest.approx((every.min(), every.max()))


def nearest(nodes: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) to, and index of, the nearest of ``nodes`` for each of ``points``."""
    d = np.linalg.norm(nodes[None, :, :] - points[:, None, :].astype(float), axis=2)
    return d.min(axis=1), d.argmin(axis=1)


def test_dem_scene_draws_each_sphere_at_its_centre_and_radius_in_its_clusters_colour(folder):
    page = interactive.dem_page(folder)
    assert page == folder / "interactive" / "dem3d.html"
    state = vtkjs.read_scene(page)
    (poly,) = nodes_of(state, "vtkPolyData")
    points, triangles, fields = polydata_arrays(state, poly)
    n = len(SPHERES["points"])
    per = len(points) // n
    assert len(points) == n * per and triangles.shape[1] == 3
    assert (triangles // per == np.repeat(np.arange(n), len(triangles) // n)[:, None]).all()  # no sphere shares
    spheres = points.reshape(n, per, 3).astype(float)
    centres = spheres.mean(axis=1)
    np.testing.assert_allclose(centres, SPHERES["points"], atol=1e-8)
    radii = np.linalg.norm(spheres - centres[:, None, :], axis=2)
    np.testing.assert_allclose(radii, np.repeat(np.array(SPHERES["radius_m"])[:, None], per, axis=1), rtol=1e-5)
    colours = fields["cluster_colour"].reshape(n, per, 3)
    assert (colours == colours[:, :1]).all()  # one colour per sphere
    tab10 = np.round(255 * np.array(mpl.colormaps["tab10"].colors)).astype(np.uint8)
    grey = np.round(255 * np.array(DEBRIS_COLOUR)).astype(np.uint8)
    expected = {0: tab10[0], 1: tab10[1], 8: tab10[9], 3: grey, 12: grey}  # cluster 8: tab10's grey skipped
    np.testing.assert_array_equal(colours[:, 0], np.array([expected[c] for c in SPHERES["cluster_id"]]))
    (mapper,) = nodes_of(state, "vtkMapper")
    assert mapper["properties"]["colorMode"] == 2  # direct RGB scalars


def test_dem_scene_legend_lists_the_coloured_clusters_and_the_grey_rest(folder):
    text = interactive.dem_page(folder).read_text()
    for line in ("cluster 0: 12 spheres", "cluster 1: 10 spheres", "cluster 8: 10 spheres",
                 "smaller clusters: 5 spheres"):  # clusters 3 (4 spheres) and 12 (1)
        assert line in text
    assert "cluster 3:" not in text and "cluster 12:" not in text


def test_a_negative_cluster_id_is_refused():
    with pytest.raises(vtkjs.SceneUnavailable, match="cluster_id must be 0 or more.*-1"):
        interactive.cluster_colours(np.array([0, -1, 0]))


def test_scene_pages_and_report_are_self_contained(folder):
    build_report(folder)
    report = (folder / "index.html").read_text()
    for bc in FEM_CONDITIONS:
        assert f'href="interactive/fem-{bc}.html"' in report
    assert 'href="interactive/dem3d.html"' in report
    for page in sorted((folder / "interactive").glob("*.html")):
        text = page.read_text()
        assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", text), page
        assert not re.search(r"""setAttribute\(\s*["'](src|href)["']\s*,\s*[`"']https?:""", text), page
        assert "kitware.github.io/vtk-js/icon" not in text  # the viewer's favicons, emptied
        assert "OfflineLocalView.load(container" in text
    assert not re.search(r"""(src|href)\s*=\s*["']\s*https?:""", report)


def test_without_the_viewer_the_report_says_why_in_place(folder, monkeypatch, tmp_path):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == vtkjs.VIEWER_PACKAGE else real(name, *a))
    text = interactive.fem_scenes(folder, FEM_CONDITIONS)
    assert "The interactive 3-D scenes of the FEM fields could not be made" in text
    assert "pip install trame-vtk" in text
    assert "could not be made" in interactive.dem3d_scene(folder)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert interactive.fem_scenes(empty, FEM_CONDITIONS) == "" and interactive.dem3d_scene(empty) == ""


def test_scenes_are_written_without_opengl_and_with_vtk_off(folder, tmp_path):
    """A child with VTK's OpenGL module made unimportable (as good as a machine without GL libraries) and
    CUBESTUDY_VTK=off writes the same scenes: nothing is rendered."""
    out = tmp_path / "copy"
    (out / "fem" / "fixed").mkdir(parents=True)
    (out / "fem" / "fixed" / "field.vtu").write_bytes((folder / "fem" / "fixed" / "field.vtu").read_bytes())
    write_particles(out / "dem3d" / "particles.vtu")
    script = ("import sys; sys.modules['vtkmodules.vtkRenderingOpenGL2'] = None\n"
              "from pathlib import Path\nimport reports.interactive as i\n"
              f"print(i.fem_scenes(Path({str(out)!r}), ('fixed',)))\nprint(i.dem3d_scene(Path({str(out)!r})))\n"
              "assert not [m for m in sys.modules if m.startswith('pyvista')]\n")
    child = subprocess.run([sys.executable, "-c", script], check=False, capture_output=True, text=True, timeout=300,
                           cwd=Path(__file__).parents[1], env={**os.environ, "CUBESTUDY_VTK": "off"})
    assert child.returncode == 0, child.stderr
    assert "fem-fixed.html" in child.stdout and "dem3d.html" in child.stdout
    here = vtkjs.read_scene(folder / "interactive" / "fem-fixed.html")
    there = vtkjs.read_scene(out / "interactive" / "fem-fixed.html")
    assert sorted(here["hashes"]) == sorted(there["hashes"])  # the same arrays, to the bit (hashes of content)


DRAG = """
const done = arguments[arguments.length - 1];
const canvas = document.querySelector('#view canvas'), box = canvas.getBoundingClientRect();
let x = box.left + box.width / 2, y = box.top + box.height / 2, k = 0;
const fire = (type, buttons) => canvas.dispatchEvent(new PointerEvent(type, {clientX: x, clientY: y, button: 0,
  buttons, pointerId: 1, pointerType: 'mouse', isPrimary: true, bubbles: true, cancelable: true}));
const step = () => { if (k++ < 20) { x -= 10; y += 5; fire('pointermove', 1); setTimeout(step, 30); }
                     else { fire('pointerup', 0); setTimeout(done, 300); } };
fire('pointerdown', 1);
setTimeout(step, 50);
"""
"""A mouse drag of 200 x 100 px from the canvas's centre in 20 steps, as DOM pointer events (WebDriver's own
pointer actions reach vtk.js's interactor only now and then in headless Chromium)."""


def open_scene(page: Path, screenshot: Path, flags=WEBGL_FLAGS) -> dict:
    """Load a scene page in headless Chromium, wait for the scene, and report what the page shows."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    browser, driver_path = chromium_binaries()
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in (*(f for f in CHROMIUM_FLAGS if f != "--disable-gpu"), *flags):  # the GPU process runs SwiftShader
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    try:
        driver.set_page_load_timeout(60)
        driver.get(page.resolve().as_uri())
        deadline = time.monotonic() + 60
        while driver.execute_script("return document.body.dataset.scene || ''") == "" and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(3)  # let vtk.js draw the first frame
        seen = driver.execute_script(
            "return {scene: document.body.dataset.scene || '', "
            "canvases: Array.from(document.querySelectorAll('#view canvas')).map(c => [c.width, c.height]), "
            "note: getComputedStyle(document.getElementById('nowebgl')).display, "
            "loader: Array.from(document.querySelectorAll('[class*=bigFileDrop]')).some(e => e.offsetParent), "
            "resources: [...performance.getEntriesByType('resource').map(e => e.name), "
            "...Array.from(document.querySelectorAll('img, script, link, iframe')).map(e => e.src || e.href)]"
            ".filter(u => u && !u.startsWith('data:'))};")
        driver.save_screenshot(str(screenshot))
        if seen["scene"] == "loaded":  # drag across the canvas: the scene's camera turns (rotatable)
            camera = ("return window.global.renderWindow.getRenderers().filter(r => r.getActors().length)"
                      ".map(r => r.getActiveCamera().getPosition())")
            seen["camera_before"] = driver.execute_script(camera)
            driver.execute_async_script(DRAG)
            seen["camera_after"] = driver.execute_script(camera)
        seen["console"] = [{"level": e["level"], "message": e["message"]} for e in driver.get_log("browser")]
        return seen
    finally:
        driver.quit()


@pytest.mark.browser
@pytest.mark.parametrize("name, coloured_share", [("fem-fixed", 0.03), ("dem3d", 0.004)])
def test_scene_opens_in_headless_chromium_and_draws(folder, tmp_path, name, coloured_share):
    interactive.fem_pages(folder, FEM_CONDITIONS)
    interactive.dem_page(folder)
    shot = tmp_path / f"{name}.png"
    seen = open_scene(folder / "interactive" / f"{name}.html", shot)
    assert seen["scene"] == "loaded" and seen["note"] == "none"
    assert len(seen["canvases"]) == 1 and min(seen["canvases"][0]) > 300
    assert [c for c in seen["console"] if c["level"] in ("SEVERE", "WARNING")] == []
    assert seen["resources"] == []  # nothing fetched: the viewer and the scene are inside the page
    (before,), (after,) = seen["camera_before"], seen["camera_after"]  # one renderer holds the scene
    assert np.linalg.norm(np.subtract(after, before)) > 0.1 * np.linalg.norm(before)  # the drag turned it
    rgb = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    view = rgb[int(0.3 * rgb.shape[0]):, :, :]  # below the caption bar: the canvas
    chroma = view.max(axis=2) - view.min(axis=2)
    assert (chroma > 60).mean() > coloured_share  # coloured surfaces drawn, not a blank white canvas
    print(f"screenshot: {shot}")


@pytest.mark.browser
def test_a_browser_without_webgl_gets_the_note_in_place_of_the_scene(folder, tmp_path):
    interactive.dem_page(folder)
    seen = open_scene(folder / "interactive" / "dem3d.html", tmp_path / "no-webgl.png", flags=("--disable-webgl",))
    assert seen["scene"] == "no-webgl" and seen["note"] == "block" and seen["canvases"] == []
    assert not seen["loader"]  # the viewer's own file-drop page stays out of sight
    assert [c for c in seen["console"] if c["level"] == "SEVERE"] == []


@pytest.mark.slow
def test_scene_of_a_real_quick_cube(tmp_path):
    """The quick 3-D cube (about 2000 spheres): its particles.vtu, as the DEM writes it, makes a scene."""
    assert main(["dem", "--dim", "3", "--size", "quick", "--out", str(tmp_path / "dem3d")]) == 0
    particles = meshio.read(tmp_path / "dem3d" / "particles.vtu")
    state = vtkjs.read_scene(interactive.dem_page(tmp_path))
    (poly,) = nodes_of(state, "vtkPolyData")
    points, _, fields = polydata_arrays(state, poly)
    n = len(particles.points)
    centres = points.reshape(n, -1, 3).astype(float).mean(axis=1)
    np.testing.assert_allclose(centres, particles.points, atol=1e-7)
    colours = fields["cluster_colour"].reshape(n, -1, 3)[:, 0]
    np.testing.assert_array_equal(colours, interactive.cluster_colours(particles.point_data["cluster_id"])[0])
