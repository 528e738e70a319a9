import pytest

from fem.params import FemConfig
from fem.study import SystemCache

HEAVY_FIXTURES = {
    "damage_variants": "the three damage variants of the report (about 20 s on 2 cores)",
    "results": "a results folder as reproduce writes it, at small sizes (about 20 s)",
}
"""Session and module fixtures whose tests belong to the full suite only: a test that uses one is marked slow."""


def pytest_collection_modifyitems(items):
    for item in items:
        if HEAVY_FIXTURES.keys() & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def cache():
    """Assembled systems shared by the whole session (assembly is the costly step)."""
    return SystemCache()


@pytest.fixture
def paper():
    """The paper's material and loading: E = 3.269 GPa, nu = 0.2, strain 1e-3, L = 0.05 m."""
    return FemConfig()


@pytest.fixture(scope="session")
def small_dem_run(tmp_path_factory):
    """One finished DEM test on the quick 3 cm specimen (about 670 disks), files written, no pictures."""
    from dem.params import DemConfig
    from dem.run import run_test

    folder = tmp_path_factory.mktemp("dem")
    run_test(DemConfig(width_m=0.03, height_m=0.03, r_min_m=0.45e-3), folder, progress=lambda _: None, render=False)
    return folder


@pytest.fixture(scope="session")
def damage_variants(tmp_path_factory):
    """The three damage variants of compare.studies.damage_variants on small meshes (paper 4^3; the brittle ones on 12^3,
    the coarsest mesh whose crack band softens without snap-back), pictures included."""
    from compare.studies.damage_variants import run_variants

    folder = tmp_path_factory.mktemp("damage") / "fem-damage"
    summaries = run_variants(folder, progress=lambda _: None, cells={"paper": 4})
    return folder, summaries


def pytest_terminal_summary(terminalreporter):
    """The fault-injection suite's tally (tests/faults.py): cases and the kind of each outcome."""
    import json
    import os

    import faults

    if not faults.TALLY:
        return
    tally = faults.counts()
    terminalreporter.write_sep("-", "fault-injection cases")
    terminalreporter.write_line("FAULTS " + json.dumps({k: v for k, v in tally.items() if k != "groups"}))
    for group, row in tally["groups"].items():
        terminalreporter.write_line(f"  {group}: " + ", ".join(f"{k} {v}" for k, v in row.items() if v))
    if os.environ.get("CUBESTUDY_FAULTS_JSON"):
        from compare.runs import provenance

        with open(os.environ["CUBESTUDY_FAULTS_JSON"], "w", encoding="utf-8") as f:
            json.dump({**tally, "rows": faults.TALLY, "provenance": provenance()}, f, indent=1)
