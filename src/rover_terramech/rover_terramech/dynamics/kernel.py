"""Compiled kernels of the rover dynamics step (:mod:`rover_terramech.dynamics.model`,
Algorithm 1).

:class:`rover_terramech.dynamics.model.Dynamics` owns the model, the geometry and the validation;
this module holds the per-rover arithmetic of its step, compiled by numba (``cache=True``, as
:mod:`rover_terramech.wheel.kernel`), each part one compiled loop over the rovers:

- :func:`mass_and_bias`: H(q) of eq 12 and the gravity + velocity-product force -C - G;
- :func:`slip_and_gradient`: eq 7 (regularised at rest) and its gradient in the velocities;
- :func:`soil_linearisation`: the sinkage solve at each wheel's load (wheel_kernel.solve_one,
  the paper's Newton step) and the finite-difference linearisation of eqs 8-10 in slip and
  sinkage;
- :func:`kkt_solve`: the linearly implicit velocity step with the contact active set (unilateral
  normals of the two contacts of each axle, soil and rock, Coulomb stick/slip on rock).

The module docstring of :mod:`rover_terramech.dynamics.model` and its ``Dynamics`` methods give
the model. Generalised velocity order u = (xd, zd, betad, theta_pd, omega_fl, omega_fr, omega_rl,
omega_rr); a CCW torque on wheel i acts on the generalised coordinates along
e_T,i = (0, 0, 1, 0, -delta_i), which the kernels use implicitly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rover_terramech.wheel import kernel as wheel_kernel

N_DOF = 8  # x, z, beta, theta_p, 4 wheel spins
N_KKT = 17  # 8 velocities + 2 soil normal + 2 rock normal + 4 rock tangential forces + joint torque
#: first multiplier of the soil normals (front, rear axle), the rock normals (front, rear axle),
#: the rock tangential forces (fl, fr, rl, rr) and the joint torque
IX_N, IX_R, IX_T, IX_P = 8, 10, 12, 16
#: number of normal contacts of a rover: soil front, soil rear, rock front, rock rear
N_NORMAL = 4
#: indices into the body constants of :func:`mass_and_bias`
MC, SCX, SCZ, MB, ARM, GRAVITY = range(6)
#: indices into the contact constants of :func:`kkt_solve`
ROCK_MU, BAUMGARTE, ACTIVATION_GAP, WHEEL_RADIUS = range(4)
#: columns of :func:`soil_linearisation`'s output
#: (DMU_DV, DTAU_DV: derivatives in the travel speed of the direction blend, set by the caller)
SINKAGE, MU, TAU, DMU_DS, DTAU_DS, DZ_DLOAD, DZ_DS, DMU_DV, DTAU_DV = range(9)
LINEARISATION_OUTPUTS = 9
ACTIVE_SET_PASSES = 8
#: the gap the caller gives a contact that is no candidate (out of reach) [m]
FAR_GAP_M = 1.0e3
_AXLE_OF_WHEEL = (0, 0, 1, 1)


@njit(cache=True, nogil=True)
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True, nogil=True)
def _e_t(i: int, k: int) -> float:
    """Component k of e_T,i, the generalised direction of a CCW torque on wheel i."""
    if k == 2:
        return 1.0
    return -1.0 if k == 4 + i else 0.0


@njit(cache=True, nogil=True)
def _mass_and_bias_one(
    q: np.ndarray,
    u: np.ndarray,
    h_const: np.ndarray,
    body: np.ndarray,
    H: np.ndarray,
    Q: np.ndarray,
) -> None:
    """H(q) (8, 8) and -C - G (8,) of one rover into ``H`` and ``Q`` (eq 12; Dynamics._mass_and_bias
    gives the Jacobians they come from)."""
    beta, phi = q[2], q[3] - q[2]
    bd, tpd = u[2], u[3]
    c, s = math.cos(beta), math.sin(beta)
    rcx = c * body[SCX] - s * body[SCZ]
    rcz = s * body[SCX] + c * body[SCZ]
    sp, cp = (
        body[ARM] * math.sin(phi),
        body[ARM] * math.cos(phi),
    )  # r_b = (sp, cp), r_b' = (cp, -sp)
    mc, mb, g = body[MC], body[MB], body[GRAVITY]
    H[:, :] = h_const
    H[0, 2] = H[2, 0] = -(mc * rcz + mb * cp)
    H[1, 2] = H[2, 1] = mc * rcx + mb * sp
    H[0, 3] = H[3, 0] = mb * cp
    H[1, 3] = H[3, 1] = -mb * sp
    bd2, w2, cross = bd * bd, bd * bd + tpd * tpd, 2.0 * bd * tpd
    fcx, fcz = mc * bd2 * rcx, mc * (-g + bd2 * rcz)  # m_c (g + betad^2 r_c)
    # m_b (g + (betad^2 + theta_pd^2) r_b - 2 betad theta_pd J r_b'), J r_b' = (sp, cp)
    fbx, fbz = mb * (w2 * sp - cross * sp), mb * (-g + w2 * cp - cross * cp)
    Q[:] = 0.0
    Q[0] = fcx + fbx
    Q[1] = fcz + fbz
    Q[2] = -rcz * fcx + rcx * fcz - cp * fbx + sp * fbz
    Q[3] = cp * fbx - sp * fbz


@njit(cache=True, nogil=True)
def mass_and_bias(q: np.ndarray, u: np.ndarray, h_const: np.ndarray, body: np.ndarray) -> tuple:
    """:func:`_mass_and_bias_one` for each rover: H (N, 8, 8), -C - G (N, 8)."""
    n = q.shape[0]
    H = np.empty((n, N_DOF, N_DOF))
    Q = np.empty((n, N_DOF))
    for k in range(n):
        _mass_and_bias_one(q[k], u[k], h_const, body, H[k], Q[k])
    return H, Q


@njit(cache=True, nogil=True)
def slip_and_gradient(
    omega_abs: np.ndarray, v_t: np.ndarray, Gt_w: np.ndarray, r: float, floor: float
) -> tuple:
    """Slip (eq 7 regularised, clipped to [-1, 1]) (N, 4) and d slip / d u (N, 4, 8)
    (Dynamics._slip_and_gradient)."""
    n = omega_abs.shape[0]
    slip = np.empty((n, 4))
    grad = np.zeros((n, 4, N_DOF))
    for k in range(n):
        for i in range(4):
            a, c = r * omega_abs[k, i], v_t[k, i]
            den = max(max(abs(a), abs(c)), floor)
            raw = (a - c) / den
            by_a = abs(a) >= abs(c) and abs(a) >= floor
            by_c = not by_a and abs(c) >= floor
            dden_da = _sign(a) if by_a else 0.0
            dden_dc = _sign(c) if by_c else 0.0
            if abs(raw) < 1.0:
                ds_da = (1.0 - raw * dden_da) / den
                ds_dc = (-1.0 - raw * dden_dc) / den
                for j in range(N_DOF):
                    grad[k, i, j] = ds_dc * Gt_w[k, i, j] - r * ds_da * _e_t(i, j)
            slip[k, i] = min(max(raw, -1.0), 1.0)
    return slip, grad


@njit(cache=True, nogil=True)
def _linearise_one(
    load_n: float,
    slip: float,
    z0_m: float,
    slope0: float,
    consts: np.ndarray,
    t: np.ndarray,
    w: np.ndarray,
    solve: tuple,
    steps: tuple,
    scratch: np.ndarray,
    ev: np.ndarray,
    row: np.ndarray,
) -> bool:
    """One wheel of :func:`soil_linearisation` into ``row``; False if the solve did not converge."""
    u_lo, u_hi, rel_tol, max_iter = solve
    slip_step, sinkage_step = steps
    converged, z = wheel_kernel.solve_one(
        math.log(load_n),
        slip,
        math.log(z0_m),
        slope0,
        u_lo,
        u_hi,
        consts,
        t,
        w,
        scratch,
        ev,
        rel_tol,
        max_iter,
    )
    if not converged:
        return False
    fz, mu, tau = (
        ev[wheel_kernel.FZ],
        ev[wheel_kernel.DP] / ev[wheel_kernel.FZ],
        ev[wheel_kernel.TORQUE] / ev[wheel_kernel.FZ],
    )
    ds = slip_step if slip + slip_step <= 1.0 else -slip_step
    wheel_kernel.evaluate(z, slip + ds, consts, t, w, scratch, ev)  # at (z, s + ds)
    fz_ds, mu_ds, tau_ds = (
        ev[wheel_kernel.FZ],
        ev[wheel_kernel.DP] / ev[wheel_kernel.FZ],
        ev[wheel_kernel.TORQUE] / ev[wheel_kernel.FZ],
    )
    z_up = min(z * (1.0 + sinkage_step), 0.99 * consts[wheel_kernel.R])
    wheel_kernel.evaluate(z_up, slip, consts, t, w, scratch, ev)  # at (z (1 + h), s)
    compliance = (z_up - z) / max(ev[wheel_kernel.FZ] - fz, 1e-9)
    row[SINKAGE], row[MU], row[TAU] = z, mu, tau
    row[DMU_DS], row[DTAU_DS] = (mu_ds - mu) / ds, (tau_ds - tau) / ds
    row[DZ_DLOAD], row[DZ_DS] = compliance, -compliance * (fz_ds - fz) / ds
    row[DMU_DV], row[DTAU_DV] = 0.0, 0.0
    return True


@njit(cache=True, nogil=True)
def soil_linearisation(
    load_n: np.ndarray,
    slip: np.ndarray,
    z0_m: np.ndarray,
    slope0: float,
    consts: np.ndarray,
    t: np.ndarray,
    w: np.ndarray,
    solve: tuple,
    steps: tuple,
) -> tuple:
    """Sinkage at each wheel's load (Newton from ``z0_m``, wheel_kernel.solve_one) and the soil
    forces' linearisation there, for (N, 4) wheels: an (N, 4, 7) array of z, mu = DP/Fz,
    tau = T/Fz, d mu/ds and d tau/ds at fixed z (one-sided difference ``steps[0]``), dz/dFz
    (relative sinkage step ``steps[1]``) and dz/ds at fixed load; and whether every solve converged.

    ``solve`` = (ln z_min, ln z_max, rel_tol, max_iter) of the Newton bracket and stop. A wheel
    whose inputs equal its axle twin's (left = right in the pitch plane) reuses the twin's row.
    """
    n = load_n.shape[0]
    out = np.empty((n, 4, LINEARISATION_OUTPUTS))
    scratch = np.empty(t.shape[0])
    ev = np.empty(wheel_kernel.OUTPUTS)
    for k in range(n):
        for i in range(4):
            twin = i - 1 if i % 2 else -1
            if (
                twin >= 0
                and load_n[k, i] == load_n[k, twin]
                and slip[k, i] == slip[k, twin]
                and z0_m[k, i] == z0_m[k, twin]
            ):
                out[k, i] = out[k, twin]
            elif not _linearise_one(
                load_n[k, i],
                slip[k, i],
                z0_m[k, i],
                slope0,
                consts,
                t,
                w,
                solve,
                steps,
                scratch,
                ev,
                out[k, i],
            ):
                return out, False
    return out, True


@njit(cache=True, nogil=True)
def _contact_rows(
    A: np.ndarray,
    b: np.ndarray,
    active: np.ndarray,
    stick: np.ndarray,
    slide_sign: np.ndarray,
    rock_w: np.ndarray,
    Gn: np.ndarray,
    Gn_r: np.ndarray,
    Wt: np.ndarray,
    gap: np.ndarray,
    compliance: np.ndarray,
    load: np.ndarray,
    damping: np.ndarray,
    dt: float,
    contact: np.ndarray,
) -> None:
    """The normal and tangential rows of one rover's KKT system for its current active set.

    ``active`` (4,): the soil contacts of the front and rear axle, then their rock contacts;
    ``gap`` (4,) in the same order. Active soil row, at the position level: the end-of-step gap to
    the centre curve lowered by the sinkage at the end-of-step load, linearised as
    z(N+) = z(N) + c (N+ - N) with the soil compliance c = dz/dFz, closes a fraction
    ``baumgarte`` of the current gap: dt n.v_axle + c (lambda/2 - N) = -baumgarte gap. The
    implicit compliance is what keeps the sinkage-load loop stable (an explicit lag rings). With
    the soil's viscous damping D per wheel (``damping``, the wheel's reaction lambda/2 gains
    -D n.v_axle) the velocity term becomes (dt + c D) n.v_axle. Active rock row (rigid, c = 0):
    dt n_r.v_axle = -baumgarte gap_r. Inactive: lambda = 0. Rock tangential rows: stick ->
    contact-point tangential velocity 0; slide -> lambda_t = sign mu lambda_r / 2.
    """
    for a in range(2):
        ia = IX_N + a
        if active[a]:
            A[ia, :N_DOF] = Gn[a] * (1.0 + compliance[a] * damping[a] / dt)
            A[ia, ia] = 0.5 * compliance[a] / dt
            b[ia] = (-contact[BAUMGARTE] * gap[a] + compliance[a] * load[a]) / dt
        else:
            A[ia, :N_DOF] = 0.0
            A[ia, ia] = 1.0
            b[ia] = 0.0
        ir = IX_R + a
        if active[2 + a]:
            A[ir, :N_DOF] = Gn_r[a]
            A[ir, ir] = 0.0
            b[ir] = -contact[BAUMGARTE] * gap[2 + a] / dt
        else:
            A[ir, :N_DOF] = 0.0
            A[ir, ir] = 1.0
            b[ir] = 0.0
    for i in range(4):
        it, a = IX_T + i, _AXLE_OF_WHEEL[i]
        rock_on = rock_w[i] and active[2 + a]
        st = rock_on and stick[i]
        if st:
            A[it, :N_DOF] = Wt[i]
        else:
            A[it, :N_DOF] = 0.0
        A[it, it] = 0.0 if st else 1.0
        A[it, IX_R + a] = -0.5 * contact[ROCK_MU] * slide_sign[i] if (rock_on and not st) else 0.0
        b[it] = 0.0


@njit(cache=True, nogil=True)
def _assemble(
    k: int,
    q: np.ndarray,
    u: np.ndarray,
    h_const: np.ndarray,
    body: np.ndarray,
    Gn: np.ndarray,
    Gt_w: np.ndarray,
    Gn_r: np.ndarray,
    Gt_r_w: np.ndarray,
    soil: np.ndarray,
    load: np.ndarray,
    soil_w: np.ndarray,
    dslip_du: np.ndarray,
    ddir_du: np.ndarray,
    pid: np.ndarray,
    rate_cmd: np.ndarray,
    dt: float,
    r: float,
    A: np.ndarray,
    b: np.ndarray,
    Wn: np.ndarray,
    Wt: np.ndarray,
) -> None:
    """Rover k's KKT matrix and right-hand side without the contact rows, and its contact columns
    Wn (2, 8) (soil normal with the soil's DP and T riding on it) and Wt (4, 8) (rock tangential
    force at the rock contact point) (Dynamics.step, step 5). ``Gn``, ``Gt_w``: the soil
    contact's directions per axle and per wheel; ``Gn_r``, ``Gt_r_w``: the rock contact's."""
    H = np.empty((N_DOF, N_DOF))
    Q = np.empty(N_DOF)
    _mass_and_bias_one(q[k], u[k], h_const, body, H, Q)
    A[:, :] = 0.0
    b[:] = 0.0
    # soil: DP = mu N and T = tau N ride on the normal-force columns; slip and travel-direction
    # blend linearised (C_soil)
    for i in range(N_DOF):
        b[i] = dt * Q[i]
        for j in range(N_DOF):
            c_soil = 0.0
            for wh in range(4):
                scale = load[wh] * soil_w[wh]
                dforce = (soil[wh, DMU_DS] * Gt_w[wh, i] + soil[wh, DTAU_DS] * _e_t(wh, i)) * scale
                dforce_v = (
                    soil[wh, DMU_DV] * Gt_w[wh, i] + soil[wh, DTAU_DV] * _e_t(wh, i)
                ) * scale
                c_soil -= dforce * dslip_du[wh, j] + dforce_v * ddir_du[wh, j]
            A[i, j] = H[i, j] + dt * c_soil
            b[i] += (H[i, j] + dt * c_soil) * u[k, j]
    for i in range(4):  # wheel-speed PID: implicit proportional term (pid[0]) and the rest (pid[1])
        A[4 + i, 4 + i] += pid[0, i]
        b[4 + i] += pid[1, i]
    A[3, IX_P] = -dt  # worm gear: rate command, its torque a multiplier
    A[IX_P, 3] = 1.0
    b[IX_P] = rate_cmd[k]
    for a in range(2):
        for j in range(N_DOF):
            force = 0.0
            for wh in (2 * a, 2 * a + 1):
                force += soil[wh, MU] * Gt_w[wh, j] + soil[wh, TAU] * _e_t(wh, j)
            Wn[a, j] = Gn[a, j] + (0.5 * force if soil_w[2 * a] else 0.0)
            A[j, IX_N + a] = -dt * Wn[a, j]
            A[j, IX_R + a] = -dt * Gn_r[a, j]
    for wh in range(4):
        for j in range(N_DOF):
            Wt[wh, j] = Gt_r_w[wh, j] + r * _e_t(wh, j)
            A[j, IX_T + wh] = -dt * Wt[wh, j]


@njit(cache=True, nogil=True)
def _entering(
    active: np.ndarray,
    entered: np.ndarray,
    gap: np.ndarray,
    Gn: np.ndarray,
    Gn_r: np.ndarray,
    sol: np.ndarray,
    dt: float,
) -> int:
    """The inactive candidate contact (gap (4,) below ``FAR_GAP_M``) that ends the step
    deepest behind its curve, gap + dt n.v+ < 0 at the solve's end-of-step velocities, or -1.
    Each contact enters once per step (``entered``): one released again stays released."""
    deepest, worst = -1, 0.0
    for c in range(N_NORMAL):
        if active[c] or entered[c] or gap[c] >= FAR_GAP_M:
            continue
        vn = 0.0
        for j in range(N_DOF):
            vn += (Gn[c, j] if c < 2 else Gn_r[c - 2, j]) * sol[j]
        end_gap = gap[c] + dt * vn
        if end_gap < worst:
            deepest, worst = c, end_gap
    return deepest


@njit(cache=True, nogil=True)
def kkt_solve(
    q: np.ndarray,
    u: np.ndarray,
    h_const: np.ndarray,
    body: np.ndarray,
    Gn: np.ndarray,
    Gt_w: np.ndarray,
    Gn_r: np.ndarray,
    Gt_r_w: np.ndarray,
    soil: np.ndarray,
    load: np.ndarray,
    soil_w: np.ndarray,
    dslip_du: np.ndarray,
    ddir_du: np.ndarray,
    pid: np.ndarray,
    rate_cmd: np.ndarray,
    gap: np.ndarray,
    rock_w: np.ndarray,
    axle_compliance: np.ndarray,
    axle_load: np.ndarray,
    axle_damping: np.ndarray,
    dt: float,
    contact: np.ndarray,
) -> tuple:
    """The end-of-step velocities and multipliers (N, 17) and the active normal contacts (N, 4:
    soil front, soil rear, rock front, rock rear).

    Per rover: assemble the system, then the active set (Dynamics.step): a normal contact is a
    candidate when its gap, closed by the approach speed over the step, is within
    ``activation_gap``; every rock contact starts sticking; one whose stick force exceeds mu N
    slides in that force's direction, and a sliding force that ends up pushing along the
    contact's slip velocity is reversed; friction settled, a normal whose force would pull is
    released (complementarity: an active normal force >= 0, an inactive one 0), and, none
    pulling, the inactive candidate that would end the step deepest behind its curve enters
    (complementarity's other half: an end-of-step gap >= 0; :func:`_entering`). Without it a
    contact whose gap opened past the activation gap, as the soil's slip sinkage lowers its curve,
    fell free for a step and landed with a jolt. At most ``ACTIVE_SET_PASSES`` solves.
    ``gap`` (N, 4) in the order of the normal contacts; ``rock_w``
    (N, 4): the rock is in reach of the wheel's axle; ``pid`` (N, 2, 4): the PID's diagonal term
    and right-hand side per wheel.
    ``ddir_du`` (N, 4, 8): the gradient of each wheel's travel speed in the velocities, which
    the soil columns DMU_DV, DTAU_DV multiply.
    """
    n = q.shape[0]
    r = contact[WHEEL_RADIUS]
    sol_all = np.empty((n, N_KKT))
    active_all = np.empty((n, N_NORMAL), dtype=np.bool_)
    A, b = np.empty((N_KKT, N_KKT)), np.empty(N_KKT)
    A_p = np.empty((N_KKT, N_KKT))
    b_p = np.empty(N_KKT)
    Wn, Wt = np.empty((2, N_DOF)), np.empty((4, N_DOF))
    for k in range(n):
        _assemble(
            k,
            q,
            u,
            h_const,
            body,
            Gn[k],
            Gt_w[k],
            Gn_r[k],
            Gt_r_w[k],
            soil[k],
            load[k],
            soil_w[k],
            dslip_du[k],
            ddir_du[k],
            pid[k],
            rate_cmd,
            dt,
            r,
            A,
            b,
            Wn,
            Wt,
        )
        active = np.empty(N_NORMAL, dtype=np.bool_)
        for c in range(N_NORMAL):
            vn = 0.0
            for j in range(N_DOF):
                vn += (Gn[k, c, j] if c < 2 else Gn_r[k, c - 2, j]) * u[k, j]
            active[c] = gap[k, c] + dt * min(vn, 0.0) <= contact[ACTIVATION_GAP]
        stick = rock_w[k].copy()
        slide_sign = np.zeros(4)
        entered = np.zeros(N_NORMAL, dtype=np.bool_)
        sol = np.empty(N_KKT)
        for _pass in range(ACTIVE_SET_PASSES):
            A_p[:, :] = A
            b_p[:] = b
            _contact_rows(
                A_p,
                b_p,
                active,
                stick,
                slide_sign,
                rock_w[k],
                Gn[k],
                Gn_r[k],
                Wt,
                gap[k],
                axle_compliance[k],
                axle_load[k],
                axle_damping[k],
                dt,
                contact,
            )
            sol = np.linalg.solve(A_p, b_p)
            changed = False
            for i in range(4):
                a = _AXLE_OF_WHEEL[i]
                lam_t = sol[IX_T + i]
                if (
                    stick[i]
                    and abs(lam_t) > contact[ROCK_MU] * 0.5 * max(sol[IX_R + a], 0.0) + 1e-9
                ):
                    slide_sign[i] = _sign(lam_t)  # the stick force exceeds mu N: slide
                    stick[i] = False
                    changed = True
                elif rock_w[k, i] and not stick[i] and active[2 + a]:
                    v_contact = 0.0
                    for j in range(N_DOF):
                        v_contact += Wt[i, j] * sol[j]
                    if v_contact * slide_sign[i] > 1e-9:  # friction must oppose the slip: reverse
                        slide_sign[i] = -slide_sign[i]
                        changed = True
            if (
                changed
            ):  # settle friction first: its impulsive forces can make a normal look negative
                continue
            pulling = False
            for c in range(N_NORMAL):
                multiplier = IX_N + c if c < 2 else IX_R + c - 2
                if active[c] and sol[multiplier] < 0.0:
                    active[c] = False
                    pulling = True
            if not pulling:
                entering = _entering(active, entered, gap[k], Gn[k], Gn_r[k], sol, dt)
                if entering < 0:
                    break
                active[entering] = True  # complementarity: an end-of-step gap >= 0
                entered[entering] = True
            # a normal released or entered changes every load: friction starts over from sticking
            for i in range(4):
                stick[i] = rock_w[k, i]
                slide_sign[i] = 0.0
        sol_all[k] = sol
        active_all[k] = active
    return sol_all, active_all
