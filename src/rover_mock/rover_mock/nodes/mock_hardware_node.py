"""mock_hardware_node: the rover dynamics on a scenario, playing every device at the wire level.

The core (:mod:`rover_mock.hardware`) hosts the simulated CiA 402 wheel drives, the pitch
drive and the CiA 401 potentiometer module on a python-can bus, and the four Robotous RFT F/T
sensors and the WitMotion IMU on pseudo-terminals (symlinks ``rover_ft_fl`` ... ``rover_ft_rr``,
``rover_imu`` in ``device_dir``), coupled to the dynamics each physics step. The real driver
nodes run against it unchanged: CAN drivers with ``can_interface``/``can_channel`` equal to the
mock's, serial drivers with ``port`` = the mock's symlinks.

CAN transport: python-can's ``virtual`` interface (default) connects buses inside ONE process
only, so the mock and the CAN drivers must run in one process (``rover-bringup --mock`` does
that, with a multi-threaded executor). On a full ROS install with separate processes
(``ros2 launch``), use ``can_interface: socketcan`` and ``can_channel: vcan0`` for the mock and
every CAN driver (``sudo ip link add dev vcan0 type vcan && sudo ip link set up vcan0``).

Physics clock: the wheel drives run cyclic synchronous torque, so the CANopen SYNC that
``wheel_pid_node`` sends every control period IS the sample clock of the wheel loop. The physics
thread therefore advances ``rate_factor x sync_period_s`` of simulated time per SYNC seen on
the bus (one step of the scenario's ``dt_s`` whenever that budget allows): the wheel loop sees a
plant that advances exactly one control period per cycle, however loaded the machine. Without
SYNC for ``sync_timeout_s`` (wheel driver not running) it falls back to the wall clock,
``rate_factor`` simulated seconds per second. A budget that piles up (the machine cannot keep
up) is dropped and counted (``resyncs``), never burst. The dynamics step runs in a worker
process by default (``physics_process``, :mod:`rover_mock.physics`). Until the wheel
driver enables the drives, their holding brakes keep the rover where it stands
(:mod:`rover_mock.hardware`). With ``drive_wheels`` the node also plays the
operator of the scenario: it publishes the scenario's wheel speed on ``/wheels/velocity_cmd``
(20 Hz; 0 rad/s during the first ``drive_delay_s`` of simulated time, so the wheel loop holds the
rover while the body settles). The scenario is *over* when its finishing axle (rear unless
``finish_axle: front``) passes ``finish_x_m`` (the course is *completed*, as rover-sim counts it) or
``duration_s`` of simulated time elapsed: the mock keeps simulating, reports it on /diagnostics,
publishes whether the course was completed on the latched ``/mock/course_completed`` and then
``true`` on the latched ``/mock/completed`` (the end of the scenario, which ends a bringup run).

Lockstep (``lockstep: true``, ``rover-bringup --mock SCENARIO --lockstep``): the mock is the
clock of the stack. It publishes ``/clock`` (rosgraph_msgs/Clock) in steps of ``lockstep_step_s``
of simulated time and every node runs with ``use_sim_time``, so their timers fire on it. Until
the drivers have brought their devices up (wheel drives OPERATION ENABLED, pitch drive and
potentiometer NMT OPERATIONAL, every F/T sensor streaming, ``/imu/data`` heard for the IMU's
first output; with ``lockstep_hold``, rover-bringup has also started every node of the stack
and seen every publisher and subscription of its processes matched, so that no reader misses
the first steps' messages) the time stays at 0 (published again and again, so that every node
hears it before its timers run), and ``lockstep_settle_s`` of wall time longer. Then the
CAN devices' heartbeat consumers, event-timer TPDOs and the drives' heartbeats switch to the
simulated time (CiA 301 §7.2.8.3.2, §7.5.2.35), and for each step to time t:

1. ``/clock`` = t;
2. when t is a multiple of ``sync_period_s``: wait until the simulated drives have answered the
   wheel loop's SYNC of t (its RPDOs applied, TPDOs sent), then, every 0.05 s, the operator's
   wheel command (``drive_wheels``: the wheel loop's next tick uses it);
3. in mode ``controlled``, when t is a multiple of ``lockstep_pitch_period_s``: wait until the
   pitch drive has received two RPDOs, pitch_motor_node's tick and the pitch controller's command
   it forwards (so the controller's tick at t sees the readings up to the step before, never
   those of t, which go out next);
4. heartbeats, consumers and event-timer TPDOs at t; every serial output period due up to t is
   written, and the mock waits until the drivers have read it all (nothing left queued on the
   ptys, :meth:`rover_mock.devices.pty_device.PtyDevice.unread_bytes`);
5. the physics steps up to t;
6. wait until ``/imu/data``, ``/body/joint_states`` and ``/ft/<w>/wrench`` have been published
   for every IMU output, potentiometer TPDO and RFT data frame sent (topic handshake: each
   reading is stamped by its driver before /clock moves on, and the controller's next tick sees
   it);
7. at a multiple of ``sync_period_s``: wait until ``/wheels/torque_estimate`` stamped t has been
   heard (wheel_torque_node publishes each SYNC cycle's estimate; from its first on).

Each wait is bounded by ``lockstep_timeout_s`` of wall time: a missing answer is a fault, named
and counted (``lockstep_missed`` on /diagnostics, WARN, and a log line), and the step goes on.
The wall time between steps is whatever the CPU needs (faster than real time where it can). At
the end of the scenario the simulated time stops (the run ends). The truth topics are stamped
with the simulated time. Without ``lockstep`` the SYNC / wall-clock pacing above applies
(real-time testing).

What the handshakes do not order (topics, CAN and ptys only, no shared objects): the sensor
drivers stamp a reading with the newest /clock their own reader holds at reception
(:class:`rover_driver.nodes.reading_clock.ReadingClock`), so a step's reading is stamped with its
step unless, on a loaded machine, the bytes or frames of step t arrive before its /clock; the
estimator aligns its inputs by these stamps, and the pitch controller's filter steps by them.
Most runs agree within 0.5 % of the range in the rover-report statistics; with a busy core some
differ, the estimator's by up to 7.7 % (tests/system/test_lockstep.py, docs/changelog.md).

With ``bag`` set, :func:`main` starts :class:`rover_mock.nodes.replay_node.ReplayNode` instead
(replay
of the driver-output topics of a rosbag2); this class refuses a non-empty ``bag``.

Topics (test/debug, OUTSIDE the docs/interfaces.md contract; ``rover-bringup --mock --record``
records them):
``/mock/truth/wheel_<w>`` (WrenchStamped, terrain frame as ``/terramech/wheel_<w>``: force.x =
drawbar pull, force.z = normal force, torque.y = resistance torque), ``/mock/truth/joint_states``
(JointState: wheel joints position/velocity/effort = motor shaft torque; ``body_pitch_joint``
position/velocity/effort = worm-gear joint torque), ``/mock/truth/chassis`` (Odometry in a
``world`` pitch plane: hub x, z, chassis orientation REP-103, velocities),
``/mock/truth/contact_angle`` (Float64MultiArray in wheel order [rad]: the inclination of the
contact normal the physics uses under each wheel's axle relative to the chassis, the convention
of ``/terramech/contact_angle``, :func:`rover_mock.sensors.contact_angles`), ``/mock/completed``
and ``/mock/course_completed`` (Bool, reliable, transient local). /diagnostics: ``physics``
(scenario, progress, completed,
overruns) and one status per simulated device (injected faults show there).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any, Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, MultiArrayDimension

from rover_common.config import ConfigError
from rover_common.interfaces import (
    BASE_FRAME,
    BODY_JOINT,
    MOCK_COMPLETED,
    MOCK_COURSE_COMPLETED,
    MOCK_TRUTH_CHASSIS,
    MOCK_TRUTH_CONTACT_ANGLE,
    MOCK_TRUTH_JOINT_STATES,
    ODOM,
    ODOM_FRAME,
    WHEEL_ARRAY_LABEL,
    WHEEL_JOINTS,
    WHEEL_VELOCITY_CMD,
    mock_truth_wheel_topic,
)
from rover_common.ros import (
    COMMAND_QOS,
    ERROR,
    OK,
    SENSOR_QOS,
    WARN,
    Diagnostics,
    accept,
    reject,
)
from rover_driver.nodes.can_node import run_can_node
from rover_mock.hardware import MockHardware
from rover_mock.nodes.mock_lockstep import WHEEL_CMD_PERIOD_S, LockstepMixin, _stamp
from rover_mock.nodes.mock_params import PARAMS
from rover_mock.odometry import SimVisualOdometry, VoReading, VoSettings
from rover_mock.options import (
    FT_LINKS,
    MODES,
    WHEELS,
    MockOptions,
    drive_options,
)
from rover_mock.sensors import Truth

SUMMARY = __doc__.split("\n\n")[0]

#: /mock/completed: latched, so a late subscriber (the bringup) still hears the end of the run.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
TRUTH_DEPTH = 10


class MockHardwareNode(LockstepMixin, Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("mock_hardware_node", **kwargs)
        self.p: dict[str, Any] = {spec.name: spec.declare(self) for spec in PARAMS}
        if self.p["bag"]:
            raise ValueError(
                f"bag: {self.p['bag']!r} is set: replay runs in "
                "rover_mock.nodes.replay_node.ReplayNode "
                "(mock_hardware_node's main() starts it)"
            )
        if self.p["mode"] not in MODES:
            raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {self.p['mode']!r}")
        self.options = MockOptions(
            scenario=self.p["scenario"],
            mode=self.p["mode"],
            soil=self.p["soil"],
            can_interface=self.p["can_interface"],
            can_channel=self.p["can_channel"],
            wheel_node_ids=tuple(int(n) for n in self.p["wheel_node_ids"]),
            pitch_node_id=int(self.p["pitch_node_id"]),
            potentiometer_node_id=int(self.p["potentiometer_node_id"]),
            device_dir=self.p["device_dir"],
            imu_rate_hz=float(self.p["imu_rate_hz"]),
            physics_process=bool(self.p["physics_process"]),
            **drive_options(self.p),
        )
        self.lockstep = bool(self.p["lockstep"])
        self.rate_factor = float(self.p["rate_factor"])
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.started = threading.Event()
        self.overruns = 0  # loop passes that found a backlog of 3 or more physics steps
        self.resyncs = 0  # times the backlog was dropped (far behind: no burst to catch up)
        self.worst_lag_s = 0.0  # largest backlog of simulated time [s]
        self.clock_source = "wall"  # "sync" while the wheel loop's SYNC paces the physics
        self._reported_overruns = (0, 0)
        self.step_cost_s = 0.0
        self._completed_sent = False
        self._stop = threading.Event()
        # Every ROS entity before the simulated devices go on the bus: creating a DDS writer or
        # reader can block for a few hundred ms inside rclpy with the interpreter held while the
        # stack's other processes are being discovered, and the CAN devices' heartbeats and PDOs
        # run on threads of this process (a real drive's do not stop while its host starts up).
        self._init_publishers()
        self.diagnostics = Diagnostics(self)
        if self.p["drive_wheels"]:
            self.cmd_pub = self.create_publisher(Float64MultiArray, WHEEL_VELOCITY_CMD, COMMAND_QOS)
        self.mock = MockHardware(self.options)
        if self.lockstep:  # its devices run on simulated time: the order does not matter there
            self._init_lockstep()
        else:
            self.mock.start_devices()
        self._init_diagnostics()
        self.completed_pub.publish(Bool(data=False))
        self.course_completed_pub.publish(Bool(data=False))
        if self.p["drive_wheels"] and not self.lockstep:
            # lockstep: the commands go out from the physics thread on simulated time
            self.create_timer(WHEEL_CMD_PERIOD_S, self._command_wheels)
        run = self._run_lockstep if self.lockstep else self._run
        self._thread = threading.Thread(target=run, name="mock_physics", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ set-up
    def _init_publishers(self) -> None:
        self.vo = SimVisualOdometry(
            VoSettings(
                float(self.p["vo_rate_hz"]),
                float(self.p["vo_speed_noise_fraction"]),
                float(self.p["vo_speed_noise_floor_m_s"]),
                float(self.p["vo_rate_noise_rad_s"]),
                int(self.p["vo_seed"]),
            )
        )
        self.odom_pub = (
            self.create_publisher(Odometry, ODOM, SENSOR_QOS) if self.vo.settings.enabled else None
        )
        self.completed_pub = self.create_publisher(Bool, MOCK_COMPLETED, LATCHED_QOS)
        self.course_completed_pub = self.create_publisher(Bool, MOCK_COURSE_COMPLETED, LATCHED_QOS)
        self.truth_wheel_pubs = []
        self.truth_joint_pub = self.truth_chassis_pub = self.truth_contact_pub = None
        if self.p["publish_truth"]:
            self.truth_wheel_pubs = [
                self.create_publisher(WrenchStamped, mock_truth_wheel_topic(w), TRUTH_DEPTH)
                for w in WHEELS
            ]
            self.truth_joint_pub = self.create_publisher(
                JointState, MOCK_TRUTH_JOINT_STATES, TRUTH_DEPTH
            )
            self.truth_chassis_pub = self.create_publisher(
                Odometry, MOCK_TRUTH_CHASSIS, TRUTH_DEPTH
            )
            self.truth_contact_pub = self.create_publisher(
                Float64MultiArray, MOCK_TRUTH_CONTACT_ANGLE, TRUTH_DEPTH
            )

    def _init_diagnostics(self) -> None:
        sc = self.mock.scenario
        self.physics_health = self.diagnostics.add("physics", f"scenario {sc.name}")
        o = self.options
        self.drive_health = [
            self.diagnostics.add(f"sim wheel drive {w}", f"CANopen node {n}")
            for w, n in zip(WHEELS, o.wheel_node_ids, strict=True)
        ]
        self.pitch_health = self.diagnostics.add(
            "sim pitch drive", f"CANopen node {o.pitch_node_id}"
        )
        self.pot_health = self.diagnostics.add(
            "sim potentiometer", f"CANopen node {o.potentiometer_node_id}"
        )
        paths = self.mock.device_paths
        self.ft_health = [
            self.diagnostics.add(f"sim F/T {w}", paths[link])
            for w, link in zip(WHEELS, FT_LINKS, strict=True)
        ]
        self.imu_health = self.diagnostics.add("sim IMU", paths["rover_imu"])
        self.bus_health = self.diagnostics.add("sim CAN bus", f"{o.can_interface}:{o.can_channel}")
        for health in self.diagnostics.statuses():
            health.level = OK
        self.diagnostics.on_publish(self._refresh_health)

    @property
    def device_paths(self) -> dict[str, str]:
        """udev basename -> pty symlink (``rover-bringup`` points the serial drivers at them)."""
        return self.mock.device_paths

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params):
        for param in params:
            if param.name == "rate_factor":
                value = param.value
                if (
                    isinstance(value, bool)
                    or not isinstance(value, (int, float))
                    or not (math.isfinite(value) and value > 0.0)
                ):
                    return reject(f"rate_factor: must be a finite number > 0, got {value!r}")
        for param in params:
            if param.name == "rate_factor":
                self.rate_factor = float(param.value)
                self.p["rate_factor"] = self.rate_factor
        return accept()

    # ------------------------------------------------------------------ operator
    def wheel_commands(self) -> tuple[float, ...]:
        """The scenario's wheel speeds at the simulated time (its ``wheel_speed_steps`` schedule,
        :meth:`rover_terramech.sim.scenario.Scenario.wheel_speeds_rad_s`), in the wheel order of
        rover_common.interfaces; 0 during the first ``drive_delay_s`` of simulated time."""
        truth = self.mock.truth
        t = truth.t_s if truth is not None else 0.0
        if t < float(self.p["drive_delay_s"]):
            return (0.0,) * 4
        return tuple(float(v) for v in self.mock.scenario.wheel_speeds_rad_s(t))

    def wheel_command(self) -> float:
        """The fastest of :meth:`wheel_commands` (0: the wheels are not driven yet)."""
        return max(self.wheel_commands())

    def _command_wheels(self) -> None:
        self.cmd_pub.publish(Float64MultiArray(data=list(self.wheel_commands())))

    # ------------------------------------------------------------------ physics thread
    def _budget(self, elapsed_wall_s: float, syncs: int) -> float:
        """Simulated time the clock grants: per SYNC while the wheel loop runs, else wall time."""
        if time.monotonic() - self.mock.last_sync_wall <= float(self.p["sync_timeout_s"]):
            self.clock_source = "sync"
            return syncs * float(self.p["sync_period_s"]) * self.rate_factor
        self.clock_source = "wall"
        return elapsed_wall_s * self.rate_factor

    def _run(self) -> None:
        self.started.set()
        dt = self.mock.dt_s
        max_budget = max(0.5, 10.0 * dt)  # simulated seconds of backlog before dropping it
        budget, last_wall, last_syncs = 0.0, time.monotonic(), self.mock.sync_count
        while not self._stop.is_set():
            now, syncs = time.monotonic(), self.mock.sync_count
            budget += self._budget(now - last_wall, syncs - last_syncs)
            last_wall, last_syncs = now, syncs
            self.worst_lag_s = max(self.worst_lag_s, budget - dt)
            if budget > max_budget:
                self.resyncs += 1
                budget = dt
            elif budget >= 3.0 * dt:
                self.overruns += 1
            while budget >= dt and not self._stop.is_set():
                budget -= dt
                if not self._step_once():
                    return
            self.mock.sync_event.clear()
            wait_s = max(0.001, (dt - budget) / self.rate_factor)
            if self.clock_source == "sync":
                self.mock.sync_event.wait(min(wait_s, 0.05))
            else:
                self._stop.wait(wait_s)

    def _step_once(self) -> bool:
        begin = time.monotonic()
        try:
            truth = self.mock.step()
        except Exception as exc:  # a physics failure must be visible, not kill the thread silently
            self.physics_health.set(ERROR, f"physics step failed: {exc!r}")
            self.get_logger().error(f"physics step failed, simulation stopped: {exc!r}")
            return False
        self.step_cost_s = time.monotonic() - begin
        self._publish_truth(truth)
        return True

    def _publish_truth(self, truth: Truth) -> None:
        if truth.completed and not self._completed_sent:
            self._completed_sent = True
            self.course_completed_pub.publish(
                Bool(data=truth.course_completed)
            )  # first: read at the end
            self.completed_pub.publish(Bool(data=True))
            outcome = (
                "completed"
                if truth.course_completed
                else "ended (duration_s) before the course was completed"
            )
            self.get_logger().info(
                f"scenario {self.mock.scenario.name} {outcome} at t = {truth.t_s:.2f} s "
                f"(rear axle x = {truth.rear_axle_x_m:.3f} m, finish_x_m "
                f"{self.mock.scenario.finish_x_m:.3f} m)"
            )
        stamp = _stamp(self.mock.sim_time_s) if self.lockstep else self.get_clock().now().to_msg()
        if self.odom_pub is not None:
            frame = self.vo.update(truth.t_s, truth.x_m, truth.z_m, truth.chassis_pitch_rad)
            if frame is not None:
                self.odom_pub.publish(_odometry(frame, stamp))
        if self.truth_joint_pub is None:
            return
        for i, pub in enumerate(self.truth_wheel_pubs):
            msg = WrenchStamped()
            msg.header.stamp, msg.header.frame_id = stamp, f"terrain_{WHEELS[i]}"
            msg.wrench.force.x, msg.wrench.force.z = (
                truth.drawbar_pull_n[i],
                truth.normal_force_n[i],
            )
            msg.wrench.torque.y = truth.resistance_torque_nm[i]
            pub.publish(msg)
        joints = JointState()
        joints.header.stamp = stamp
        joints.name = [*WHEEL_JOINTS, BODY_JOINT]
        joints.position = [*truth.wheel_angle_rad, truth.body_pitch_rad]
        joints.velocity = [*truth.wheel_speed_rad_s, truth.body_rate_rad_s]
        joints.effort = [*truth.motor_torque_nm, truth.joint_torque_nm]
        self.truth_joint_pub.publish(joints)
        odom = Odometry()
        odom.header.stamp, odom.header.frame_id, odom.child_frame_id = stamp, "world", BASE_FRAME
        odom.pose.pose.position.x, odom.pose.pose.position.z = truth.x_m, truth.z_m
        half = -0.5 * truth.chassis_pitch_rad  # REP-103 pitch = -beta, quaternion about y
        odom.pose.pose.orientation.y, odom.pose.pose.orientation.w = math.sin(half), math.cos(half)
        odom.twist.twist.linear.x, odom.twist.twist.linear.z = truth.vx_m_s, truth.vz_m_s
        odom.twist.twist.angular.y = -truth.chassis_pitch_rate_rad_s
        self.truth_chassis_pub.publish(odom)
        contact = Float64MultiArray(data=list(truth.contact_angle_rad))
        contact.layout.dim = [
            MultiArrayDimension(label=WHEEL_ARRAY_LABEL, size=len(WHEELS), stride=len(WHEELS))
        ]
        self.truth_contact_pub.publish(contact)

    # ------------------------------------------------------------------ diagnostics
    def _refresh_health(self) -> None:
        truth, mock, sc = self.mock.truth, self.mock, self.mock.scenario
        h = self.physics_health
        h.values.update(
            {
                "scenario": sc.name,
                "mode": self.options.mode,
                "soil": sc.soil_name,
                "rate_factor": f"{self.rate_factor:g}",
                "dt_s": f"{mock.dt_s:g}",
                "steps": str(mock.steps),
                "overruns": str(self.overruns),
                "resyncs": str(self.resyncs),
                "worst_backlog_s": f"{self.worst_lag_s:.3f}",
                "clock": self.clock_source,
                "step_cost_ms": f"{1e3 * self.step_cost_s:.2f}",
                "completed": str(mock.completed),
                "course_completed": str(mock.course_completed),
                "sim_time_s": f"{truth.t_s:.2f}" if truth else "0",
                "progress": f"{truth.progress:.3f}" if truth else "0",
                "x_m": f"{truth.x_m:.3f}" if truth else "",
                "wheel_command_rad_s": f"{self.wheel_command():g}",
            }
        )
        if self.lockstep:
            h.values["lockstep_steps"] = str(self.lockstep_steps)
            h.values["lockstep_waiting_for"] = "; ".join(self.lockstep_waiting_for) or "none"
            h.values["lockstep_missed"] = (
                ", ".join(f"{n}: {c}" for n, c in sorted(self.lockstep_missed.items())) or "none"
            )
        if h.level >= ERROR:
            pass  # a failed physics step stays reported
        elif mock.completed:
            h.set(
                OK,
                "completed"
                if mock.course_completed
                else "ended: duration_s ran out before the course was completed",
            )
        elif self.lockstep and self.lockstep_missed:
            h.set(WARN, f"lockstep: answers missed: {h.values['lockstep_missed']}")
        elif (
            self.overruns,
            self.resyncs,
        ) != self._reported_overruns:  # new ones since the last report
            h.set(
                WARN,
                f"falling behind its clock ({self.clock_source}, x{self.rate_factor:g}): "
                f"{self.overruns} overruns, {self.resyncs} resyncs so far",
            )
        else:
            h.set(OK, "running")
        self._reported_overruns = (self.overruns, self.resyncs)
        faults = mock.faults
        for drive, health in zip(mock.wheel_drives, self.drive_health, strict=True):
            self._drive_status(drive, health, drive.node_id in faults.heartbeat_stopped)
        self._drive_status(
            mock.pitch_drive,
            self.pitch_health,
            mock.pitch_drive.node_id in faults.heartbeat_stopped,
        )
        pot_silent = mock.pot.node_id in faults.heartbeat_stopped
        self.pot_health.values.update({"raw": str(mock.pot.raw())})
        self.pot_health.set(
            WARN if pot_silent else OK,
            "heartbeat stopped (fault injected)" if pot_silent else "simulating",
        )
        for wheel, sensor, health in zip(WHEELS, mock.ft_sensors, self.ft_health, strict=True):
            health.values.update(
                {
                    "frames_sent": str(sensor.frames_sent),
                    "streaming": str(sensor.streaming),
                    "rate_hz": f"{sensor.rate_hz:g}",
                    "bad_commands": str(sensor.bad_commands),
                }
            )
            if wheel in faults.ft_unplugged:
                health.set(WARN, "unplugged (fault injected)")
            else:
                health.set(OK, "streaming" if sensor.streaming else "waiting for the start command")
        if mock.imu is not None:
            self.imu_health.values.update(
                {"cycles": str(mock.imu.cycles), "overrun_bytes": str(mock.imu.overrun_bytes)}
            )
            self.imu_health.set(OK, "streaming")
        self.bus_health.values.update(
            {
                "garbage_frames_injected": str(faults.can_garbage_frames),
                "serial_garbage_bytes_injected": str(faults.serial_garbage_bytes),
            }
        )
        self.bus_health.set(OK, "connected")

    @staticmethod
    def _drive_status(drive, health, heartbeat_stopped: bool) -> None:
        health.values.update(
            {
                "state": drive.state.value,
                "mode": str(drive.mode),
                **{k: str(v) for k, v in drive.counters.items()},
            }
        )
        if heartbeat_stopped:
            health.set(WARN, "heartbeat stopped (fault injected)")
        else:
            health.set(OK, f"{drive.state.value}")

    # ------------------------------------------------------------------ shutdown
    def destroy_node(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.mock.close()
        super().destroy_node()


def _bag_of() -> str:
    """The ``bag`` parameter as ROS resolves it from the command line (-p, --params-file), read by
    a throw-away node of the same name (rclpy is initialised)."""
    probe = Node("mock_hardware_node", automatically_declare_parameters_from_overrides=True)
    try:
        return str(probe.get_parameter("bag").value) if probe.has_parameter("bag") else ""
    finally:
        probe.destroy_node()


def _odometry(frame: VoReading, stamp: Time) -> Odometry:
    """/odom from one visual-odometry frame: the twist of ``base_link`` in ``base_link``
    (REP-105: child_frame_id), its variances; no pose (the estimator reads the twist)."""
    msg = Odometry()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, ODOM_FRAME, BASE_FRAME
    msg.twist.twist.linear.x, msg.twist.twist.linear.z = frame.vx_m_s, frame.vz_m_s
    msg.twist.twist.angular.y = frame.pitch_rate_rad_s
    covariance = [0.0] * 36
    covariance[0] = covariance[7] = covariance[14] = frame.speed_std_m_s**2
    covariance[21] = covariance[28] = covariance[35] = frame.rate_std_rad_s**2
    msg.twist.covariance = covariance
    msg.pose.covariance = [0.0] * 36
    msg.pose.covariance[0] = -1.0  # no pose
    return msg


def _make_node() -> Node:
    if _bag_of():
        from rover_mock.nodes.replay_node import ReplayNode

        return ReplayNode()
    return MockHardwareNode()


def main(argv: Sequence[str] | None = None) -> None:
    """``--help`` without ROS; else the mock (or, with ``bag`` set, the replay) until Ctrl-C /
    SIGTERM.
    A bad parameter (scenario, mode, bag...) exits with status 2 and one line naming it."""
    try:
        run_can_node(_make_node, argv, "mock_hardware_node", __doc__.split("\n\nTopics")[0], PARAMS)
    except (ValueError, ConfigError) as exc:
        print(f"mock_hardware_node: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
