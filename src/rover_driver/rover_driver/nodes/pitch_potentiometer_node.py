"""pitch_potentiometer_node: body pitch θ_p from a potentiometer on a CiA 401 analogue input.

The I/O module's analogue input 0x6401 sub ``analogue_input`` (INTEGER16) is mapped to TPDO1
(0x180 + id) with an event timer; each sample is mapped to θ_p by the two-point calibration
(:mod:`rover_driver.control.potentiometer`) and published on ``/body/joint_states``
(``body_pitch_joint``). A raw value outside [calibration.valid_raw_min, valid_raw_max] is a
fault: counted, reported as ERROR on /diagnostics, and not published. The calibration is read
from the params file at start and refused at runtime (read-only parameters). Malformed CAN frames
are counted (per node id) and dropped.
"""

from __future__ import annotations

import math
import time
from typing import Any, Sequence

from sensor_msgs.msg import JointState

from rover_common.config import FROM_NODE_FILE
from rover_common.health import RateMeter
from rover_common.interfaces import BODY_JOINT, BODY_JOINT_STATES
from rover_common.ros import ERROR, OK, SENSOR_QOS, WARN, ParamSpec, with_node_file_defaults
from rover_driver.canopen.cia401 import Cia401Master
from rover_driver.canopen.codec import check_node_id
from rover_driver.canopen.drive import DriveSupervisor
from rover_driver.control.potentiometer import PotCalibration
from rover_driver.nodes.can_node import BUS_PARAMS, CanDriverNode, eds_path, run_can_node
from rover_driver.nodes.reading_clock import ReadingClock

SUMMARY = __doc__.split("\n\n")[0]

PARAMS: tuple[ParamSpec, ...] = with_node_file_defaults(
    "pitch_potentiometer_node",
    (
        ParamSpec(
            "node_id",
            FROM_NODE_FILE,
            "CANopen node id of the CiA 401 I/O module",
            read_only=True,
            int_range=(1, 127),
        ),
        ParamSpec(
            "analogue_input",
            FROM_NODE_FILE,
            "analogue input channel (0x6401 subindex)",
            read_only=True,
            int_range=(1, 2),
        ),
        ParamSpec(
            "tpdo_event_timer_ms",
            FROM_NODE_FILE,
            "event timer of TPDO1 [ms] (sample period)",
            read_only=True,
            int_range=(1, 1000),
        ),
        *(
            ParamSpec(f"calibration.{key}", FROM_NODE_FILE, description, read_only=True)
            for key, description in (
                ("raw_1", "raw count at calibration point 1"),
                ("theta_1_deg", "body pitch at calibration point 1 [deg]"),
                ("raw_2", "raw count at calibration point 2"),
                ("theta_2_deg", "body pitch at calibration point 2 [deg]"),
                ("valid_raw_min", "lowest plausible raw count; below is a fault"),
                ("valid_raw_max", "highest plausible raw count; above is a fault"),
            )
        ),
        *[spec for spec in BUS_PARAMS if spec.name != "heartbeat_period_ms"],
        ParamSpec(
            "heartbeat_period_ms",
            FROM_NODE_FILE,
            "heartbeat producer time written to 0x1017 [ms]",
            read_only=True,
            int_range=(10, 1000),
        ),
    ),
)

CAL_KEYS = ("raw_1", "theta_1_deg", "raw_2", "theta_2_deg", "valid_raw_min", "valid_raw_max")


def calibration_from(values: dict[str, Any]) -> PotCalibration:
    c = {k: float(values[f"calibration.{k}"]) for k in CAL_KEYS}
    return PotCalibration(
        c["raw_1"],
        math.radians(c["theta_1_deg"]),
        c["raw_2"],
        math.radians(c["theta_2_deg"]),
        c["valid_raw_min"],
        c["valid_raw_max"],
    )


class PitchPotentiometerNode(CanDriverNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("pitch_potentiometer_node", PARAMS, **kwargs)
        node_id = check_node_id(int(self.p["node_id"]))
        self.calibration = calibration_from(self.p)
        link = self.make_link()
        self.health = self.add_health(
            "potentiometer", f"CANopen node {node_id} AI{self.p['analogue_input']}"
        )
        self.diagnostics.on_publish(self._refresh_health)
        self.rate = RateMeter()
        # the reading's stamp: on simulated time the newest /clock taken at the TPDO
        # (rover_driver.nodes.reading_clock: a step's reading is stamped with its step)
        self.reading_clock = ReadingClock(self)
        self.faults = 0
        self.last_raw: int | None = None
        self.last_fault = ""
        self.last_fault_time = -math.inf
        self.io = Cia401Master(
            link.network,
            node_id,
            eds_path(self.p["eds_file"], "cia401_io.eds"),
            channel=int(self.p["analogue_input"]),
            heartbeat_period_ms=self.p["heartbeat_period_ms"],
            heartbeat_timeout_s=self.p["heartbeat_timeout_s"],
            sdo_timeout_s=self.p["sdo_timeout_s"],
            tpdo_event_timer_ms=self.p["tpdo_event_timer_ms"],
            on_raw=self._on_raw,
            backoff=self.drive_backoff(),
        )
        self.pub = self.create_publisher(JointState, BODY_JOINT_STATES, SENSOR_QOS)
        self.supervisor = DriveSupervisor(link, [self.io])
        self.start_when_spinning(self.supervisor.start)
        self.create_timer(0.05, self._check)

    def _on_raw(self, raw: int) -> None:
        self.last_raw = raw
        calibration = self.calibration
        theta = calibration.angle_rad(raw)
        if theta is None or not math.isfinite(theta):
            self.faults += 1
            self.last_fault = (
                f"raw {raw} out of range [{calibration.valid_raw_min:g}, "
                f"{calibration.valid_raw_max:g}]: wiper open or shorted"
            )
            self.last_fault_time = time.monotonic()
            return
        self.rate.tick()
        msg = JointState()
        msg.header.stamp = self.reading_clock.now().to_msg()
        msg.name = [BODY_JOINT]
        msg.position = [theta]
        self.pub.publish(msg)

    def _check(self) -> None:
        reason = self.io.check()
        if reason:
            self.io.fail(reason)

    @property
    def in_fault(self) -> bool:
        return time.monotonic() - self.last_fault_time < 0.5

    def _refresh_health(self) -> None:
        self.health.values.update({k: str(v) for k, v in self.io.counters.items()})
        self.health.values.update(
            {
                "range_faults": str(self.faults),
                "last_raw": str(self.last_raw),
                "rate_hz": f"{self.rate.update():.1f}",
                "link_state": self.io.state,
                "nmt_state": self.io.heartbeat_state,
                "malformed_frames": str(self.link.malformed.get(self.io.node_id, 0)),
            }
        )
        if not self.io.ready:
            self.health.set(WARN if self.io.state == "configuring" else ERROR, self.io.message)
        elif self.in_fault:
            self.health.set(ERROR, self.last_fault)
        else:
            self.health.set(OK, "operational")

    def destroy_node(self) -> None:
        self.supervisor.stop()
        self.reading_clock.close()
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> None:
    run_can_node(PitchPotentiometerNode, argv, "pitch_potentiometer_node", SUMMARY, PARAMS)


if __name__ == "__main__":
    main()
