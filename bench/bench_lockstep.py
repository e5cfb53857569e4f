"""Benchmark of the lockstep mock: repeatability of the rover-report statistics and the real-time
factor of a full scenario.

Runs ``rover-bringup --mock SCENARIO --mode MODE --lockstep --record BAG`` ``--runs`` times (each
a separate process, to the end of the scenario), reads every bag with the rover-report API
(:func:`rover_terramech.analysis.read_bag`, :func:`~rover_terramech.analysis.run_metrics` with
rover-report's defaults: hazard 1 deg, 0.25 s window) and prints per run the statistics of the
comparison table (peak torque of each axle and of all wheels, lowest traction coefficient, front
load share) and the real-time factor = simulated time / wall time of the lockstep (the mock's
log line "lockstep: X s simulated in Y s of wall time"; start-up excluded).

Baseline (same run): the first run. Printed: each statistic's largest relative spread over the
runs, (max - min) / max |value|, and each run's real-time factor.

Targets: every spread <= 0.5 % and every real-time factor >= 1; exit status 1 otherwise.

Usage: .venv/bin/python bench/bench_lockstep.py [--scenario rock_0.10m] [--mode controlled]
    [--runs 3] [--timeout 900]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# a ROS domain above the 1..100 that scripts/env.sh and the tests draw from: no other stack's
# topics reach the bags
os.environ["ROS_DOMAIN_ID"] = str(101 + os.getpid() % 100)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "helpers"))
from lockstep_run import lockstep_argv  # noqa: E402  (the tests' lockstep command line)

SPREAD_TARGET = 0.005
RTF_TARGET = 1.0
LOCKSTEP_LINE = re.compile(r"lockstep: ([0-9.]+) s simulated in ([0-9.]+) s of wall time")


def run_once(scenario: str, mode: str, bag: Path, timeout_s: float) -> tuple[float, float, float]:
    """One lockstep run to the end of the scenario: (simulated s, lockstep wall s, total wall s)."""
    begin = time.monotonic()
    proc = subprocess.run(
        lockstep_argv(scenario, bag, "--mode", mode),
        capture_output=True,
        text=True,
        timeout=timeout_s,
        env=os.environ.copy(),
    )
    total_s = time.monotonic() - begin
    if proc.returncode != 0:
        raise SystemExit(f"rover-bringup failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    match = LOCKSTEP_LINE.search(proc.stderr + proc.stdout)
    if match is None:
        raise SystemExit(f"no lockstep end line in the output:\n{proc.stderr[-3000:]}")
    return float(match.group(1)), float(match.group(2)), total_s


def statistics(bag: Path) -> dict[str, float]:
    """The comparison table's per-run statistics, as rover-report computes them."""
    from rover_terramech import analysis

    run = analysis.read_bag(bag)
    m = analysis.run_metrics(
        run,
        analysis.default_min_load_n(),
        hazard_deg=analysis.DEFAULT_HAZARD_DEG,
        window_s=analysis.DEFAULT_WINDOW_S,
    )
    return {
        "max torque front [N m]": m["front"]["max_wheel_torque_nm"],
        "max torque rear [N m]": m["rear"]["max_wheel_torque_nm"],
        "max wheel torque [N m]": m["max_wheel_torque_nm"],
        "min traction coeff.": m["min_traction_coefficient"],
        "front load share": m["front_load_share"],
        "duration [s]": m["duration_s"],
    }


def spread(values: list[float]) -> float:
    scale = max(abs(v) for v in values)
    return 0.0 if scale == 0.0 else (max(values) - min(values)) / scale


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="rock_0.10m")
    parser.add_argument("--mode", default="controlled", choices=("controlled", "uncontrolled"))
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=900.0, help="per run [s]")
    args = parser.parse_args(argv)
    stats: list[dict[str, float]] = []
    rtfs: list[float] = []
    with tempfile.TemporaryDirectory(prefix="bench_lockstep_") as tmp:
        for i in range(args.runs):
            bag = Path(tmp) / f"run_{i}"
            sim_s, lock_s, total_s = run_once(args.scenario, args.mode, bag, args.timeout)
            rtfs.append(sim_s / lock_s)
            stats.append(statistics(bag))
            print(
                f"run {i + 1}: {sim_s:.2f} s simulated in {lock_s:.1f} s "
                f"(real-time factor {rtfs[-1]:.2f}; whole run with start-up {total_s:.1f} s)",
                flush=True,
            )
    print(f"\n{args.scenario} {args.mode}, {args.runs} lockstep runs (baseline: run 1)")
    print(f"{'statistic':28s} " + " ".join(f"{'run ' + str(i + 1):>12s}" for i in range(args.runs)))
    ok = True
    for name in stats[0]:
        values = [s[name] for s in stats]
        worst = spread(values)
        ok &= worst <= SPREAD_TARGET
        print(
            f"{name:28s} "
            + " ".join(f"{v:12.6g}" for v in values)
            + f"   spread {100 * worst:.4f} %"
        )
    print(
        "real-time factor: "
        + ", ".join(f"{r:.2f}" for r in rtfs)
        + f" (target >= {RTF_TARGET:g}); spread target <= {100 * SPREAD_TARGET:g} %"
    )
    ok &= min(rtfs) >= RTF_TARGET
    print("met" if ok else "MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
