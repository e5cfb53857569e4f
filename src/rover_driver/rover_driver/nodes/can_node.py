"""Shared shell of the CANopen driver nodes: bus parameters, the CanLink, bus diagnostics, main().

The drive masters (wheel_pid_node, pitch_motor_node) also get here (:meth:`CanDriverNode.
setup_master_safety`): their heartbeat producer (sent from the control loop's tick), the e-stop
latch (``/estop`` reliable + transient local, ``~/release_estop``), ``~/clear_faults`` and the
"e-stop" /diagnostics status. Parameters declared read-only are refused at runtime with the
reason "read-only: set at start from the params file".

Parameter specs and ``--help`` printing are shared with the serial drivers
(:class:`rover_common.ros.ParamSpec`, :func:`rover_common.ros.print_help`); defaults marked
FROM_NODE_FILE come from the node's config/nodes/<executable>.yaml.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any, Callable, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from rover_common.config import FROM_NODE_FILE, config_path
from rover_common.interfaces import CLEAR_FAULTS, ESTOP, RELEASE_ESTOP
from rover_common.ros import (
    ERROR,
    LATCHED_QOS,
    OK,
    WARN,
    Diagnostics,
    ParamSpec,
    accept,
    reject,
    run_node,
)
from rover_driver.backoff import Backoff
from rover_driver.canopen.constants import DriveConstants, from_mapping
from rover_driver.canopen.safety import EstopLatch, MasterHeartbeat
from rover_driver.canopen.transport import CanLink, check_interface

READ_ONLY_REASON = "read-only: set at start from the params file"

BUS_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "can_interface",
        FROM_NODE_FILE,
        "python-can interface: socketcan (rover), virtual (tests, mock in one process) or "
        "canhub (mock in child processes)",
        read_only=True,
    ),
    ParamSpec(
        "can_channel",
        FROM_NODE_FILE,
        "CAN channel (socketcan interface name, virtual bus name, or canhub socket path)",
        read_only=True,
    ),
    ParamSpec(
        "eds_file",
        FROM_NODE_FILE,
        "EDS of the device ('' = config/cia402_drive.eds or cia401_io.eds)",
        read_only=True,
    ),
    ParamSpec(
        "heartbeat_period_ms",
        FROM_NODE_FILE,
        "heartbeat producer time written to 0x1017 [ms]",
        read_only=True,
        int_range=(10, 1000),
    ),
    ParamSpec(
        "heartbeat_timeout_s",
        FROM_NODE_FILE,
        "device counts as lost after this long without a heartbeat [s]",
        read_only=True,
        float_range=(0.02, 10.0),
    ),
    ParamSpec(
        "sdo_timeout_s",
        FROM_NODE_FILE,
        "SDO response timeout [s]",
        read_only=True,
        float_range=(0.01, 5.0),
    ),
    ParamSpec(
        "diagnostics_period_s",
        1.0,
        "period of /diagnostics [s]",
        read_only=True,
        float_range=(0.05, 60.0),
    ),
    ParamSpec(
        "reconnect_backoff_max_s",
        FROM_NODE_FILE,
        "longest wait between reconnection attempts [s] (starts at 0.1 s)",
        read_only=True,
        float_range=(0.1, 60.0),
    ),
)

MOTOR_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "rated_torque_nm",
        FROM_NODE_FILE,
        "motor rated torque, written to 0x6076 (mN·m) [N·m at the motor]",
        read_only=True,
        float_range=(1e-4, 100.0),
    ),
    ParamSpec(
        "rated_current_a",
        FROM_NODE_FILE,
        "motor rated current, written to 0x6075 (mA) [A]",
        read_only=True,
        float_range=(1e-3, 500.0),
    ),
    ParamSpec(
        "torque_constant_nm_per_a",
        FROM_NODE_FILE,
        "motor torque constant k_t [N·m/A]",
        read_only=True,
        float_range=(1e-5, 10.0),
    ),
    ParamSpec(
        "gear_ratio",
        FROM_NODE_FILE,
        "gearhead reduction N (motor turns per output turn)",
        read_only=True,
        float_range=(1.0, 100000.0),
    ),
    ParamSpec(
        "efficiency",
        FROM_NODE_FILE,
        "gearhead efficiency η",
        read_only=True,
        float_range=(0.01, 1.0),
    ),
    ParamSpec(
        "no_load_current_a",
        FROM_NODE_FILE,
        "motor no-load current I_0 [A]",
        read_only=True,
        float_range=(0.0, 100.0),
    ),
    ParamSpec(
        "encoder_counts_per_rev",
        FROM_NODE_FILE,
        "encoder counts per motor revolution (quadrature)",
        read_only=True,
        int_range=(1, 10_000_000),
    ),
)


MASTER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "master_node_id",
        FROM_NODE_FILE,
        "node id of this master's heartbeat (COB-ID 0x700 + id), consumed by its drives (0x1016)",
        read_only=True,
        int_range=(1, 127),
    ),
    ParamSpec(
        "master_heartbeat_period_s",
        FROM_NODE_FILE,
        "period of this master's heartbeat, sent from the control loop [s]",
        read_only=True,
        float_range=(0.005, 10.0),
    ),
    ParamSpec(
        "master_consumer_time_s",
        FROM_NODE_FILE,
        "drive-side consumer time of the master heartbeat, 0x1016 sub 1 (> 2 periods) [s]",
        read_only=True,
        float_range=(0.011, 65.535),
    ),
)


def eds_path(value: str, default_name: str) -> str:
    return str(config_path(value or default_name))


class CanDriverNode(Node):
    """Node with a CanLink built from the bus parameters and a CAN-bus diagnostics status."""

    def __init__(self, node_name: str, params: Sequence[ParamSpec], **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        # SDO timeouts of an absent device are expected and reported on /diagnostics, not on stderr
        logging.getLogger("canopen").setLevel(logging.CRITICAL)
        self.p: dict[str, Any] = {spec.name: spec.declare(self) for spec in params}
        self._specs = {spec.name: spec for spec in params}
        check_interface(self.p["can_interface"])
        self.diagnostics = Diagnostics(self, float(self.p["diagnostics_period_s"]))
        self.bus_health = self.add_health(
            "CAN bus", f"{self.p['can_interface']}:{self.p['can_channel']}"
        )
        self.diagnostics.on_publish(self._refresh_bus_health)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def start_when_spinning(self, start: Callable[[], None]) -> None:
        """Run ``start`` (a drive supervisor's bring-up) from the executor's first pass, not from
        the constructor: every node of this process has then created its ROS entities. Creating
        one can hold the interpreter for a few hundred ms inside rclpy while the stack's
        processes discover each other; after a bring-up that stall would stop this master's
        SYNC and heartbeat and age the drives' heartbeats past their timeout. Steady clock: a
        lockstep run's /clock starts only once the drives are up."""
        timer: Any = None

        def once() -> None:
            timer.cancel()
            start()

        timer = self.create_timer(0.0, once, clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def sim_time(self) -> bool:
        """The node runs on /clock (``use_sim_time``, the mock's lockstep)."""
        return bool(self.get_parameter("use_sim_time").value)

    def clock_s(self) -> float:
        """The control loops' and the drive supervision's time [s]: ``time.monotonic()``; with
        ``use_sim_time``, once the simulated time runs (the first /clock > 0), the node clock,
        continued from the monotonic time of that moment (so intervals measured across it stay
        right: the drives are brought up, by SDO, while the simulated time stands at 0).
        Periods, command timeouts, heartbeats and PDO freshness use it."""
        if not self.sim_time:
            return time.monotonic()
        sim_s = self.get_clock().now().nanoseconds * 1e-9
        origin = getattr(self, "_sim_origin_s", None)
        if origin is None:
            if sim_s <= 0.0:
                return time.monotonic()
            origin = self._sim_origin_s = time.monotonic() - sim_s
        return origin + sim_s

    def add_health(self, name: str, hardware_id: str = ""):
        """A /diagnostics status with an int level (DeviceHealth.to_msg packs ints)."""
        health = self.diagnostics.add(name, hardware_id)
        health.level = OK
        return health

    def make_link(self, can_filters=None) -> CanLink:
        backoff = Backoff(initial_s=0.1, maximum_s=float(self.p["reconnect_backoff_max_s"]))
        self.link = CanLink(
            self.p["can_interface"], self.p["can_channel"], can_filters=can_filters, backoff=backoff
        )
        self.link.connect()
        return self.link

    def drive_backoff(self) -> Backoff:
        return Backoff(initial_s=0.1, maximum_s=float(self.p["reconnect_backoff_max_s"]))

    def drive_constants(self) -> DriveConstants:
        return from_mapping(self.p, f"{self.get_name()} parameters")

    def _refresh_bus_health(self) -> None:
        link = getattr(self, "link", None)
        if link is None:
            return
        stats = link.stats
        self.check_link_loss()
        self.bus_health.counters.update(stats.as_dict())
        self.bus_health.counters["malformed_frames"] = link.malformed_total()
        self.bus_health.values["malformed_by_node"] = (
            ", ".join(f"{n}: {c}" for n, c in sorted(dict(link.malformed).items())) or "none"
        )
        self.bus_health.values["last_malformed"] = link.last_malformed or "none"
        self.bus_health.values["link_state"] = link.state
        if stats.last_error:
            self.bus_health.last_error = stats.last_error
        if not link.up:
            self.bus_health.set(ERROR, f"bus down: {stats.last_error}")
        elif stats.error_frames:
            self.bus_health.set(WARN, f"{stats.error_frames} CAN error frames seen")
        else:
            self.bus_health.set(OK, "connected")

    # --- master safety: heartbeat, e-stop latch, fault clearing ---------------------------
    def setup_master_safety(self, drives: Sequence[Any]) -> None:
        """Heartbeat producer, e-stop latch and the two services of a drive master."""
        self.safety_drives = list(drives)
        self.master_heartbeat = MasterHeartbeat(
            int(self.p["master_node_id"]),
            float(self.p["master_heartbeat_period_s"]),
            float(self.p["master_consumer_time_s"]),
        )
        self.latch = EstopLatch()
        self.estop_health = self.add_health("e-stop", ESTOP)
        self.create_subscription(Bool, ESTOP, self._on_estop_msg, LATCHED_QOS)
        self.create_service(Trigger, RELEASE_ESTOP, self._on_release_estop)
        self.create_service(Trigger, CLEAR_FAULTS, self._on_clear_faults)
        self.diagnostics.on_publish(self._refresh_safety_health)

    def send_master_heartbeat(self, now_s: float) -> None:
        """From the control loop's tick: the heartbeat frame when due (CiA 301 §7.2.8.3.2.1)."""
        if self.master_heartbeat.due(now_s):
            self.link.send(self.master_heartbeat.cob_id, self.master_heartbeat.payload())

    def on_estop_latched(self) -> None:
        """Hook: the e-stop just latched (the control loop applies it at its next tick)."""

    def on_estop_released(self) -> None:
        """Hook: the e-stop was released by ``~/release_estop``."""

    def _on_estop_msg(self, msg: Bool) -> None:
        if self.latch.on_estop(bool(msg.data)):
            self.on_estop_latched()

    def _on_release_estop(self, request, response):
        was_latched = self.latch.latched
        response.success, response.message = self.latch.release()
        if response.success and was_latched:
            self.on_estop_released()
        return response

    def _on_clear_faults(self, request, response):
        if self.latch.latched:
            response.success = False
            response.message = "refused: e-stop latched (~/release_estop first)"
            return response
        requested = [d.node_id for d in self.safety_drives if not d.ready]
        for drive in self.safety_drives:
            if not drive.ready:
                drive.request_bring_up()
        response.success = True
        response.message = (
            f"fault reset and bring-up requested for node(s) {requested}"
            if requested
            else "no drive lost or in fault"
        )
        return response

    def check_link_loss(self) -> None:
        """Before a /diagnostics publication: a link that went down (bus-off, dead adapter)
        marks every ready drive lost now, naming the cause."""
        link = getattr(self, "link", None)
        if link is None or link.up:
            return
        for drive in getattr(self, "safety_drives", ()):
            if drive.ready:
                drive.fail(f"CAN link down: {link.down_reason or link.stats.last_error}")

    def _refresh_safety_health(self) -> None:
        self.estop_health.values["estop_input"] = str(self.latch.estop_input)
        self.estop_health.values["latched"] = str(self.latch.latched)
        self.estop_health.counters["latches"] = self.latch.latch_count
        self.estop_health.counters["master_heartbeats"] = self.master_heartbeat.sent
        if self.latch.estop_input:
            self.estop_health.set(ERROR, "e-stop active (/estop true)")
        elif self.latch.latched:
            self.estop_health.set(WARN, "e-stop latched (~/release_estop to release)")
        else:
            self.estop_health.set(OK, "released")

    # live parameter changes: subclasses extend validate_parameter
    def validate_parameter(self, name: str, value: Any) -> str | None:
        return None

    def _on_set_parameters(self, params):
        for param in params:
            spec = self._specs.get(param.name)
            if spec is None:
                continue
            if spec.read_only:
                return reject(f"{param.name}: {READ_ONLY_REASON}")
            value = param.value
            if (
                isinstance(spec.default, float)
                and isinstance(value, (int, float))
                and not math.isfinite(float(value))
            ):
                return reject(f"{param.name}: must be finite, got {value!r}")
            reason = self.validate_parameter(param.name, value)
            if reason:
                return reject(reason)
        for param in params:
            if param.name in self.p:
                self.p[param.name] = param.value
                self.on_parameter_changed(param.name, param.value)
        return accept()

    def on_parameter_changed(self, name: str, value: Any) -> None:
        pass

    def destroy_node(self) -> None:
        link = getattr(self, "link", None)
        if link is not None:
            link.close()
        super().destroy_node()


#: Body of a CAN driver's ``main(argv)``: :func:`rover_common.ros.run_node`.
run_can_node = run_node
