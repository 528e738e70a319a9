"""The fault suite of the command line (issue 21): bad command lines of every sub-command, each a clear error (exit 2,
one line naming the parameter or flag) before any computation and before the output folder is made; TOML values of
the wrong type; and the damaged files a run finds (a truncated cache entry, partial files of killed writes)."""

import json
import os
from pathlib import Path
from typing import get_args

import faults
import pytest

from compare.cli.dem import CUBE_ONLY_FLAGS, DEM_FLAGS
from compare.cli.dem3d import CUBE_FLAGS
from compare.cli.diagnose import MODE_OPTIONS
from compare.cli.fem import DAMAGE_FLAGS, FEM_FLAGS, PLASTIC_FLAGS, UNUSED_FEM_FLAGS
from dem.params import DemConfig
from dem.spheres.params import CubeConfig
from fem.damage import DamageConfig
from fem.params import FemConfig
from fem.plasticity import PlasticConfig

GROUP, FILES = "cli", "files"

MATERIAL = {"fem": [], "damage": ["--material", "damage"], "plastic": ["--material", "plastic"]}
TABLES = {"fem": (FEM_FLAGS, FemConfig), "damage": (DAMAGE_FLAGS, DamageConfig),
          "plastic": (PLASTIC_FLAGS, PlasticConfig)}


def field_of(model, dotted: str):
    for part in dotted.split(".")[:-1]:
        model = model.model_fields[part].annotation
    return model.model_fields[dotted.split(".")[-1]]


def kind_of_field(info) -> str:
    if all(isinstance(a, int) for a in get_args(info.annotation)) and get_args(info.annotation):
        return "int"  # a literal of integers (order)
    return {float: "float", int: "int", float | None: "float"}.get(info.annotation, "text")


def flag_cases():
    """One bad value per flag of every flags table (and more per number): the message shows that flag."""
    cases = []
    tables = [(["fem", *MATERIAL[m]], *TABLES[m]) for m in TABLES] + [(["dem"], DEM_FLAGS, DemConfig),
                                                                      (["dem", "--dim", "3"], CUBE_FLAGS, CubeConfig)]
    for prefix, flags, model in tables:
        for field, flag in flags.items():
            kind = kind_of_field(field_of(model, field))
            label = (f"{field} ({flag})",)
            if kind == "float":
                cases.append(([*prefix, flag, "nan"], label))
                cases += [([*prefix, flag, v], (flag,)) for v in ("inf", "-1e30", "true", "1e999")]
            elif kind == "int":
                cases += [([*prefix, flag, "-5"], label), ([*prefix, flag, "1.5"], (flag,))]
            else:
                cases.append(([*prefix, flag, "bogus"], label))
    return cases


def unused_flag_cases():
    """A flag given where it has no effect: refused, not ignored."""
    cases = []
    values = {**{f: "1" for f in (*DAMAGE_FLAGS.values(), *PLASTIC_FLAGS.values())},
              "--on-nonconverged": "stop", "--solver": "direct"}
    for flag in DAMAGE_FLAGS.values():
        cases.append((["fem", flag, values[flag]], (flag, "not used with --material elastic")))
    for flag in PLASTIC_FLAGS.values():
        if flag not in DAMAGE_FLAGS.values():
            cases.append((["fem", "--material", "damage", flag, values[flag]], (flag, "not used with --material damage")))
    for material, unused in UNUSED_FEM_FLAGS.items():
        for flag in unused:
            cases.append((["fem", "--material", material, flag, values.get(flag, "0.002")],
                          (flag, f"not used with --material {material}")))
    cases += [(["fem", "--no-regularise"], ("--no-regularise",)), (["fem", "--no-bbar"], ("--no-bbar",)),
              (["fem", "--material", "plastic", "--no-regularise"], ("--no-regularise",))]
    mode_args = {"lab": ["--lab", "{dir}"], "validate": ["--validate"], "paper": ["--paper"],
                 "lab_checks": ["--lab-checks", "{dir}"]}
    values = {"--sim": ["{dir}"], "--train": ["x*"], "--effects": ["compliance"], "--features": ["E_tan50_Pa"],
              "--nu": ["0.2"], "--threshold": ["5"], "--hide-extensometers": [], "--no-bootstrap": [],
              "--shape": ["cube"], "--side": ["0.1"], "--diameter": ["0.1"], "--height": ["0.1"], "--age": ["28"],
              "--cases": ["2"], "--costly-cases": ["2"], "--brackets": [], "--seed": ["1"], "--twins": ["none"], "--dem-size": ["quick"],
              "--compliance": ["1e-9"], "--workers": ["2"]}
    for flag, modes in MODE_OPTIONS.items():
        for mode, mode_argv in mode_args.items():
            if mode not in modes:
                cases.append((["diagnose", *mode_argv, flag, *values[flag]], (flag, "not used with")))
    for field, flag in CUBE_ONLY_FLAGS.items():  # the 3-D cube's own flags with the 2-D model
        value = "quick" if field == "size" else "1"
        cases.append((["dem", "--dim", "2", flag, value], (flag, "not used with --dim 2")))
    for study in ("kn", "friction", "bond"):
        cases += [(["sweep", study, "--friction-values", "10,20"], ("--friction-values", f"sweep {study}")),
                  (["sweep", study, "--bond-values", "1e4"], ("--bond-values", f"sweep {study}"))]
    cases += [(["sweep", "surface", "--values", "10"], ("--values",)),
              (["sweep", "kn", "--serial", "--workers", "2"], ("--workers", "--serial")),
              (["sweep", "kn", "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], ("--workers", "--scheduler")),
              (["calibrate", "--serial", "--workers", "2"], ("--workers", "--serial")),
              (["sweep", "kn", "--serial", "--scheduler", "tcp://127.0.0.1:1"], ("--serial", "--scheduler")),
              (["reproduce", "--skip-sweeps", "--skip-dem3d", "--full"], ("--full", "--skip-sweeps", "--skip-dem3d"))]
    return cases


NUMBER_CASES = [
    # option values that are not finite, out of range, of the wrong type or negative where not allowed
    *[(["sweep", "kn", flag, v], (flag,)) for flag in ("--seeds", "--workers") for v in ("0", "-1", "1.5", "nan")],
    *[(["calibrate", flag, v], (flag,)) for flag in ("--E", "--strength", "--tolerance")
      for v in ("nan", "inf", "-1e9", "0", "x")],
    *[(["calibrate", "--max-iterations", v], ("--max-iterations",)) for v in ("0", "2.5", "-3")],
    (["calibrate", "--friction-angle", "95"], ("friction_deg (--friction-angle)",)),
    (["calibrate", "--friction-angle", "nan"], ("friction_deg (--friction-angle)",)),
    (["calibrate", "--tolerance", "0.9"], ("tolerance (--tolerance) = 0.9", "0 < tolerance <= 0.5", "dimensionless")),
    (["sweep", "kn", "--values", "nan"], ("--values", "finite")),
    (["sweep", "kn", "--values", "1e9,inf"], ("--values", "finite")),
    (["sweep", "kn", "--values", "-1e9"], ("kn_N_m (--values) = -1000000000.0", "0 < kn_N_m", "N/m")),
    (["sweep", "friction", "--values", "-5"], ("friction_deg (--values)", "deg")),
    (["sweep", "bond", "--values", "-1e4"], ("bond_normal_N (--values)", "N")),
    (["sweep", "surface", "--friction-values", "95"], ("friction_deg (--friction-values)",)),
    (["sweep", "surface", "--bond-values", "-1e3"], ("bond_normal_N (--bond-values)",)),
    (["sweep", "surface", "--bond-values", ","], ("--bond-values", "no values")),
    (["sweep", "kn", "--size", "huge"], ("size (--size)", "quick, paper")),
    (["sweep", "stiffness"], ("study", "stiffness")),
    (["sweep", "kn", "--scheduler", "tcp://127.0.0.1:1"], ("--scheduler", "no dask scheduler answers")),
    (["sweep", "kn", "--scheduler", "tcp://host:port"], ("--scheduler", "not an address")),
    (["sweep", "kn", "--scheduler", "ucx://"], ("--scheduler", "not an address")),
    (["calibrate", "--scheduler", "127.0.0.1:1"], ("--scheduler", "no dask scheduler answers")),
    *[(["diagnose", "--paper", "--compliance", v], ("compliance_m_N (--compliance)", "m/N"))
      for v in ("-1e-9", "inf", "nan", "1e-8", "x")],
    *[(["diagnose", "--lab", "{dir}", "--threshold", v], ("threshold (--threshold)",)) for v in ("nan", "-1", "inf")],
    *[(["diagnose", "--lab", "{dir}", "--nu", v], ("nu (--nu)", "dimensionless")) for v in ("0.5", "-0.1", "nan")],
    *[(["diagnose", "--validate", "--cases", v], ("cases (--cases)",)) for v in ("0", "2.5", "-1")],
    *[(["diagnose", "--validate", "--costly-cases", v], ("costly_cases (--costly-cases)",)) for v in ("0", "2.5")],
    *[(["diagnose", "--validate", "--seed", v], ("seed (--seed)",)) for v in ("-1", "1.5")],
    *[(["diagnose", "--validate", "--workers", v], ("workers (--workers)",)) for v in ("0", "-2", "nan")],
    (["diagnose", "--validate", "--twins", "foo"], ("twins (--twins) = foo",)),
    (["diagnose", "--validate", "--dem-size", "huge"], ("--dem-size",)),
    (["diagnose", "--lab", "{dir}", "--effects", "magic"], ("effects (--effects) = magic",)),
    (["diagnose", "--lab", "{dir}", "--features", "colour"], ("features (--features) = colour",)),
    (["diagnose", "--lab", "{file}", "--train", "nomatch*"], ("train (--train) = 'nomatch*'",)),
    *[(["diagnose", "--lab", "{dir}", flag, v], (f"{name} ({flag})", unit))
      for flag, name, unit in (("--side", "side_m", "m"), ("--diameter", "diameter_m", "m"),
                               ("--height", "height_m", "m"), ("--age", "age_days", "d"))
      for v in ("inf", "-1", "0", "nan")],
    (["diagnose", "--lab", "{dir}", "--shape", "sphere"], ("--shape", "sphere")),
    *[(["lab", "{dir}", flag, v], (f"{name} ({flag})", unit))
      for flag, name, unit in (("--side", "side_m", "m"), ("--diameter", "diameter_m", "m"),
                               ("--height", "height_m", "m"), ("--age", "age_days", "d"))
      for v in ("inf", "-1e-3", "nan", "x")],
    (["lab", "{dir}", "--shape", "sphere"], ("--shape", "sphere")),
    *[(["reproduce", "--workers", v], ("workers (--workers)",)) for v in ("0", "-1", "1.5")],
    (["reproduce", "--palette", "rainbow"], ("palette (--palette)", "rainbow")),
    (["fem", "--bc", "glued"], ("bc (--bc)", "glued")),
    (["fem", "--bc", "coulomb"], ("mu (--mu)", "required")),
    (["fem", "--material", "rubber"], ("--material", "rubber")),
    (["fem", "--material", "damage", "--order", "2"], ("order (--order)",)),
    (["fem", "--cells", "4", "--slices", "5"], ("slices (--slices)",)),
    (["fem", "--material", "damage", "--step-strain", "1e-3", "--max-step-strain", "1e-4"],
     ("step_strain (--step-strain) =", "max_step_strain (--max-step-strain) =")),
    (["fem", "--material", "plastic", "--dilation-angle", "40"], ("dilation_angle_deg (--dilation-angle)",)),
    (["fem", "--material", "damage", "--shear-retention", "2e7"], ("shear_retention_Pa (--shear-retention)",)),
    (["dem", "--platen", "bonded", "--platen-friction", "0.3"], ("platen_friction (--platen-friction)",)),
    (["dem", "--r-min", "1e-6"], ("r_min_m (--r-min)",)),
    *[(["dem", "--dim", v], (f"dim (--dim) = {v} is not allowed", "one of 2, 3"))
      for v in ("4", "1", "x", "2.5", "nan")],
    (["dem", "--dim", "3", "--dt", "1e-3"], ("dt_s (--dt) = 0.001", "above the critical time step", "s")),
    (["dem", "--dim", "3", "--size", "quick", "--dt", "7e-7"], ("dt_s (--dt) = 7e-07", "6.066e-07 s", "<= 6.066e-07")),
    (["dem", "--dim", "3", "--platen", "bonded", "--platen-friction", "0.3"],
     ("platen_friction (--platen-friction) = 0.3", "platen (--platen) = 'frictional'")),
    (["dem", "--dim", "3", "--platen", "frictionless", "--platen-friction", "0.1"],
     ("platen_friction (--platen-friction)",)),
    (["dem", "--dim", "3", "--r-min", "0.01"], ("r_min_m (--r-min) = 0.01", "cube_side_m (--side) = 0.05", "m")),
    (["dem", "--dim", "3", "--side", "0.005", "--size", "quick", "--r-min", "1e-3"], ("r_min_m (--r-min)", "8")),
    (["dem", "--dim", "3", "--checkpoint-every", "77"], ("checkpoint_every (--checkpoint-every) = 77",
                                                         "record_every (--record-every) = 50")),
    (["dem", "--dim", "3", "--porosity", "0.36"], ("porosity (--porosity) = 0.36", "0.39 <= porosity <= 0.41")),
    (["dem", "--dim", "3", "--radius-ratio", "0.9"], ("radius_ratio (--radius-ratio) = 0.9", "1 <= radius_ratio")),
    (["dem", "--dim", "3", "--threads", "200"], ("threads (--threads) = 200", "numba")),
    (["dem", "--dim", "3", "--size", "huge"], ("size (--size) = 'huge'", "'quick' or 'default'")),
]

PATH_CASES = [
    # missing files, a file where a folder is expected, a folder where a file is
    (["fem", "--config", "{missing}"], ("--config", "not found")),
    (["fem", "--config", "{dir}"], ("--config", "cannot be read")),
    (["dem", "--config", "{missing}"], ("--config", "not found")),
    (["dem", "--dim", "3", "--config", "{missing}"], ("--config", "not found")),
    (["dem", "--dim", "3", "--config", "{dir}"], ("--config", "cannot be read")),
    (["dem", "--dim", "3", "--config", "{file}"], ("--config", "not valid TOML")),
    (["fem", "--material", "damage", "--config", "{missing}"], ("--config", "not found")),
    (["lab", "{missing}"], ("paths", "not found")),
    (["diagnose", "--lab", "{missing}"], ("--lab", "no such file")),
    (["diagnose", "--lab-checks", "{missing}"], ("--lab", "no such file")),
    (["diagnose", "--lab-checks", "{file}"], ("--lab-checks", "not a folder")),
    (["diagnose", "--lab", "{dir}", "--sim", "{missing}"], ("--sim", "no such")),
    (["reproduce", "--lab", "{missing}"], ("--lab", "no such file")),
    (["report", "--out", "{missing}"], ("--out", "no such results folder")),
    (["report", "--out", "{dir}", "--lab", "{missing}"], ("--lab", "no such file")),
]

COMMANDS = {
    "fem": ["fem", "--cells", "4", "--slices", "3", "--no-render"],
    "fem damage": ["fem", "--material", "damage", "--cells", "4", "--slices", "3", "--no-render"],
    "fem plastic": ["fem", "--material", "plastic", "--cells", "4", "--slices", "3", "--no-render"],
    "dem": ["dem", "--no-render"],
    "dem --dim 3": ["dem", "--dim", "3", "--size", "quick"],
    "lab": ["lab", "{dir}"],
    "sweep": ["sweep", "kn", "--serial"],
    "calibrate": ["calibrate", "--serial"],
    "diagnose --paper": ["diagnose", "--paper"],
    "diagnose --validate": ["diagnose", "--validate", "--cases", "1"],
    "diagnose --lab": ["diagnose", "--lab", "{dir}"],
    "diagnose --lab-checks": ["diagnose", "--lab-checks", "{dir}"],
    "reproduce": ["reproduce", "--skip-sweeps"],
    "report": ["report"],
}
OUTPUT_CASES = [
    # an output folder that cannot be written (root writes anywhere but in /proc), cannot be made, or is a file
    *[([*argv, "--out", "/proc"], ("--out /proc", "cannot be written")) for argv in COMMANDS.values()],
    *[([*argv, "--out", "/proc/cubestudy-test"], ("--out /proc/cubestudy-test", "cannot be created"))
      for name, argv in COMMANDS.items() if name != "report"],
    *[([*argv, "--out", "{file}"], ("--out", "not a folder")) for name, argv in COMMANDS.items() if name != "report"],
]

CASES = flag_cases() + unused_flag_cases() + NUMBER_CASES + PATH_CASES + OUTPUT_CASES


@pytest.fixture
def places(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "notes.txt").write_text("not a record\n")
    return {"{dir}": str(tmp_path / "data"), "{file}": str(tmp_path / "data" / "notes.txt"),
            "{missing}": str(tmp_path / "missing"), "out": tmp_path / "o"}


@pytest.mark.parametrize("argv,words", CASES, ids=[" ".join(a) for a, _ in CASES])
def test_bad_command_line_is_one_clear_line_before_any_work(argv, words, places):
    argv = [places.get(a, a) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(places["out"])]
    before = sorted(Path(places["{dir}"]).iterdir())
    outcome = faults.expect_clear_error(GROUP, argv, words)
    assert len(outcome.err.strip().splitlines()) == 1, outcome.err
    assert not places["out"].exists()
    assert sorted(Path(places["{dir}"]).iterdir()) == before  # nothing written into a folder given as input


def test_the_suite_covers_every_sub_command_with_over_150_command_lines():
    commands = {argv[0] for argv, _ in CASES}
    assert commands == {"fem", "dem", "sweep", "calibrate", "lab", "diagnose", "reproduce", "report"}
    assert len(CASES) > 150


TOML_CASES = [
    # a value of the wrong type in --config: a type error, never a number
    ("fem", "E_Pa = true\n", ("E_Pa (--E) = True", "expected a number", "Pa")),
    ("fem", "cells = 4.0\n", ("cells (--cells) = 4.0", "expected an integer")),
    ("fem", "order = true\n", ("order (--order) = True", "expected an integer")),
    ("fem", "nu = '0.2'\n", ("nu (--nu) = '0.2'", "expected a number")),
    ("fem", "side_m = inf\n", ("side_m (--side) = inf", "finite")),
    ("fem", "strain = nan\n", ("strain (--strain) = nan", "finite")),
    ("fem", "[failure]\ncohesion_Pa = false\n", ("failure.cohesion_Pa (--cohesion) = False", "expected a number")),
    ("fem", "[solver]\ncontact_max_iter = 10.0\n", ("solver.contact_max_iter = 10.0", "expected an integer")),
    ("fem", "bc = 'fixed'\npalette = 1\n", ("palette (--palette) = 1",)),
    ("damage", "[damage]\ntensile_limit_Pa = true\n", ("tensile_limit_Pa (--tensile-limit) = True", "expected a number")),
    ("damage", "[damage]\nregularise = 1\n", ("regularise = 1", "expected true or false")),
    ("damage", "[damage]\n[damage.solver]\nmax_steps = 10.5\n", ("solver.max_steps (--max-steps)", "expected an integer")),
    ("plastic", "[plastic]\ncompressive_strength_Pa = inf\n", ("compressive_strength_Pa", "finite")),
    ("dem", "kn_N_m = true\n", ("kn_N_m (--kn) = True", "expected a number", "N/m")),
    ("dem", "seed = 1.5\n", ("seed (--seed) = 1.5", "expected an integer")),
    ("dem", "dt_s = false\n", ("dt_s (--dt) = False", "expected a number")),
    ("dem", "porosity = nan\n", ("porosity (--porosity) = nan", "finite")),
    ("dem3", "kn_N_m = true\n", ("kn_N_m (--kn) = True", "expected a number", "N/m")),
    ("dem3", "checkpoint_every = 5000.0\n", ("checkpoint_every (--checkpoint-every) = 5000.0", "expected an integer")),
    ("dem3", "size = 1\n", ("size (--size) = 1",)),
    ("dem3", "isotropic_stress_Pa = '1e5'\n", ("isotropic_stress_Pa (--isotropic-stress) = '1e5'", "expected a number")),
    ("dem3", "porosity = inf\n", ("porosity (--porosity) = inf", "finite")),
    ("dem3", "dt_s = nan\n", ("dt_s (--dt) = nan", "finite")),
    ("dem3", "platen = 'bonded'\nplaten_friction = 0.2\n", ("platen_friction (--platen-friction) = 0.2",)),
    ("dem3", "mesh = 4\n", ("unknown parameter 'mesh'", "cube_side_m")),
    ("dem", "size = 'quick'\n", ("unknown parameter 'size'",)),
]


@pytest.mark.parametrize("mode,text,words", TOML_CASES, ids=[t for _, t, _ in TOML_CASES])
def test_toml_value_of_the_wrong_type_is_a_type_error(mode, text, words, tmp_path):
    config = tmp_path / "c.toml"
    config.write_text(text)
    prefix = {"dem": ["dem"], "dem3": ["dem", "--dim", "3"]}.get(mode) or ["fem", *MATERIAL[mode]]
    outcome = faults.expect_clear_error(GROUP, [*prefix, "--config", str(config), "--out", str(tmp_path / "o")], words)
    assert len(outcome.err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_toml_strings_literals_and_integers_for_floats_still_load():
    c = FemConfig.model_validate({"E_Pa": 3, "side_m": 1, "bc": "coulomb", "mu": 0, "palette": "paper", "order": 2,
                                  "solver": {"method": "cg"}, "failure": {"cohesion_Pa": 9000000}})
    assert (c.E_Pa, c.side_m, c.order, c.solver.method) == (3.0, 1.0, 2, "cg") and isinstance(c.E_Pa, float)
    d = DemConfig(kn_N_m=1000000000, platen="frictional", platen_friction=0, seed=3)
    assert d.kn_N_m == 1e9 and d.seed == 3
    assert DamageConfig(regularise=False, tensile_limit_Pa=12000000).tensile_limit_Pa == 12e6
    # the JSON round trip of a run's configuration (the cache, the checkpoints)
    assert DemConfig.model_validate_json(d.model_dump_json()) == d
    assert FemConfig.model_validate_json(c.model_dump_json()) == c


def test_negative_values_reach_the_range_check():
    outcome = faults.expect_clear_error(GROUP, ["fem", "--E", "-1e9", "--out", "/nonexistent/never"],
                                        ("E_Pa (--E) = -1000000000.0", "0 < E_Pa"))
    assert "expected one argument" not in outcome.err
    faults.expect_clear_error(GROUP, ["fem", "--material", "damage", "--max-step-strain", "-1e-5"],
                              ("solver.max_step_strain (--max-step-strain) = -1e-05",))


def test_truncated_cache_entry_is_recomputed_and_said(tmp_path):
    from compare.runs import Backend, ResultCache, base_config, execute

    def task(config_json: str) -> dict:
        return {"seed": json.loads(config_json)["seed"]}

    configs = [base_config("quick", seed=s) for s in (1, 2)]
    cache = ResultCache(tmp_path / "cache")
    execute(configs, cache, Backend("serial"), lambda _: None, task)
    entry = min(cache.folder.glob("*.json"))
    entry.write_text(entry.read_text()[:40])  # a write killed half way, before atomic writes were in place
    said = []
    try:
        results, computed = execute(configs, ResultCache(tmp_path / "cache"), Backend("serial"), said.append, task)
    except Exception:  # an escaped exception is this case's fault
        faults.record(FILES, "sweep cache entry truncated", faults.TRACEBACK)
        raise
    handled = computed == 1 and [r["seed"] for r in results] == [1, 2] and any("damaged" in m for m in said)
    kind = faults.record(FILES, "sweep cache entry truncated", faults.HANDLED if handled else faults.SILENT)
    assert kind == faults.HANDLED, said
    assert json.loads(entry.read_text())["result"]  # rewritten whole


def dead_pid() -> int:
    return int(Path("/proc/sys/kernel/pid_max").read_text()) + 1


def test_partial_files_of_killed_writes_are_removed_and_never_reported(tmp_path):
    out = tmp_path / "results"
    (out / "fem" / "fixed").mkdir(parents=True)
    stale = [out / "fem" / "fixed" / f".summary.partial-{dead_pid()}.json", out / f".study.partial-{dead_pid()}.csv"]
    live = out / f".other.partial-{os.getpid()}.json"  # a write of a process still running stays
    for p in (*stale, live):
        p.write_text("{")
    outcome = faults.run_cli(["report", "--out", str(out)])
    page = (out / "index.html").read_text() if (out / "index.html").exists() else ""
    handled = (outcome.status == 0 and not any(p.exists() for p in stale) and live.exists()
               and ".partial-" not in page and "removed 2 partial file" in outcome.out)
    kind = faults.record(FILES, "partial files left by a killed atomic write", faults.HANDLED if handled
                         else faults.kind_of(outcome))
    assert kind == faults.HANDLED, (outcome.out, outcome.err, outcome.traceback)


def test_report_lists_no_partial_file_even_when_one_is_there(tmp_path):
    from reports.main import files_section

    (tmp_path / "summary.json").write_text("{}")
    (tmp_path / f".summary.partial-{os.getpid()}.json").write_text("{")
    section = files_section(tmp_path)
    assert "summary.json" in section and ".partial-" not in section


@pytest.mark.parametrize("name", ["genesis.npz", "checkpoint.npz"])
def test_reproduce_refuses_a_damaged_3d_cube_before_anything_runs(name, tmp_path):
    (tmp_path / "dem3d").mkdir()
    (tmp_path / "dem3d" / name).write_bytes(b"PK\x03\x04 not a whole zip file")
    faults.expect_clear_error("cli", ["reproduce", "--skip-sweeps", "--out", str(tmp_path)],
                              words=(f"dem3d/{name}", "damaged"))
    assert [p for p in tmp_path.rglob("*") if p.is_file()] == [tmp_path / "dem3d" / name]  # nothing ran
