"""Output contract of `cubestudy fem`: files per condition, VTU read back, summary keys, pictures."""

import json

import meshio
import numpy as np
import pytest
from pictures import chromatic, panel_boxes, read_rgb

from compare.cli import main
from fem.params import FemConfig
from fem.study import run_condition

FIELDS = [
    "displacement_m", "stress_Pa", "sigma_xx_Pa", "sigma_yy_Pa", "sigma_zz_Pa", "sigma_yz_Pa", "sigma_xz_Pa",
    "sigma_xy_Pa", "von_mises_Pa", "principal_1_Pa", "principal_2_Pa", "principal_3_Pa", "mohr_coulomb_index",
    "rankine_index", "failure_index", "failure_mode", "singular_edge",
]
POINTS = ["center", "top_face_center", "top_corner", "vertical_edge_mid", "vertical_face_center"]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("fem")
    assert main(["fem", "--bc", "all", "--cells", "8", "--out", str(out)]) == 0
    assert main(["fem", "--bc", "coulomb", "--mu", "0.15", "--cells", "8", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("bc", ["fixed", "top-frictionless", "both-frictionless", "coulomb"])
def test_every_condition_writes_its_files(study, bc):
    folder = study / bc
    names = {"config.toml", "field.vtu", "summary.json", "slices-sigma_zz.png", "slices-von_mises.png", "slices-failure_index.png"}
    if bc == "coulomb":
        names |= {"contact.csv", "contact-map.png"}
    assert {p.name for p in folder.iterdir()} == names  # and no temporary leftovers


@pytest.mark.parametrize("bc", ["fixed", "coulomb"])
def test_vtu_reads_back_with_every_field(study, bc):
    mesh = meshio.read(study / bc / "field.vtu")
    assert mesh.points.shape == (9**3, 3)
    assert mesh.cells_dict["hexahedron"].shape == (8**3, 8)
    assert set(FIELDS) <= set(mesh.point_data)
    kw = {"mu": 0.15} if bc == "coulomb" else {}
    ref = run_condition(FemConfig(bc=bc, cells=8, **kw))
    for name in FIELDS:
        np.testing.assert_allclose(mesh.point_data[name].reshape(ref.fields[name].shape), ref.fields[name], rtol=1e-12, atol=1e-12)
    # VTK hexahedra have positive volume: node order converted correctly
    p = mesh.points[mesh.cells_dict["hexahedron"]]
    a, b, e = p[:, 1] - p[:, 0], p[:, 3] - p[:, 0], p[:, 4] - p[:, 0]
    assert np.all(np.einsum("ij,ij->i", np.cross(a, b), e) > 0)


def test_summary_holds_the_contract(study):
    s = json.loads((study / "fixed" / "summary.json").read_text())
    for key in ("bc", "cells", "E_Pa", "nu", "strain", "reaction_force_N", "points", "sigma_zz_min_Pa",
                "sigma_zz_max_Pa", "timings_s", "nu_note"):
        assert key in s
    assert s["reaction_force_N"] < 0
    assert set(POINTS) <= set(s["points"])
    for p in POINTS:
        assert {"sigma_zz_Pa", "von_mises_Pa", "u_z_m"} <= set(s["points"][p])
    assert s["points"]["top_corner"]["singular"] and "grows with mesh refinement" in s["points"]["top_corner"]["note"]
    assert s["points"]["top_face_center"]["u_z_m"] == pytest.approx(-s["strain"] * 0.05, rel=1e-12)
    assert s["sigma_zz_min_singular"]
    assert {"assembly", "solve", "post", "render"} <= set(s["timings_s"])
    c = json.loads((study / "coulomb" / "summary.json").read_text())["contact"]
    assert c["iterations"] >= 2 and 0 < c["slip_fraction_top"] < 1
    study_json = json.loads((study / "study.json").read_text())
    assert set(study_json["conditions"]) == {"fixed", "top-frictionless", "both-frictionless", "coulomb"}  # both invocations


@pytest.mark.parametrize("bc", ["fixed", "top-frictionless", "coulomb"])
@pytest.mark.parametrize("field", ["sigma_zz", "von_mises", "failure_index"])
def test_pictures_are_non_blank_and_show_five_slices(study, bc, field):
    img = read_rgb(study / bc / f"slices-{field}.png")
    assert chromatic(img).mean() > 0.1
    boxes = panel_boxes(img)
    assert len(boxes) == 5
    inside = [img[r0 + 3:r1 - 3, c0 + 3:c1 - 3].reshape(-1, 3) for r0, r1, c0, c1 in boxes]
    assert max(len(np.unique(p, axis=0)) for p in inside) > 5  # a real contour, not a flat fill
