"""``rover-bringup --mock SCENARIO --lockstep --record BAG`` as users run it (a subprocess), for
the system tests that need a repeatable mock run whatever the machine's load: in lockstep the
physics waits for the drivers' answers, so a busy core slows the run down but does not change
what the wheel loop sees."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from rover_common.config import config_path, load_yaml

#: Log lines that mark a failed run even when it exits 0.
BAD_LOG_LINES = ("Traceback", "callback error", "no answer from", "not matched")


def private_env(run: int) -> dict[str, str]:
    """The environment with a ROS domain of its own for each run, above the 1..100 that
    scripts/env.sh and tests/conftest.py draw from: no other stack's topics reach the bag."""
    env = os.environ.copy()
    env["ROS_DOMAIN_ID"] = str(101 + (os.getpid() + 50 * run) % 100)
    return env


def shortened_scenario(name: str, folder: Path, duration_s: float) -> Path:
    """A copy of ``config/scenarios/<name>.yaml`` that ends at ``duration_s`` (simulated)."""
    text = config_path(f"scenarios/{name}.yaml").read_text()
    lines = [
        f'duration_s: {{value: {duration_s}, source: "test: shortened"}}'
        if line.startswith("duration_s:")
        else line
        for line in text.splitlines()
    ]
    path = folder / f"{name}_short.yaml"
    path.write_text("\n".join(lines) + "\n")
    assert load_yaml(path)["duration_s"]["value"] == duration_s
    return path


def lockstep_argv(scenario: str | Path, bag: Path, *args: str) -> list[str]:
    """The command line of a lockstep run of ``scenario`` (a name or a YAML path) recorded to
    ``bag``, with extra rover-bringup ``args`` (also bench/bench_lockstep.py's)."""
    return [
        sys.executable,
        "-m",
        "rover_bringup.bringup",
        "--mock",
        str(scenario),
        "--lockstep",
        "--record",
        str(bag),
        *args,
    ]


def run_lockstep(scenario: Path, bag: Path, run: int, *args: str, timeout_s: float = 300.0) -> str:
    """Run the scenario in lockstep, recorded to ``bag`` (extra rover-bringup ``args``); checks
    that it exits 0 with none of :data:`BAD_LOG_LINES`, and returns its output."""
    proc = subprocess.run(
        lockstep_argv(scenario, bag, *args),
        capture_output=True,
        text=True,
        timeout=timeout_s,
        env=private_env(run),
    )
    assert proc.returncode == 0, (proc.returncode, proc.stdout, proc.stderr[-4000:])
    for bad in BAD_LOG_LINES:
        assert bad not in proc.stderr, proc.stderr[-4000:]
    return proc.stdout + proc.stderr
