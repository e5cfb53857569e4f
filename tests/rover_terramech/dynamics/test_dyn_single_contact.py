"""Axles with one contact (only soil or only rock in reach) move exactly as with the single-contact
model the two-contact step replaced.

Reference: ``data/single_contact_reference.json``, the trajectories of the cases below computed by
the single-contact step (one contact per axle, soil or rock) of the dynamics module. On those
cases an axle never has both contacts in reach, so the two-contact step must reproduce them to
round-off; the cases drive forward (slip > 0 on soil), leaving the skid and backward-travel
branches of the wheel model out.

The reference once held a third case, the rover starting on a 10 deg soil slope; there the old
step released the front soil contact in its third step (0 N, then 49 N) because its active set
never took back a contact that ended a step behind its curve. That case is now covered by the
property of test_dyn_soil_contact.py, not by a trajectory of the old step.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rover_terramech.dynamics.model import Dynamics, load_model
from rover_terramech.dynamics.terrain import Segment, Terrain

REFERENCE = Path(__file__).parent / "data" / "single_contact_reference.json"
R = 0.08
SAMPLE_EVERY = 25
FIELDS = ("normal_force_n", "drawbar_pull_n", "torque_nm", "sinkage_m", "slip")


def _terrain(case: str) -> Terrain:
    if case == "soil_level":
        return Terrain((Segment(4.0, 0.0, "soil"),), R)
    if case == "rock_step_0.05m":  # rigid only: a 0.05 m step with a 30 deg face
        return Terrain(
            (
                Segment(1.0, 0.0, "rock"),
                Segment(0.0866, 0.05, "rock"),
                Segment(2.0, 0.0, "rock"),
            ),
            R,
        )
    raise KeyError(case)


CASES = {
    # case: (hub x at the start [m], body pitch [deg], wheel speed [rad/s], steps, dt [s])
    "soil_level": (1.0, 10.0, 0.5, 150, 0.01),
    "rock_step_0.05m": (0.75, 0.0, 0.5, 300, 0.01),
}


def run_case(case: str) -> dict[str, list]:
    """The case's sampled trajectory: q, u and the wheel outputs every SAMPLE_EVERY steps."""
    x0, theta_deg, speed, steps, dt = CASES[case]
    dyn = Dynamics(load_model(), _terrain(case))
    state = dyn.initial_state(np.array([x0]), math.radians(theta_deg))
    record: dict[str, list] = {"q": [], "u": [], **{f: [] for f in FIELDS}}
    for k in range(1, steps + 1):
        state, out = dyn.step(state, speed, 0.0, dt)
        if k % SAMPLE_EVERY == 0:
            record["q"].append(state.q[0].tolist())
            record["u"].append(state.u[0].tolist())
            for f in FIELDS:
                record[f].append(getattr(out, f)[0].tolist())
    return record


@pytest.mark.parametrize("case", sorted(CASES))
def test_single_contact_cases_are_unchanged(case):
    reference = json.loads(REFERENCE.read_text())[case]
    got = run_case(case)
    for name, values in reference.items():
        np.testing.assert_allclose(
            np.asarray(got[name]), np.asarray(values), rtol=1e-7, atol=1e-9, err_msg=name
        )
