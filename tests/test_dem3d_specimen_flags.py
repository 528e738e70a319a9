"""The issue's benchmark specimen (issue 18, "Speed") is settable from ``cubestudy dem --dim 3`` flags and from its
TOML config: every parameter named there given explicitly reaches its ``CubeConfig`` field, and a changed value of
each reaches it too (a flag that were ignored would leave the default and fail here)."""

import math

import pytest

from compare.cli import build_parser
from compare.cli.dem3d import CUBE_FLAGS, cube_config
from dem.spheres.params import CubeConfig

SPECIMEN = {
    # the words -> field, value (SI)
    "a 5 cm cube": ("cube_side_m", 0.05),
    "of about 8000 spheres": ("size", "default"),
    "r_max / r_min = 1.66": ("radius_ratio", 1.66),
    "sized for a porosity of 0.40": ("porosity", 0.40),
    "density 2500 kg/m3": ("density_kg_m3", 2500.0),
    "kn = 1e7 N/m per contact": ("kn_N_m", 1e7),
    "ks = 0.2083 kn": ("ks_N_m", 0.2083e7),
    "walls too (kn)": ("wall_kn_N_m", 1e7),
    "walls too (ks)": ("wall_ks_N_m", 0.2083e7),
    "friction 20 deg between spheres": ("friction_deg", 20.0),
    "and on the platens": ("platen_friction", math.tan(math.radians(20.0))),
    "frictional platens": ("platen", "frictional"),
    "local damping 0.7": ("local_damping", 0.7),
    "contact bonds": ("bond_model", "contact"),
    "of 40 N in tension": ("bond_normal_N", 40.0),
    "and in shear": ("bond_shear_N", 40.0),
    "on touching pairs": ("bond_gap_tol", 0.0),
    "after an isotropic stress of 0.1 MPa": ("isotropic_stress_Pa", 1e5),
    "each platen at 0.02 m/s": ("platen_speed_m_s", 0.02),
}
CHANGED = {"cube_side_m": 0.06, "size": "quick", "radius_ratio": 1.5, "porosity": 0.395, "density_kg_m3": 2400.0,
           "kn_N_m": 2e7, "ks_N_m": 3e6, "wall_kn_N_m": 3e7, "wall_ks_N_m": 4e6, "friction_deg": 25.0,
           "platen_friction": 0.2, "platen": "bonded", "local_damping": 0.5, "bond_model": "parallel",
           "bond_normal_N": 30.0, "bond_shear_N": 50.0, "bond_gap_tol": 0.01, "isotropic_stress_Pa": 2e5,
           "platen_speed_m_s": 0.01}


def from_flags(values: dict) -> CubeConfig:
    argv = ["dem", "--dim", "3"]
    for field, value in values.items():
        argv += [CUBE_FLAGS[field], str(value)]
    return cube_config(build_parser().parse_args(argv))


def from_toml(values: dict, path) -> CubeConfig:
    lines = [f"{k} = {v!r}".replace("'", '"') for k, v in values.items()]
    path.write_text("\n".join(lines) + "\n")
    return cube_config(build_parser().parse_args(["dem", "--dim", "3", "--config", str(path)]))


def test_the_specimen_is_the_default_and_every_parameter_has_a_flag():
    values = dict(SPECIMEN.values())
    assert set(values) <= set(CUBE_FLAGS)
    config = CubeConfig()
    for field, value in values.items():
        assert getattr(config, field) == pytest.approx(value, rel=1e-6) if isinstance(value, float) \
            else getattr(config, field) == value, field
    assert 7900 <= config.estimated_spheres <= 8100


@pytest.mark.parametrize("source", ["flags", "toml"])
def test_every_specimen_parameter_given_explicitly_reaches_its_field(source, tmp_path):
    values = dict(SPECIMEN.values())
    config = from_flags(values) if source == "flags" else from_toml(values, tmp_path / "c.toml")
    for field, value in values.items():
        assert getattr(config, field) == value, field


@pytest.mark.parametrize("field", list(CHANGED))
@pytest.mark.parametrize("source", ["flags", "toml"])
def test_a_changed_specimen_parameter_reaches_its_field(field, source, tmp_path):
    values = {field: CHANGED[field]}
    if field == "platen_friction":
        values["platen"] = "frictional"
    if field == "size":  # the quick preset's larger spheres need no smaller cube
        values["cube_side_m"] = 0.05
    config = from_flags(values) if source == "flags" else from_toml(values, tmp_path / "c.toml")
    assert getattr(config, field) == CHANGED[field]
    assert getattr(config, field) != getattr(CubeConfig(), field)
