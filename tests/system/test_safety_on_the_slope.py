"""Safe state on the mock stack, on the 10 deg slope of ``slope_10deg``: the real drivers against
the simulated CiA 402 drives (CANopen frames on a virtual bus), the mock's dynamics underneath.

- e-stop: every wheel drive goes to QUICK STOP ACTIVE, decelerates and holds zero speed, so the
  rover comes to rest on the slope and does not roll back while the e-stop is latched; ``/estop``
  false alone does not release it, ``~/release_estop`` does, and the rover climbs again;
- master hang: the wheel master's loop stops (its heartbeat with it), the drives' heartbeat
  consumer (0x1016) expires and the abort connection option (0x6007 = quick stop) holds the rover;
- drive fault: an over-current EMCY latches the drive in FAULT, named on /diagnostics, until
  ``~/clear_faults``.

Times are judged on the mock's simulated clock (its truth), so a loaded machine that runs the
mock slower than real time does not change the verdict; wall-clock waits only bound the test.
"""

from __future__ import annotations

import pytest
from can_fixtures import trigger
from diagnostic_msgs.msg import DiagnosticArray
from mock_stack import Stack, climb_scenario, climbing, latest_status, level
from std_msgs.msg import Bool

from rover_common.health import ERROR
from rover_common.interfaces import DIAGNOSTICS, ESTOP
from rover_common.ros import LATCHED_QOS
from rover_driver.canopen import cia402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REST_SPEED_M_S = 0.01  # "at rest": chassis speed below this
STOP_WITHIN_S = 1.0  # simulated seconds from the e-stop to rest
#: held, not rolling back: the mean backward speed over the hold stays under a quarter of the
#: at-rest speed (held wheels on a soft-soil slope may creep as the soil under them shears;
#: a freewheeling rover rolls back at tenths of a metre per second there)
MAX_CREEP_M_S = REST_SPEED_M_S / 4


def climbing_stack(ros, tmp_path) -> Stack:
    """The mock and the drivers on the slope, the mock's operator commanding the climb."""
    scenario = climb_scenario(tmp_path)
    stack = Stack(ros, tmp_path, scenario, mode="uncontrolled", mock_params={"drive_wheels": True})
    assert stack.wait_drives(60.0), "wheel drives never enabled"
    assert climbing(ros, stack), "the rover does not climb"
    return stack


def sample_until(ros, stack: Stack, t_end_s: float, timeout_s: float) -> list[tuple]:
    """(t, x, vx, wheel speeds, drive states) of the mock's truth until its simulated time
    reaches ``t_end_s`` (the last two for failure messages)."""
    samples: list[tuple] = []

    def record() -> bool:
        truth = stack.mock.truth
        if not samples or truth.t_s > samples[-1][0]:
            states = tuple(d.state.name for d in stack.mock.wheel_drives)
            speeds = tuple(round(w, 4) for w in truth.wheel_speed_rad_s)
            samples.append((truth.t_s, truth.x_m, truth.vx_m_s, speeds, states))
        return truth.t_s >= t_end_s

    assert ros.wait_for(record, timeout_s, period_s=0.005), f"sim time did not reach {t_end_s}"
    return samples


def assert_held(samples: list[tuple], since_s: float) -> None:
    """At rest from ``since_s`` on, and no roll-back below where it came to rest."""
    held = [s for s in samples if s[0] >= since_s]
    assert held, "no samples after the stop"
    i = max(range(len(held)), key=lambda k: abs(held[k][2]))
    around = held[max(0, i - 3) : i + 3]  # the fastest sample and its neighbours
    assert abs(held[i][2]) < REST_SPEED_M_S, (since_s, held[0], held[-1], around)
    duration_s = held[-1][0] - held[0][0]
    roll_back_m = held[0][1] - min(s[1] for s in held)
    assert roll_back_m < MAX_CREEP_M_S * duration_s, (roll_back_m, duration_s)


QUICK = cia402.State.QUICK_STOP_ACTIVE


def all_quick_stopped(stack: Stack) -> bool:
    return all(d.state is QUICK for d in stack.mock.wheel_drives)


def estop(ros, value: bool):
    """Publish ``/estop`` (reliable, transient local) and return the publisher."""
    publisher = ros.publisher(Bool, ESTOP, LATCHED_QOS)
    publisher.publish(Bool(data=value))
    return publisher


def test_estop_latches_until_released(ros, tmp_path):
    stack = climbing_stack(ros, tmp_path)
    publisher = estop(ros, True)
    assert ros.wait_for(lambda: all_quick_stopped(stack), 10.0), [
        d.state for d in stack.mock.wheel_drives
    ]
    # /estop false does not release the latch
    publisher.publish(Bool(data=False))
    sample_until(ros, stack, stack.mock.truth.t_s + 2.0, 30.0)
    assert all_quick_stopped(stack)
    # the operator releases it: the drives are enabled again and the rover climbs on
    assert trigger(ros, "/wheel_pid_node/release_estop").success
    assert trigger(ros, "/pitch_motor_node/release_estop").success
    assert stack.wait_drives(30.0), [d.state for d in stack.mock.wheel_drives]
    assert climbing(ros, stack), "no climb after release"


def test_estop_holds_the_rover_on_the_slope(ros, tmp_path):
    stack = climbing_stack(ros, tmp_path)
    t_stop = stack.mock.truth.t_s
    publisher = estop(ros, True)
    assert ros.wait_for(lambda: all_quick_stopped(stack), 10.0)
    samples = sample_until(ros, stack, t_stop + STOP_WITHIN_S + 4.0, 60.0)
    assert_held(samples, t_stop + STOP_WITHIN_S)
    publisher.publish(Bool(data=False))  # still latched: still held
    samples = sample_until(ros, stack, stack.mock.truth.t_s + 2.0, 30.0)
    assert_held(samples, samples[0][0])


def test_release_is_refused_while_estop_is_true(ros, tmp_path):
    stack = climbing_stack(ros, tmp_path)
    estop(ros, True)
    assert ros.wait_for(lambda: all_quick_stopped(stack), 10.0)
    response = trigger(ros, "/wheel_pid_node/release_estop")
    assert not response.success and response.message
    assert all_quick_stopped(stack)


def hang_the_master(ros, stack: Stack) -> float:
    """Stop the wheel master's executor (a hung process); the simulated time the drives were
    all in quick stop. Asserts that it is within the consumer time (+2 heartbeat periods)."""
    p = stack.wheel_pid.p
    bound_s = float(p["master_consumer_time_s"]) + 2 * float(p["master_heartbeat_period_s"])
    ros.hang(stack.wheel_pid)
    t_hang = stack.mock.truth.t_s
    assert ros.wait_for(lambda: all_quick_stopped(stack), bound_s + 5.0, 0.002), [
        d.state for d in stack.mock.wheel_drives
    ]
    t_quick = stack.mock.truth.t_s
    assert t_quick - t_hang <= bound_s + 0.1, (t_hang, t_quick, bound_s)
    return t_quick


def test_master_hang_puts_the_drives_in_quick_stop(ros, tmp_path):
    stack = climbing_stack(ros, tmp_path)
    t_quick = hang_the_master(ros, stack)
    sample_until(ros, stack, t_quick + 3.0, 60.0)
    assert all_quick_stopped(stack)


def test_after_a_master_hang_the_rover_holds(ros, tmp_path):
    stack = climbing_stack(ros, tmp_path)
    t_quick = hang_the_master(ros, stack)
    samples = sample_until(ros, stack, t_quick + STOP_WITHIN_S + 3.0, 60.0)
    assert all_quick_stopped(stack)
    assert_held(samples, t_quick + STOP_WITHIN_S)


def test_a_drive_fault_latches_until_clear_faults(ros, tmp_path):
    stack = climbing_stack(ros, tmp_path)
    diags = ros.collect(DiagnosticArray, DIAGNOSTICS)
    faulty = stack.mock.wheel_drives[2]
    stack.mock.inject_drive_fault(faulty.node_id, 0x2310)

    def named_error() -> bool:
        status = latest_status(diags, "wheel rl drive")
        return status is not None and level(status) == ERROR and "0x2310" in status.message

    assert ros.wait_for(named_error, 10.0), latest_status(diags, "wheel rl drive")
    # latched: it stays in FAULT with no operator action
    sample_until(ros, stack, stack.mock.truth.t_s + 3.0, 30.0)
    assert faulty.state is cia402.State.FAULT
    assert named_error()
    assert trigger(ros, "/wheel_pid_node/clear_faults").success
    assert ros.wait_for(lambda: faulty.enabled, 30.0), faulty.state
