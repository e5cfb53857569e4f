"""wheel_pid_node: the four wheel velocity loops on CiA 402 drives in cyclic synchronous torque.

Each control period (``rate_hz``, default 100 Hz) the node, for every wheel (order fl, fr, rl, rr):
reads the latest velocity actual 0x606C (TPDO2, sent by the drive on the previous SYNC), runs the
velocity PID (:mod:`rover_driver.control.pid`), writes controlword + target torque 0x6071 (per
mille of
the rated torque 0x6076) in RPDO1, then sends one SYNC, on which the drives apply the RPDOs and
answer with TPDO1/TPDO2 (PDO layout: :mod:`rover_driver.canopen.drive`).

Setpoints: ``/wheels/velocity_cmd`` (Float64MultiArray, 4 wheel rates [rad/s]) or ``/cmd_vel``
(TwistStamped) by skid-steer over the axle track; ``/wheels/velocity_cmd`` wins while fresh.
Every wheel setpoint is clamped to ±``max_wheel_speed_rad_s``; a non-finite command (also a
``/cmd_vel`` whose skid-steer overflows to inf) is rejected (the previous valid command stays);
both are counted on /diagnostics.

Safety:
- no valid command for ``cmd_timeout_s`` (or none yet): speed setpoint 0 through the PID (the
  rover holds, also on a slope);
- ``/estop`` true: every drive gets the CiA 402 "quick stop" command (controlword 0x0002) and
  stays in QUICK STOP ACTIVE (0x605A = 6), integrators reset; latched until ``~/release_estop``
  while ``/estop`` is false, then enable operation (transition 16) and speed 0 until a new
  command arrives;
- the master's own heartbeat (``master_node_id``, ``master_heartbeat_period_s``) is sent from
  this loop's tick; each drive consumes it (0x1016, ``master_consumer_time_s``) and quick-stops
  (0x6007 = 3) when this loop stops;
- a drive fault (EMCY, statusword FAULT) or loss (heartbeat timeout, SDO failure, bus-off) is
  ERROR on /diagnostics naming the cause, and EVERY drive is sent quick stop + zero torque (the
  rover stops and holds as a whole, as it does while a drive is not up yet); the lost drive is
  brought up again (with the fault-reset edge) only by ``~/clear_faults``. A drive absent at
  start is retried with back-off by a background thread.

This node is the only CANopen master on the bus (it sends NMT, SDO, RPDOs and SYNC);
``wheel_torque_node`` only listens to the TPDO2 frames.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any, Sequence

import numpy as np
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from rover_common.config import FROM_NODE_FILE
from rover_common.interfaces import (
    CMD_VEL,
    WHEEL_JOINT_STATES,
    WHEEL_JOINTS,
    WHEEL_ORDER,
    WHEEL_VELOCITY_CMD,
)
from rover_common.ros import (
    COMMAND_QOS,
    ERROR,
    OK,
    SENSOR_QOS,
    WARN,
    ParamSpec,
    with_node_file_defaults,
)
from rover_driver.canopen import cia402
from rover_driver.canopen.codec import check_node_id
from rover_driver.canopen.drive import LOST, READY, Cia402Master, DriveSupervisor
from rover_driver.control.pid import PidGains, VelocityPid
from rover_driver.control.skid_steer import clamp_wheel_speeds, wheel_speeds
from rover_driver.nodes.can_node import (
    BUS_PARAMS,
    MASTER_PARAMS,
    MOTOR_PARAMS,
    CanDriverNode,
    eds_path,
    run_can_node,
)

SUMMARY = __doc__.split("\n\n")[0]

PARAMS: tuple[ParamSpec, ...] = with_node_file_defaults(
    "wheel_pid_node",
    (
        ParamSpec(
            "node_ids",
            FROM_NODE_FILE,
            "CANopen node ids of the wheel drives, wheel order fl, fr, rl, rr",
            read_only=True,
        ),
        ParamSpec(
            "rate_hz",
            FROM_NODE_FILE,
            "velocity loop and SYNC rate [Hz]",
            read_only=True,
            float_range=(1.0, 1000.0),
        ),
        ParamSpec(
            "kp", FROM_NODE_FILE, "proportional gain [N·m per rad/s]", float_range=(0.0, 1000.0)
        ),
        ParamSpec("ki", FROM_NODE_FILE, "integral gain [N·m per rad]", float_range=(0.0, 10000.0)),
        ParamSpec(
            "kd",
            FROM_NODE_FILE,
            "derivative gain on the measurement [N·m·s per rad/s]",
            float_range=(0.0, 100.0),
        ),
        ParamSpec(
            "torque_limit_nm",
            FROM_NODE_FILE,
            "wheel-shaft torque limit of the PID output [N·m]",
            read_only=True,
            float_range=(0.01, 1000.0),
        ),
        ParamSpec(
            "max_wheel_speed_rad_s",
            FROM_NODE_FILE,
            "every wheel setpoint is clamped to ± this [rad/s at the wheel]",
            read_only=True,
            float_range=(0.01, 1000.0),
        ),
        ParamSpec(
            "quick_stop_deceleration_rad_s2",
            FROM_NODE_FILE,
            "quick stop ramp written to 0x6085 [rad/s² at the wheel]",
            read_only=True,
            float_range=(0.1, 10000.0),
        ),
        ParamSpec(
            "cmd_timeout_s",
            FROM_NODE_FILE,
            "speed setpoint 0 when no command arrived for this long [s]",
            read_only=True,
            float_range=(0.01, 10.0),
        ),
        ParamSpec(
            "axle_track_m",
            FROM_NODE_FILE,
            "axle track for skid-steer of /cmd_vel [m] (paper Table 1)",
            read_only=True,
            float_range=(0.01, 10.0),
        ),
        ParamSpec(
            "wheel_radius_m",
            FROM_NODE_FILE,
            "wheel radius for skid-steer of /cmd_vel [m] (paper Table 1)",
            read_only=True,
            float_range=(0.001, 10.0),
        ),
        *BUS_PARAMS,
        *MASTER_PARAMS,
        *MOTOR_PARAMS,
    ),
)


class WheelPidNode(CanDriverNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("wheel_pid_node", PARAMS, **kwargs)
        node_ids = [check_node_id(int(n)) for n in self.p["node_ids"]]
        if len(node_ids) != 4 or len(set(node_ids)) != 4:
            raise ValueError(
                f"node_ids: need 4 distinct ids in wheel order fl, fr, rl, rr, got {node_ids}"
            )
        if int(self.p["master_node_id"]) in node_ids:
            raise ValueError(
                f"master_node_id: {self.p['master_node_id']} is also a drive's id ({node_ids})"
            )
        self.period_s = 1.0 / float(self.p["rate_hz"])
        constants = self.drive_constants()
        link = self.make_link()
        eds = eds_path(self.p["eds_file"], "cia402_drive.eds")
        torque_limit_pm = min(
            1000,
            int(
                math.ceil(
                    1000.0
                    * constants.wheel_torque_to_motor_nm(self.p["torque_limit_nm"])
                    / constants.rated_torque_nm
                )
            ),
        )
        self.drives = [
            Cia402Master(
                link.network,
                node_id,
                constants,
                mode=cia402.MODE_CYCLIC_SYNC_TORQUE,
                eds_file=eds,
                heartbeat_period_ms=self.p["heartbeat_period_ms"],
                heartbeat_timeout_s=self.p["heartbeat_timeout_s"],
                sdo_timeout_s=self.p["sdo_timeout_s"],
                max_torque_per_mille=max(1, torque_limit_pm),
                quick_stop_decel_rpm_s=int(
                    round(
                        constants.wheel_rad_s_to_motor_rpm(self.p["quick_stop_deceleration_rad_s2"])
                    )
                ),
                master_node_id=int(self.p["master_node_id"]),
                master_consumer_time_s=float(self.p["master_consumer_time_s"]),
                backoff=self.drive_backoff(),
                clock=self.clock_s,
            )
            for node_id in node_ids
        ]
        self.pids = [VelocityPid(self._gains()) for _ in WHEEL_ORDER]
        self.health = [
            self.add_health(f"wheel {w} drive", f"CANopen node {n}")
            for w, n in zip(WHEEL_ORDER, node_ids, strict=True)
        ]
        self.loop_health = self.add_health("velocity loop")
        self._lock = threading.Lock()
        self._wheel_cmd: list[float] | None = None
        self._wheel_cmd_time = -math.inf
        self._twist_cmd: list[float] | None = None
        self._twist_cmd_time = -math.inf
        self.last_command_wall = (
            0.0  # time.time() of the last accepted command (tests, diagnostics)
        )
        self.estop_wall = 0.0
        self.release_time = -math.inf  # commands older than the last e-stop release are ignored
        self.cycle = 0
        self.torques_nm = [0.0] * 4
        self.invalid_commands = 0
        self.non_finite_commands = 0
        self.clamped_commands = 0
        self._periods: list[float] = []
        self._last_tick: float | None = None
        self.safe_reason = "no command yet"
        self.create_subscription(
            Float64MultiArray, WHEEL_VELOCITY_CMD, self._on_wheel_cmd, COMMAND_QOS
        )
        self.create_subscription(TwistStamped, CMD_VEL, self._on_cmd_vel, COMMAND_QOS)
        self.setup_master_safety(self.drives)
        self.joint_pub = self.create_publisher(JointState, WHEEL_JOINT_STATES, SENSOR_QOS)
        self.diagnostics.on_publish(self._refresh_health)
        self.supervisor = DriveSupervisor(
            link, self.drives, may_bring_up=lambda: not self.latch.latched
        )
        self.start_when_spinning(self.supervisor.start)
        self.timer = self.create_timer(self.period_s, self._tick)

    def _gains(self) -> PidGains:
        return PidGains(self.p["kp"], self.p["ki"], self.p["kd"], self.p["torque_limit_nm"])

    # --- parameters ---------------------------------------------------------------------
    def validate_parameter(self, name: str, value: Any) -> str | None:
        if name in ("kp", "ki", "kd") and not (isinstance(value, (int, float)) and value >= 0.0):
            return f"{name}: must be >= 0, got {value!r}"
        return None

    def on_parameter_changed(self, name: str, value: Any) -> None:
        if name in ("kp", "ki", "kd"):
            gains = self._gains()
            for pid in self.pids:
                pid.gains = gains

    # --- commands -----------------------------------------------------------------------
    def _limited(self, values: list[float]) -> list[float]:
        limited, clamped = clamp_wheel_speeds(values, float(self.p["max_wheel_speed_rad_s"]))
        self.clamped_commands += int(clamped)
        return limited

    def _on_wheel_cmd(self, msg: Float64MultiArray) -> None:
        values = list(msg.data)
        if len(values) != 4:
            self.invalid_commands += 1
            self.loop_health.last_error = f"{WHEEL_VELOCITY_CMD}: need 4 values, got {values}"
            return
        if not all(math.isfinite(v) for v in values):
            self.non_finite_commands += 1
            self.loop_health.last_error = f"{WHEEL_VELOCITY_CMD}: not finite: {values}"
            return
        values = self._limited(values)
        with self._lock:
            self._wheel_cmd, self._wheel_cmd_time = values, self.clock_s()
        self.last_command_wall = time.time()

    def _on_cmd_vel(self, msg: TwistStamped) -> None:
        try:
            values = wheel_speeds(
                msg.twist.linear.x,
                msg.twist.angular.z,
                self.p["axle_track_m"],
                self.p["wheel_radius_m"],
            )
        except ValueError as exc:  # non-finite twist, or wheel rates overflowing to inf
            self.non_finite_commands += 1
            self.loop_health.last_error = f"{CMD_VEL}: {exc}"
            return
        values = self._limited(values)
        with self._lock:
            self._twist_cmd, self._twist_cmd_time = values, self.clock_s()
        self.last_command_wall = time.time()

    def on_estop_latched(self) -> None:
        self.estop_wall = time.time()
        for pid in self.pids:
            pid.reset()

    def on_estop_released(self) -> None:
        with self._lock:
            self.release_time = self.clock_s()
        for pid in self.pids:
            pid.reset()

    @property
    def estop(self) -> bool:
        """The e-stop is latched (quick stop on every drive)."""
        return self.latch.latched

    def _fresh(self, stamp: float, now: float) -> bool:
        """A command received within ``cmd_timeout_s`` and after the last e-stop release."""
        return stamp > self.release_time and now - stamp <= float(self.p["cmd_timeout_s"])

    def setpoints(self, now: float) -> list[float] | None:
        """Active wheel setpoints [rad/s]: the fresh command, zero speed when there is none (or
        none since the last e-stop release), or None while the e-stop is latched (quick stop)."""
        if self.latch.latched:
            self.safe_reason = "e-stop latched"
            return None
        held = self._held_by_a_drive()
        if held:
            self.safe_reason = held
            return None
        with self._lock:
            for command, stamp in (
                (self._wheel_cmd, self._wheel_cmd_time),
                (self._twist_cmd, self._twist_cmd_time),
            ):
                if command is not None and self._fresh(stamp, now):
                    return command
        self.safe_reason = "command timeout" if self.last_command_wall else "no command yet"
        return [0.0] * len(WHEEL_ORDER)

    def _held_by_a_drive(self) -> str | None:
        """Why every wheel is held in quick stop because of one drive, or None: a lost or faulted
        drive (latched until ``~/clear_faults``) or one not brought up yet. The rover stops and
        holds as a whole; it never drives on with a wheel missing."""
        for wheel, drive in zip(WHEEL_ORDER, self.drives, strict=True):
            if drive.state == LOST:
                return f"wheel {wheel} drive lost ({drive.message}): held until ~/clear_faults"
            if drive.state != READY:
                return f"wheel {wheel} drive not up ({drive.state})"
        return None

    # --- control loop -----------------------------------------------------------------------
    def _tick(self) -> None:
        now = self.clock_s()
        if self._last_tick is not None:
            self._periods.append(now - self._last_tick)
            del self._periods[:-1000]
        self._last_tick = now
        self.cycle += 1
        self.send_master_heartbeat(now)
        # from the second tick: before this loop's first SYNC no drive owes a TPDO2 (on simulated
        # time the bring-up may end long before the first tick)
        for drive in self.drives if self.cycle > 1 else ():
            reason = drive.check()
            if reason:
                drive.fail(reason)
        setpoints = self.setpoints(now)
        quick_stop = setpoints is None
        for i, (drive, pid) in enumerate(zip(self.drives, self.pids, strict=True)):
            if setpoints is None or not drive.operation_enabled:
                pid.reset()
                torque = 0.0
            else:
                torque = pid.update(setpoints[i], drive.wheel_velocity_rad_s(), self.period_s)
            self.torques_nm[i] = torque
            self.link.guarded(lambda d=drive, t=torque: d.command_torque(t, quick_stop=quick_stop))
        self.link.guarded(self.link.network.sync.transmit)
        for drive in self.drives:
            drive.note_sync()
        self._publish_joint_states()

    def _publish_joint_states(self) -> None:
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(WHEEL_JOINTS)
        msg.position = [d.wheel_position_rad() for d in self.drives]
        msg.velocity = [d.wheel_velocity_rad_s() for d in self.drives]
        msg.effort = list(self.torques_nm)
        self.joint_pub.publish(msg)

    def period_stats(self) -> dict[str, float]:
        periods = np.array(self._periods[-1000:]) if self._periods else np.array([self.period_s])
        jitter = np.abs(periods - self.period_s)
        return {
            "rate_hz": 1.0 / float(np.mean(periods)),
            "jitter_p50_ms": 1e3 * float(np.percentile(jitter, 50)),
            "jitter_p99_ms": 1e3 * float(np.percentile(jitter, 99)),
        }

    def _refresh_health(self) -> None:
        for drive, health in zip(self.drives, self.health, strict=True):
            health.values.update(drive.diagnostics())
            health.counters["malformed_frames"] = self.link.malformed.get(drive.node_id, 0)
            if drive.ready:
                health.set(OK, drive.message)
            elif drive.state == "configuring":
                health.set(WARN, "configuring")
            else:
                health.set(ERROR, drive.message)
        stats = self.period_stats()
        self.loop_health.values.update({k: f"{v:.3f}" for k, v in stats.items()})
        self.loop_health.counters.update(
            {
                "invalid_commands": self.invalid_commands,
                "non_finite_commands": self.non_finite_commands,
                "clamped_commands": self.clamped_commands,
            }
        )
        self.loop_health.values["max_wheel_speed_rad_s"] = f"{self.p['max_wheel_speed_rad_s']:g}"
        self.loop_health.values["cycles"] = str(self.cycle)
        now = self.clock_s()
        active = not self.latch.latched and any(
            cmd is not None and self._fresh(stamp, now)
            for cmd, stamp in (
                (self._wheel_cmd, self._wheel_cmd_time),
                (self._twist_cmd, self._twist_cmd_time),
            )
        )
        self.loop_health.values["torque_nm"] = ", ".join(f"{t:.3f}" for t in self.torques_nm)
        if active:
            self.loop_health.set(OK, "tracking setpoints")
        elif self.latch.latched:
            self.loop_health.set(WARN, "quick stop: e-stop latched")
        else:
            self.loop_health.set(OK, f"speed setpoint 0: {self.safe_reason}")

    def destroy_node(self) -> None:
        self.supervisor.stop()
        for drive in self.drives:
            self.link.guarded(lambda d=drive: d.command_torque(0.0, quick_stop=True))
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> None:
    run_can_node(WheelPidNode, argv, "wheel_pid_node", SUMMARY, PARAMS)


if __name__ == "__main__":
    main()
