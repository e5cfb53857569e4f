"""A rover driving slowly on continuous soil stays on the ground (rover_terramech.dynamics.model).

Reference, physical: on a soil slope with no edge, at wheel speeds of a fraction of a metre per
second, nothing throws a 20 kg rover into the air. The wheels' soil normal forces then carry the
weight's component normal to the slope, W cos(alpha), within a factor 2 (the pitch dynamics
shift load between the axles, the sum stays near it), and no loaded wheel drops to 0 N in one
step. Hypothesis draws the slope, where the rover starts on it, the body pitch and the wheel
speed. The step once failed this on a 10 deg slope, releasing the front contact in the third
step: its active set never took back a contact that ended a step behind its curve.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rover_terramech.dynamics.model import Dynamics, load_model
from rover_terramech.dynamics.terrain import Segment, Terrain
from rover_terramech.robot import load_robot

MODEL = load_model()
R = MODEL.wheel_radius_m
SETTLE_STEPS = 3  # the initial state's sinkage is a guess; its first steps settle it


@settings(max_examples=10, deadline=None, derandomize=True)
@given(
    slope_deg=st.floats(0.0, 15.0),
    start_m=st.floats(0.1, 0.5),
    theta_deg=st.floats(-10.0, 10.0),
    speed_rad_s=st.floats(0.2, 1.0),
)
def test_a_rover_on_a_soil_slope_keeps_its_wheels_loaded(
    slope_deg, start_m, theta_deg, speed_rad_s
):
    rise_m = 3.0 * math.tan(math.radians(slope_deg))
    terrain = Terrain((Segment(1.0, 0.0, "soil"), Segment(3.0, rise_m, "soil")), R)
    dyn = Dynamics(MODEL, terrain)
    # both axles on the slope: the hub start_m past its foot plus half a wheelbase
    x_hub = 1.0 + 0.5 * MODEL.wheelbase_m + start_m
    state = dyn.initial_state(np.array([x_hub]), math.radians(theta_deg))
    weight_normal_n = load_robot().weight_n * math.cos(math.radians(slope_deg))
    dt = 0.01
    previous = None
    for k in range(150):
        state, out = dyn.step(state, speed_rad_s, 0.0, dt)
        normal = out.soil_normal_force_n[0]
        if k >= SETTLE_STEPS:
            total = float(normal.sum())
            assert 0.5 * weight_normal_n < total < 2.0 * weight_normal_n, (k, normal)
            assert np.all(normal[previous > 0.0] > 0.0), (k, previous, normal)
        previous = normal
