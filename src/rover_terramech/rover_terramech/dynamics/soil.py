"""Soil rows of the rover dynamics step (paper Algorithm 1 steps 3-4): the slip of each wheel
(eq 7, regularised at rest), the sinkage solve at the wheels' normal loads with the
linearisation of eqs 8-10 in slip and sinkage, and the travel-direction blend of a wheel
travelling backward.

Travel direction: eqs 1-10 describe a wheel travelling forward; a wheel whose centre travels
backward (v_d < 0, the soil compacted behind it) is evaluated mirrored, at slip -s of its own frame
(eq 7 of (-r w, -v)), with DP and T sign-flipped, blended smoothly through v_d = 0 over
``direction_band_m_s`` (config/soils.yaml; :func:`rover_terramech.wheel.direction.
travel_direction_weight`). The step linearises the blend in the travel speed by its chord through
rest (:meth:`SoilRows.direction`) and treats that derivative implicitly, so the forces pass through
their value at rest without ringing (:meth:`SoilRows.directional`).

Used by :class:`rover_terramech.dynamics.model.Dynamics`; the per-wheel arithmetic is compiled
(:func:`rover_terramech.dynamics.kernel.slip_and_gradient`,
:func:`rover_terramech.dynamics.kernel.soil_linearisation`).
"""

from __future__ import annotations

import numpy as np

from rover_terramech.dynamics import kernel
from rover_terramech.dynamics.params import RoverModel
from rover_terramech.wheel.direction import travel_direction_weight
from rover_terramech.wheel.model import (
    SinkageSolveError,
    kernel_constants,
    newton_settings,
    warm_start_slope,
    wheel_forces_at_load,
)
from rover_terramech.wheel.soils import direction_band_m_s

_COMPLIANCE_STEP = 0.01  # relative sinkage step for the finite-difference soil compliance dz/dFz
#: the step linearises the direction blend by its chord through rest over |v_d| below this many
#: direction bands (a numerical choice; see SoilRows.direction)
_CHORD_BANDS = 1.0


class SoilRows:
    """The soil side of one rover model's step: slip, sinkage solve, direction blend."""

    def __init__(self, model: RoverModel) -> None:
        self.model = model
        self._soil_kernel = kernel_constants(model.soil)
        self._solve_settings = newton_settings(model.soil)
        self.direction_band_m_s = direction_band_m_s()

    def slip_and_gradient(
        self, omega_abs: np.ndarray, v_t: np.ndarray, Gt_w: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Slip (eq 7, regularised at rest) and d slip / d u for each wheel, (N, 4) and (N, 4, 8),
        from the absolute wheel rates (N, 4), the tangential axle velocities Gt . u (N, 4) and the
        wheels' tangential Jacobians (N, 4, 8) (compiled:
        :func:`kernel.slip_and_gradient`).

        s = (r w - v) / max(|r w|, |v|, v_floor), clipped to [-1, 1]. Whenever |r w| or |v| exceeds
        ``slip_velocity_floor_m_s`` this is eq 7 exactly (driving branch when |r w| > |v|, skidding
        branch otherwise, :func:`rover_terramech.wheel.model.slip_ratio`); below it (start from
        rest) the floor keeps slip and its derivative bounded. Positive slip when the rim outruns
        the ground. The gradient is 0 where the slip is clipped.

        This is the slip of the forward frame; a wheel travelling backward (v_d = (r w + v) / 2 < 0)
        is evaluated mirrored at slip -s (:meth:`directional`).
        """
        m = self.model
        return kernel.slip_and_gradient(
            np.ascontiguousarray(omega_abs, dtype=float),
            np.ascontiguousarray(v_t, dtype=float),
            np.ascontiguousarray(Gt_w, dtype=float),
            m.wheel_radius_m,
            m.slip_velocity_floor_m_s,
        )

    def hold_secant(
        self,
        soil: np.ndarray,
        dslip_du: np.ndarray,
        omega_abs: np.ndarray,
        v_t: np.ndarray,
        Gt_w: np.ndarray,
        held: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The soil rows and d slip / d u with the held wheels (``held`` (N, 4): a holding brake
        or a drive holding zero speed) linearised by their secant through rest.

        A held wheel's slip s = (a - c) / max(|a|, |c|, v_floor), a = r w, c = v_t, depends
        outside the floor only on the direction of (a, c) (s = -1 for a wheel sliding forward):
        its tangent is 0, the implicit step would treat the soil force as constant, and a
        sliding or rocking rover would overshoot rest every step and chatter (the soil force
        flipping sign step to step, as explicit Coulomb friction does). At rest the blended
        world-frame coefficients mu and tau are 0 (:meth:`directional`), so along the ray
        lambda (a, c) they fall from their present value to 0. The secant in lambda,
        d(mu, tau)/du = (mu, tau) (a da/du + c dc/du) / (a^2 + c^2), is exact now and at rest,
        so a step ends at rest instead of through it. It is written into the kernel's columns:
        DMU_DS = mu, DTAU_DS = tau, DMU_DV = DTAU_DV = 0 and d slip / d u = the ray gradient.
        Only on the sliding branch, |v_t| >= |r w| outside the floor: a wheel whose rim still
        outruns its travel (the hold just engaged, s = (a - c) / |a| depends on c) keeps its
        tangents, steep in c; its secant from a traction near 0 would be flat, and the step would
        see no resistance from the held wheel. Inside the floor (the regularised start from rest)
        the tangents, steep, are kept."""
        m = self.model
        r = m.wheel_radius_m
        a, c = r * omega_abs, v_t
        outside = held & (np.abs(c) >= np.abs(a)) & (np.abs(c) > m.slip_velocity_floor_m_s)
        if not np.any(outside):
            return soil, dslip_du
        norm2 = np.where(outside, a * a + c * c, 1.0)
        da_du = np.zeros((4, Gt_w.shape[-1]))  # a = r (u[4 + i] - u[2])
        da_du[:, 2] = -r
        da_du[np.arange(4), 4 + np.arange(4)] = r
        ray = ((c / norm2)[..., None] * Gt_w) + ((a / norm2)[..., None] * da_du[None, :, :])
        out = soil.copy()
        out[..., kernel.DMU_DS] = np.where(outside, soil[..., kernel.MU], soil[..., kernel.DMU_DS])
        out[..., kernel.DTAU_DS] = np.where(
            outside, soil[..., kernel.TAU], soil[..., kernel.DTAU_DS]
        )
        for col in (kernel.DMU_DV, kernel.DTAU_DV):
            out[..., col] = np.where(outside, 0.0, soil[..., col])
        return out, np.where(outside[..., None], ray, dslip_du)

    def direction(self, v_t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Main travel direction d = +-1, its blend weight w_m and the chord dw/dv_d, each (N, 4),
        from the wheel centres' tangential velocities v_t (the travel speed v_d).

        The weight w of :func:`travel_direction_weight` picks the main direction (forward where
        w >= 1/2, w_m = w; else backward, w_m = 1 - w). The step linearises the blend by its chord
        through rest, (w - 1/2) / v_d, over |v_d| < ``_CHORD_BANDS`` band (0 outside): the
        end-of-step force then moves linearly to its value at rest and a step can never carry the
        wheel through rest (the tangent, flat at the band's edges, let a coasting rover overshoot
        it).
        """
        band = self.direction_band_m_s
        weight, _ = travel_direction_weight(v_t, band)
        forward = weight >= 0.5
        direction = np.where(forward, 1.0, -1.0)
        w_main = np.where(forward, weight, 1.0 - weight)
        v_d = v_t
        near = np.abs(v_d) < _CHORD_BANDS * band
        safe_v = np.where(np.abs(v_d) > 1e-12 * band, v_d, 1.0)
        chord = np.where(np.abs(v_d) > 1e-12 * band, (weight - 0.5) / safe_v, 0.75 / band)
        dweight = np.where(near, chord, 0.0)
        return direction, w_main, dweight

    def directional(
        self,
        soil: np.ndarray,
        load: np.ndarray,
        slip_main: np.ndarray,
        z0: np.ndarray,
        direction: np.ndarray,
        w_main: np.ndarray,
        dweight: np.ndarray,
        frozen: np.ndarray,
    ) -> np.ndarray:
        """The soil rows in the world frame for either travel direction.

        ``soil`` holds the solve in the wheel's main direction (forward where the weight w of
        wheel.direction.travel_direction_weight is >= 1/2, else the mirrored wheel at
        slip_main = -s). World coefficients: mu = d (w_m mu(s_m) - (1 - w_m) mu(-s_m)), d = +-1 the
        main direction, w_m its weight; the same for tau. Their slip derivatives (in the forward
        slip s) are w_m mu'(s_m) + (1 - w_m) mu'(-s_m), and their derivatives in the travel speed
        dw/dv_d (mu(s_m) + mu(-s_m)), with ``dweight`` the chord of w through rest (kernel columns
        DMU_DV, DTAU_DV; the step treats them implicitly, so the forces pass through their value
        at rest without ringing). The other direction is solved only when some wheel is near rest;
        sinkage and compliance are blended with the same weights.
        """
        out = soil.copy()
        near = ((w_main < 1.0) | (dweight != 0.0)) & ~frozen
        other = self.solve(load, -slip_main, z0) if np.any(near) else soil
        wm = np.where(near, w_main, 1.0)
        dv = np.where(near, dweight, 0.0)
        for col, dcol, dvcol in (
            (kernel.MU, kernel.DMU_DS, kernel.DMU_DV),
            (kernel.TAU, kernel.DTAU_DS, kernel.DTAU_DV),
        ):
            main_c, other_c = soil[..., col], other[..., col]
            out[..., col] = direction * (wm * main_c - (1.0 - wm) * other_c)
            out[..., dcol] = wm * soil[..., dcol] + (1.0 - wm) * other[..., dcol]
            out[..., dvcol] = dv * (main_c + other_c)
        for col in (kernel.SINKAGE, kernel.DZ_DLOAD):
            out[..., col] = wm * soil[..., col] + (1.0 - wm) * other[..., col]
        return out

    def solve(self, load: np.ndarray, slip: np.ndarray, z0: np.ndarray) -> np.ndarray:
        """Sinkage solve at the wheel loads (the Newton step of :func:`wheel_forces_at_load`,
        warm-started at ``z0``) and the linearisation of the soil forces, for all N x 4 wheels in
        one compiled pass (:func:`kernel.soil_linearisation`).

        Returns (N, 4, 9), columns kernel.SINKAGE ... DTAU_DV: sinkage z, mu = DP/Fz, tau = T/Fz,
        d mu/ds, d tau/ds (at fixed z, one-sided difference ``slip_derivative_step``), the
        compliance dz/dFz (relative sinkage step ``_COMPLIANCE_STEP``), dz/ds at fixed load, and
        the direction-blend derivatives (set by :meth:`directional`). The left and right wheels
        of an axle are identical in the pitch-plane model (same terrain line, equal load split,
        same PID and start), so a wheel whose inputs equal its twin's reuses the twin's result.
        A load the soil cannot carry, or a non-finite input, raises the error of
        :func:`wheel_forces_at_load`.
        """
        m = self.model
        consts, t, w = self._soil_kernel
        out, converged = kernel.soil_linearisation(
            np.ascontiguousarray(load, dtype=float),
            np.ascontiguousarray(slip, dtype=float),
            np.ascontiguousarray(z0, dtype=float),
            warm_start_slope(m.soil),
            consts,
            t,
            w,
            self._solve_settings,
            (m.slip_derivative_step, _COMPLIANCE_STEP),
        )
        if not converged:
            wheel_forces_at_load(
                load, slip, m.soil, z0_m=z0
            )  # raises, naming the load and the soil's capacity
            raise SinkageSolveError(
                f"sinkage solve did not converge for load_n={load.tolist()!r}, "
                f"slip={slip.tolist()!r}"
            )
        return out
