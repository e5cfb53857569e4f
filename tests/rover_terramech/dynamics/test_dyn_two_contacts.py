"""Two contacts per axle (rover_terramech.dynamics.model): a wheel sunk into the soil whose rim
rests on a rock edge shares its load between the soil and the rigid edge.

References, independent of the dynamics code:
- statics: a wheel of radius r centred over a soil-filled trench of width w in rock rests on
  the two trench edges, its centre sqrt(r^2 - w^2/4) above the edges, so its bottom is sunk
  d = r - sqrt(r^2 - w^2/4) into the soil level with them. The soil then carries the wheel
  model's normal force at that sinkage and slip 0 (eqs 1-10 evaluated by the public wheel API,
  rover_terramech.wheel.model.wheel_forces), the edges the rest of the wheel's share of the
  weight. With both axles in identical trenches and the mass centre over the hub (Table 1 parts
  fore-aft symmetric, body at theta_p = 0), each wheel carries W/4;
- complementarity and penetration (hypothesis): on random step edges driven over at random
  speeds and body pitches, a rock normal force is never negative, is zero unless the rim was
  within the activation gap of the rock at the start of the step, and the wheel centre never
  sinks into the rock's centre curve by more than that gap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rover_terramech.dynamics.model import Dynamics, load_model
from rover_terramech.dynamics.terms import AXLE_OF_WHEEL
from rover_terramech.dynamics.terrain import ROCK, Segment, Terrain
from rover_terramech.robot import load_robot
from rover_terramech.wheel.model import wheel_forces

MODEL = load_model()
R = MODEL.wheel_radius_m
L = MODEL.wheelbase_m


def _trenches(width_m: float) -> tuple[Terrain, float]:
    """Rock, a soil-filled trench, rock, a second trench one wheelbase further, rock; returns the
    terrain and the hub abscissa with both axles over the trench centres."""
    gap = L - width_m  # rock between the trenches
    terrain = Terrain(
        (
            Segment(1.0, 0.0, "rock"),
            Segment(width_m, 0.0, "soil"),
            Segment(gap, 0.0, "rock"),
            Segment(width_m, 0.0, "soil"),
            Segment(1.0, 0.0, "rock"),
        ),
        R,
    )
    rear_centre = 1.0 + 0.5 * width_m
    return terrain, rear_centre + 0.5 * L


# half-widths in whole millimetres: the trench centres lie on the terrain's 1 mm centre-curve grid,
# where the tabulated curve is exact (between nodes its linear interpolation rounds the V between
# the two edges by up to a slope x half a grid step)
@pytest.mark.parametrize("half_width_mm", [25, 35])  # sunk d = 4.0, 8.1 mm
def test_a_wheel_on_two_trench_edges_and_the_soil_shares_its_load_as_statics_says(half_width_mm):
    half = half_width_mm * 1e-3
    d = R - math.sqrt(R * R - half * half)
    terrain, x_hub = _trenches(2.0 * half)
    dyn = Dynamics(MODEL, terrain)
    state = dyn.initial_state(np.array([x_hub]), 0.0)
    dt = 0.01
    for _ in range(400):  # 4 s: the wheel PID's slowest pole ~2.2 /s (test_dyn_statics)
        state, out = dyn.step(state, 0.0, 0.0, dt)
    assert np.abs(state.u[0, :3]).max() < 1e-4  # at rest
    weight_n = load_robot().weight_n
    # the wheels are held by their speed PID, which lets them turn a little under the soil's
    # resistance torque before its integrator holds them: the rover rolls a fraction of a
    # millimetre off the trench centres, which on these shallow V's moves the sinkage by under
    # 0.2 mm (the tolerances below)
    axle_z = dyn.axle_positions(state.q)[0, :, 1]
    sunk = R - axle_z[AXLE_OF_WHEEL]
    np.testing.assert_allclose(sunk, d, atol=2e-4)
    soil_ref = wheel_forces(np.full(4, d), np.zeros(4), MODEL.soil).normal_force_n
    assert np.all((soil_ref > 0.0) & (soil_ref < weight_n / 4))  # both contacts loaded
    soil, rock = out.soil_normal_force_n[0], out.rock_normal_force_n[0]
    # tolerance: 1 % of W/4 (the settling residual of the 4 s hold)
    np.testing.assert_allclose(soil, soil_ref, atol=0.01 * weight_n / 4)
    np.testing.assert_allclose(rock, weight_n / 4 - soil_ref, atol=0.01 * weight_n / 4)
    # the reported wheel force is the total: the weight's share, vertical on level ground
    np.testing.assert_allclose(out.normal_force_n[0], weight_n / 4, atol=0.01 * weight_n / 4)
    np.testing.assert_allclose(out.sinkage_m[0], sunk, atol=2e-5)
    assert out.on_rock[0].all()


@st.composite
def _edge_drives(draw):
    height_m = draw(st.floats(0.02, 0.12))
    face_deg = draw(st.floats(25.0, 75.0))
    speed = draw(st.floats(0.2, 1.0))
    theta_deg = draw(st.floats(-20.0, 20.0))
    return height_m, face_deg, speed, theta_deg


@settings(max_examples=12, deadline=None, derandomize=True)
@given(_edge_drives())
# found by hypothesis: the rear soil contact, its gap opened by the slip sinkage, was dropped for a
# step, the rover fell and the front wheel then ended a step 2.3 mm inside the rock face
@example((0.0625, 75.0, 0.5, 0.0))
def test_rock_normal_forces_are_complementary_and_the_rock_is_not_penetrated(case):
    height_m, face_deg, speed, theta_deg = case
    face = height_m / math.tan(math.radians(face_deg))
    terrain = Terrain(
        (
            Segment(1.0, 0.0, "soil"),
            Segment(face, height_m, "rock"),
            Segment(1.0, 0.0, "rock"),
        ),
        R,
    )
    dyn = Dynamics(MODEL, terrain)
    # the front wheel 0.12 m before the face
    state = dyn.initial_state(np.array([1.0 - 0.12 - 0.5 * L]), math.radians(theta_deg))
    dt, act = 0.02, MODEL.activation_gap_m
    for _ in range(250):
        axles = dyn.axle_positions(state.q)[0]
        rock = terrain.contact(axles[:, 0], ROCK)
        gap_start = (axles[:, 1] - rock.centre_z_m) * rock.normal_z
        speed_axle = np.hypot(state.u[0, 0], state.u[0, 1]) + abs(state.u[0, 2]) * L
        state, out = dyn.step(state, speed, 0.0, dt)
        rock_n = out.rock_normal_force_n[0]
        assert np.all(rock_n >= 0.0) and np.all(out.soil_normal_force_n[0] >= 0.0)
        loaded = rock_n[::2] > 0.0
        assert np.all(gap_start[loaded] <= act + dt * speed_axle + 1e-9)
        axles = dyn.axle_positions(state.q)[0]
        rock = terrain.contact(axles[:, 0], ROCK)
        reach = np.isfinite(rock.centre_z_m)
        depth = (rock.centre_z_m - axles[:, 1])[reach] * rock.normal_z[reach]
        assert np.all(depth <= act), f"penetration {depth.max()!r} m"
    assert AXLE_OF_WHEEL.shape == (4,)
