"""run_modes: both modes in one vectorised integration equal two separate runs."""

from dataclasses import replace

import numpy as np
import pytest

from rover_terramech.sim.runner import MODES, run, run_modes
from rover_terramech.sim.scenario import load_scenario

FIELDS = (
    "normal_force_n",
    "drawbar_pull_n",
    "torque_nm",
    "slip",
    "motor_torque_nm",
    "alpha_rad",
    "body_pitch_rad",
    "body_pitch_setpoint_rad",
    "x_m",
    "vx_m_s",
)


@pytest.mark.parametrize("name, duration_s", [("slope_10deg", 20.0), ("rock_0.10m", 20.0)])
def test_each_mode_of_the_batch_equals_its_own_run(name, duration_s):
    # the controlled rover leans its body (its setpoint moves) while the other holds 0: the
    # batch is not two copies of one rover, and neither run leaks into the other
    scenario = replace(load_scenario(name), duration_s=duration_s)
    both = run_modes(scenario, ("uncontrolled", "controlled"))
    assert set(both) == set(MODES)
    assert np.abs(both["controlled"].series.body_pitch_rad).max() > np.radians(5.0)
    assert np.abs(both["uncontrolled"].series.body_pitch_rad).max() == 0.0
    for mode in MODES:
        alone = run(scenario, mode)
        batch = both[mode]
        assert batch.mode == mode and batch.lut_path == alone.lut_path
        assert batch.extra == alone.extra
        for field in FIELDS:
            a, b = getattr(batch.series, field), getattr(alone.series, field)
            assert a.shape == b.shape, field
            np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7, err_msg=f"{mode} {field}")
        assert batch.series.completed.tolist() == alone.series.completed.tolist()


@pytest.mark.parametrize("modes", [(), ("controlled", "controlled"), ("controled",)])
def test_bad_modes_are_refused_naming_them(modes):
    with pytest.raises(ValueError, match="mode"):
        run_modes(load_scenario("slope_10deg"), modes)
