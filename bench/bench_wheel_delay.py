"""Benchmark: the delay margin of the wheel-speed loop on each soil set, on the pitch-plane
dynamics (no ROS, no CAN).

The loop is the wheel driver's own law (:class:`rover_driver.control.pid.VelocityPid`, the gains,
torque limit and rate of ``config/nodes/wheel_pid_node.yaml``), closed around the dynamics of the
mock (:class:`rover_terramech.dynamics.model.Dynamics` on ``soil_id_level``, whose front/rear rate
steps excite it): each tick reads the wheel rates as they were ``delay`` earlier, and its torque is
held over the physics step (as the mock holds the drives' torque). The PID's torque is applied
at the shaft as commanded (the drive's current conversion, k_t (I - I_0 sign w) N eta, left out).
A run **oscillates** when the front-left normal force varies by more than
``OSCILLATION_FRACTION`` of its mean over the last half of the run (the stable loop holds it to
about 0.2 % after the steps; an unstable one rocks the rover between its axles, 30/70 N and
more). The **margin** is the largest delay of ``DELAYS_S`` below the first one that oscillates.

Two physics steps: ``--fine-step-s`` (default 5 ms, finer than the loop: the loop's own margin)
and the scenario's own (20 ms, the mock's: its zero-order hold costs about half a step of it).

Baseline: the same loop with no delay, same run (its normal-force spread is printed).
Target: on every soil set at the fine step, a margin of at least ``TARGET_PERIODS`` control
periods (design choice: the loop's own period of transport delay, SYNC to RPDO, plus as much
again for a late tick on a loaded computer). Exit 1 when a soil misses it; the ratio printed is
margin / target.

Run: .venv/bin/python bench/bench_wheel_delay.py [--soil NAME] [--duration S] [--fine-step-s S]
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
from dataclasses import replace

import numpy as np

from rover_common.config import node_defaults
from rover_driver.control.pid import PidGains, VelocityPid
from rover_terramech.sim.scenario import load_scenario, scenario_dynamics
from rover_terramech.wheel.soils import soil_names

SCENARIO = "soil_id_level"
DELAYS_S = (0.0, 0.01, 0.02, 0.03, 0.04, 0.06, 0.08, 0.1)
OSCILLATION_FRACTION = 0.05  # normal-force std / mean over the last half of the run
TARGET_PERIODS = 2.0


@functools.cache
def loop_params() -> tuple[PidGains, float]:
    """The wheel PID's gains and control period from its parameters file (read once)."""
    p = node_defaults("wheel_pid_node")
    gains = PidGains(float(p["kp"]), float(p["ki"]), float(p["kd"]), float(p["torque_limit_nm"]))
    return gains, 1.0 / float(p["rate_hz"])


def normal_force_spread(
    soil: str, delay_s: float, step_s: float, duration_s: float
) -> tuple[float, float]:
    """(std, mean) of the front-left normal force over the last half of the run [N]."""
    gains, period_s = loop_params()
    scenario = replace(load_scenario(SCENARIO).with_soil(soil), dt_s=step_s)
    dyn = scenario_dynamics(scenario)
    state = dyn.initial_state(scenario.start_x_m, 0.0, n=1)
    dyn.warm_up(state)
    pids = [VelocityPid(gains) for _ in range(4)]
    rates = [np.zeros(4)]  # wheel spin rates after each physics step (index k: time k * step)
    torque_nm, tick, steps = np.zeros(4), 0, int(round(duration_s / step_s))
    no_brake = np.zeros((1, 4))
    fz: list[float] = []
    for k in range(steps):
        t_s = k * step_s
        cmd = np.asarray(scenario.wheel_speeds_rad_s(t_s))
        while tick * period_s < t_s + step_s - 1e-9:  # the ticks inside this step
            seen = max(0, math.floor((tick * period_s - delay_s) / step_s + 1e-9))
            measured = rates[min(seen, len(rates) - 1)]
            torque_nm = np.array(
                [pid.update(c, m, period_s) for pid, c, m in zip(pids, cmd, measured, strict=True)]
            )
            tick += 1
        state, out = dyn.step(
            state,
            cmd[None],
            np.zeros(1),
            step_s,
            motor_torque_nm=torque_nm[None],
            brake_nm=no_brake,
        )
        rates.append(np.array(state.u[0, 4:8]))
        fz.append(float(out.normal_force_n[0, 0]))
    late = np.array(fz[len(fz) // 2 :])
    return float(late.std()), float(late.mean())


def margin_s(soil: str, step_s: float, duration_s: float) -> tuple[float | None, list[str]]:
    """The delay margin (None: even no delay oscillates) and one printed line per delay."""
    margin, lines = None, []
    for delay_s in DELAYS_S:
        std_n, mean_n = normal_force_spread(soil, delay_s, step_s, duration_s)
        oscillates = std_n > OSCILLATION_FRACTION * mean_n
        lines.append(
            f"  step {step_s * 1e3:4.1f} ms, delay {delay_s * 1e3:5.0f} ms: Fz fl std "
            f"{std_n:7.2f} N of mean {mean_n:6.1f} N" + ("  OSCILLATES" if oscillates else "")
        )
        if oscillates:
            break
        margin = delay_s
    return margin, lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--soil", choices=soil_names(), default=None, help="one set (default all)")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    parser.add_argument("--fine-step-s", type=float, default=0.005, help="the fine physics step")
    args = parser.parse_args(argv)
    _, period_s = loop_params()
    target_s = TARGET_PERIODS * period_s
    mock_step_s = float(load_scenario(SCENARIO).dt_s)
    ok = True
    for soil in [args.soil] if args.soil else soil_names():
        for step_s in (args.fine_step_s, mock_step_s):
            margin, lines = margin_s(soil, step_s, args.duration)
            print(f"{soil}, physics step {step_s * 1e3:.1f} ms:")
            print("\n".join(lines))
            shown = "none" if margin is None else f"{margin * 1e3:.0f} ms"
            ratio = 0.0 if margin is None else margin / target_s
            verdict = ""
            if step_s == args.fine_step_s:
                met = margin is not None and margin >= target_s - 1e-12
                ok &= met
                verdict = f" -> target {target_s * 1e3:.0f} ms: " + ("met" if met else "MISSED")
            print(f"  delay margin {shown}, ratio {ratio:.2f}{verdict}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
