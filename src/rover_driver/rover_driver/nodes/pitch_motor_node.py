"""pitch_motor_node: the worm-gear body pitch motor, a CiA 402 drive in profile velocity mode (3).

``/body/pitch_motor_cmd`` (Float64, rad/s at the motor) is clamped to ±``max_velocity`` (also
written to the drive's max motor speed 0x6080) and sent as target velocity 0x60FF (motor rpm)
with the controlword in RPDO2 (0x300 + id, event-driven) at ``rate_hz``. A zero command, no
command for ``cmd_timeout_s``, or the e-stop de-energise the motor: controlword "shutdown"
(0x0006) takes the drive to READY TO SWITCH ON, power stage off; the self-locking worm gear holds
the body. The drive's TPDOs are set to event-timer transmission (no SYNC needed). On simulated
time (``use_sim_time``, the mock's lockstep) a valid command is also sent at once (RPDO2 is
event-driven, CiA 301 transmission type 255), so the drive holds the command of this period
whichever of the command and the tick comes first; time is the node clock.

``/estop`` true latches the e-stop (reliable + transient local subscription): de-energised until
``~/release_estop`` while ``/estop`` is false, then still until a new command arrives. The
master's heartbeat (``master_node_id``) is sent from the command loop's tick and consumed by the
drive (0x1016; 0x6007 = 3 quick stop on its loss, 0x605A = 6, 0x6085 quick stop deceleration).
A drive fault or loss is ERROR on /diagnostics naming the cause; the drive is brought up again
(with the fault-reset edge) only by ``~/clear_faults``; a drive absent at start is retried with
back-off.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

from std_msgs.msg import Float64

from rover_common.config import FROM_NODE_FILE
from rover_common.interfaces import PITCH_MOTOR_CMD
from rover_common.ros import COMMAND_QOS, ERROR, OK, WARN, ParamSpec, with_node_file_defaults
from rover_driver.canopen import cia402
from rover_driver.canopen.codec import check_node_id
from rover_driver.canopen.constants import RPM_PER_RAD_S
from rover_driver.canopen.drive import Cia402Master, DriveSupervisor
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
    "pitch_motor_node",
    (
        ParamSpec(
            "node_id",
            FROM_NODE_FILE,
            "CANopen node id of the pitch drive",
            read_only=True,
            int_range=(1, 127),
        ),
        ParamSpec(
            "max_velocity",
            FROM_NODE_FILE,
            "speed limit at the motor [rad/s]; commands beyond it are clamped",
            read_only=True,
            float_range=(0.1, 5000.0),
        ),
        ParamSpec(
            "profile_acceleration_rad_s2",
            FROM_NODE_FILE,
            "velocity ramp of the drive (0x6083/0x6084) [rad/s² at the motor]",
            read_only=True,
            float_range=(1.0, 1e6),
        ),
        ParamSpec(
            "rate_hz",
            FROM_NODE_FILE,
            "command rate [Hz]",
            read_only=True,
            float_range=(1.0, 1000.0),
        ),
        ParamSpec(
            "cmd_timeout_s",
            FROM_NODE_FILE,
            "de-energise when no command arrived for this long [s]",
            read_only=True,
            float_range=(0.01, 10.0),
        ),
        ParamSpec(
            "quick_stop_deceleration_rad_s2",
            FROM_NODE_FILE,
            "quick stop ramp written to 0x6085 [rad/s² at the motor]",
            read_only=True,
            float_range=(1.0, 1e6),
        ),
        ParamSpec(
            "tpdo_event_timer_ms",
            FROM_NODE_FILE,
            "event timer of the drive's TPDOs [ms]",
            read_only=True,
            int_range=(1, 1000),
        ),
        *BUS_PARAMS,
        *MASTER_PARAMS,
        *MOTOR_PARAMS,
    ),
)


class PitchMotorNode(CanDriverNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("pitch_motor_node", PARAMS, **kwargs)
        node_id = check_node_id(int(self.p["node_id"]))
        if int(self.p["master_node_id"]) == node_id:
            raise ValueError(f"master_node_id: {node_id} is also the drive's node_id")
        link = self.make_link()
        self.max_rpm = int(math.floor(self.p["max_velocity"] * RPM_PER_RAD_S))
        self.drive = Cia402Master(
            link.network,
            node_id,
            self.drive_constants(),
            mode=cia402.MODE_PROFILE_VELOCITY,
            eds_file=eds_path(self.p["eds_file"], "cia402_drive.eds"),
            heartbeat_period_ms=self.p["heartbeat_period_ms"],
            heartbeat_timeout_s=self.p["heartbeat_timeout_s"],
            sdo_timeout_s=self.p["sdo_timeout_s"],
            tpdo_event_timer_ms=self.p["tpdo_event_timer_ms"],
            max_motor_rpm=self.max_rpm,
            profile_accel_rpm_s=int(self.p["profile_acceleration_rad_s2"] * RPM_PER_RAD_S),
            quick_stop_decel_rpm_s=int(
                round(self.p["quick_stop_deceleration_rad_s2"] * RPM_PER_RAD_S)
            ),
            master_node_id=int(self.p["master_node_id"]),
            master_consumer_time_s=float(self.p["master_consumer_time_s"]),
            backoff=self.drive_backoff(),
            clock=self.clock_s,
        )
        self.health = self.add_health("pitch drive", f"CANopen node {node_id}")
        self.diagnostics.on_publish(self._refresh_health)
        self.command_rad_s = 0.0
        self.command_time = -math.inf
        self.clamped = 0
        self.invalid_commands = 0
        self.commanded_rpm = 0
        self.energised = False
        self.create_subscription(Float64, PITCH_MOTOR_CMD, self._on_cmd, COMMAND_QOS)
        self.setup_master_safety([self.drive])
        self.supervisor = DriveSupervisor(
            link, [self.drive], may_bring_up=lambda: not self.latch.latched
        )
        self.start_when_spinning(self.supervisor.start)
        self.create_timer(1.0 / float(self.p["rate_hz"]), self._tick)

    def _on_cmd(self, msg: Float64) -> None:
        if not math.isfinite(msg.data):
            self.invalid_commands += 1
            self.health.last_error = f"{PITCH_MOTOR_CMD}: not finite ({msg.data!r})"
            return
        self.command_rad_s = msg.data
        self.command_time = self.clock_s()
        if self.sim_time:
            self._send_command()

    @property
    def estop(self) -> bool:
        """The e-stop is latched (motor de-energised)."""
        return self.latch.latched

    def on_estop_released(self) -> None:
        self.command_rad_s, self.command_time = 0.0, -math.inf  # still until a new command

    def limited_rpm(self) -> int:
        limit = float(self.p["max_velocity"])
        command = self.command_rad_s
        if abs(command) > limit:
            self.clamped += 1
            command = math.copysign(limit, command)
        return int(round(command * RPM_PER_RAD_S))

    def _tick(self) -> None:
        self.send_master_heartbeat(self.clock_s())
        reason = self.drive.check_deenergised_ok()
        if reason:
            self.drive.fail(reason)
        self._send_command()

    def _send_command(self) -> None:
        fresh = self.clock_s() - self.command_time <= float(self.p["cmd_timeout_s"])
        rpm = self.limited_rpm() if fresh and not self.estop else 0
        self.energised = rpm != 0
        self.commanded_rpm = rpm
        self.link.guarded(lambda: self.drive.command_velocity(rpm, energise=self.energised))

    def _refresh_health(self) -> None:
        self.health.values.update(self.drive.diagnostics())
        self.health.values.update(
            {
                "commanded_rpm": str(self.commanded_rpm),
                "energised": str(self.energised),
                "clamped_commands": str(self.clamped),
                "invalid_commands": str(self.invalid_commands),
                "estop": str(self.estop),
            }
        )
        self.health.counters["malformed_frames"] = self.link.malformed.get(self.drive.node_id, 0)
        if self.drive.ready:
            self.health.set(OK, "energised" if self.energised else "de-energised")
        elif self.drive.state == "configuring":
            self.health.set(WARN, "configuring")
        else:
            self.health.set(ERROR, self.drive.message)

    def destroy_node(self) -> None:
        self.supervisor.stop()
        self.link.guarded(lambda: self.drive.command_velocity(0, energise=False))
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> None:
    run_can_node(PitchMotorNode, argv, "pitch_motor_node", SUMMARY, PARAMS)


if __name__ == "__main__":
    main()
