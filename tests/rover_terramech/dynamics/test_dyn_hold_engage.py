"""A holding brake engaging on one axle must not lift the rover off the ground.

The steps of ``data/hold_engage_steps.json`` are the wheel torques and holding capacities that the
mock applied in a failing run of the master-hang safety test. The wheel PID stalled during the
climb (its torque held for 0.5 s, the wheels racing), then every drive went to quick stop. The
front drives reached zero speed first and held, while the rear wheels still turned at about 1 rad/s
with the rover at rest on the 10 deg slope. Replayed on the dynamics from the mock's start, the
step in which the front hold engages once returned zero normal force on all four wheels, and the
next step landed on the rear axle and threw the hub forward at 0.27 m/s; in the mock the rover
was still moving 1 s after the stop, so the safety test failed. Two defects, both fixed
(docs/changelog.md): the held front wheels, their rims still turning a little faster than they
travelled, took the hold's secant through rest from a traction near 0 (no front resistance in
the linear step; SoilRows.hold_secant now keeps the tangents there), and the active set, once
it had released both soil normals, never took back a contact that ended the step inside the
soil (kernel._entering). A rover at rest with its wheels on the ground keeps a load on them
whatever its brakes do: every step here must carry the rover's weight normal to the slope,
within a factor 2.
"""

import json
from pathlib import Path

import numpy as np
from mock_stack import climb_scenario

from rover_terramech.robot import load_robot
from rover_terramech.sim.scenario import load_scenario, scenario_dynamics

DATA = Path(__file__).parent / "data" / "hold_engage_steps.json"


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
