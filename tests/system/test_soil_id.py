"""Soil identification end to end, as users run it: ``rover-bringup --mock soil_id_level --soil
NAME --lockstep --record BAG`` (a subprocess) on each set of config/soils.yaml, the estimator on
its configured default soil. The run is the stock manoeuvre (its slip sweep of front/rear
wheel-rate steps) cut to one sweep (20 s simulated). In lockstep the wheel loop sees the same
physics whatever the machine's load: in one process on a busy core the test stack's wheel-speed
loop ran up to ~0.1 s late, and on Toyoura sand the rover then rocked between its axles for the
rest of the run, so no sample was ever steady. From the bag: /terramech/soil_class names the
mock's set within the manoeuvre (and only that set), and the soil fit publishes c, phi and K on
/terramech/soil_estimate (those the window identifies) with intervals that contain the mock's set
(Z_BOUND sigmas: 1 % false failures for the run's values together)."""

from __future__ import annotations

import numpy as np
import pytest
from lockstep_run import run_lockstep, shortened_scenario
from scipy.stats import norm

from rover_bringup.plan import build_parser, make_plan
from rover_common.interfaces import SOIL_CLASS, SOIL_ESTIMATE
from rover_terramech.analysis.bagio import read_bag
from rover_terramech.estimation.soil_id import FIT_PARAMS
from rover_terramech.robot import load_robot
from rover_terramech.wheel.soils import get_soil, soil_names, wheel_params

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(400)]

SCENARIO = "soil_id_level"
#: One sweep of the manoeuvre (its wheel_speed_steps repeat_s): on both sets the class came at
#: 6-8 s and three estimates after it by 17 s of simulated time.
DURATION_S = 20.0
#: Estimates checked after the class: each a fit on a later 2 s period (soil_id.period_s).
ESTIMATES = 3
#: The interval each estimate must hold the mock's value in, in posterior sigmas: a run checks up
#: to ESTIMATES x 3 values, so a per-value 2 sigma (95.4 %) check of a calibrated fit could fail a
#: correct run up to once in three (independent values). Bonferroni, whatever their dependence:
#: each value at a two-sided 1 % / (number of values) level, so a correct run fails at most 1 %
#: of the time (3.26 sigma for 9 values). The 2 sigma coverage itself (>= 90 % of windows) is
#: tested over many windows in tests/rover_terramech/estimation/test_est_soil_id.py.
FAMILY_FALSE_FAILURE = 0.01
#: The soil inputs an estimate may carry (those the window identifies).
CHECKED = ("c", "phi_rad", "K")
Z_BOUND = float(norm.isf(FAMILY_FALSE_FAILURE / (ESTIMATES * len(CHECKED)) / 2.0))


def _estimate(msg) -> dict[str, tuple[float, float]]:
    """label -> (value, 1 sigma) of a soil-estimate message (2 x p, labels in dim[1])."""
    labels = msg.layout.dim[1].label.split(",")
    p = len(labels)
    return {k: (msg.data[i], msg.data[p + i]) for i, k in enumerate(labels)}


def _soil_status(bag_topics: dict) -> dict[str, dict[str, str]]:
    """The estimator's last soil statuses on /diagnostics, by name (for failure messages)."""
    last: dict[str, dict[str, str]] = {}
    for _, msg in bag_topics.get("/diagnostics", []):
        for status in msg.status:
            if "soil" in status.name:
                values = {kv.key: kv.value for kv in status.values}
                last[status.name] = {"message": status.message, **values}
    return last


@pytest.mark.parametrize("soil", soil_names())
def test_soil_class_and_fit_name_the_mocks_soil(tmp_path, soil):
    scenario = shortened_scenario(SCENARIO, tmp_path, DURATION_S)
    args = ("--soil", soil)
    # the estimator's own soil stays the configured default, whatever the mock drives on
    plan = make_plan(
        build_parser().parse_args(["--mock", str(scenario), *args]), device_dir="/tmp/x"
    )
    params = {spec.node_name: values for spec, values in plan.nodes}
    assert params["mock_hardware_node"]["soil"] == soil
    assert params["terramech_estimator_node"]["soil"] == get_soil(None).name
    bag = tmp_path / "bag"
    run_lockstep(scenario, bag, 0, *args)
    topics = read_bag(bag)
    diag = _soil_status(topics)
    # the receive time of each class and estimate: simulated (the bag is on /clock)
    classes = [(t, m.data) for t, m in topics.get(SOIL_CLASS, [])]
    assert classes, ("no /terramech/soil_class", diag)
    assert classes[0][0] <= DURATION_S, classes
    # the first decisive class, and the one it holds, are the mock's soil
    assert [c for _, c in classes] == [soil], classes
    fits = [(t, m) for t, m in topics.get(SOIL_ESTIMATE, []) if t > classes[0][0]]
    assert len(fits) >= ESTIMATES, (f"{len(fits)} soil estimates after the class", diag)
    truth = wheel_params(get_soil(soil), load_robot())
    labels = {FIT_PARAMS[n][0]: n for n in CHECKED}
    for t_s, msg in fits[:ESTIMATES]:
        assert t_s <= DURATION_S + 1e-6
        got = _estimate(msg)
        # the identified inputs only (posterior std <= soil_id.max_std_ratio of the prior's)
        assert got and set(got) <= set(labels), got
        for label, (value, std) in got.items():
            name = labels[label]
            assert np.isfinite(std) and std > 0.0, (name, got)
            assert abs(value - getattr(truth, name)) <= Z_BOUND * std, (
                name,
                getattr(truth, name),
                got,
            )
