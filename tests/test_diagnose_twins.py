"""Synthetic twins diagnosed blind: no effect gives no effect; compliance is not seating and the reverse;
a small validation on the FEM twins (the 20-per-effect run is ``compare.twins.validate``, a command)."""

import numpy as np
import pytest

from compare import effects as fx
from compare import twins
from compare.diagnose import THRESHOLD, analyse


def diagnose_twin(kind: str, i: int = 1, seed: int = 0, maker=None):
    maker = maker or twins.TwinMaker(None)
    base, clean, truth = maker.make(kind, i, twins.points([kind], i + 1, seed)[kind][i])
    case = twins.twin_case(base, clean, twins.noise_rng(seed, kind, i), f"{kind}-{i}")
    return analyse([case], None, None, lambda _: None, held=False, uncertainty=False), truth


@pytest.mark.parametrize("i", [1, 3])
def test_no_effect_twin_gives_no_effect(i):
    result, _ = diagnose_twin("none", i)
    assert not result["verdict"]["diagnosed"]
    assert all(c["score"] < THRESHOLD for c in result["candidates"])


@pytest.mark.parametrize("i", [1, 3, 5])
def test_compliance_twin_is_compliance_not_seating(i):
    result, truth = diagnose_twin("compliance", i)
    assert result["verdict"]["effect"] == "compliance"
    fitted = result["_fits"]["compliance"].values["compliance"]["machine_compliance_m_N"]
    assert fitted == pytest.approx(truth["compliance"]["machine_compliance_m_N"], rel=0.1)


@pytest.mark.parametrize("i", [1, 3, 5])
def test_seating_twin_is_seating_not_compliance(i):
    result, truth = diagnose_twin("seating", i)
    assert result["verdict"]["effect"] == "seating"
    fitted = result["_fits"]["seating"].values["seating"]["seating_gap_m"]
    assert fitted == pytest.approx(truth["seating"]["seating_gap_m"], rel=0.1)


def test_dem_twins_of_the_closed_form_effects(tmp_path):
    """On the DEM base (one cached run): none, compliance and seating twins named right among the cheap effects."""
    maker = twins.TwinMaker(tmp_path)
    for kind in ("none", "compliance", "seating"):
        base, clean, _ = maker.make(kind, 0, twins.points([kind], 1, 7)[kind][0])
        case = twins.twin_case(base, clean, twins.noise_rng(7, kind, 0), kind)
        result = analyse([case], None, ["seating", "compliance"], lambda _: None, held=False, uncertainty=False)
        assert (result["verdict"]["effect"] or "none") == kind


def test_small_validation_on_fem_twins():
    summary = twins.validate(3, seed=1, kinds=["friction", "dimension"], progress=lambda _: None)
    for kind in ("friction", "dimension"):
        assert summary["per_kind"][kind]["named_right_pct"] == 100.0
        assert summary["per_kind"][kind]["recovered_pct"] == 100.0
    assert summary["confusion"]["friction"]["friction"] == 3


def test_noise_and_resampling_keep_the_curve():
    base, clean, _ = twins.TwinMaker(None).make("friction", 0, np.array([0.5, 0.5]))
    lab = twins.noisy(clean, np.random.default_rng(1))
    assert len(lab.strain) != len(clean.strain)
    assert lab.stress_Pa.max() == pytest.approx(clean.stress_Pa.max(), rel=0.01)
    assert fx.FRICTION.name in {e.name for e in fx.applicable("fem", base.spec)}
