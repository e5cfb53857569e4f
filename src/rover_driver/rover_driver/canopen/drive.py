"""Master side of one CiA 402 drive, through the ``canopen`` library (no rclpy).

PDO layout (the contract with ``config/cia402_drive.eds``; the master writes it to the drive by
SDO at every bring-up, so a drive with other defaults is configured the same way):

=========  ==========  =====================================================  =========
PDO        COB-ID      content (little-endian)                                trigger
=========  ==========  =====================================================  =========
RPDO1      0x200 + id  controlword 0x6040 u16, target torque 0x6071 i16 (‰)   SYNC (1)
RPDO2      0x300 + id  controlword 0x6040 u16, target velocity 0x60FF i32     event (255)
TPDO1      0x180 + id  statusword 0x6041 u16, position actual 0x6064 i32      SYNC (1) or timer
TPDO2      0x280 + id  velocity actual 0x606C i32 (rpm), current actual       SYNC (1) or timer
                       0x6078 i16 (‰ of 0x6075), torque actual 0x6077 i16 (‰)
=========  ==========  =====================================================  =========

Bring-up (:meth:`Cia402Master.bring_up`, blocking, run off the control thread):
SDO probe of 0x1000 (profile 402) -> NMT pre-operational -> SDO: 0x1017 heartbeat, the master's
supervision (0x1016 sub 1 consumer heartbeat time of the master, 0x6007 = 3 abort connection
option "quick stop"; CiA 301 0x1016, CiA 402-2 0x6007), 0x605A = 6 quick stop option "quick stop
ramp, stay in QUICK STOP ACTIVE", 0x6085 quick stop deceleration
(:func:`rover_driver.canopen.safety.safety_sdo_writes`), 0x6075/0x6076 rated current/torque,
mode limits, 0x6060 mode -> PDO mapping by SDO (``canopen`` PdoMap.save) -> NMT start -> wait
for an OPERATIONAL heartbeat (a drive that cannot be monitored is never energised) -> 402 state
machine to OPERATION ENABLED by SDO writes of 0x6040 while reading 0x6041 -> check 0x6061. A
drive found in FAULT is reset (transition 15) only when the bring-up was requested with
``fault_reset=True`` (the node's ``~/clear_faults``); the master never resets a fault by itself.

Supervision (:meth:`Cia402Master.check`, from the control thread): heartbeat timeout, heartbeat
state other than OPERATIONAL (a reboot), TPDO2 older than the heartbeat timeout (the first check
after a stall of the master's own process leaves these to the next one,
:class:`rover_driver.canopen.stall.StallGate`), an EMCY with a
non-zero error code or a statusword FAULT (latched), statusword not OPERATION ENABLED (QUICK STOP
ACTIVE is expected while the master commands quick stop). Any of them marks the drive lost: the
master then sends quick stop / zero torque on every cycle. A drive that was never ready is
retried with back-off; a drive lost after it was ready is brought up again only on request
(:meth:`Cia402Master.request_bring_up`).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import canopen
from canopen.objectdictionary.datatypes import SIGNED_TYPES

from rover_driver.backoff import Backoff
from rover_driver.canopen import cia402
from rover_driver.canopen.codec import (
    NMT_PRE_OPERATIONAL,
    NMT_START,
    Emergency,
    payload_ok,
    to_per_mille,
)
from rover_driver.canopen.constants import DriveConstants
from rover_driver.canopen.emcy import emcy_text
from rover_driver.canopen.safety import safety_sdo_writes
from rover_driver.canopen.stall import StallGate

READY, CONFIGURING, LOST, ABSENT = "ready", "configuring", "lost", "absent"


class DriveError(RuntimeError):
    """A drive refused or failed a bring-up step."""


@dataclass(frozen=True)
class Feedback:
    """Latest decoded TPDO values (drive units) and their arrival time (monotonic s)."""

    statusword: int = 0
    position_counts: int = 0
    velocity_rpm: int = 0
    current_per_mille: int = 0
    torque_per_mille: int = 0
    status_stamp: float = 0.0
    motion_stamp: float = 0.0


def decode_pdo(pdo_map: "canopen.pdo.PdoMap", data: bytes | bytearray) -> dict[int, int] | None:
    """{object index: value} of a received PDO, or None when its length does not match the
    mapping (then the frame is counted as invalid and dropped)."""
    expected = sum(var.length for var in pdo_map.map) // 8
    if not payload_ok(data, expected):
        return None
    values: dict[int, int] = {}
    offset = 0
    for var in pdo_map.map:
        size = var.length // 8
        values[var.index] = int.from_bytes(
            bytes(data[offset : offset + size]), "little", signed=var.od.data_type in SIGNED_TYPES
        )
        offset += size
    return values


def default_eds() -> Path:
    from rover_common.config import config_path

    return config_path("cia402_drive.eds")


class Cia402Master:
    """One remote CiA 402 drive on a :class:`canopen.Network`."""

    def __init__(
        self,
        network: canopen.Network,
        node_id: int,
        constants: DriveConstants,
        *,
        mode: int = cia402.MODE_CYCLIC_SYNC_TORQUE,
        eds_file: str | Path | None = None,
        heartbeat_period_ms: int = 50,
        heartbeat_timeout_s: float = 0.25,
        sdo_timeout_s: float = 0.3,
        tpdo_event_timer_ms: int = 0,
        max_torque_per_mille: int = 1000,
        max_motor_rpm: int = 8000,
        profile_accel_rpm_s: int = 10000,
        quick_stop_decel_rpm_s: int = 10000,
        master_node_id: int | None = None,
        master_consumer_time_s: float = 0.25,
        backoff: Backoff | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.node_id = node_id
        self.constants = constants
        self.mode = mode
        self.heartbeat_period_ms = int(heartbeat_period_ms)
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.tpdo_event_timer_ms = int(tpdo_event_timer_ms)
        self.max_torque_per_mille = int(max_torque_per_mille)
        self.max_motor_rpm = int(max_motor_rpm)
        self.profile_accel_rpm_s = int(profile_accel_rpm_s)
        # validated now: a bad value is a start-up error naming the parameter, not a bring-up one
        self.safety_writes = safety_sdo_writes(
            master_node_id, master_consumer_time_s, quick_stop_decel_rpm_s
        )
        self._clock = clock
        self.backoff = backoff or Backoff()
        self.node = canopen.RemoteNode(node_id, str(eds_file or default_eds()))
        self.node.sdo.RESPONSE_TIMEOUT = sdo_timeout_s
        network.add_node(self.node)
        self.node.tpdo.read(from_od=True)
        self.node.rpdo.read(from_od=True)
        self.node.nmt.add_heartbeat_callback(self._on_heartbeat)
        self.node.emcy.add_callback(self._on_emcy)
        self.node.tpdo[1].add_callback(self._on_tpdo1)
        self.node.tpdo[2].add_callback(self._on_tpdo2)
        self.state = ABSENT
        self.message = "not yet seen"
        self.feedback = Feedback()
        self.last_heartbeat = 0.0
        self.heartbeat_state = "none"
        self.last_emcy: Emergency | None = None
        self.counters = {
            "tpdo_rx": 0,
            "rpdo_tx": 0,
            "invalid_frames": 0,
            "emcy": 0,
            "heartbeats": 0,
            "bring_ups": 0,
            "losses": 0,
            "faults": 0,
        }
        #: the fault that latched the drive (EMCY text or statusword), until a fault reset
        self.fault: str | None = None
        #: lost after being ready: brought up again only on request (request_bring_up)
        self.ever_ready = False
        self.bring_up_requested = False
        self._fault_reset_allowed = False
        self._quick_stop = False
        self._grace_until = -math.inf
        self._stall_gate = StallGate(0.5 * heartbeat_timeout_s)  # wall clock, as the process
        self._lock = threading.Lock()
        self._last_controlword = 0
        self._not_enabled_count = 0
        self.ready_since = 0.0
        self._rate_mark = (clock(), 0)
        # the SYNC master's bookkeeping (note_sync): when the oldest SYNC still without a TPDO2
        # reply was sent; None while this master has sent none
        self._unanswered_sync_s: float | None = None

    # --- receive callbacks (notifier thread) -------------------------------------------
    def _on_heartbeat(self, state: int) -> None:
        self.counters["heartbeats"] += 1
        self.last_heartbeat = self._clock()
        self.heartbeat_state = canopen.nmt.NMT_STATES.get(state, f"0x{state:02X}")

    def _on_emcy(self, error: canopen.emcy.EmcyError) -> None:
        self.counters["emcy"] += 1
        self.last_emcy = Emergency(self.node_id, error.code, error.register, bytes(error.data))
        if error.code & 0xFF00 and self.fault is None:  # 0x00xx = error reset / no error
            self.fault = f"fault: EMCY {emcy_text(error.code)} (node {self.node_id})"

    def _on_tpdo1(self, pdo_map: "canopen.pdo.PdoMap") -> None:
        values = decode_pdo(pdo_map, pdo_map.data)
        if values is None or 0x6041 not in values:
            self.counters["invalid_frames"] += 1
            return
        self.counters["tpdo_rx"] += 1
        enabled = cia402.decode_statusword(values[0x6041]) is cia402.State.OPERATION_ENABLED
        self._not_enabled_count = 0 if enabled else self._not_enabled_count + 1
        fb = self.feedback
        self.feedback = Feedback(
            values[0x6041] & 0xFFFF,
            values.get(0x6064, fb.position_counts),
            fb.velocity_rpm,
            fb.current_per_mille,
            fb.torque_per_mille,
            self._clock(),
            fb.motion_stamp,
        )

    def _on_tpdo2(self, pdo_map: "canopen.pdo.PdoMap") -> None:
        values = decode_pdo(pdo_map, pdo_map.data)
        if values is None or 0x606C not in values:
            self.counters["invalid_frames"] += 1
            return
        self.counters["tpdo_rx"] += 1
        fb = self.feedback
        self.feedback = Feedback(
            fb.statusword,
            fb.position_counts,
            values[0x606C],
            values.get(0x6078, 0),
            values.get(0x6077, 0),
            fb.status_stamp,
            self._clock(),
        )

    # --- derived values --------------------------------------------------------------
    @property
    def ready(self) -> bool:
        return self.state == READY

    @property
    def drive_state(self) -> cia402.State:
        return cia402.decode_statusword(self.feedback.statusword)

    @property
    def commanded_state(self) -> cia402.State:
        """The state the next controlword acts on: the latest TPDO1's, or OPERATION ENABLED
        (verified by SDO at bring-up) while no TPDO1 arrived since the bring-up ended."""
        if self.state == READY and self.feedback.status_stamp <= self.ready_since:
            return cia402.State.OPERATION_ENABLED
        return self.drive_state

    @property
    def operation_enabled(self) -> bool:
        return self.state == READY and self.commanded_state is cia402.State.OPERATION_ENABLED

    def wheel_position_rad(self) -> float:
        return self.constants.counts_to_wheel_rad(self.feedback.position_counts)

    def wheel_velocity_rad_s(self) -> float:
        return self.constants.motor_rpm_to_wheel_rad_s(self.feedback.velocity_rpm)

    # --- bring-up (blocking; supervisor thread) ---------------------------------------
    def request_bring_up(self) -> None:
        """Bring the drive up again at the supervisor's next step, resetting a drive FAULT
        (the fault-reset edge of transition 15) if there is one; kept until a bring-up succeeds."""
        self.bring_up_requested = True
        self._fault_reset_allowed = True
        self.backoff.succeeded()

    def bring_up_due(self) -> bool:
        """A never-ready drive is retried with back-off; a lost one only when requested."""
        if self.state not in (ABSENT, LOST) or not self.backoff.due():
            return False
        return self.bring_up_requested or not self.ever_ready

    def bring_up(self) -> None:
        """Configure and enable the drive; raises on any failure (SDO timeout/abort, DriveError)."""
        self.state = CONFIGURING
        self.counters["bring_ups"] += 1
        if self._fault_reset_allowed:
            self.fault = None
        started = self._clock()
        sdo = self.node.sdo
        device_type = sdo[0x1000].raw
        if device_type & 0xFFFF != 402:
            raise DriveError(
                f"node {self.node_id}: device type 0x{device_type:08X} is not a CiA 402 drive"
            )
        self.node.nmt.send_command(NMT_PRE_OPERATIONAL)
        sdo[0x1017].raw = self.heartbeat_period_ms
        for write in self.safety_writes:  # raw downloads: the EDS need not list these objects
            try:
                sdo.download(write.index, write.subindex, write.data())
            except canopen.SdoAbortedError as exc:
                raise DriveError(
                    f"node {self.node_id}: {write.name} 0x{write.index:04X} sub "
                    f"{write.subindex} refused ({exc}): the drive cannot be supervised"
                ) from exc
        sdo[0x6075].raw = self.constants.rated_current_ma
        sdo[0x6076].raw = self.constants.rated_torque_mnm
        if self.mode == cia402.MODE_CYCLIC_SYNC_TORQUE:
            sdo[0x6072].raw = self.max_torque_per_mille
        else:
            sdo[0x6080].raw = self.max_motor_rpm
            sdo[0x6083].raw = self.profile_accel_rpm_s
            sdo[0x6084].raw = self.profile_accel_rpm_s
        sdo[0x6060].raw = self.mode
        self._configure_pdos()
        self.node.nmt.send_command(NMT_START)
        # never energise a drive that cannot be monitored: heartbeat first, then the power stage
        self._wait_operational_heartbeat(started)
        self._enable_by_sdo()
        display = sdo[0x6061].raw
        if display != self.mode:
            raise DriveError(
                f"node {self.node_id}: modes of operation display is {display}, wanted {self.mode}"
            )
        self._last_controlword = cia402.CW_ENABLE_OPERATION
        self._not_enabled_count = 0
        self.ready_since = self._clock()
        self.fault = None
        self.ever_ready = True
        self.bring_up_requested = False
        self._fault_reset_allowed = False
        self.state = READY
        self.message = f"operation enabled, mode {self.mode}"
        self.backoff.succeeded()

    def _configure_pdos(self) -> None:
        for pdo_maps, is_tpdo in ((self.node.tpdo, True), (self.node.rpdo, False)):
            pdo_maps.read(from_od=True)
            for number in (1, 2):
                pdo_map = pdo_maps[number]
                if is_tpdo and self.tpdo_event_timer_ms > 0:
                    pdo_map.trans_type = 255
                    pdo_map.event_timer = self.tpdo_event_timer_ms
                pdo_map.save()

    def _enable_by_sdo(self) -> None:
        sdo = self.node.sdo
        previous = 0
        for _ in range(8):
            state = cia402.decode_statusword(sdo[0x6041].raw)
            if state is cia402.State.OPERATION_ENABLED:
                return
            if state is cia402.State.FAULT and not self._fault_reset_allowed:
                emcy = f" ({self.last_emcy.describe()})" if self.last_emcy else ""
                raise DriveError(
                    f"node {self.node_id}: drive in FAULT{emcy}: ~/clear_faults resets it"
                )
            previous = cia402.next_controlword(state, previous)
            sdo[0x6040].raw = previous
        state = cia402.decode_statusword(sdo[0x6041].raw)
        if state is not cia402.State.OPERATION_ENABLED:
            raise DriveError(
                f"node {self.node_id}: stuck in '{state.value}' on the way to operation enabled"
            )

    def _wait_operational_heartbeat(self, since: float) -> None:
        deadline = self._clock() + max(
            self.heartbeat_timeout_s, 3.0 * self.heartbeat_period_ms / 1000.0
        )
        while self._clock() < deadline:
            if self.last_heartbeat > since and self.heartbeat_state == "OPERATIONAL":
                return
            time.sleep(0.005)
        raise DriveError(f"node {self.node_id}: no OPERATIONAL heartbeat after bring-up")

    def fail(self, reason: str) -> None:
        """Mark the drive lost (safe state: quick stop, zero torque); a never-ready drive is
        retried with back-off, a lost one waits for :meth:`request_bring_up`."""
        with self._lock:
            if self.state == READY:
                self.counters["losses"] += 1
                if reason.startswith("fault"):
                    self.counters["faults"] += 1
            self.state = LOST if self.ever_ready else ABSENT
            self.message = reason
            self.backoff.failed()

    def set_quick_stop(self, active: bool) -> None:
        """The node commands quick stop (QUICK STOP ACTIVE is then the expected state); on the
        way back the drive gets ``heartbeat_timeout_s`` to report OPERATION ENABLED again."""
        if self._quick_stop and not active:
            self._grace_until = self._clock() + self.heartbeat_timeout_s
            self._not_enabled_count = 0
        self._quick_stop = bool(active)

    # --- supervision (control thread) --------------------------------------------------
    def _link_problem(self, now: float) -> str | None:
        """Heartbeat, NMT state and PDO freshness of a READY drive: why it is lost, or None."""
        age_s = now - self.last_heartbeat
        if age_s > self.heartbeat_timeout_s:
            return (
                f"heartbeat timeout (node {self.node_id}, {age_s:.3f} s > "
                f"{self.heartbeat_timeout_s:.2f} s)"
            )
        if self.heartbeat_state != "OPERATIONAL":
            return f"NMT state {self.heartbeat_state}"
        return self._stale_pdo(now)

    def check(self) -> str | None:
        """Reason the drive must be treated as lost, or None while it is healthy."""
        if self.state != READY:
            self._stall_gate.reset()
            return None
        now = self._clock()
        link_deferred = self._stall_gate.defer()  # after a stall of this process: next check
        problem = self._fault_problem() or (None if link_deferred else self._link_problem(now))
        if problem:
            return problem
        if self._quick_stop or now < self._grace_until:
            return None  # QUICK STOP ACTIVE commanded, or on the way back (transition 16)
        # two consecutive TPDO1s not "operation enabled", both sent after the bring-up ended
        # (one frame may have been in flight from the enable sequence)
        if (
            self._not_enabled_count >= 2
            and self.feedback.status_stamp > max(self.ready_since, self._grace_until)
            and self.drive_state is not cia402.State.OPERATION_ENABLED
        ):
            emcy = f"; {self.last_emcy.describe()}" if self.last_emcy else ""
            return f"drive state '{self.drive_state.value}'{emcy}"
        return None

    def _fault_problem(self) -> str | None:
        """A latched EMCY, or a statusword FAULT / FAULT REACTION ACTIVE after the bring-up."""
        if self.fault is None and self.feedback.status_stamp > self.ready_since:
            state = self.drive_state
            if state in (cia402.State.FAULT, cia402.State.FAULT_REACTION_ACTIVE):
                emcy = f"; {emcy_text(self.last_emcy.error_code)}" if self.last_emcy else ""
                self.fault = f"fault: drive state '{state.value}' (node {self.node_id}){emcy}"
        return self.fault

    def note_sync(self) -> None:
        """The master just sent a SYNC, to which the drive answers with TPDO2 (control thread).

        Once called, staleness is judged on the SYNCs sent: the drive is stale when a SYNC older
        than the timeout is still unanswered. A master whose own loop stalled (no SYNC sent for a
        second: start-up, a GC pause) then does not blame the drive for the silence it caused."""
        if not self._sync_pending():
            self._unanswered_sync_s = self._clock()

    def _sync_pending(self) -> bool:
        """A SYNC sent since the last TPDO2 and since the bring-up has not been answered yet."""
        pending = self._unanswered_sync_s
        return (
            pending is not None
            and pending > self.feedback.motion_stamp
            and pending >= self.ready_since
        )

    def _stale_pdo(self, now: float) -> str | None:
        """A drive that heartbeats but stopped sending TPDO2 (no SYNC response) feeds the loop
        stale velocities: it counts as lost too (same timeout as the heartbeat)."""
        since = max(self.feedback.motion_stamp, self.ready_since)
        if self._unanswered_sync_s is not None:  # this master sends SYNC (note_sync)
            if not self._sync_pending():
                return None  # every SYNC sent since the last TPDO2 (or the bring-up) is answered
            since = float(self._unanswered_sync_s)
        age = now - since
        if age > self.heartbeat_timeout_s:
            return f"no TPDO2 (velocity/current) for {age:.3f} s"
        return None

    # --- commands (control thread) -----------------------------------------------------
    def command_torque(self, wheel_torque_nm: float, quick_stop: bool = False) -> None:
        """RPDO1: the next enable step (:func:`cia402.enable_controlword`, never a fault reset)
        + target torque when ready, quick stop (0x0002, CiA 402-2 "quick stop" command) + 0 when
        ``quick_stop``, not ready or the torque is not finite (nothing while configuring, so the
        SDO enable sequence is not disturbed)."""
        if self.state == CONFIGURING:
            return
        pdo = self.node.rpdo[1]
        self.set_quick_stop(quick_stop)
        if self.state == READY and not quick_stop and math.isfinite(wheel_torque_nm):
            state = self.commanded_state
            controlword = cia402.enable_controlword(state)
            per_mille = 0
            if state is cia402.State.OPERATION_ENABLED:
                motor_nm = self.constants.wheel_torque_to_motor_nm(wheel_torque_nm)
                per_mille = to_per_mille(motor_nm, self.constants.rated_torque_nm, "target torque")
                limit = self.max_torque_per_mille
                per_mille = max(-limit, min(limit, per_mille))
        else:
            per_mille, controlword = 0, cia402.CW_QUICK_STOP
        self._last_controlword = controlword
        pdo[0x6040].raw = controlword
        pdo[0x6071].raw = per_mille
        pdo.transmit()
        self.counters["rpdo_tx"] += 1

    def command_velocity(self, motor_rpm: int, energise: bool) -> None:
        """RPDO2 (profile velocity): step toward operation enabled and command ``motor_rpm`` when
        ``energise``; shutdown (power stage off) and 0 otherwise."""
        if self.state == CONFIGURING:
            return
        pdo = self.node.rpdo[2]
        state = self.commanded_state
        if self.state == READY and energise:
            controlword = cia402.enable_controlword(state)
            velocity = motor_rpm if state is cia402.State.OPERATION_ENABLED else 0
        else:
            controlword, velocity = cia402.CW_SHUTDOWN, 0
        self._last_controlword = controlword
        pdo[0x6040].raw = controlword
        pdo[0x60FF].raw = int(velocity)
        pdo.transmit()
        self.counters["rpdo_tx"] += 1

    def check_deenergised_ok(self) -> str | None:
        """Like :meth:`check`, but a drive that is powered down on purpose is healthy."""
        if self.state != READY:
            return None
        return self._fault_problem() or self._link_problem(self._clock())

    def diagnostics(self) -> dict[str, str]:
        now = self._clock()
        last_time, last_count = self._rate_mark
        elapsed = now - last_time
        rate_hz = (self.counters["tpdo_rx"] - last_count) / elapsed if elapsed > 0.0 else 0.0
        self._rate_mark = (now, self.counters["tpdo_rx"])
        values = {k: str(v) for k, v in self.counters.items()}
        values["tpdo_rate_hz"] = f"{rate_hz:.1f}"
        values.update(
            {
                "node_id": str(self.node_id),
                "link_state": self.state,
                "nmt_state": self.heartbeat_state,
                "cia402_state": self.drive_state.value,
                "statusword": f"0x{self.feedback.statusword:04X}",
                "heartbeat_age_s": f"{now - self.last_heartbeat:.3f}"
                if self.last_heartbeat
                else "never",
                "last_emcy": self.last_emcy.describe() if self.last_emcy else "none",
                "fault": self.fault or "none",
                "retry_in_s": f"{max(0.0, self.backoff.next_attempt - now):.2f}",
            }
        )
        return values


class DriveSupervisor:
    """Background thread: brings absent/lost drives up with per-drive back-off, keeps the link."""

    def __init__(
        self,
        link,
        drives: list[Cia402Master],
        period_s: float = 0.05,
        may_bring_up: Callable[[], bool] = lambda: True,
    ) -> None:
        self.link = link
        self.drives = drives
        self.may_bring_up = may_bring_up
        self.period_s = period_s
        self._generation = link.generation
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cia402-supervisor", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=3.0)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.step()
            self._stop.wait(self.period_s)

    def step(self) -> None:
        up = self.link.poll()
        if not up or self.link.generation != self._generation:
            # link down, or re-opened (after bus-off or a dead adapter): re-initialise every drive
            for drive in self.drives:
                if drive.state == READY:
                    drive.fail(
                        f"CAN link down: {self.link.down_reason or self.link.stats.last_error}"
                    )
            self._generation = self.link.generation
        if not up:
            return
        for drive in self.drives:
            if self._stop.is_set():
                return
            if self.may_bring_up() and drive.bring_up_due():
                try:
                    drive.bring_up()
                # SDO timeout/abort, DriveError, CAN errors: all mean "retry"
                except Exception as exc:
                    drive.fail(f"bring-up failed: {type(exc).__name__}: {exc}")
