"""The study's minimum traction coefficient in three frames (docs/study.md, "Frame of the traction
coefficient").

rover-sim reports DP and Fz in each wheel's contact frame (the terrain normal at the contact: a
face's normal on a rock face, the radial line through a rock edge). This script re-runs a scenario
in both modes and expresses the same contact forces in
- the chassis frame (x along the chassis, as the rover's estimator transforms the F/T wrench with
  ``terrain_inclination_mode: chassis``, and as the paper's field F/T values were taken), and
- the level frame (DP horizontal, Fz vertical),
then takes rover-report's statistic (0.25 s window, from the hazard after the 1 s start-up,
wheels above 5 % of W/4) in each.

Usage: .venv/bin/python scripts/traction_frames.py [SCENARIO ...]   (default: rock_0.10m rock_0.22m)
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from rover_terramech import report, sim
from rover_terramech.stats import load_startup_s, window_mean
from rover_terramech.terrain import ROCK, SOIL


def frame_forces(name: str, mode: str) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """(t, {frame: (DP, Fz)} per wheel (steps, 4), the statistics window) of one run."""
    scenario = sim.load_scenario(name)
    series = sim.run(scenario, mode).series
    dynamics = sim.scenario_dynamics(scenario)
    steps = series.t_s.size
    q = np.zeros((steps, 4))
    q[:, 0], q[:, 1] = series.x_m[:, 0], series.z_m[:, 0]
    q[:, 2], q[:, 3] = series.chassis_pitch_rad[:, 0], series.body_pitch_rad[:, 0]
    axles = dynamics.axle_positions(q)
    normal, pull, rock = series.normal_force_n[:, 0], series.drawbar_pull_n[:, 0], series.on_rock[:, 0]
    beta = series.chassis_pitch_rad[:, 0]
    chassis, level = (np.empty((steps, 4)), np.empty((steps, 4))), (np.empty((steps, 4)), np.empty((steps, 4)))
    for w in range(4):
        x = axles[:, 0 if w < 2 else 1, 0]
        soil, stone = dynamics.terrain.contact(x, SOIL), dynamics.terrain.contact(x, ROCK)
        nx = np.where(rock[:, w], stone.normal_x, soil.normal_x)
        nz = np.where(rock[:, w], stone.normal_z, soil.normal_z)
        fx = normal[:, w] * nx + pull[:, w] * nz  # world: N along n, DP along the tangent (n_z, -n_x)
        fz = normal[:, w] * nz - pull[:, w] * nx
        level[0][:, w], level[1][:, w] = fx, fz
        chassis[0][:, w] = fx * np.cos(beta) + fz * np.sin(beta)
        chassis[1][:, w] = -fx * np.sin(beta) + fz * np.cos(beta)
    t = series.t_s
    window = (t >= load_startup_s())
    reached = np.flatnonzero(window & (np.abs(series.alpha_rad[:, 0]) >= math.radians(report.DEFAULT_HAZARD_DEG)))
    if reached.size:
        window &= np.arange(steps) >= reached[0]
    return t, {"contact": (pull, normal), "chassis": chassis, "level": level}, window


def minimum(t: np.ndarray, dp: np.ndarray, fz: np.ndarray, window: np.ndarray, min_load_n: float) -> float:
    dp_mean = window_mean(dp, t, report.DEFAULT_WINDOW_S)
    fz_mean = window_mean(fz, t, report.DEFAULT_WINDOW_S)
    mu = np.where(fz_mean >= min_load_n, dp_mean / np.where(fz_mean > 0.0, fz_mean, 1.0), np.inf)
    return float(mu[window].min())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenarios", nargs="*", default=["rock_0.10m", "rock_0.22m"])
    args = parser.parse_args(argv)
    min_load = report.default_min_load_n()
    print("| scenario | frame | min traction coeff. u -> c | change |")
    print("|---|---|---|---|")
    for name in args.scenarios:
        runs = {mode: frame_forces(name, mode) for mode in ("uncontrolled", "controlled")}
        for frame in ("contact", "chassis", "level"):
            u, c = (minimum(t, *forces[frame], window, min_load) for t, forces, window in
                    (runs["uncontrolled"], runs["controlled"]))
            print(f"| {name} | {frame} | {u:.3f} -> {c:.3f} | {100.0 * (c - u) / abs(u):+.1f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
