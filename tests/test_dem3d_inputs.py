"""Bad input of the 3-D cube refused by its configuration, in one line naming the parameter, its value, the
allowed range and the unit, before anything runs (issue 18). Each case is tallied under the group "dem3d"
(tests/faults.py); the line is the one the command line prints (compare.cli.inputs.describe)."""

import faults
import pytest
from pydantic import ValidationError

from compare.cli.inputs import describe
from dem.spheres.params import CubeConfig

GROUP = "dem3d"

CASES = [
    # (parameters, words the line must hold: parameter, value, range, unit)
    ({"porosity": 0.30}, ("porosity", "0.3", "0.39", "0.41", "dimensionless")),
    ({"porosity": 0.60}, ("porosity", "0.6", "0.39", "0.41", "dimensionless")),
    ({"radius_ratio": 0.9}, ("radius_ratio", "0.9", "1", "dimensionless")),
    ({"cube_side_m": 0.02, "r_min_m": 1.5e-3}, ("r_min_m", "0.0015", "cube_side_m", "0.02", "<=", "[unit: m]")),
    ({"dt_s": 1e-5}, ("dt_s", "1e-05", "critical", "<=", "[unit: s]")),
    ({"size": "huge"}, ("size", "huge", "quick", "default")),
]


@pytest.mark.parametrize("params, words", CASES, ids=[",".join(c[0]) for c in CASES])
def test_bad_input_is_one_clear_line(params, words):
    try:
        CubeConfig(**params)
    except ValidationError as e:
        line = describe(e, CubeConfig)
        clear = "\n" not in line and all(w in line for w in words)
        kind = faults.record(GROUP, f"CubeConfig({params})", faults.CLEAR_ERROR if clear else faults.TRACEBACK)
        assert kind == faults.CLEAR_ERROR, line
    else:
        faults.record(GROUP, f"CubeConfig({params})", faults.SILENT)
        pytest.fail(f"{params} accepted")


def test_the_critical_step_is_named_with_the_step():
    critical = CubeConfig().dt_critical_s
    CubeConfig(dt_s=critical)  # at the bound: accepted
    with pytest.raises(ValidationError, match=f"{critical:.4g} s"):
        CubeConfig(dt_s=1.01 * critical)
