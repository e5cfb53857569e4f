"""Controlled vs uncontrolled (paper §IV.B), and the pitch controller's law on simulated time.

The comparison runs use the shipped config/pitch_lut.yaml (whatever rover-optimize last wrote)
and config/nodes/pitch_controller_node.yaml on the paper's scenarios, shortened to the part where
the paper reports the effect.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from rover_common.interfaces import REAR_WHEELS
from rover_terramech.control.inclination import InclinationFilter
from rover_terramech.control.law import LoopParams, PitchController, SafetyParams
from rover_terramech.control.lut import make_lut
from rover_terramech.control.params import file_getter, load_node_params
from rover_terramech.robot import load_robot
from rover_terramech.sim.controller import (
    ControllerSetup,
    PitchDriveRamp,
    SimPitchControl,
    build_controller,
    load_pitch_drive_accel_rad_s2,
)
from rover_terramech.sim.output import write_run_dir
from rover_terramech.sim.runner import MODES, run, run_modes
from rover_terramech.sim.scenario import load_scenario, scenario_dynamics
from rover_terramech.sim.summary import summarize
from rover_terramech.wheel.soils import direction_band_m_s

D = math.radians


def _setup(rate_hz: float) -> ControllerSetup:
    """A hand-made table and loop: alpha 20 deg -> theta_p* 12 deg; kp 2/s, 10 deg/s, gear 50."""
    law = PitchController(
        make_lut([0.0, 10.0, 20.0, 30.0], [0.0, 5.0, 12.0, 20.0]),
        load_robot(),
        LoopParams(2.0, D(1.0), D(10.0), (D(-60.0), D(60.0)), 50.0),
        SafetyParams(0.5, 0.0, 1.0, 0.25, D(0.5), 2.0, 5.0, 3),
        InclinationFilter(0.0, 0.0),
    )
    return ControllerSetup(law, rate_hz, "hand-made", "hand-made")


def test_the_law_steps_at_its_rate_and_the_drive_ramps_the_command():
    # 50 Hz law, 10 ms integration steps: a new command every second step, held in between.
    # Error 12 deg: kp 2/s -> 24 deg/s, clipped to 10 deg/s = 500 deg/s at the motor (gear 50);
    # the drive (100 rad/s^2 at the motor = 2 rad/s^2 at the body) ramps 0.02 rad/s per step.
    control = SimPitchControl(_setup(50.0), drive_accel_rad_s2=100.0, worm_ratio=50.0)
    calls = []
    step = control.core.step
    control.core.step = lambda t_s: calls.append(t_s) or step(t_s)
    rates = [control.update(k * 0.01, D(20.0), 0.0, 0.01) for k in range(100)]
    assert calls == pytest.approx([0.02 * k for k in range(50)])
    assert control.setpoint_rad == pytest.approx(D(12.0))
    assert control.motor_cmd == pytest.approx(D(10.0) * 50.0)
    expected = [min(0.02 * (k + 1), D(10.0)) for k in range(100)]
    np.testing.assert_allclose(rates, expected, rtol=1e-12)


def test_the_law_holds_the_body_inside_the_deadband():
    control = SimPitchControl(_setup(50.0), drive_accel_rad_s2=100.0, worm_ratio=50.0)
    rates = [control.update(k * 0.01, D(20.0), D(11.5), 0.01) for k in range(10)]
    assert rates == [0.0] * 10 and control.setpoint_rad == pytest.approx(D(12.0))


def test_the_simulated_controller_uses_the_node_parameters_file():
    values = load_node_params()
    setup = build_controller()
    law = setup.controller
    assert setup.rate_hz == values["rate_hz"]
    assert law.loop.kp_per_s == values["kp_per_s"]
    assert law.loop.deadband_rad == D(values["deadband_deg"])
    assert law.safety.min_axle_load_fraction == values["min_axle_load_fraction"]
    assert law.mode == "auto" and law.rock_height_m == values["rock_height_m"]
    assert setup.lut_path.endswith(values["lut_file"])
    assert build_controller(rock_height_m=0.2).controller.rock_height_m == 0.2
    with pytest.raises(ValueError, match="rock_height_m"):
        build_controller(rock_height_m=-0.1)


def _pair(name: str, duration_s: float):
    scenario = replace(load_scenario(name), duration_s=duration_s)
    both = run_modes(scenario)
    return summarize(both["controlled"]), summarize(both["uncontrolled"])


def test_controlled_lowers_the_downhill_torque_on_slope_10deg():
    # 45 s: the approach and the climb until the rear axle is on the slope
    ctl, unc = _pair("slope_10deg", 45.0)
    assert ctl["max_body_pitch_rad"] > math.radians(5.0)
    assert unc["max_body_pitch_rad"] == 0.0
    assert ctl["max_downhill_torque_nm"] < unc["max_downhill_torque_nm"]
    assert ctl["torque_margin"] > unc["torque_margin"]
    assert ctl["load_split"]["front_fraction_mean"] > unc["load_split"]["front_fraction_mean"]


# On the default soil (lunar_regolith_simulant), with rover-report's statistics (0.25 s moving
# averages: the rigid rock contact's per-step peaks are not step-converged, the windowed ones are;
# docs/study.md "Step size"). On toyoura_sand the model disagrees with the paper here
# (docs/study.md), and the minimum over the soil wheels alone goes the other way on both soils.
def test_both_modes_pass_the_rocks_and_control_leans_the_body(tmp_path):
    # the whole passage of both rocks (Figs 18-21, 29-32): approach, front axle onto and off the
    # rock, rear axle over it. How much control changes the statistics is the study's result
    # (docs/study.md), not a property to pin here.
    for name in ("rock_0.10m", "rock_0.22m"):
        both = run_modes(load_scenario(name))
        summaries = {mode: write_run_dir(both[mode], tmp_path / name / mode) for mode in MODES}
        assert all(summary["completed"] for summary in summaries.values()), name
        assert summaries["controlled"]["max_body_pitch_rad"] > math.radians(5.0), name
        assert abs(summaries["uncontrolled"]["max_body_pitch_rad"]) < 1e-9, name


def test_both_modes_reach_the_17_deg_slope_and_control_lowers_the_stall_torque():
    # slope_17deg (Figs 25-28): the scenario lasts until both axles are on the slope in both modes;
    # there both stall at high slip, and evening the loads lowers the rear wheels' torque
    # (the paper: -42.8 %, 2.658 -> 1.52 N m)
    scenario = load_scenario("slope_17deg")
    foot_x_m = 1.0  # config/scenarios/slope_17deg.yaml: 1 m of level soil, then the slope
    peaks = {}
    both = run_modes(scenario)
    for mode in ("uncontrolled", "controlled"):
        series = both[mode].series
        rear_x = series.rear_axle_x_m[:, 0]
        assert rear_x[-1] > foot_x_m - 0.05, mode  # the rear wheel (r 0.08 m) touches the slope
        # stalled: the hub at rest to within the direction band of the wheel forces (soils.yaml
        # direction_band_m_s: below it the forward and mirrored forces blend), the rear wheels
        # at high slip
        band = direction_band_m_s()
        stalled = (np.abs(series.vx_m_s[:, 0]) < band) & (series.slip[:, 0, REAR_WHEELS[0]] > 0.5)
        assert stalled[-1] and stalled.sum() * scenario.dt_s > 30.0, (
            mode
        )  # stalled for the last 30 s or more
        peaks[mode] = float(series.torque_nm[:, 0, list(REAR_WHEELS)].max())
    assert peaks["controlled"] < 0.85 * peaks["uncontrolled"]


def test_the_pitch_drive_ramps_the_body_rate():
    # hand-computed: 2000 rad/s^2 at the motor / worm ratio 2000 = 1 rad/s^2 at the body; a 0.1
    # rad/s
    # command from rest at 20 ms steps: 0.02, 0.04, ... 0.1, then held; back to 0 the same way
    assert load_pitch_drive_accel_rad_s2() == 2000.0
    drive = PitchDriveRamp(1.0)
    rates = [drive.step(0.1, 0.02) for _ in range(7)] + [drive.step(0.0, 0.02) for _ in range(2)]
    np.testing.assert_allclose(
        rates, [0.02, 0.04, 0.06, 0.08, 0.1, 0.1, 0.1, 0.08, 0.06], atol=1e-15
    )


def test_a_controlled_run_moves_the_body_at_the_drive_acceleration():
    # rover-sim's controlled body rate changes by at most the drive's ramp per step (no rate steps:
    # each would be an impulse on the body, growing with 1/dt), and the body still reaches its
    # setpoint
    scenario = load_scenario("slope_10deg")
    series = run(replace(scenario, duration_s=15.0), "controlled").series
    accel = load_pitch_drive_accel_rad_s2() / scenario_dynamics(scenario).model.worm_ratio
    rate = series.body_pitch_rate_rad_s[:, 0]
    assert np.abs(np.diff(rate)).max() <= accel * scenario.dt_s * (1 + 1e-9)
    get = file_getter(load_node_params(), "pitch_controller_node.yaml")
    assert np.abs(rate).max() > 0.5 * D(get("max_rate_deg_s"))
    error = series.body_pitch_setpoint_rad[-1, 0] - series.body_pitch_rad[-1, 0]
    assert abs(error) <= D(get("deadband_deg")) + D(0.5)
