"""The paper's brittle-damage re-run: the flattening of the platen layers is measured, and it follows the model
(brittle with a pressure-insensitive shear onset), not the platen condition alone."""

import json

from compare.studies.damage_variants import compare_damage


def test_brittle_pressure_insensitive_damage_flattens_the_platen_layers_and_confinement_prevents_it(damage_variants):
    _, s = damage_variants
    for name in s:
        assert s[name]["onset"]["first_point_element_class"] == "corner"  # the singular corners fail first
    brittle, confined = s["brittle"]["flattening"], s["brittle-confined"]["flattening"]
    assert brittle["platen_layers_flatten"] and brittle["platen_layers_share_end"] > 0.8
    assert not confined["platen_layers_flatten"] and confined["platen_layers_share_end"] < brittle["uniform_share"]
    # confinement raises the shear onset, so the confined cube is stronger than the pressure-insensitive one
    assert s["brittle-confined"]["peak"]["nominal_stress_Pa"] > 1.5 * s["brittle"]["peak"]["nominal_stress_Pa"]


def test_comparison_writes_the_measures_the_paragraph_and_the_figure(damage_variants, tmp_path):
    folder, s = damage_variants
    d = compare_damage(folder, None, None, tmp_path)
    assert set(d["variants"]) == {"paper", "brittle", "brittle-confined"}
    assert json.loads((tmp_path / "damage.json").read_text())["verdict"] == d["verdict"]
    assert "brittle: flattened" in d["verdict"] and "brittle-confined: not flattened" in d["verdict"]
    paper_flat = s["paper"]["flattening"]["platen_layers_flatten"]
    assert ("does not reproduce the paper's flattening" in d["paragraph"]) == (not paper_flat)
    assert "not of concrete" in d["paragraph"]
    assert (tmp_path / "damage-curves.png").stat().st_size > 20_000
