"""The base of every simulated CANopen device of the mock (no rclpy).

A ``canopen.LocalNode`` that plugs into a network, boots (boot-up frame, PRE-OPERATIONAL,
heartbeat 0x1017), follows NMT commands (CiA 301 §7.2.8.3.1: start -> PDOs on, stop /
pre-operational -> PDOs off, reset -> reboot), and can be unplugged, replugged or silenced for
fault injection.

Heartbeat consumer (CiA 301 object 0x1016 "Consumer heartbeat time", when the device's EDS has
it): each sub-index 1..n holds bits 16-23 the producer's node id and bits 0-15 the consumer time
[ms]; a time of 0 or a node id of 0 disables the entry. An entry is monitored from the first
heartbeat (any 1-byte frame on COB-ID 0x700 + producer id, the boot-up message included) received
after it was configured. When the next one does not arrive within the consumer time, the device
sends EMCY 0x8130 ("life guard error or heartbeat error", CiA 301 emergency error codes) with
error register 0x11 (bit 0 generic, bit 4 communication), runs :meth:`_on_heartbeat_lost` (the
device profile's reaction) and stops monitoring that producer until its heartbeat comes back;
then, with no other error active, it sends the EMCY "error reset" (code 0x0000). A monitor that
wakes more than ``_LATE_WAKE_S`` after its deadline (the mock's process was stalled) waits
``_CATCH_UP_S`` for the heartbeats queued meanwhile before it judges them.

Simulated time (:meth:`SimCanopenSlave.set_sim_clock`, the mock's lockstep): the heartbeat
consumer times heartbeats on the given clock and is checked by :meth:`poll_heartbeats` (called
by the owner once per simulated step) instead of its wall-clock thread, and the event-timer
TPDOs (transmission type 254/255, CiA 301 §7.5.2.35 event timer 0x1800 sub 5) are sent by
:meth:`tick_tpdos` on that clock instead of python-can's wall-clock periodic tasks. A write of an
entry whose producer id is already monitored by another entry with a non-zero time is refused
with SDO abort 0x06040043 (CiA 301: general parameter incompatibility).

Subclasses (:mod:`rover_mock.devices.cia402_drive`, :mod:`rover_mock.devices.cia401_io`) add their
object values: :meth:`SimCanopenSlave._publish_tpdo_values` writes the live values into the TPDO
maps, :meth:`_reload_pdos` re-reads the PDO configuration on NMT start, :meth:`_on_reboot` resets
device state, and :meth:`_extra_subscriptions` names further COB-IDs to listen to (e.g. SYNC).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Callable

import can
import canopen
from canopen.nmt import NmtSlave
from canopen.sdo import SdoAbortedError

from rover_driver.canopen.codec import (
    NMT_COB_ID,
    NMT_PRE_OPERATIONAL,
    NMT_RESET_COMMUNICATION,
    NMT_RESET_NODE,
    NMT_START,
    NMT_STOP,
)

Subscription = tuple[int, Callable[[int, bytearray, float], None]]

CONSUMER_HEARTBEAT_INDEX = 0x1016  # CiA 301: consumer heartbeat time
#: heartbeat consumer (wall clock): a monitor that wakes this much after its deadline was stalled
#: with its process, and gives the bus thread _CATCH_UP_S to deliver the heartbeats queued
#: meanwhile before it judges them; a real device's timer does not stop while a host is busy
#: (numerical choices: a few scheduler periods)
_LATE_WAKE_S = 0.02
_CATCH_UP_S = 0.03
HEARTBEAT_COB_BASE = 0x700  # CiA 301: NMT error control, COB-ID 0x700 + node id
EMCY_HEARTBEAT_ERROR = 0x8130  # CiA 301 emergency error codes: life guard or heartbeat error
ERROR_REGISTER_GENERIC = 0x01  # CiA 301 object 0x1001 bit 0
ERROR_REGISTER_COMMUNICATION = 0x10  # CiA 301 object 0x1001 bit 4
SDO_ABORT_PARAMETER_INCOMPATIBLE = 0x06040043  # CiA 301 SDO abort codes


def decode_consumer_entry(value: int) -> tuple[int, int]:
    """(producer node id, consumer time [ms]) of a 0x1016 sub-index value (CiA 301)."""
    value = int(value) & 0xFFFFFFFF
    return (value >> 16) & 0xFF, value & 0xFFFF


class _SimNmt(NmtSlave):
    """NmtSlave whose heartbeat can be suppressed for fault injection, and produced on simulated
    time (:meth:`tick`) instead of python-can's wall-clock periodic task."""

    suppressed = False
    sim_clock: Callable[[], float] | None = None
    _next_heartbeat_s: float | None = None

    def start_heartbeat(self, heartbeat_time_ms: int) -> None:
        self._heartbeat_time_ms = heartbeat_time_ms
        self._next_heartbeat_s = None
        if self.suppressed or self.sim_clock is not None:
            self.stop_heartbeat()
            return
        super().start_heartbeat(heartbeat_time_ms)

    def tick(self) -> bool:
        """Simulated time: send the heartbeat (CiA 301 §7.2.8.3.2.2, period 0x1017) when due."""
        if self.sim_clock is None or self.suppressed or self._heartbeat_time_ms <= 0:
            return False
        now = self.sim_clock()
        due = self._next_heartbeat_s
        if due is not None and now + 1e-9 < due:
            return False
        self.network.send_message(0x700 + self.id, bytes([self._state]))
        self._next_heartbeat_s = (now if due is None else due) + self._heartbeat_time_ms / 1000.0
        return True


class SimCanopenSlave:
    """A simulated CANopen slave on ``network`` with object dictionary ``eds_file``."""

    def __init__(self, network: canopen.Network, node_id: int, eds_file: str | Path) -> None:
        self.network = network
        self.node_id = node_id
        node = canopen.LocalNode(node_id, str(eds_file))
        node._write_callbacks.remove(node.nmt.on_write)
        node.nmt = _SimNmt(node_id, node)
        node.add_write_callback(node.nmt.on_write)
        node.add_read_callback(self._on_sdo_read)
        node.add_write_callback(self._on_consumer_write)
        self.node = node
        self._plugged = False
        # heartbeat consumer: producer id -> consumer time [s], -> monotonic time last heard
        self._hb_lock = threading.Condition()
        self._hb_times_s: dict[int, float] = {}
        self._hb_last_seen: dict[int, float] = {}
        self._hb_lost: set[int] = set()
        self._hb_subscribed: set[int] = set()
        self._hb_thread: threading.Thread | None = None
        self._hb_closed = False
        # simulated time (set_sim_clock): heartbeat consumer and event-timer TPDOs on this clock
        self._sim_clock: Callable[[], float] | None = None
        self._event_tpdos: list[list] = []  # [pdo map, period [s], next due [s] or None]
        self.event_tpdos_sent = 0  # by tick_tpdos

    # ------------------------------------------------------------------ for subclasses
    def _on_sdo_read(self, index: int, subindex: int, od) -> int | None:
        """Live value of an object read over SDO (None: the object dictionary's own value)."""
        return None

    def _publish_tpdo_values(self) -> None:
        """Write the live values into the TPDO maps (cyclic tasks pick them up)."""

    def _reload_pdos(self) -> None:
        """Re-read the PDO configuration from the object dictionary."""
        self.node.tpdo.read()

    def _on_reboot(self) -> None:
        """Reset the device state on a (re)boot."""

    def _extra_subscriptions(self) -> list[Subscription]:
        return []

    def _on_heartbeat_lost(self, producer_id: int) -> None:
        """The device profile's reaction to a heartbeat event (after the EMCY 0x8130)."""

    def _other_error_active(self) -> bool:
        """An error other than a heartbeat event is active (no EMCY error reset yet)."""
        return False

    # ------------------------------------------------------------------ simulated time
    def set_sim_clock(self, clock: Callable[[], float], heartbeat: bool = True) -> None:
        """Time the heartbeat consumer and the event-timer TPDOs on ``clock`` [s] (see the
        module docstring), with ``heartbeat`` also the device's own heartbeat; the owner calls
        :meth:`poll_heartbeats`, :meth:`tick_tpdos` and :meth:`tick_heartbeat`."""
        self._sim_clock = clock
        if heartbeat:
            self.node.nmt.sim_clock = clock
            self.node.nmt.start_heartbeat(self._od_int(0x1017, 0))
        with self._hb_lock:
            self._hb_last_seen = {}
            self._hb_lock.notify_all()
        if any(m._task is not None for m in self.node.tpdo.map.values()):
            self._stop_cyclic_tpdos()
            self._start_cyclic_tpdos()

    def _now(self) -> float:
        return self._sim_clock() if self._sim_clock is not None else time.monotonic()

    def poll_heartbeats(self) -> None:
        """Simulated time: heartbeat events of every producer silent beyond its consumer time."""
        now = self._now()
        with self._hb_lock:
            expired = [
                p
                for p, seen in self._hb_last_seen.items()
                if now - seen > self._hb_times_s.get(p, float("inf"))
            ]
            for producer in expired:
                del self._hb_last_seen[producer]
                self._hb_lost.add(producer)
        for producer in expired:
            self._heartbeat_event(producer)

    def tick_heartbeat(self) -> bool:
        """Simulated time: the device's heartbeat when due (while plugged)."""
        if not self._plugged:
            return False
        try:
            return self.node.nmt.tick()
        except (can.CanError, RuntimeError, OSError):
            return False

    def tick_tpdos(self) -> int:
        """Simulated time: send the event-timer TPDOs that are due; returns how many."""
        if not self._plugged or self._sim_clock is None:
            return 0
        now, sent = self._sim_clock(), 0
        for entry in self._event_tpdos:
            pdo_map, period_s, due = entry
            if due is not None and now + 1e-9 < due:
                continue
            self._publish_tpdo_values()
            self._send(pdo_map.transmit)
            entry[2] = (now if due is None else due) + period_s
            sent += 1
        self.event_tpdos_sent += sent
        return sent

    # ------------------------------------------------------------------ heartbeat consumer
    @property
    def error_register(self) -> int:
        """Error register 0x1001 (CiA 301): bit 4 while a heartbeat event is unresolved."""
        with self._hb_lock:
            if self._hb_lost:
                return ERROR_REGISTER_GENERIC | ERROR_REGISTER_COMMUNICATION
        return 0

    def consumer_entries(self) -> dict[int, tuple[int, int]]:
        """Sub-index -> (producer node id, consumer time [ms]) of object 0x1016 (empty without)."""
        try:
            array = self.node.object_dictionary[CONSUMER_HEARTBEAT_INDEX]
        except KeyError:
            return {}
        entries = {}
        for sub in array.subindices:
            if sub == 0:
                continue
            entries[sub] = decode_consumer_entry(self._od_sub_int(CONSUMER_HEARTBEAT_INDEX, sub, 0))
        return entries

    def configure_consumer(self, subindex: int, producer_id: int, consumer_time_ms: int) -> None:
        """Write 0x1016 sub ``subindex`` locally, as the device's stored configuration."""
        if not 0 <= producer_id <= 127:
            raise ValueError(f"producer_id: must be in 0..127, got {producer_id!r}")
        if not 0 <= consumer_time_ms <= 0xFFFF:
            raise ValueError(f"consumer_time_ms: must be in 0..65535, got {consumer_time_ms!r}")
        value = (producer_id << 16) | consumer_time_ms
        self.node.sdo[CONSUMER_HEARTBEAT_INDEX][subindex].raw = value

    def _on_consumer_write(self, index: int, subindex: int, od, data: bytes) -> None:
        if index != CONSUMER_HEARTBEAT_INDEX or subindex == 0:
            return
        producer, time_ms = decode_consumer_entry(int.from_bytes(data, "little"))
        entries = self.consumer_entries()
        if producer and time_ms:
            for sub, (other, other_ms) in entries.items():
                if sub != subindex and other == producer and other_ms:
                    raise SdoAbortedError(SDO_ABORT_PARAMETER_INCOMPATIBLE)
        entries[subindex] = (producer, time_ms)
        self._apply_consumer_entries(entries)

    def _apply_consumer_entries(self, entries: dict[int, tuple[int, int]] | None = None) -> None:
        """(Re)start monitoring per ``entries`` (default: the object dictionary's 0x1016)."""
        entries = self.consumer_entries() if entries is None else entries
        times = {p: ms / 1000.0 for p, ms in entries.values() if p and ms}
        with self._hb_lock:
            self._hb_times_s = times
            self._hb_last_seen = {}  # monitoring starts at the next heartbeat (CiA 301)
            self._hb_lost &= set(times)
            self._hb_lock.notify_all()
        self._resubscribe_heartbeats()
        if times and self._hb_thread is None:
            self._hb_thread = threading.Thread(
                target=self._heartbeat_monitor, daemon=True, name=f"sim-hb-{self.node_id}"
            )
            self._hb_thread.start()

    def _resubscribe_heartbeats(self) -> None:
        wanted = set(self._hb_times_s) if self._plugged else set()
        for producer in self._hb_subscribed - wanted:
            self.network.unsubscribe(HEARTBEAT_COB_BASE + producer, self._on_heartbeat)
        for producer in wanted - self._hb_subscribed:
            self.network.subscribe(HEARTBEAT_COB_BASE + producer, self._on_heartbeat)
        self._hb_subscribed = wanted

    def _on_heartbeat(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if len(data) != 1:
            return  # not a heartbeat (CiA 301: one byte, the producer's NMT state)
        producer = can_id - HEARTBEAT_COB_BASE
        recovered = False
        with self._hb_lock:
            if producer not in self._hb_times_s:
                return
            first = producer not in self._hb_last_seen
            self._hb_last_seen[producer] = self._now()
            if first:
                self._hb_lock.notify_all()  # a new deadline for the monitor
            if producer in self._hb_lost:
                self._hb_lost.discard(producer)
                recovered = not self._hb_lost
        if recovered and not self._other_error_active():
            self._send(lambda: self.node.emcy.reset())

    def _heartbeat_monitor(self) -> None:
        planned_wake = None  # when the last timed wait should have ended (monotonic s)
        catch_up_until = None  # after a late wake-up: judge expired producers from then on
        with self._hb_lock:
            while not self._hb_closed:
                if self._sim_clock is not None:  # poll_heartbeats checks on simulated time
                    self._hb_lock.wait(0.5)
                    planned_wake = None
                    continue
                now = time.monotonic()
                expired = [
                    p
                    for p, seen in self._hb_last_seen.items()
                    if now - seen > self._hb_times_s.get(p, float("inf"))
                ]
                late = planned_wake is not None and now - planned_wake > _LATE_WAKE_S
                if expired and late and catch_up_until is None:
                    # this process was stalled: heartbeats that came meanwhile may still wait
                    # in the receive queue; give the bus thread a moment before judging them
                    catch_up_until = now + _CATCH_UP_S
                if expired and catch_up_until is not None and now < catch_up_until:
                    planned_wake = None
                    self._hb_lock.wait(catch_up_until - now)
                    continue
                catch_up_until = None
                for producer in expired:
                    del self._hb_last_seen[producer]  # monitoring resumes at its next heartbeat
                    self._hb_lost.add(producer)
                if expired:
                    self._hb_lock.release()
                    try:
                        for producer in expired:
                            self._heartbeat_event(producer)
                    finally:
                        self._hb_lock.acquire()
                    continue
                deadlines = [
                    seen + self._hb_times_s[p] - now for p, seen in self._hb_last_seen.items()
                ]
                wait_s = max(0.0, min(deadlines)) + 1e-4 if deadlines else None
                planned_wake = None if wait_s is None else now + wait_s
                if not self._hb_lock.wait(wait_s):
                    continue
                planned_wake = None  # woken by a new heartbeat or a new entry, not by the time

    def _heartbeat_event(self, producer_id: int) -> None:
        if not self._plugged:
            return
        register = ERROR_REGISTER_GENERIC | ERROR_REGISTER_COMMUNICATION
        self._send(lambda: self.node.emcy.send(EMCY_HEARTBEAT_ERROR, register))
        self._on_heartbeat_lost(producer_id)

    # ------------------------------------------------------------------ fault injection
    def stop_heartbeat(self) -> None:
        """The node stays on the bus, its heartbeat stops (writes of 0x1017 do not restart it)."""
        self.node.nmt.suppressed = True
        self.node.nmt.stop_heartbeat()

    def start_heartbeat(self) -> None:
        self.node.nmt.suppressed = False
        self.node.nmt.start_heartbeat(self._od_int(0x1017, 0))

    def unplug(self) -> None:
        """Leave the bus: no heartbeat, no SDO answers, no PDOs (cable pulled)."""
        if not self._plugged:
            return
        self._plugged = False
        self.node.nmt.stop_heartbeat()
        self._stop_cyclic_tpdos()
        for cob_id, callback in self._subscriptions():
            self.network.unsubscribe(cob_id, callback)
        self._resubscribe_heartbeats()
        with self._hb_lock:
            self._hb_last_seen = {}
        del self.network[self.node_id]

    def plug(self, boot: bool = True) -> None:
        """(Re)join the bus and, with ``boot``, boot: boot-up message, PRE-OPERATIONAL."""
        if self._plugged:
            return
        self._plugged = True
        self.network.add_node(self.node)
        for cob_id, callback in self._subscriptions():
            self.network.subscribe(cob_id, callback)
        self._reload_pdos()
        self._apply_consumer_entries()
        if boot:
            self.reboot()

    def reboot(self) -> None:
        self._on_reboot()
        self._stop_cyclic_tpdos()
        # INITIALISING, boot-up frame
        self._send(lambda: self.node.nmt.send_command(NMT_RESET_NODE))
        self._send(lambda: self.node.nmt.send_command(NMT_PRE_OPERATIONAL))  # heartbeat starts

    def close(self) -> None:
        self.unplug()
        self._stop_heartbeat_monitor()

    def _stop_heartbeat_monitor(self) -> None:
        with self._hb_lock:
            self._hb_closed = True
            self._hb_lock.notify_all()
        if self._hb_thread is not None and self._hb_thread is not threading.current_thread():
            self._hb_thread.join(timeout=1.0)

    # ------------------------------------------------------------------ internals
    def _subscriptions(self) -> list[Subscription]:
        return [(NMT_COB_ID, self._on_nmt), *self._extra_subscriptions()]

    def _send(self, action: Callable[[], object]) -> None:
        try:
            action()
        except (can.CanError, RuntimeError, OSError):
            pass  # the bus went away under the simulation; a real device would not notice either

    def _od_int(self, index: int, fallback: int) -> int:
        try:
            return int(self.node.sdo[index].raw)
        except (SdoAbortedError, KeyError, TypeError):
            return fallback

    def _od_sub_int(self, index: int, subindex: int, fallback: int) -> int:
        try:
            return int(self.node.sdo[index][subindex].raw)
        except (SdoAbortedError, KeyError, TypeError):
            return fallback

    def _stop_cyclic_tpdos(self) -> None:
        self._event_tpdos = []
        for pdo_map in self.node.tpdo.map.values():
            if pdo_map._task is not None:
                pdo_map.stop()
                pdo_map._task = None

    def _start_cyclic_tpdos(self) -> None:
        self._publish_tpdo_values()
        for pdo_map in self.node.tpdo.map.values():
            if pdo_map.enabled and pdo_map.trans_type in (254, 255) and pdo_map.event_timer:
                if self._sim_clock is not None:
                    self._event_tpdos.append([pdo_map, pdo_map.event_timer / 1000.0, None])
                else:
                    self._send(lambda m=pdo_map: m.start(m.event_timer / 1000.0))

    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if len(data) != 2 or data[1] not in (0, self.node_id):
            return
        command = data[0]
        if command == NMT_START:
            self._stop_cyclic_tpdos()
            try:
                self._reload_pdos()
            except SdoAbortedError:  # an inconsistent mapping: stay silent, as a device would
                return
            self._start_cyclic_tpdos()
        elif command in (NMT_STOP, NMT_PRE_OPERATIONAL):
            self._stop_cyclic_tpdos()
        elif command in (NMT_RESET_NODE, NMT_RESET_COMMUNICATION):
            # not from the notifier thread
            threading.Thread(target=self.reboot, daemon=True).start()
