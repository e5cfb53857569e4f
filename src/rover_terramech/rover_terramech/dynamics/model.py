"""Pitch-plane multibody dynamics of the rover on soft soil and rock (paper §III.A.2, eq 12,
Algorithm 1).

Pure numpy, batched: every array carries a leading rover axis of length N, so N independent
rovers (an NSGA-II population) advance in one vectorised step with no Python loop over rovers
or wheels; the wheel-terrain model is called once per step on all N x 4 wheels. The parameters
are :class:`~rover_terramech.dynamics.params.RoverModel` (:func:`load_model`), the state and the
outputs :class:`~rover_terramech.dynamics.state.RoverState` and
:class:`~rover_terramech.dynamics.state.StepOutputs`; all are importable from here.

Equations of motion (eq 12 reduced to the pitch plane): H(q) ud + C(q, u) + G(q) =
tau + J^T F_ex, with H assembled from the bodies' Jacobians, C from their velocity-product
accelerations, G gravity, tau the wheel motor torques and the worm-gear joint torque, and
J^T F_ex the wheel-terrain forces at the axles.

Terrain contact (Algorithm 1 steps 3-5). Each axle rides on the wheel centre curve of the
terrain (:mod:`rover_terramech.dynamics.terrain`); forces act along the local contact normal n
and tangent t (the paper's transformation to the inclined surface). Left and right wheels of an
axle share the axle's normal load equally.

- Soft soil: the sinkage comes from the equilibrium solve at each wheel's normal load
  (:func:`rover_terramech.wheel.model.wheel_forces_at_load`, the paper's Newton step), not from
  the wheel's penetration (eq 10 has no unloading branch). The normal load is the contact
  constraint force of the rigid-body dynamics (it includes the dynamic load transfer), the axle
  is held at the centre curve lowered by the solved sinkage (z / n_z), and the solve of step k
  uses the normal load of step k-1 (Algorithm 1 step 3, "dynamic states from the last
  iteration"), warm-started with the previous sinkage. Drawbar pull and torque enter as
  DP = mu(s) Fz and T = tau(s) Fz with the coefficients of that solve. The normal reaction also
  carries a viscous soil damping, R v_n over the contact area (as in Project Chrono's SCM terrain
  model; R in ``config/dynamics.yaml``), in both directions, since the solved sinkage is
  reversible in the load.
- Travel direction: a wheel whose centre travels backward is evaluated mirrored (eqs 7-10 for
  (-omega, -v), DP and T sign-flipped), blended smoothly through v = 0 over
  ``direction_band_m_s`` (config/soils.yaml; :func:`rover_terramech.wheel.direction.
  travel_direction_weight`), implicitly in the step
  (:meth:`rover_terramech.dynamics.soil.SoilRows.directional`).
- Rock: rigid contact with Coulomb friction (coefficient in config): rolling without slip while
  |F_t| <= mu F_n, otherwise sliding at mu F_n opposing the slip; sinkage 0.
- Two contacts per axle. Each axle has a soil contact (the soil centre curve lowered by the
  sinkage, normal n_s) and a rock contact (the rigid rock centre curve, normal n_r from the rock
  geometry at the touching point: the face normal, or the line from an edge to the wheel
  centre), each with its own normal multiplier in the same KKT solve. The contact on the higher
  curve always enters the solve; the one on the lower curve enters when the axle reaches it within
  the step (gap + dt min(n.v, 0) <= ``activation_gap_m``). So a wheel sunk into the soil whose rim
  touches a rock edge or face carries N_s on the soil (its sinkage then follows from N_s through
  the compliant soil row, z(N_s), eqs 1-10) and N_r on the rock, with N_s + N_r and their split
  set by the rigid-body equations, not by choosing a material. The soil's DP and T ride on N_s,
  the rock's Coulomb force on N_r. A wheel held by the rock alone solves its soil at the load
  floor, so the soil takes load as soon as the wheel bottom reaches it. Reported per wheel: the
  soil and rock normal forces; the normal force and DP of the total contact force along and
  across the resultant normal (N_s n_s + N_r n_r)/|...| (each contact's own frame when only one
  is loaded); the torque tau N_s + r F_t; the wheel counts as on rock where the rock is loaded.
- Contacts are unilateral (complementarity: each normal force >= 0, and 0 when its contact is
  released): a contact whose constraint force would pull is released; releasing a normal restarts
  the friction active set from sticking, since every contact's load changes.

Body joint: the worm gear is position-controlled and rate-limited (the caller passes a body
rate command, clipped to ``max_body_rate``), and irreversible: with the motor off the rate is 0
whatever the load, and the joint torque is the holding torque the gear supplies.

Wheel drives: a wheel-speed PID with the motor torque limit (anti-windup: the integrator freezes
while saturated), or torques from outside the model with optional holding brakes.

Per step (Algorithm 1): slip of each wheel from the current velocities (eq 7, regularised
below the slip velocity floor); one vectorised sinkage solve on all wheels at their last normal
loads (the left and right wheels of an axle are mirror twins here, so the call runs on the
N x 2 distinct ones), warm-started with the first-order prediction from the previous solve; one
evaluation of eqs 8-10 at perturbed slip and sinkage for the linearisation; the KKT solve;
positions; the outputs with the tractive coefficient (eq 15).

Integration: fixed step, linearly implicit Euler at the velocity level with the contact
constraints solved at the end-of-step velocities (a KKT system per rover, 17 unknowns:
8 velocities, 2 soil and 2 rock axle normal forces, 4 rock tangential forces, the joint torque),
Baumgarte
stabilisation of the position-level contact gap, then positions by semi-implicit (symplectic)
Euler with the new velocities. The soil forces are linearised in slip (d mu / ds, d tau / ds by
a finite difference at fixed sinkage) and the PID's proportional term is implicit, because slip
reacts to velocity far faster than the step. The step is ``config/dynamics.yaml``
``integration.dt_s`` unless the caller passes one. The rigid rock contact is impulsive: peak
forces on the rock scale with 1/dt (docs/study.md).

The per-rover arithmetic of the step is compiled (:mod:`rover_terramech.dynamics.kernel`). The
contact selection and the per-wheel reporting of the contact forces are
:mod:`rover_terramech.dynamics.contact`; the slip, the sinkage solve with its linearisation and
the travel-direction blend are :mod:`rover_terramech.dynamics.soil`; this module assembles the
step (the PID, the brakes, the KKT solve, positions and outputs).
"""

from __future__ import annotations

import math

import numpy as np

from rover_terramech.dynamics import contact, kernel, terms
from rover_terramech.dynamics.params import DYNAMICS_FILE, RoverModel, load_model
from rover_terramech.dynamics.soil import SoilRows
from rover_terramech.dynamics.state import RoverState, StepOutputs
from rover_terramech.dynamics.terms import AXLE_OF_WHEEL
from rover_terramech.dynamics.terrain import Terrain
from rover_terramech.wheel.model import traction_coefficient, wheel_forces_at_load

__all__ = [
    "DYNAMICS_FILE",
    "N_DOF",
    "N_KKT",
    "Dynamics",
    "RoverModel",
    "RoverState",
    "StepOutputs",
    "load_model",
]

N_DOF = kernel.N_DOF  # x, z, beta, theta_p, 4 wheel spins
N_KKT = kernel.N_KKT  # 8 velocities, 2 soil + 2 rock normal, 4 rock tangential, joint torque
_IX_N, _IX_R, _IX_T, _IX_P = kernel.IX_N, kernel.IX_R, kernel.IX_T, kernel.IX_P
#: holding brake as an implicit damper c with c dt = _BRAKE_PENALTY x the wheel's spin inertia:
#: the braked wheel keeps 1/(1 + _BRAKE_PENALTY) of the speed a free wheel would have after the
#: step (a numerical choice, not a physical constant: the brake is a velocity constraint)
_BRAKE_PENALTY = 1.0e3


class Dynamics:
    """One rover model on one terrain; :meth:`step` advances a batch of rovers by ``dt``."""

    def __init__(self, model: RoverModel, terrain: Terrain) -> None:
        if abs(terrain.wheel_radius_m - model.wheel_radius_m) > 1e-12:
            raise ValueError(
                f"terrain.wheel_radius_m={terrain.wheel_radius_m!r} differs from the model's "
                f"{model.wheel_radius_m!r}"
            )
        self.model = model
        self.terrain = terrain
        mc, cx, cz = model.chassis_com
        self._h_const = terms.constant_mass_matrix(model)
        self._axles = model.axle_points
        body = np.zeros(6)  # kernel.MC ... GRAVITY
        body[[kernel.MC, kernel.SCX, kernel.SCZ, kernel.MB, kernel.ARM, kernel.GRAVITY]] = (
            mc,
            cx,
            cz,
            model.body_mass_kg,
            model.arm_m,
            model.gravity_m_s2,
        )
        self._body = body
        constants = np.zeros(4)  # kernel.ROCK_MU ... WHEEL_RADIUS
        columns = [kernel.ROCK_MU, kernel.BAUMGARTE, kernel.ACTIVATION_GAP, kernel.WHEEL_RADIUS]
        constants[columns] = (
            model.rock_mu,
            model.baumgarte,
            model.activation_gap_m,
            model.wheel_radius_m,
        )
        self._contact_constants = constants
        self._soil_rows = SoilRows(model)
        # e_T,i of kernel._e_t: the generalised direction of a CCW torque on wheel i
        self._e_t = np.zeros((4, N_DOF))
        self._e_t[:, 2] = 1.0
        self._e_t[np.arange(4), 4 + np.arange(4)] = -1.0

    # the contact force directions (eq 12, J^T F_ex), as a method for the tests
    _axle_jacobians = staticmethod(terms.axle_jacobians)

    # -------------------------------------------------------------------------- geometry helpers
    def axle_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions of the front and rear axle centres, (N, 2, 2)."""
        return q[:, None, :2] + self._axle_offsets(q)

    def _axle_offsets(self, q: np.ndarray) -> np.ndarray:
        """World offsets R(beta) s of the axle centres from the hub, (N, 2, 2)."""
        c, s = np.cos(q[:, 2:3]), np.sin(q[:, 2:3])
        ax, az = self._axles[:, 0], self._axles[:, 1]
        offsets = np.empty((q.shape[0], 2, 2))
        offsets[..., 0] = c * ax - s * az
        offsets[..., 1] = s * ax + c * az
        return offsets

    def _contact(self, axle_xz: np.ndarray, sinkage_axle: np.ndarray):
        """Active contact per axle: effective centre height, normal, material (ROCK/SOIL)
        (:func:`rover_terramech.dynamics.contact.active_contact`)."""
        return contact.active_contact(self.terrain, axle_xz, sinkage_axle)

    def place(
        self, x_hub_m: np.ndarray, theta_p_rad: np.ndarray, sinkage_m: np.ndarray
    ) -> np.ndarray:
        """Hub pose (N, 4) with both axles on their contact curves (fixed-point on the pitch)."""
        n = x_hub_m.shape[0]
        q = np.zeros((n, 4))
        q[:, 0], q[:, 3] = x_hub_m, theta_p_rad
        sink_axle = terms.axle_mean(sinkage_m)
        for _ in range(30):
            axles = self.axle_positions(q)
            centre, *_ = self._contact(axles, sink_axle)
            dz = centre - axles[..., 1]
            front, rear = axles[:, 0], axles[:, 1]
            beta_new = np.arctan2(
                (front[:, 1] + dz[:, 0]) - (rear[:, 1] + dz[:, 1]), front[:, 0] - rear[:, 0]
            )
            q[:, 1] += dz.mean(axis=1)
            q[:, 2] = beta_new
        axles = self.axle_positions(q)
        centre, *_ = self._contact(axles, sink_axle)
        q[:, 1] += (centre - axles[..., 1]).mean(axis=1)
        return q

    def static_wheel_loads(self, beta_rad: np.ndarray, theta_p_rad: np.ndarray) -> np.ndarray:
        """Rigid-slope statics with the model's mass centre: (N, 4) normal load per wheel.

        Moments about the rear contact on a plane inclined at beta (traction acts along the plane,
        through both contacts): N_front = W cos(b) (1/2 + d/L) - W sin(b) h / L, d, h the mass
        centre's offset along and height above the contact line. With all the mass in the body,
        this is eqs 13-14 multiplied by cos(alpha) (tests/dynamics check both).
        """
        m = self.model
        beta, tp = np.asarray(beta_rad, dtype=float), np.asarray(theta_p_rad, dtype=float)
        cx, cz = m.com_chassis_frame(tp)
        h = cz + m.hub_height_m
        front = m.weight_n * (
            np.cos(beta) * (0.5 + cx / m.wheelbase_m) - np.sin(beta) * h / m.wheelbase_m
        )
        rear = m.weight_n * np.cos(beta) - front
        return np.stack([front, front, rear, rear], axis=-1) / 2.0

    def initial_state(
        self,
        x_hub_m: np.ndarray | float,
        theta_p_rad: np.ndarray | float = 0.0,
        n: int | None = None,
    ) -> RoverState:
        """Rovers at rest on the terrain at hub abscissa ``x_hub_m``, with the static sinkage."""
        x = np.atleast_1d(np.asarray(x_hub_m, dtype=float))
        tp = np.atleast_1d(np.asarray(theta_p_rad, dtype=float))
        size = n or max(x.size, tp.size)
        x, tp = np.broadcast_to(x, (size,)).copy(), np.broadcast_to(tp, (size,)).copy()
        sink = np.full((size, 4), 1e-3)
        q = self.place(x, tp, sink)
        loads = np.maximum(self.static_wheel_loads(q[:, 2], tp), 0.05 * self.model.weight_n / 4)
        sink = wheel_forces_at_load(loads, 0.0, self.model.soil).sinkage_m
        q = self.place(x, tp, sink)
        return RoverState(
            q=q,
            u=np.zeros((size, N_DOF)),
            wheel_angle_rad=np.zeros((size, 4)),
            pid_integral=np.zeros((size, 4)),
            sinkage_m=sink,
            normal_load_n=loads,
            prev_error=np.zeros((size, 4)),
            solve_load_n=loads,
            solve_slip=np.zeros((size, 4)),
            dz_dload_m_n=np.zeros((size, 4)),
            dz_dslip_m=np.zeros((size, 4)),
            in_contact=np.ones((size, 4), dtype=bool),
        )

    # -------------------------------------------------------------------------- eq 12 terms
    def _mass_and_bias(self, q: np.ndarray, u: np.ndarray):
        """H(q) of eq 12 (N, 8, 8) and the generalised gravity + velocity-product force -C - G
        (N, 8).

        From the bodies' Jacobians: chassis mass centre r_c = R(beta) s_c; body mass centre
        r_b = A (sin phi, cos phi) with phi = theta_p - beta, whose theta_p-derivative is
        r_b' = A (cos phi, -sin phi); the body turns at betad - theta_pd, each wheel at
        betad - phid. Only the x-beta, z-beta, x-theta_p and z-theta_p entries depend on q; the
        rest is constant. Compiled: :func:`kernel.mass_and_bias`.
        """
        return kernel.mass_and_bias(
            np.ascontiguousarray(q, dtype=float),
            np.ascontiguousarray(u, dtype=float),
            self._h_const,
            self._body,
        )

    # -------------------------------------------------------------------------- the step
    def warm_up(self, state: RoverState) -> None:
        """One discarded step from a copy of ``state``: loads the compiled kernels from numba's
        cache, or compiles them, so that a node's first physics step
        does not hold its process."""
        self.step(state.copy(), 0.0, 0.0)

    def step(
        self,
        state: RoverState,
        wheel_speed_cmd_rad_s: np.ndarray,
        body_rate_cmd_rad_s: np.ndarray,
        dt_s: float | None = None,
        motor_torque_nm: np.ndarray | None = None,
        brake_nm: np.ndarray | None = None,
    ) -> tuple[RoverState, StepOutputs]:
        """Advance every rover by one step (Algorithm 1 steps 3-7); returns the new state and the
        outputs of the step (forces at the end-of-step velocities).

        ``motor_torque_nm`` (N, 4), when given, is the wheel-shaft motor torque held over the step
        (e.g. from simulated drives, the mock hardware node) and replaces the built-in PID's torque:
        no implicit proportional term, the PID integrator is left unchanged, and
        ``wheel_speed_cmd_rad_s`` only feeds the PID's error bookkeeping.

        ``brake_nm`` (N, 4), with ``motor_torque_nm``: the holding-brake capacity of each wheel
        [N m], 0 where the brake is released. A braked wheel's motor torque is ignored; its brake
        holds the wheel's spin relative to the chassis at zero with whatever torque that takes
        (implicit, in the same solve as the soil and contact forces), unless that exceeds the
        capacity: then the brake slips with the capacity against the spin. The brake torque is
        reported in ``StepOutputs.motor_torque_nm``."""
        m = self.model
        dt = m.dt_s if dt_s is None else float(dt_s)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        q, u = state.q, state.u
        n = q.shape[0]
        w_cmd = np.broadcast_to(np.asarray(wheel_speed_cmd_rad_s, dtype=float), (n, 4))
        rate_cmd = np.clip(
            np.broadcast_to(np.asarray(body_rate_cmd_rad_s, dtype=float), (n,)),
            -m.max_body_rate_rad_s,
            m.max_body_rate_rad_s,
        )
        r = m.wheel_radius_m
        rows = np.arange(n)

        # --- step 3: slip from the current state (tangent of the soil contact's geometry)
        sink_prev = terms.axle_mean(state.sinkage_m)
        offsets = self._axle_offsets(q)
        axles = q[:, None, :2] + offsets
        soil_c, rock_c = contact.axle_contacts(self.terrain, axles, sink_prev)
        soil_reach, rock_reach = np.isfinite(soil_c.centre_z_m), np.isfinite(rock_c.centre_z_m)
        rock0 = rock_c.centre_z_m >= soil_c.centre_z_m  # the rigid curve is the higher one
        Gn, Gt = self._axle_jacobians(offsets, soil_c.normal_x, soil_c.normal_z)
        Gn_r, Gt_r = self._axle_jacobians(offsets, rock_c.normal_x, rock_c.normal_z)
        Gt_w = np.ascontiguousarray(Gt[:, AXLE_OF_WHEEL])  # (N, 4, 8)
        Gt_r_w = np.ascontiguousarray(Gt_r[:, AXLE_OF_WHEEL])
        v_t = np.einsum("nwk,nk->nw", Gt_w, u)
        slip, dslip_du = self._slip_and_gradient(u[:, 4:] - u[:, 2:3], v_t, Gt_w)
        # travel direction (wheel.direction.travel_direction_weight): a wheel travelling backward
        # is evaluated mirrored, at slip -s in its own frame (eq 7 of (-r w, -v)), DP and T
        # flipped; the travel direction is that of the wheel centre's tangential velocity v_t
        # (v < 0: travelling backward, the soil is compacted behind the wheel), the blend
        # linearised by its chord through rest (SoilRows.direction)
        direction, w_main, dweight = self._soil_rows.direction(v_t)
        ddir_du = Gt_w  # d v_d / du, (N, 4, 8)

        # --- step 4: wheel-terrain forces at the last normal loads (one vectorised solve), plus one
        # evaluation of eqs 8-10 at perturbed slip and sinkage for the linearisation
        # Wheels off the ground in the last step, or with no soil in reach, keep the inputs of their
        # last solve (their soil forces are not used; this keeps the batched Newton solve to a few
        # iterations); a wheel held by the rock alone solves at the load floor. Warm start: the
        # first-order prediction from the last solve, limited to +-30 % of its sinkage.
        frozen = ~soil_reach[:, AXLE_OF_WHEEL] | ~state.in_contact
        load = np.where(
            frozen, state.solve_load_n, np.maximum(state.normal_load_n, 0.02 * m.weight_n / 4)
        )
        slip_in = np.where(frozen, state.solve_slip, direction * slip)
        z0 = (
            state.sinkage_m
            + state.dz_dload_m_n * (load - state.solve_load_n)
            + state.dz_dslip_m * (slip_in - state.solve_slip)
        )
        z0 = np.clip(np.clip(z0, 0.7 * state.sinkage_m, 1.3 * state.sinkage_m), 1e-6 * r, 0.9 * r)
        soil = self._soil(load, slip_in, z0)  # (N, 4, 9), columns kernel.SINKAGE ... DTAU_DV
        soil = self._soil_rows.directional(
            soil, load, slip_in, z0, direction, w_main, dweight, frozen
        )
        if brake_nm is not None and motor_torque_nm is not None:
            held = (terms.external_torques(motor_torque_nm, brake_nm, n)[1] > 0.0) & ~frozen
            soil, dslip_du = self._soil_rows.hold_secant(
                soil, dslip_du, u[:, 4:] - u[:, 2:3], v_t, Gt_w, held
            )
        sinkage, mu, tau = soil[..., kernel.SINKAGE], soil[..., kernel.MU], soil[..., kernel.TAU]

        # contact gaps with the new sinkage: the soil centre curve moves down by the sinkage change
        # along the normal (contact points and normals are those of the step's start); the rock
        # curve is rigid. Candidates (contact.contact_candidates): a contact on the higher curve,
        # and one on the lower curve that the axle reaches within the step.
        gap_s = (axles[..., 1] - soil_c.centre_z_m) * soil_c.normal_z + (
            terms.axle_mean(sinkage) - sink_prev
        )
        gap_r = (axles[..., 1] - rock_c.centre_z_m) * rock_c.normal_z
        soil_axle, rock_axle = contact.contact_candidates(
            u, Gn, Gn_r, gap_s, gap_r, soil_reach, rock_reach, rock0, dt, m.activation_gap_m
        )
        gap = np.concatenate(
            [
                np.where(soil_axle, gap_s, kernel.FAR_GAP_M),
                np.where(rock_axle, gap_r, kernel.FAR_GAP_M),
            ],
            axis=1,
        )
        soil_w, rock_w = soil_axle[:, AXLE_OF_WHEEL], rock_axle[:, AXLE_OF_WHEEL]
        axle_compliance = np.where(soil_axle, terms.axle_mean(soil[..., kernel.DZ_DLOAD]), 0.0)
        axle_load = np.where(soil_axle, terms.axle_mean(load), 0.0)
        axle_damping = np.where(soil_axle, contact.soil_damping(m, terms.axle_mean(sinkage)), 0.0)

        # --- step 5: eq 12 terms and the KKT system at the end-of-step velocities
        # (kernel.kkt_solve)
        # wheel-speed PID, proportional term implicit, torque limit with anti-windup
        err = w_cmd - u[:, 4:]
        deriv = (err - state.prev_error) / dt if m.kd_nm_s2_rad > 0.0 else np.zeros_like(err)
        t_unsat = m.kp_nm_s_rad * err + m.ki_nm_rad * state.pid_integral + m.kd_nm_s2_rad * deriv
        saturated = np.abs(t_unsat) >= m.torque_limit_nm
        pid = np.zeros((n, 2, 4))  # per wheel: the implicit diagonal term, the right-hand side
        if motor_torque_nm is None:
            if brake_nm is not None:
                raise ValueError(
                    "brake_nm: needs motor_torque_nm (the brake replaces a drive's torque)"
                )
            pid[:, 0] = np.where(saturated, 0.0, dt * m.kp_nm_s_rad)
            pid[:, 1] = dt * np.where(
                saturated,
                np.sign(t_unsat) * m.torque_limit_nm,
                m.kp_nm_s_rad * w_cmd + m.ki_nm_rad * state.pid_integral + m.kd_nm_s2_rad * deriv,
            )
        else:
            external, capacity = terms.external_torques(motor_torque_nm, brake_nm, n)
            braked = capacity > 0.0
            brake_damping = (
                _BRAKE_PENALTY * (m.wheel_spin_inertia_kg_m2 + m.reflected_rotor_inertia_kg_m2) / dt
            )
            pid[:, 0] = np.where(braked, dt * brake_damping, 0.0)
            pid[:, 1] = dt * external

        def solve() -> tuple[np.ndarray, np.ndarray]:
            return kernel.kkt_solve(
                np.ascontiguousarray(q, dtype=float),
                np.ascontiguousarray(u, dtype=float),
                self._h_const,
                self._body,
                Gn,
                Gt_w,
                Gn_r,
                Gt_r_w,
                soil,
                load,
                soil_w,
                dslip_du,
                np.ascontiguousarray(ddir_du),
                pid,
                np.ascontiguousarray(rate_cmd),
                np.ascontiguousarray(gap),
                rock_w,
                axle_compliance,
                axle_load,
                axle_damping,
                dt,
                self._contact_constants,
            )

        sol, active = solve()
        if motor_torque_nm is not None and np.any(braked):
            # a brake that would need more than its capacity slips: the capacity against the spin
            hold = -brake_damping * sol[:, 4:8]
            slipping = braked & (np.abs(hold) > capacity)
            if np.any(slipping):
                pid[:, 0] = np.where(slipping, 0.0, pid[:, 0])
                pid[:, 1] = np.where(slipping, -dt * capacity * np.sign(sol[:, 4:8]), pid[:, 1])
                sol, active = solve()
        # with equal left and right inputs the wheels of an axle are mirror twins in the pitch
        # plane: remove the round-off asymmetry of the solve so that they stay bitwise equal
        # (see _soil)
        twins = (
            terms.twin_inputs(w_cmd)
            if motor_torque_nm is None
            else terms.twin_inputs(external) & terms.twin_inputs(capacity)
        )[:, None]
        for left in (4, 6, _IX_T, _IX_T + 2):
            mean = 0.5 * (sol[:, left] + sol[:, left + 1])
            sol[:, left : left + 2] = np.where(twins, mean[:, None], sol[:, left : left + 2])
        lam_s = np.where(active[:, :2], np.maximum(sol[:, _IX_N : _IX_N + 2], 0.0), 0.0)
        lam_r = np.where(active[:, 2:], np.maximum(sol[:, _IX_R : _IX_R + 2], 0.0), 0.0)
        u_new = sol[:, :8]

        # --- step 6: positions (semi-implicit Euler) and controller states
        q_new = q.copy()
        q_new[:, :4] += dt * u_new[:, :4]
        err_new = w_cmd - u_new[:, 4:]
        pid_integral = state.pid_integral + np.where(saturated, 0.0, dt * err_new)
        motor = np.where(
            saturated,
            np.sign(t_unsat) * m.torque_limit_nm,
            m.kp_nm_s_rad * err_new + m.ki_nm_rad * state.pid_integral + m.kd_nm_s2_rad * deriv,
        )
        if (
            motor_torque_nm is not None
        ):  # the drives' torques; a brake's = its implicit damping or its capacity
            brake = pid[:, 1] / dt - pid[:, 0] / dt * u_new[:, 4:]
            pid_integral, motor = state.pid_integral.copy(), np.where(braked, brake, external)

        # --- step 7: outputs (tractive coefficient eq 15) and the next soil solve's load
        soil_normal = 0.5 * lam_s[:, AXLE_OF_WHEEL]
        rock_normal = 0.5 * lam_r[:, AXLE_OF_WHEEL]
        lam_t = np.where(rock_w & (rock_normal > 0.0), sol[:, _IX_T : _IX_T + 4], 0.0)
        soil_dp = mu * soil_normal
        wheel = contact.resultant(soil_c, rock_c, soil_normal, rock_normal, soil_dp, lam_t, rock0)
        normal, dp, on_rock, contact_x = wheel
        torque = tau * soil_normal + r * lam_t
        sinkage_out = np.where(soil_normal > 0.0, sinkage, 0.0)
        # the next sinkage solve's load: the soil's elastic (pressure-sinkage) share of the
        # reaction, without the damping force D v_n (v_n < 0 while sinking), which sinks nothing by
        # itself
        v_n = np.einsum("nak,nk->na", Gn, u_new)
        elastic = np.maximum(
            soil_normal + (axle_damping * v_n)[:, AXLE_OF_WHEEL], 0.5 * soil_normal
        )
        # the reported slip: along the soil contact where it carries load, else along the rock
        # contact where that does, else along the higher curve
        rock_tangent = np.where(
            soil_normal > 0.0, False, (rock_normal > 0.0) | rock0[:, AXLE_OF_WHEEL]
        )
        Gt_out = np.ascontiguousarray(np.where(rock_tangent[..., None], Gt_r_w, Gt_w))
        v_t_new = np.einsum("nwk,nk->nw", Gt_out, u_new)
        slip_new = self._slip_and_gradient(u_new[:, 4:] - u_new[:, 2:3], v_t_new, Gt_out)[0]
        contact_z = self.terrain.elevation(contact_x)
        alpha = np.arctan2(contact_z[:, 0] - contact_z[:, 1], contact_x[:, 0] - contact_x[:, 1])
        new_state = RoverState(
            q=q_new,
            u=u_new,
            wheel_angle_rad=state.wheel_angle_rad + dt * u_new[:, 4:],
            pid_integral=pid_integral,
            sinkage_m=np.where(soil_w, sinkage, state.sinkage_m),
            # a wheel held by the rock alone: its soil contact unloaded, so the next solve at the
            # load floor gives the sinkage at which the soil starts to take load
            normal_load_n=np.where(
                soil_normal > 0.0, elastic, np.where(rock_normal > 0.0, 0.0, state.normal_load_n)
            ),
            prev_error=err_new,
            solve_load_n=load,
            solve_slip=slip_in,
            dz_dload_m_n=soil[..., kernel.DZ_DLOAD],
            dz_dslip_m=soil[..., kernel.DZ_DS],
            in_contact=(soil_normal > 0.0) | (rock_normal > 0.0),
            t_s=state.t_s + dt,
        )
        out = StepOutputs(
            normal_force_n=normal,
            drawbar_pull_n=dp,
            torque_nm=torque,
            slip=slip_new,
            sinkage_m=sinkage_out,
            traction_coefficient=traction_coefficient(dp, normal),
            omega_rad_s=u_new[:, 4:].copy(),
            motor_torque_nm=motor,
            on_rock=on_rock,
            alpha_rad=alpha,
            joint_torque_nm=sol[rows, _IX_P].copy(),
            soil_normal_force_n=soil_normal,
            rock_normal_force_n=rock_normal,
        )
        return new_state, out

    def _soil(self, load: np.ndarray, slip: np.ndarray, z0: np.ndarray) -> np.ndarray:
        """Sinkage solve and soil linearisation at the wheel loads, (N, 4, 9)
        (:meth:`rover_terramech.dynamics.soil.SoilRows.solve`)."""
        return self._soil_rows.solve(load, slip, z0)

    def _slip_and_gradient(
        self, omega_abs: np.ndarray, v_t: np.ndarray, Gt_w: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Slip (eq 7, regularised at rest) and d slip / d u for each wheel, (N, 4) and (N, 4, 8)
        (:meth:`rover_terramech.dynamics.soil.SoilRows.slip_and_gradient`)."""
        return self._soil_rows.slip_and_gradient(omega_abs, v_t, Gt_w)
