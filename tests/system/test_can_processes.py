"""``rover-bringup --mock`` as users run it (child processes, the default): the CAN drivers run
outside the mock's process and reach its simulated drives through the CAN hub.

The supervisor reports the hub, ``can_wheels`` (wheel PID, wheel torque) and ``can_body``
(pitch motor, body potentiometer) as processes of their own, none of them the mock's; the hub's
socket in the run's device directory is 0600. Over the hub the wheel drives follow the wheel
PID's velocity targets (CiA 402 RPDO/TPDO at every SYNC): once running, the measured wheel
speeds are the scenario's ``wheel_speed_rad_s`` (config/scenarios/slope_10deg.yaml) within 30 %
(the drives' velocity loop on a slope: a bound on the order of the command itself, not fitted);
the torque estimate (TPDO2 on the wheel torque node's own filtered bus) and the body
potentiometer (CiA 401) are published. SIGINT ends every process with exit 0 and the hub's
socket is gone.
"""

from __future__ import annotations

import os
import signal
import stat
import statistics
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from mock_stack import level
from proctree import alive, children_argv, group_name
from sensor_msgs.msg import JointState

from rover_common.config import config_path, load_yaml
from rover_common.interfaces import (
    BODY_JOINT_STATES,
    DIAGNOSTICS,
    WHEEL_JOINT_STATES,
    WHEEL_TORQUE_ESTIMATE,
)
from rover_common.ros import SENSOR_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]


def _not_ok(diag_msgs: list[DiagnosticArray]) -> dict[str, str]:
    """name -> message of every status whose latest report is not OK (for failure messages)."""
    latest: dict[str, tuple[int, str]] = {}
    for msg in diag_msgs:
        for status in msg.status:
            latest[status.name] = (level(status), status.message)
    return {name: message for name, (lvl, message) in latest.items() if lvl != 0}


def test_can_drivers_in_their_own_processes_drive_the_mock_over_the_hub(ros):
    wheel_speed_rad_s = float(
        load_yaml(config_path("scenarios/slope_10deg.yaml"))["wheel_speed_rad_s"]["value"]
    )
    wheels = ros.collect(JointState, WHEEL_JOINT_STATES, SENSOR_QOS)
    torque = ros.collect(JointState, WHEEL_TORQUE_ESTIMATE, SENSOR_QOS)
    body = ros.collect(JointState, BODY_JOINT_STATES, SENSOR_QOS)
    diags = ros.collect(DiagnosticArray, DIAGNOSTICS)
    proc = subprocess.Popen(
        [sys.executable, "-m", "rover_bringup.bringup", "--mock", "slope_10deg"]
        + ["--duration", "300"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ.copy(),
    )
    names: dict[int, str] = {}
    try:
        deadline = time.monotonic() + 240.0
        line = ""
        while time.monotonic() < deadline and "stack up" not in line:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
        assert "stack up" in line, (proc.poll(), line)
        children = children_argv(proc.pid)
        names = {pid: n for pid, argv in children.items() if (n := group_name(argv))}
        by_group = {n: pid for pid, n in names.items()}
        assert {"can_hub", "mock_hardware", "can_wheels", "can_body"} <= set(by_group), names
        assert len({by_group[n] for n in ("mock_hardware", "can_wheels", "can_body")}) == 3
        hub_argv = children[by_group["can_hub"]]
        socket_path = hub_argv[-1]
        assert stat.S_ISSOCK(os.stat(socket_path).st_mode)
        assert stat.S_IMODE(os.stat(socket_path).st_mode) == 0o600

        # 100 wheel messages after the first one at speed: the loop has run a second
        def rolling() -> list[JointState]:
            start = next(
                (i for i, m in enumerate(wheels) if min(m.velocity, default=0.0) > 0.0), None
            )
            return [] if start is None else wheels[start:]

        assert ros.wait_for(lambda: len(rolling()) > 200 and torque and body, 120.0), (
            len(wheels),
            len(torque),
            len(body),
            wheels[-1].velocity if wheels else None,
            _not_ok(diags),
        )
        steady = rolling()[100:200]
        for joint in range(4):
            speed = statistics.median(m.velocity[joint] for m in steady)
            assert abs(speed - wheel_speed_rad_s) <= 0.3 * wheel_speed_rad_s, (joint, speed)
        assert all(len(m.name) == 4 for m in steady)
        assert len(body[-1].position) == 1
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, (proc.returncode, err[-3000:])
    assert "Traceback" not in err and "exited with" not in err, err[-3000:]
    assert not [pid for pid in names if alive(pid)]  # no orphan, the hub included
    assert not os.path.exists(socket_path)
