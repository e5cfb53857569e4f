"""One child process of ``rover-bringup``: a group of nodes run by :class:`.bringup.Bringup`.

    python -m rover_bringup.group --name NAME --events FD [--niceness N] SPEC_JSON

Started by :mod:`.supervisor`, never by hand. ``--niceness N``: the offset it adds to its own
niceness before it starts a thread (config/scheduling.yaml, :mod:`.scheduling`). ``SPEC_JSON``
(a file in the supervisor's private temporary directory) holds the group's part of the plan
(:func:`write_spec`): the mode, the executor, the bag's metadata, each node's name and merged
parameter values, and the bag path when the group is the recorder. The child talks to the
supervisor over two pipes, one JSON object per line:

* events, child -> supervisor, on file descriptor ``FD``: ``ready`` once every node is built
  (``nodes``: the node names; ``readers`` and ``writers``: this process's subscriptions and
  publishers per topic; ``device_paths``: the mock's udev name -> pty symlink, ``--mock``
  only), ``matched`` in answer to ``match`` (``unmatched``: what did not match in time, one
  line each), ``finished`` when a non-looping replay reached the end of its bag;
* commands, supervisor -> child, on stdin: ``start_replay`` with ``readers``, the readers of the
  other processes the replay waits for; ``match`` with ``readers`` and ``writers``, those of the
  whole stack: the child waits (at most :data:`LOCKSTEP_MATCH_S`) until each of its publishers
  has matched every reader of its topic and each of its subscriptions every writer
  (:func:`unmatched`), then reports ``matched``; ``start_lockstep``: the mock's time may run.
  End of file on stdin (the supervisor is gone) stops the child, so it never outlives the
  supervisor.

SIGINT and SIGTERM stop the child cleanly: the nodes are destroyed and a bag is closed (MCAP
summary, metadata.yaml). A shutdown that takes longer than
``slow_close.CLOSE_STACK_DUMP_S`` prints every thread's stack on stderr, before the supervisor's
SIGKILL. Exit status: 0 after a clean stop, 2 for a configuration error (an
undeclared parameter), 1 when a node cannot start or the recorder failed to write.
"""

from __future__ import annotations

import signal
import sys
import threading

_stop = threading.Event()
if __name__ == "__main__":  # the child process: first, before the slow imports
    for _sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_sig, lambda *_: _stop.set())

import argparse  # noqa: E402  (after the signal handlers: a signal during import stops cleanly)
import json  # noqa: E402
import os  # noqa: E402
import queue  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Sequence  # noqa: E402

from rover_common.niceness import apply_niceness  # noqa: E402

from . import nodes as stack  # noqa: E402
from .plan import Plan  # noqa: E402
from .slow_close import stack_dump_if_slow  # noqa: E402

PROG = "rover-bringup"
#: Seconds the replay waits for its readers in the other processes before it plays anyway
#: (design choice: discovery of a few processes on a loaded 2-core machine takes 1-5 s).
REPLAY_MATCH_S = 10.0
#: Seconds a child waits for its endpoints to match the whole stack's before ``--lockstep``
#: time runs, then reports what is unmatched (design choice: discovery of a few processes on a
#: loaded 2-core machine takes 1-5 s; a match that takes longer is a fault worth naming).
LOCKSTEP_MATCH_S = 30.0


def write_spec(
    path: Path,
    plan: Plan,
    name: str,
    nodes: list[tuple[stack.NodeSpec, dict[str, Any]]],
    *,
    record: bool,
) -> None:
    """Write the part of ``plan`` the group ``name`` runs (``nodes``; the recorder if
    ``record``) as the child's SPEC_JSON."""
    spec = {
        "group": name,
        "mode": plan.mode,
        "executor": plan.executor,
        "custom_data": plan.custom_data or {},
        "record": plan.record if record else None,
        "use_sim_time": plan.use_sim_time,
        "nodes": [{"node_name": s.node_name, "params": values} for s, values in nodes],
    }
    path.write_text(json.dumps(spec, indent=1), encoding="utf-8")


def read_spec(path: Path) -> tuple[str, Plan]:
    """The group name and its :class:`Plan` from SPEC_JSON; ValueError naming an unknown node."""
    spec = json.loads(Path(path).read_text(encoding="utf-8"))
    by_name = {s.node_name: s for s in stack.nodes_for(spec["mode"])}
    nodes = []
    for entry in spec["nodes"]:
        if entry["node_name"] not in by_name:
            raise ValueError(
                f"{path}: node_name {entry['node_name']!r} is no node of mode {spec['mode']}"
            )
        nodes.append((by_name[entry["node_name"]], dict(entry["params"])))
    plan = Plan(
        spec["mode"],
        nodes,
        record=spec["record"],
        custom_data=dict(spec["custom_data"]),
        executor=spec["executor"],
        processes="one",
        use_sim_time=bool(spec.get("use_sim_time", False)),
    )
    return str(spec["group"]), plan


class Channel:
    """The two pipes to the supervisor: events out on ``fd``, commands in from stdin."""

    def __init__(self, fd: int, stop: threading.Event) -> None:
        self._events = os.fdopen(fd, "w", buffering=1, encoding="utf-8")
        self._lock = threading.Lock()
        self.commands: queue.Queue = queue.Queue()
        self._stop = stop
        threading.Thread(target=self._read, name="supervisor_commands", daemon=True).start()

    def send(self, event: str, **fields: Any) -> None:
        with self._lock:
            try:
                self._events.write(json.dumps({"event": event, **fields}) + "\n")
            except OSError:  # the supervisor is gone: stdin's end of file stops the child
                pass

    def _read(self) -> None:
        for line in sys.stdin:
            try:
                self.commands.put(json.loads(line))
            except ValueError:
                print(f"{PROG}: bad command from the supervisor: {line!r}", file=sys.stderr)
        self._stop.set()  # end of file: the supervisor is gone


def _device_paths(bringup: Any) -> dict[str, str]:
    mock = bringup.nodes.get("mock_hardware_node")
    paths = getattr(mock, "device_paths", None) if mock is not bringup.replay else None
    if callable(paths):
        paths = paths()
    return {str(k): str(v) for k, v in (paths or {}).items()}


def _local_nodes(bringup: Any) -> list[Any]:
    """This process's nodes and recorder, without the replay (its readers are not waited for)."""
    nodes = [*bringup.nodes.values()] + ([bringup.recorder] if bringup.recorder else [])
    return [node for node in nodes if node is not bringup.replay]


def published_topics(bringup: Any) -> dict[str, int]:
    """Writers per topic of this process's nodes and recorder (not the replay's own)."""
    writers: dict[str, int] = {}
    for node in _local_nodes(bringup):
        for pub in node.publishers:
            writers[pub.topic_name] = writers.get(pub.topic_name, 0) + 1
    return writers


def unmatched(bringup: Any, readers: dict[str, int], writers: dict[str, int]) -> list[str]:
    """This process's endpoints that have not matched the stack's yet, one line each: a publisher
    with fewer matched subscriptions than ``readers`` of its topic, a subscription with fewer
    matched publishers than ``writers`` (a DDS match is two-way: a sample reaches a reader once
    both sides know each other)."""
    missing = []
    for node in _local_nodes(bringup):
        for pub in node.publishers:
            want, have = int(readers.get(pub.topic_name, 0)), pub.get_subscription_count()
            if have < want:
                missing.append(
                    f"{pub.topic_name}: {node.get_name()}'s publisher matched {have} of {want} "
                    "readers"
                )
        for sub in node.subscriptions:
            want, have = int(writers.get(sub.topic_name, 0)), sub.get_publisher_count()
            if have < want:
                missing.append(
                    f"{sub.topic_name}: {node.get_name()}'s subscription matched {have} of "
                    f"{want} writers"
                )
    return missing


def _match(bringup: Any, channel: Channel, command: dict[str, Any], stop: threading.Event) -> None:
    """Wait until :func:`unmatched` is empty or :data:`LOCKSTEP_MATCH_S` passed; report it."""
    readers, writers = command.get("readers") or {}, command.get("writers") or {}
    deadline = time.monotonic() + LOCKSTEP_MATCH_S
    missing = unmatched(bringup, readers, writers)
    while missing and time.monotonic() < deadline and not stop.wait(0.02):
        missing = unmatched(bringup, readers, writers)
    channel.send("matched", unmatched=missing)


def run(name: str, plan: Plan, channel: Channel, stop: threading.Event) -> int:
    """Start the group, report ``ready``, serve the supervisor until ``stop``; exit status."""
    from rover_common.config import ConfigError

    from .bringup import Bringup, report_recording, report_start_failure

    bringup = Bringup(plan, whole_stack=False, monitor_name=f"rover_bringup_{name}")
    bringup.stop_event = stop  # a signal, end of file on stdin or a recorder error ends the run
    code = 0
    try:
        bringup.start()
        names = list(bringup.nodes) + ([bringup.recorder.get_name()] if bringup.recorder else [])
        channel.send(
            "ready",
            nodes=names,
            readers=dict(bringup.subscribed_topics()),
            writers=published_topics(bringup),
            device_paths=_device_paths(bringup),
        )
        finished_sent = False
        while not stop.wait(0.05):
            if not finished_sent and bringup.replay_finished():
                channel.send("finished")
                finished_sent = True
            try:
                command = channel.commands.get_nowait()
            except queue.Empty:
                continue
            if command.get("cmd") == "match":  # a thread: stop and replay stay served
                threading.Thread(
                    target=_match, args=(bringup, channel, command, stop), daemon=True
                ).start()
            if command.get("cmd") == "start_lockstep":
                bringup.release_lockstep()
            if command.get("cmd") == "start_replay" and bringup.replay is not None:
                # readers in other processes: discovery across processes takes longer
                bringup.start_replay(command.get("readers") or {}, timeout_s=REPLAY_MATCH_S)
    except (ConfigError, RuntimeError) as exc:
        code = report_start_failure(PROG, exc)
    finally:
        with stack_dump_if_slow():  # a shutdown that hangs says where, before the SIGKILL
            bringup.shutdown()
    recording = report_recording(bringup)
    return code or recording


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m rover_bringup.group",
        description="One child process of rover-bringup (started by its supervisor).",
    )
    parser.add_argument("--name", required=True, help="the group's name")
    parser.add_argument("--events", type=int, required=True, help="file descriptor of events")
    parser.add_argument(
        "--niceness", type=int, default=None, help="offset to this process's niceness, first"
    )
    parser.add_argument("spec", help="the group's SPEC_JSON")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.niceness is not None:  # before any thread: each inherits its creator's niceness
        apply_niceness(args.niceness, f"{PROG}: {args.name}")
    channel = Channel(args.events, _stop)
    try:
        name, plan = read_spec(Path(args.spec))
    except (OSError, ValueError, KeyError) as exc:
        print(f"{PROG}: {args.name}: bad group spec: {exc}", file=sys.stderr)
        sys.exit(2)
    sys.exit(run(name, plan, channel, _stop))


if __name__ == "__main__":
    main()
