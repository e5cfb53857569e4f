"""A holding brake engaging on one axle must not lift the rover off the ground.

The steps of ``data/hold_engage_steps.json`` are the wheel torques and holding capacities that the
mock applied in a failing run of the master-hang safety test. The wheel PID stalled during the
climb (its torque held for 0.5 s, the wheels racing), then every drive went to quick stop. The
front drives reached zero speed first and held, while the rear wheels still turned at about 1 rad/s
with the rover at rest on the 10 deg slope. Replayed on the dynamics from the mock's start, the
step in which the front hold engages returns zero normal force on all four wheels, and the hub
drops at 0.2 m/s. The next step lands on the rear axle (119 N per wheel) and throws the hub forward
at 0.27 m/s. In the mock the same event left the rover moving 1 s after the stop, so the safety
test failed. In that step the first KKT solve, both soil normals active, returns -248 N on the
front and +455 N on the rear, and the active set then releases both: the held front wheels' soil
rows take the hold's secant through rest (no front resistance in the linear step) while the
spinning rear wheels push at full slip (docs/changelog.md). A rover at rest with its wheels on the
ground keeps a load on them whatever its brakes do: every step here must carry the rover's weight
normal to the slope, within a factor 2.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from mock_stack import climb_scenario

from rover_terramech.robot import load_robot
from rover_terramech.sim.scenario import load_scenario, scenario_dynamics

DATA = Path(__file__).parent / "data" / "hold_engage_steps.json"


@pytest.mark.xfail(
    strict=True,
    reason="known defect: the step in which the front hold engages loses every contact "
    "(docs/changelog.md, 2026-12-25 later)",
)
def test_a_hold_engaging_on_one_axle_keeps_the_wheels_loaded(tmp_path):
    data = json.loads(DATA.read_text())
    scenario = load_scenario(climb_scenario(tmp_path))
    assert scenario.dt_s == data["dt_s"]
    dyn = scenario_dynamics(scenario)
    state = dyn.initial_state(scenario.start_x_m, 0.0, n=1)
    dyn.warm_up(state)
    weight_normal_n = load_robot().weight_n * np.cos(np.radians(10.0))
    totals = []
    for step in data["steps"]:
        torque = np.array(step["motor_torque_nm"])[None]
        brake = np.array(step["brake_nm"])[None]
        state, out = dyn.step(
            state,
            np.zeros((1, 4)),
            np.zeros(1),
            data["dt_s"],
            motor_torque_nm=torque,
            brake_nm=brake,
        )
        totals.append(float(out.normal_force_n[0].sum()))
    totals = np.array(totals)
    after_start = totals[5:]  # the first steps settle the warm start
    assert np.all(after_start > 0.5 * weight_normal_n), np.round(after_start, 1)
    assert np.all(after_start < 2.0 * weight_normal_n), np.round(after_start, 1)
