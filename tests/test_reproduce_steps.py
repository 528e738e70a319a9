"""The 3-D cube calibrated to the lab in reproduce: the recorded calibration is run and checked, and calibrated again
from where it stands only when it misses the lab (the runs replaced by stand-ins that say what was asked)."""

import json

import pytest

from compare.cli import reproduce_steps as steps
from compare.runs import Backend
from compare.studies import calibration
from compare.studies.calibration import LAB

RECORDED = {"kn_N_m": 3.7e7, "bond_N": 470.0, "seed": 1, "friction_deg": 20.0, "source": "a test"}


@pytest.fixture
def stand_ins(monkeypatch):
    """The cube runs give ``measured`` (E, strength in Pa) and say their kn; calibrate says what it was asked."""
    said = {"runs": [], "calibrate": []}
    measured = {"E_Pa": LAB["E_Pa"], "peak_stress_Pa": LAB["strength_Pa"]}

    def cube_run(config, out, what):
        said["runs"].append((config.kn_N_m, config.bond_normal_N, config.seed, config.size))
        return dict(measured)

    def calibrate(E, strength, friction, seeds, model, out, backend, tolerance, progress, start):
        said["calibrate"].append({"seeds": seeds, "start": start, "size": model.size})
        return {"found": {"kn_N_m": 4e7, "bond_N": 480.0}, "converged": True, "dim": 3, "specimen": model.size,
                "seeds": seeds, "targets": {"friction_deg": friction}, "overrides": {}}

    monkeypatch.setattr(steps, "cube_run", cube_run)
    monkeypatch.setattr(calibration, "calibrate", calibrate)
    monkeypatch.setattr(calibration, "RECORDED_3D", {"quick": RECORDED})
    return said, measured


def test_a_recorded_calibration_that_still_meets_the_lab_is_run_once_and_not_calibrated_again(stand_ins, tmp_path):
    said, measured = stand_ins
    measured["E_Pa"] *= 1.019  # inside the 2 % tolerance
    check = steps.calibrated_cube(tmp_path, False, Backend("serial"))
    assert said["runs"] == [(3.7e7, 470.0, 1, "quick")] and said["calibrate"] == []
    assert check["recorded_within_tolerance"] is True and check["calibrated_again"] is False
    assert json.loads((tmp_path / "dem3d-calibrated" / "calibration_check.json").read_text()) == check


def test_a_recorded_calibration_that_misses_the_lab_is_calibrated_again_from_itself_and_run_again(stand_ins,
                                                                                                  tmp_path):
    said, measured = stand_ins
    measured["peak_stress_Pa"] *= 0.97  # 3 % off: the model changed since the calibration was recorded
    check = steps.calibrated_cube(tmp_path, False, Backend("serial"))
    assert said["calibrate"] == [{"seeds": [1], "start": (3.7e7, 470.0), "size": "quick"}]
    assert said["runs"] == [(3.7e7, 470.0, 1, "quick"), (4e7, 480.0, 1, "quick")]  # then the calibrated cube
    assert check["recorded_within_tolerance"] is False and check["calibrated_again"] is True
    assert check["recorded_run"]["strength_Pa"] == pytest.approx(0.97 * LAB["strength_Pa"])


def test_a_cube_with_no_recorded_calibration_is_calibrated_from_the_probes_on_two_seeds(stand_ins, tmp_path):
    said, _ = stand_ins
    check = steps.calibrated_cube(tmp_path, True, Backend("serial"))  # --full: the default cube
    assert said["calibrate"] == [{"seeds": steps.CUBE_SEEDS, "start": None, "size": "default"}]
    assert said["runs"] == [(4e7, 480.0, 1, "default")]
    assert check["recorded"] is None and check["recorded_within_tolerance"] is None and check["calibrated_again"]


def test_the_recorded_quick_cube_calibration_met_the_lab_within_the_tolerance_when_it_was_found():
    recorded = calibration.RECORDED_3D["quick"]
    assert abs(recorded["E_Pa"] / LAB["E_Pa"] - 1) <= 0.02
    assert abs(recorded["strength_Pa"] / LAB["strength_Pa"] - 1) <= 0.02
