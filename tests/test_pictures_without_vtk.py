"""Where VTK cannot render off screen (a machine with Python alone): the probe says so without crashing, and the
main job's pictures are drawn by matplotlib, every one of them, with the renderer recorded and reported."""

import json

import pytest
from PIL import Image

import plotting.offscreen as offscreen
from compare.cli import main
from compare.cli.fem import announce_pictures
from reports.main import build_report

CRASH = "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"


@pytest.fixture
def vtk_cannot_render(monkeypatch):
    """The probe's child crashes as it does without EGL and OSMesa; the answer is asked anew."""
    monkeypatch.delenv(offscreen.ENV_SWITCH, raising=False)
    monkeypatch.setattr(offscreen, "PROBE_SCRIPT", CRASH)
    offscreen.vtk_offscreen.cache_clear()
    announce_pictures.cache_clear()
    yield
    offscreen.vtk_offscreen.cache_clear()
    announce_pictures.cache_clear()


def test_a_crash_of_the_probe_is_a_no_with_its_reason():
    crashed = offscreen.probe(CRASH)
    assert not crashed.available and "crashed (SIGSEGV)" in crashed.reason
    failed = offscreen.probe("import sys; print('vtkEGLRenderWindow.c:669 WARN| Failed to load EGL! Install it.', "
                             "file=sys.stderr); sys.exit(3)")
    assert not failed.available and failed.reason.endswith("failed (exit status 3): Failed to load EGL!")
    assert offscreen.probe("pass").available


def test_the_switch_turns_vtk_off_and_refuses_other_values(monkeypatch):
    monkeypatch.setenv(offscreen.ENV_SWITCH, "off")
    offscreen.vtk_offscreen.cache_clear()
    try:
        assert offscreen.vtk_offscreen() == offscreen.OffscreenSupport(False, "CUBESTUDY_VTK=off")
        monkeypatch.setenv(offscreen.ENV_SWITCH, "maybe")
        offscreen.vtk_offscreen.cache_clear()
        with pytest.raises(ValueError, match="CUBESTUDY_VTK = 'maybe' is not allowed: one of auto, off"):
            offscreen.vtk_offscreen()
    finally:
        offscreen.vtk_offscreen.cache_clear()


def test_main_job_pictures_are_all_drawn_without_vtk(vtk_cannot_render, tmp_path, capsys):
    """The picture steps of cubestudy reproduce (the elastic study, the limit loads and a damage run, small) and the
    report, with the probe crashing: every slice picture exists, drawn by matplotlib, and the run says so once."""
    out = tmp_path / "results"
    assert main(["fem", "--cells", "4", "--slices", "3", "--out", str(out / "fem")]) == 0
    assert main(["fem", "--material", "plastic", "--cells", "4", "--slices", "3", "--out", str(out / "fem-plastic")]) == 0
    assert main(["fem", "--material", "damage", "--bc", "fixed", "--cells", "4", "--slices", "3", "--out",
                 str(out / "fem-damage" / "paper")]) == 0
    said = capsys.readouterr().out
    assert said.count("[pictures] VTK cannot render off screen here (the off-screen render test crashed (SIGSEGV)") == 1
    assert "left out: none; for VTK rendering: apt-get install -y libegl1 libgl1" in said
    expected = [f"fem/{bc}/slices-{field}.png" for bc in ("fixed", "top-frictionless", "both-frictionless")
                for field in ("sigma_zz", "von_mises", "failure_index")]
    expected += [f"fem-plastic/{bc}/slices-plastic_strain.png" for bc in ("fixed", "top-frictionless",
                                                                         "both-frictionless")]
    expected += ["fem-damage/paper/fixed/slices-damage-peak.png", "fem-damage/paper/fixed/slices-damage-end.png"]
    for rel in expected:
        with Image.open(out / rel) as image:
            assert image.info["Software"].startswith("matplotlib"), rel
            assert image.size[0] > 900 and image.size[1] == 460, rel
    summaries = [out / "fem" / "fixed" / "summary.json", out / "fem-plastic" / "fixed" / "summary.json",
                 out / "fem-damage" / "paper" / "fixed" / "summary.json"]
    for path in summaries:
        rendering = json.loads(path.read_text())["rendering"]
        assert rendering["vtk_offscreen"] is False and rendering["slices_drawn_by"] == "matplotlib", path
        assert rendering["pictures_left_out"] == [] and rendering["install_for_vtk"].startswith("apt-get install")
    pictures = json.loads((out / "fem" / "fixed" / "summary.json").read_text())["pictures"]
    assert {p["renderer"] for key, p in pictures.items()} == {"matplotlib"}
    page = build_report(out).read_text()
    assert page.count("(drawn by matplotlib)") >= len(expected) and "(drawn by VTK)" not in page
