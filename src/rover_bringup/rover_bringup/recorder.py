"""Record every public topic (docs/interfaces.md, :data:`rover_common.interfaces.TOPICS`) to a
rosbag2 MCAP bag with rosbags.

Generic, type-agnostic recording: each topic is subscribed with ``raw=True``, so rclpy hands
over the serialized CDR bytes exactly as rosbag2 stores them; the message definitions written
into the bag come from rosbags' ROS 2 Jazzy typestore. The output is a rosbag2 directory
(``BAG/metadata.yaml`` + ``BAG/BAG.mcap``), readable by rosbags, ``ros2 bag`` and any MCAP tool.

Crash safety: callbacks only queue ``(connection, log time, bytes)``; one writer thread writes
them. rosbags' MCAP writer closes a chunk each 1 MiB; the writer thread also closes the open
chunk and flushes the file every ``chunk_period_s``, so a crash (SIGKILL, power loss after the
OS wrote back) leaves every message older than about one period in complete chunks. Such a
file has no summary or footer; :func:`rover_mock.replay.read_truncated_mcap` (and so the
replay and :func:`recover`) read it up to the last complete chunk. On SIGINT/SIGTERM and on
node destruction the queue is drained and the bag closed properly (summary, footer,
metadata.yaml).

Faults: the queue between the callbacks and the writer thread holds at most ``max_queue``
messages; a message arriving at a full queue is dropped and counted (``dropped``), so a writer
that cannot keep up costs messages, not unbounded memory. A write error (disk full, I/O error)
stops the writer: it is kept as :attr:`BagWriter.error` (the error and the file), every later
message is dropped and counted, ``on_error`` is called once, and the recorder's status on
/diagnostics turns ERROR naming the error and the file. ``rover-bringup --record`` and
``python -m rover_bringup.recorder`` then end with exit status 1 and the error on stderr.

TF: a bag that records a joint-state topic also gets ``/tf_static`` (the URDF's fixed joints)
and ``/tf`` (body pitch and wheel angles from each joint-state message), :mod:`.description.bag_tf`.

``python -m rover_bringup.recorder --out BAG [--topics T ...]`` records until Ctrl-C/SIGTERM.
"""

from __future__ import annotations

import argparse
import queue
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rover_common import interfaces as table
from rover_common.ros import (
    ERROR,
    OK,
    WARN,
    Diagnostics,
    declare,
    executor_for,
    exit_on_bad_executor_kind,
    message_class,
)

from .description.bag_tf import JOINT_TOPICS, TF_ROWS, recorder_tf
from .slow_close import stack_dump_if_slow

#: Subscription depth: a deep reader queue so bursts are not dropped before the callback runs.
RECORD_DEPTH = 200
#: Default bound of the writer queue [messages]: the mock stack publishes about 1500 messages/s
#: (four F/T sensors at 200 Hz, the IMU's two topics at 100 Hz, the drives' and the estimator's
#: topics), so 20000 messages bridge a writer stall of about 13 s; at most a few hundred bytes
#: each (sensor_msgs/Imu: 300 B of CDR), that is under 10 MB of memory (design choice).
DEFAULT_MAX_QUEUE = 20000


def subscription_qos(kind: str) -> QoSProfile:
    """Best effort for sensor streams (matches both kinds of publisher), reliable for commands,
    reliable and transient local for latched topics (the last value is recorded too)."""
    reliable = kind in (table.COMMAND, table.LATCHED)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if kind == table.LATCHED else DurabilityPolicy.VOLATILE
        ),
    )


def offered_qos(kind: str) -> list[Any]:
    """The publishers' QoS of docs/interfaces.md, as rosbag2 metadata (``offered_qos_profiles``)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    reliable = kind in (table.COMMAND, table.LATCHED)
    depth = {table.COMMAND: 10, table.LATCHED: 1}.get(kind, 5)
    zero = QosTime(0, 0)
    return [
        Qos(
            QosHistory.KEEP_LAST,
            depth,
            QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
            QosDurability.TRANSIENT_LOCAL if kind == table.LATCHED else QosDurability.VOLATILE,
            zero,
            zero,
            QosLiveliness.AUTOMATIC,
            zero,
            False,
        )
    ]


class BagWriter:
    """A rosbags MCAP writer fed from a queue by one thread (see the module docstring)."""

    def __init__(
        self,
        path: str | Path,
        rows: Sequence[table.Topic],
        chunk_period_s: float = 1.0,
        custom_data: dict[str, str] | None = None,
        max_queue: int = DEFAULT_MAX_QUEUE,
        on_error: Callable[[str], None] | None = None,
        tf: Any = None,
    ) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        if not chunk_period_s > 0.0:
            raise ValueError(f"chunk_period_s: must be > 0, got {chunk_period_s}")
        if not (isinstance(max_queue, int) and max_queue >= 1):
            raise ValueError(f"max_queue: must be an integer >= 1, got {max_queue!r}")
        self.path = Path(path)
        self.max_queue = max_queue
        self.on_error = on_error
        #: the write error that stopped the writer ("OSError: [Errno 28] ... (file BAG/BAG.mcap)")
        self.error: str | None = None
        self.dropped = 0  # messages not written: queue full, or after a write error
        self.chunk_period_s = float(chunk_period_s)
        self._writer = Writer(
            self.path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP
        )
        for key, value in (
            custom_data or {}
        ).items():  # rosbag2 metadata.yaml custom_data (bag format >= 6)
            self._writer.set_custom_data(str(key), str(value))
        self._writer.open()
        if not hasattr(
            self._writer.storage, "close_chunk"
        ):  # rosbags internals this file relies on
            raise RuntimeError(
                "rosbags MCAP storage has no close_chunk(): check the pinned rosbags version"
            )
        store = get_typestore(Stores.ROS2_JAZZY)
        self.tf = tf  # a description.bag_tf.BagTf: /tf_static and /tf written beside the messages
        rows = list(rows) + (list(TF_ROWS) if tf is not None else [])
        self.connections = {
            row.name: self._writer.add_connection(
                row.name, row.msgtype, typestore=store, offered_qos_profiles=offered_qos(row.qos)
            )
            for row in rows
        }
        self.counts: dict[str, int] = {row.name: 0 for row in rows}
        self.bytes_written = 0
        self.chunks_flushed = 0
        self._queue: queue.Queue = queue.Queue(maxsize=max_queue)
        self._drop_lock = threading.Lock()
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bag_writer", daemon=True)
        self._thread.start()

    def put(self, topic: str, log_time_ns: int, data: bytes) -> None:
        """Queue one serialized message (any thread, never blocks); dropped and counted when the
        queue is full or the writer has failed."""
        if self._closed.is_set():
            return
        if self.error is None:
            try:
                self._queue.put_nowait((topic, log_time_ns, data))
                return
            except queue.Full:
                pass
        self._count_drop()

    def _count_drop(self, count: int = 1) -> None:
        with self._drop_lock:
            self.dropped += count

    @property
    def queued(self) -> int:
        """Messages waiting for the writer thread."""
        return self._queue.qsize()

    @property
    def written(self) -> int:
        return sum(self.counts.values())

    @property
    def file(self) -> Path:
        """The MCAP file of the bag."""
        return Path(self._writer.storage.path)

    def _run(self) -> None:
        next_flush = time.monotonic() + self.chunk_period_s
        while True:
            timeout = max(0.0, next_flush - time.monotonic())
            try:
                item = self._queue.get(timeout=timeout)
            except queue.Empty:
                item = None
            if item is _STOP:
                return
            try:
                if item is not None:
                    self._write(*item)
                if time.monotonic() >= next_flush:
                    self._flush()
                    next_flush = time.monotonic() + self.chunk_period_s
            except Exception as exc:  # disk full, I/O error: stop writing, report it
                self._fail(exc, lost=1 if item is not None else 0)
                return

    def _fail(self, exc: BaseException, lost: int) -> None:
        """Keep the first write error, count what will not be written, tell ``on_error``."""
        if self.error is not None:
            return
        self.error = f"{type(exc).__name__}: {exc} (file {self.file})"
        self._count_drop(lost + self._discard_queue())
        if self.on_error is not None:
            self.on_error(self.error)

    def _discard_queue(self) -> int:
        discarded = 0
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return discarded
            discarded += item is not _STOP

    def _write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        self._writer.write(self.connections[topic], log_time_ns, data)
        self.counts[topic] += 1
        self.bytes_written += len(data)
        for tf_topic, tf_data in self.tf.derived(topic, log_time_ns, data) if self.tf else ():
            self._write(tf_topic, log_time_ns, tf_data)

    def _flush(self) -> None:
        """Close the open chunk (if it holds messages) and push the file to the OS (writer thread
        only)."""
        storage = self._writer.storage
        if storage.chunk.msgs:
            storage.close_chunk()
            self.chunks_flushed += 1
        storage.bio.flush()

    def set_custom_data(self, key: str, value: str) -> None:
        """Add a metadata custom_data entry; written with metadata.yaml at :meth:`close`."""
        if self._closed.is_set():
            raise ValueError(f"custom_data {key!r}: the bag is closed already")
        self._writer.set_custom_data(str(key), str(value))

    def close(self) -> None:
        """Write what is queued, then the summary, footer and metadata.yaml (idempotent). After a
        write error the queue is discarded (counted as dropped) and closing is attempted; a
        failure to close is kept in :attr:`error` too, never raised."""
        if self._closed.is_set():
            return
        self._closed.set()
        while self._thread.is_alive():  # the writer drains the queue, so the marker gets in
            try:
                self._queue.put(_STOP, timeout=0.1)
                break
            except queue.Full:
                continue
        self._thread.join()
        try:
            while self.error is None:  # messages queued after the stop marker
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    break
                if item is not _STOP:
                    self._write(*item)
            self._count_drop(self._discard_queue())
            self._writer.close()
        except Exception as exc:
            self._fail(exc, lost=0)


_STOP = object()


class RecorderNode(Node):
    """Subscribes to every public topic and writes a bag; the bag closes with the node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("rover_recorder", **kwargs)
        bag = declare(self, "bag", "", "output rosbag2 directory (must not exist)", read_only=True)
        names = declare(
            self,
            "topics",
            [t.name for t in table.TOPICS],
            "topics to record (default: every public topic of docs/interfaces.md)",
            read_only=True,
        )
        custom = declare(
            self,
            "custom_data",
            ["recorder=rover_bringup"],
            "KEY=VALUE entries for the bag's metadata custom_data (rover-bringup adds scenario, "
            "mode, source; rover-report reads scenario and mode)",
            read_only=True,
        )
        period = declare(
            self,
            "chunk_period_s",
            1.0,
            "close and flush an MCAP chunk at least this often [s]: the most a crash can lose",
            read_only=True,
            float_range=(0.05, 60.0),
        )
        max_queue = declare(
            self,
            "max_queue",
            DEFAULT_MAX_QUEUE,
            "bound of the writer queue [messages]: beyond it messages are dropped and counted "
            "(20000: a writer stall of about 13 s at the mock stack's ~1500 messages/s, under "
            "10 MB)",
            read_only=True,
            int_range=(1, 10_000_000),
        )
        if not bag:
            raise ValueError("bag: an output path is required")
        rows = [table.topic(name) for name in names]
        tf = recorder_tf() if any(r.name in JOINT_TOPICS for r in rows) else None
        self.writer = BagWriter(bag, rows, period, parse_custom_data(custom), int(max_queue), tf=tf)
        self._clock = self.get_clock()
        for row in rows:
            self.create_subscription(
                message_class(row.msgtype),
                row.name,
                self._callback(row.name),
                subscription_qos(row.qos),
                raw=True,
            )
        self.diagnostics = Diagnostics(self)
        self.health = self.diagnostics.add("bag recorder", str(bag))
        self.health.set(OK, "recording")
        self.diagnostics.on_publish(self._refresh)

    def _callback(self, topic: str):
        put = self.writer.put
        clock = self._clock

        def on_message(data: bytes) -> None:
            put(topic, clock.now().nanoseconds, data)

        return on_message

    def _refresh(self) -> None:
        writer = self.writer
        dropped_before = int(self.health.values.get("dropped", "0"))
        self.health.values.update(
            {
                "messages": str(writer.written),
                "bytes": str(writer.bytes_written),
                "chunks_flushed": str(writer.chunks_flushed),
                "queued": str(writer.queued),
                "queue_capacity": str(writer.max_queue),
                "dropped": str(writer.dropped),
                "file": str(writer.file),
            }
        )
        if writer.error is not None:
            self.health.set(ERROR, f"write failed, recording stopped: {writer.error}")
        elif writer.dropped > dropped_before:
            self.health.set(
                WARN,
                f"writer queue full ({writer.max_queue} messages): "
                f"{writer.dropped - dropped_before} dropped in the last period",
            )
        else:
            self.health.set(OK, "recording")

    @property
    def written(self) -> int:
        return self.writer.written

    def destroy_node(self) -> None:
        self.writer.close()
        super().destroy_node()


def parse_custom_data(entries: Sequence[str]) -> dict[str, str]:
    """``["scenario=slope_10deg", ...]`` -> ``{"scenario": "slope_10deg"}``; ValueError naming a
    bad entry."""
    out: dict[str, str] = {}
    for entry in entries:
        key, sep, value = str(entry).partition("=")
        if not sep or not key.strip():
            raise ValueError(f"custom_data: expected KEY=VALUE, got {entry!r}")
        out[key.strip()] = value
    return out


def recover(crashed: str | Path, out: str | Path) -> int:
    """Rewrite the readable part of a crashed recording as a complete bag; returns its message
    count."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from rover_mock.replay import BagSource

    source = BagSource(crashed)
    store = get_typestore(Stores.ROS2_JAZZY)
    count = 0
    with Writer(
        Path(out), version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP
    ) as writer:
        conns = {}
        for topic, msgtype in sorted(source.types.items()):
            kind = table.BY_NAME[topic].qos if topic in table.BY_NAME else table.SENSOR
            conns[topic] = writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=offered_qos(kind)
            )
        for msg in source.messages():
            writer.write(conns[msg.topic], msg.log_time_ns, msg.data)
            count += 1
    return count


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m rover_bringup.recorder",
        description="Record the rover's public topics to a rosbag2 MCAP bag "
        "until Ctrl-C / SIGTERM.",
    )
    parser.add_argument("--out", required=True, help="output rosbag2 directory (must not exist)")
    parser.add_argument(
        "--topics", nargs="+", default=None, help="topics (default: all of docs/interfaces.md)"
    )
    parser.add_argument("--chunk-period", type=float, default=1.0, help="chunk flush period [s]")
    parser.add_argument(
        "--recover", metavar="CRASHED", help="instead: rewrite a crashed recording into --out"
    )
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.recover:
        print(f"recovered {recover(args.recover, args.out)} messages into {args.out}")
        return
    if Path(args.out).exists():
        print(f"--out: {args.out!r} exists already", file=sys.stderr)
        sys.exit(2)
    exit_on_bad_executor_kind(parser.prog)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    overrides = [
        Parameter("bag", value=args.out),
        Parameter("chunk_period_s", value=float(args.chunk_period)),
    ]
    if args.topics:
        overrides.append(Parameter("topics", value=list(args.topics)))
    node = RecorderNode(parameter_overrides=overrides)
    executor = executor_for(node)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    print(f"recording {len(node.writer.connections)} topics to {args.out}", flush=True)
    node.writer.on_error = lambda _error: stop.set()
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        with stack_dump_if_slow():  # a close that hangs says where, before the SIGKILL
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
    if node.writer.error is not None:
        print(
            f"{parser.prog}: recording failed: {node.writer.error}; {node.written} messages "
            f"written, {node.writer.dropped} dropped",
            file=sys.stderr,
        )
        sys.exit(1)
    print(f"bag closed: {args.out} ({node.written} messages)", flush=True)


if __name__ == "__main__":
    main()
