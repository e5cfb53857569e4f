"""Simulated runs: N rovers at constant body pitch in one batch, or one rover with its controller.

:func:`simulate_batch` steps N rovers, each holding a constant commanded body pitch, in one
vectorised run of the pitch-plane dynamics (:class:`rover_terramech.dynamics.model.Dynamics`,
paper §III.A.2, eq 12, Algorithm 1); the optimiser's objectives (eq 16) come from it.
:func:`run` drives one rover ``uncontrolled`` (theta_p = 0 throughout) or ``controlled``: the
pitch controller's own law on simulated time (:mod:`.controller`), its body following the lookup
table indexed by the measured chassis inclination (paper §IV.A, §IV.B); :func:`run_modes` runs
both modes side by side in one batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rover_terramech.dynamics.model import RoverState

from .controller import SimPitchControl, build_controller, load_pitch_drive_accel_rad_s2
from .scenario import Scenario, scenario_dynamics

MODES = ("controlled", "uncontrolled")
IN_CONTACT_N = 1.0  # a wheel carrying less than this is off the ground for the summary statistics


@dataclass
class BatchResult:
    """Time series of N rovers. Per wheel: (steps, N, 4) in WHEEL_ORDER; per rover: (steps, N)."""

    scenario: str
    soil: str
    t_s: np.ndarray  # (steps,)
    normal_force_n: np.ndarray
    drawbar_pull_n: np.ndarray
    torque_nm: np.ndarray  # terrain resistance torque (eq 8 on soil)
    slip: np.ndarray
    sinkage_m: np.ndarray
    traction_coefficient: np.ndarray  # eq 15, 0 for a wheel off the ground
    omega_rad_s: np.ndarray
    motor_torque_nm: np.ndarray
    alpha_rad: np.ndarray  # terrain inclination under the rover (line through the contact points)
    chassis_pitch_rad: np.ndarray
    body_pitch_rad: np.ndarray
    body_pitch_setpoint_rad: np.ndarray
    joint_torque_nm: np.ndarray
    x_m: np.ndarray
    z_m: np.ndarray
    vx_m_s: np.ndarray
    vz_m_s: np.ndarray
    rear_axle_x_m: np.ndarray
    chassis_pitch_rate_rad_s: np.ndarray
    body_pitch_rate_rad_s: np.ndarray
    wheel_angle_rad: np.ndarray  # (steps, N, 4) encoder angles
    on_rock: np.ndarray  # (steps, N, 4) bool: the wheel's contact is rock (else soft soil)
    # (N,) the finish axle (rear unless the scenario says front) passed finish_x_m
    completed: np.ndarray
    settled: np.ndarray  # (steps, N) the body has reached its commanded pitch (within 1e-6 rad)
    torque_limit_nm: float = 0.0

    @property
    def in_contact(self) -> np.ndarray:
        return self.normal_force_n > IN_CONTACT_N

    def rover(self, i: int) -> "BatchResult":
        """Rover ``i`` alone, as a batch of one."""
        kw = {}
        for name, value in self.__dict__.items():
            if isinstance(value, np.ndarray) and value.ndim >= 2:
                kw[name] = value[:, i : i + 1]
            elif isinstance(value, np.ndarray) and value.ndim == 1 and name == "completed":
                kw[name] = value[i : i + 1]
            else:
                kw[name] = value
        return BatchResult(**kw)


_STEP_FIELDS = (
    "normal_force_n",
    "drawbar_pull_n",
    "torque_nm",
    "slip",
    "sinkage_m",
    "traction_coefficient",
    "omega_rad_s",
    "motor_torque_nm",
    "alpha_rad",
    "joint_torque_nm",
    "on_rock",
)


class _Recorder:
    def __init__(self, steps: int) -> None:
        self.steps = steps
        self.data: dict[str, list[np.ndarray]] = {}

    def add(self, **arrays: np.ndarray) -> None:
        for k, v in arrays.items():
            self.data.setdefault(k, []).append(np.array(v))

    def stacked(self) -> dict[str, np.ndarray]:
        return {k: np.stack(v) for k, v in self.data.items()}


def _simulate(scenario: Scenario, n: int, body_rate_fn, setpoint_fn) -> BatchResult:
    """Shared loop: ``body_rate_fn(t, state, out) -> (N,) rate``, ``setpoint_fn(...) -> (N,)``."""
    dyn = scenario_dynamics(scenario)
    model = dyn.model
    dt = scenario.dt_s or model.dt_s
    steps = int(round(scenario.duration_s / dt))
    state = dyn.initial_state(np.full(n, scenario.start_x_m), 0.0, n=n)
    if scenario.start_speed_m_s:  # along the terrain at the start, wheels rolling at v / r
        beta = state.q[:, 2]
        state.u[:, 0] = scenario.start_speed_m_s * np.cos(beta)
        state.u[:, 1] = scenario.start_speed_m_s * np.sin(beta)
        state.u[:, 4:] = scenario.start_speed_m_s / model.wheel_radius_m
    free = np.zeros((n, 4)) if scenario.drives == "freewheel" else None
    rec = _Recorder(steps)
    axle = 1 if scenario.finish_axle == "rear" else 0
    completed = dyn.axle_positions(state.q)[:, axle, 0] >= scenario.finish_x_m
    out = None
    for k in range(steps):
        rate = body_rate_fn(state.t_s, state, out, dt)
        setpoint = setpoint_fn()
        wheel_cmd = np.asarray(scenario.wheel_speeds_rad_s(state.t_s))
        state, out = dyn.step(state, wheel_cmd, rate, dt, motor_torque_nm=free)
        state.t_s = (k + 1) * dt  # no accumulated round-off in the time axis
        axles_x = dyn.axle_positions(state.q)[:, :, 0]
        rear_x = axles_x[:, 1]
        completed |= axles_x[:, axle] >= scenario.finish_x_m
        rec.add(
            t_s=state.t_s,
            x_m=state.q[:, 0],
            z_m=state.q[:, 1],
            chassis_pitch_rad=state.q[:, 2],
            body_pitch_rad=state.q[:, 3],
            vx_m_s=state.u[:, 0],
            vz_m_s=state.u[:, 1],
            rear_axle_x_m=rear_x,
            chassis_pitch_rate_rad_s=state.u[:, 2],
            body_pitch_rate_rad_s=state.u[:, 3],
            wheel_angle_rad=state.wheel_angle_rad,
            body_pitch_setpoint_rad=setpoint,
            **{f: getattr(out, f) for f in _STEP_FIELDS},
        )
    data = rec.stacked()
    settled = np.abs(data["body_pitch_rad"] - data["body_pitch_setpoint_rad"]) <= 1e-6
    return BatchResult(
        scenario=scenario.name,
        soil=scenario.soil_name,
        completed=completed,
        settled=settled,
        torque_limit_nm=model.torque_limit_nm,
        **data,
    )


def simulate_batch(scenario: Scenario, theta_p_rad: np.ndarray) -> BatchResult:
    """N rovers on ``scenario``, rover i holding the commanded body pitch ``theta_p_rad[i]``.

    All start at rest at ``scenario.start_x_m`` with theta_p = 0; the worm gear drives each body
    to its command at the joint's rate limit (``config/dynamics.yaml``
    ``worm_gear.max_body_rate_deg_s``), reaching it exactly, then holds (motor off, irreversible).
    One vectorised step for all rovers; results equal N single runs (tests/dynamics).
    """
    target = np.atleast_1d(np.asarray(theta_p_rad, dtype=float))
    if target.ndim != 1 or target.size == 0:
        raise ValueError(f"theta_p_rad must be a non-empty 1-D array, got shape {target.shape}")
    if not np.all(np.isfinite(target)) or np.any(np.abs(target) > math.radians(90.0)):
        raise ValueError(f"theta_p_rad must be finite and within +-pi/2, got {target!r}")
    max_rate = scenario_dynamics(scenario).model.max_body_rate_rad_s

    def rate(_t, state, _out, dt):
        return np.clip((target - state.q[:, 3]) / dt, -max_rate, max_rate)

    return _simulate(scenario, target.size, rate, lambda: target)


@dataclass
class RunResult:
    """One rover's run (``series`` is a batch of one) with its mode and the table used."""

    scenario: Scenario
    mode: str
    series: BatchResult
    lut_path: str | None = None
    controller_source: str | None = None
    extra: dict = field(default_factory=dict)


def run(
    scenario: Scenario,
    mode: str,
    lut_path: str | None = None,
    rock_height_m: float | None = None,
) -> RunResult:
    """One rover on ``scenario``: ``uncontrolled`` (theta_p = 0) or ``controlled`` (the law).

    ``lut_path`` and ``rock_height_m`` override the controller's ``lut_file`` and
    ``rock_height_m`` parameters (the second axis of a 2-D table; on the rover
    ``~/rock_height`` sets it); None keeps the values of its parameters file."""
    return run_modes(scenario, (mode,), lut_path, rock_height_m)[mode]


def run_modes(
    scenario: Scenario,
    modes: tuple[str, ...] = MODES,
    lut_path: str | None = None,
    rock_height_m: float | None = None,
) -> dict[str, RunResult]:
    """Each mode of ``modes`` (of :data:`MODES`, each at most once) on ``scenario`` in one
    vectorised integration, rover i running ``modes[i]``: one step of the dynamics advances all
    of them, so both modes cost about as much as one. Each result equals its own :func:`run` to
    the batch's round-off (``tests/rover_terramech/sim/test_run_modes.py``). ``lut_path`` and
    ``rock_height_m``: as :func:`run`."""
    for mode in modes:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if not modes or len(set(modes)) != len(modes):
        raise ValueError(f"modes must name one or more modes, each once, got {modes!r}")
    n = len(modes)
    if "controlled" not in modes:
        series = _simulate(scenario, n, lambda *_: np.zeros(n), lambda: np.zeros(n))
        return {mode: RunResult(scenario, mode, series.rover(i)) for i, mode in enumerate(modes)}
    setup = build_controller(lut_path, rock_height_m)
    model = scenario_dynamics(scenario).model
    control = SimPitchControl(setup, load_pitch_drive_accel_rad_s2(), model.worm_ratio)
    ctl = modes.index("controlled")

    def rate(t_s: float, state: RoverState, _out, dt_s: float) -> np.ndarray:
        rates = np.zeros(n)
        alpha_rad, theta_p_rad = float(state.q[ctl, 2]), float(state.q[ctl, 3])
        rates[ctl] = control.update(t_s, alpha_rad, theta_p_rad, dt_s)
        return rates

    def setpoint() -> np.ndarray:
        setpoints = np.zeros(n)
        setpoints[ctl] = control.setpoint_rad
        return setpoints

    series = _simulate(scenario, n, rate, setpoint)
    extra = {"rock_height_m": setup.controller.rock_height_m}
    results = {}
    for i, mode in enumerate(modes):
        if mode == "controlled":
            results[mode] = RunResult(
                scenario, mode, series.rover(i), setup.lut_path, setup.source, extra
            )
        else:
            results[mode] = RunResult(scenario, mode, series.rover(i))
    return results
