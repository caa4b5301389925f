"""Dynamic bicycle model of the ego (report §1; Rajamani "Vehicle Dynamics and Control" 2nd ed. §2.3).

States (``EgoState``): vehicle-frame vx, vy (m/s) and yaw rate r (rad/s); inertial X, Y (m) and
yaw psi (rad). Inputs: Acc (m/s^2, report eq. 13) and front-wheel steer delta (rad).

One step of length dt, in the order of the report:

1. lateral dynamics, eq. 8 (from eqs. 1-7), explicit Euler from the previous states and the
   current steer (§1.3.1):  vy_t = vy_{t-1} + vy_dot*dt,  r_t = r_{t-1} + r_dot*dt
       vy_dot = -(2Cf+2Cr)/(m vx) vy + (-vx - (2Cf lf - 2Cr lr)/(m vx)) r + 2Cf/m delta
       r_dot  = -(2Cf lf - 2Cr lr)/(Iz vx) vy - (2Cf lf^2 + 2Cr lr^2)/(Iz vx) r + 2Cf lf/Iz delta
   (The report's expanded Euler formulas of §1.3.1 show "Cαf lf/Iz" and a garbled sign in the
   vy row; we follow the matrix form eq. 8, which agrees with Rajamani eq. 2.31.)
2. longitudinal, eqs. 12-14: vx_t = vx_{t-1} + (Acc - a_x) dt, with the steering drag
   a_x = (1/m) 2Cf (delta - (vy_t + lf r_t)/vx_{t-1}) delta  (eq. 14 uses the new vy, r and the
   old vx). vx is clamped at 0: a car braking to standstill stops, it never reverses.
3. pose: psi_t = psi_{t-1} + r_t dt (§1.3.1), and X, Y integrated with the inertial velocity of
   §1.2 (Xdot = cos(psi) vx - sin(psi) vy, Ydot = sin(psi) vx + cos(psi) vy) evaluated at the new
   states, the same semi-implicit Euler as the report's y_t = y_{t-1} + ydot_t dt.

Low speed (the model has 1/vx):
* The explicit Euler step of eq. 8 is unstable when dt*|lambda| is too large; the eigenvalues
  grow like 1/vx (volvo_s60, dt = 0.05 s: unstable below ~5.5 m/s). We then split the step
  into n equal sub-steps of the SAME scheme, n chosen from the 2x2 eigenvalues so each sub-step
  is stable and non-oscillating. At highway speeds (>= ~9 m/s for volvo_s60 at 0.05 s) n = 1,
  i.e. exactly the report's scheme.
* Below V_KINEMATIC the tyre model is meaningless; we use the kinematic bicycle (Rajamani
  §2.2): vy = vx tan(beta), r = vx tan(delta)/L, beta of §1.3.2, no steering drag. At low speed
  the dynamic model's steady state tends to the same values, so the switch is nearly seamless.

The hot path (``step``) uses ``math`` on floats only (no numpy): it runs every 0.05 s step.
"""
from __future__ import annotations

import math

from .types import EgoState
from .vehicle import VehicleParams

V_KINEMATIC = 1.0  # m/s, below this speed the kinematic bicycle replaces the tyre model
_MAX_SUBSTEPS = 64  # bound on sub-steps per step (reached only for vx just above V_KINEMATIC
                    # with very large dt)

__all__ = [
    "V_KINEMATIC",
    "step",
    "beta",
    "course_angle",
    "inertial_velocity",
    "to_vehicle_frame",
    "steering_drag",
    "lateral_matrices",
    "steady_state_yaw_rate_gain",
    "understeer_gradient",
]


class _Constants:
    """The parameter-only terms of eq. 8 and eq. 14 for one VehicleParams, formed once (each
    with the very float operations the step uses, so the numbers are the same)."""

    __slots__ = ("p", "m", "iz", "lf", "L", "two_cf", "c_sum", "c_mom", "c_sq", "b_vy", "b_r",
                 "k_beta", "s_sum", "s_mom", "s_sq")

    def __init__(self, p: VehicleParams) -> None:
        self.p = p
        self.m, self.iz, self.lf = p.mass, p.yaw_inertia, p.lf
        self.L = p.lf + p.lr
        two_cf = self.two_cf = 2.0 * p.cf
        self.c_sum = two_cf + 2.0 * p.cr                          # 2Cf + 2Cr            (N/rad)
        self.c_mom = two_cf * p.lf - 2.0 * p.cr * p.lr            # 2Cf lf - 2Cr lr      (N*m/rad)
        self.c_sq = two_cf * p.lf * p.lf + 2.0 * p.cr * p.lr * p.lr   # 2Cf lf^2 + 2Cr lr^2
        self.b_vy = two_cf / p.mass                               # 2Cf/m   (m/s^2 per rad)
        self.b_r = two_cf * p.lf / p.yaw_inertia                  # 2Cf lf/Iz (rad/s^2 per rad)
        self.k_beta = p.lr / self.L                               # §1.3.2
        # the same sums as _substeps forms them (2 (Cf + Cr) is not always 2Cf + 2Cr to the bit)
        self.s_sum = 2.0 * (p.cf + p.cr)
        self.s_mom = 2.0 * (p.cf * p.lf - p.cr * p.lr)
        self.s_sq = 2.0 * (p.cf * p.lf * p.lf + p.cr * p.lr * p.lr)


_LAST: list[_Constants | None] = [None]     # the constants of the parameters of the last step


def _constants(p: VehicleParams) -> _Constants:
    k = _LAST[0]            # read once: another thread may replace it meanwhile
    if k is None or k.p is not p:
        k = _LAST[0] = _Constants(p)
    return k


def _substeps(vx: float, dt: float, p: VehicleParams) -> int:
    """Number of Euler sub-steps that keeps the explicit Euler of eq. 8 stable at speed vx.

    Real eigenvalues: require h*|lambda|max <= 1 (monotone decay, no sign flipping).
    Complex pair a +- ib: |1 + h*lambda|^2 = 1 + h*tr + h^2*det <= 1  <=>  h <= -tr/det;
    we keep 20 % margin (h <= 0.8 * -tr/det).
    """
    return _substeps_of(vx, dt, _constants(p))


def _substeps_of(vx: float, dt: float, k: _Constants) -> int:
    """_substeps with the parameters' constants at hand (the step has them)."""
    m, iz = k.m, k.iz
    a11 = -k.s_sum / (m * vx)
    a12 = -vx - k.s_mom / (m * vx)
    a21 = -k.s_mom / (iz * vx)
    a22 = -k.s_sq / (iz * vx)
    tr = a11 + a22
    det = a11 * a22 - a12 * a21
    disc = 0.25 * tr * tr - det
    if disc >= 0.0:
        rho = abs(0.5 * tr) + math.sqrt(disc)
        n = math.ceil(dt * rho - 1e-12)
    else:
        h_max = 0.8 * (-tr / det) if tr < 0.0 else dt  # tr < 0 always for positive params
        n = math.ceil(dt / h_max - 1e-12)
    if n < 1:
        return 1
    return n if n < _MAX_SUBSTEPS else _MAX_SUBSTEPS


def step(state: EgoState, accel: float, steer: float, dt: float, p: VehicleParams) -> EgoState:
    """Advance the ego one step of dt (s) with Acc = ``accel`` (m/s^2) and delta = ``steer`` (rad).

    Returns a new EgoState; ``state`` is not modified.
    """
    x = state.x
    y = state.y
    psi = state.psi
    vx = state.vx if state.vx > 0.0 else 0.0
    vy = state.vy
    r = state.yaw_rate
    d = steer

    k = _constants(p)
    m, iz, lf, L, c_sum, c_mom, c_sq = k.m, k.iz, k.lf, k.L, k.c_sum, k.c_mom, k.c_sq
    b_vy = k.b_vy * d                                # 2Cf/m delta          (m/s^2)
    b_r = k.b_r * d                                  # 2Cf lf/Iz delta      (rad/s^2)
    k_drag = k.b_vy                                  # 2Cf/m of eq. 14

    n = _substeps_of(vx, dt, k) if vx >= V_KINEMATIC else 1
    h = dt / n
    cos, sin = math.cos, math.sin
    for _ in range(n):
        if vx >= V_KINEMATIC:
            inv_mv = 1.0 / (m * vx)
            inv_iv = 1.0 / (iz * vx)
            # eq. 8, explicit Euler (§1.3.1)
            vy_dot = -c_sum * inv_mv * vy + (-vx - c_mom * inv_mv) * r + b_vy
            r_dot = -c_mom * inv_iv * vy - c_sq * inv_iv * r + b_r
            vy = vy + vy_dot * h
            r = r + r_dot * h
            # eqs. 12-14: steering drag with the new vy, r and the previous vx
            a_drag = k_drag * (d - (vy + lf * r) / vx) * d
            vx = vx + (accel - a_drag) * h
            if vx < 0.0:
                vx = 0.0
        else:
            # kinematic bicycle (Rajamani §2.2), no tyre slip and hence no steering drag
            # (tan delta only here: the dynamic branch, nearly every step, needs none)
            tan_d = math.tan(d)
            tan_beta = k.k_beta * tan_d                  # §1.3.2
            vx = vx + accel * h
            if vx < 0.0:
                vx = 0.0
            vy = vx * tan_beta
            r = vx * tan_d / L
        psi = psi + r * h
        c = cos(psi)
        s = sin(psi)
        x = x + (c * vx - s * vy) * h   # §1.2, Xdot
        y = y + (s * vx + c * vy) * h   # §1.2, Ydot
    return EgoState(x, y, psi, vx, vy, r)


def beta(steer: float, p: VehicleParams) -> float:
    """Report §1.3.2: beta = atan(lr/(lf+lr) tan(delta)) (rad), the kinematic slip at the CoG."""
    return math.atan(p.lr / (p.lf + p.lr) * math.tan(steer))


def course_angle(psi: float, steer: float, p: VehicleParams) -> float:
    """Report eq. 16: gamma = psi + beta (rad), with beta of §1.3.2."""
    return psi + beta(steer, p)


def inertial_velocity(state: EgoState) -> tuple[float, float]:
    """Report §1.2: (Xdot, Ydot) = R(psi) (vx, vy), m/s in the road frame."""
    c = math.cos(state.psi)
    s = math.sin(state.psi)
    return c * state.vx - s * state.vy, s * state.vx + c * state.vy


def to_vehicle_frame(psi: float, Xdot: float, Ydot: float) -> tuple[float, float]:
    """Report §1.2: (vx, vy) = R(psi)^T (Xdot, Ydot), m/s in the vehicle frame."""
    c = math.cos(psi)
    s = math.sin(psi)
    return c * Xdot + s * Ydot, -s * Xdot + c * Ydot


def steering_drag(state: EgoState, steer: float, p: VehicleParams) -> float:
    """Report eq. 12: a_x = (1/m) 2Cf (delta - (vy + lf r)/vx) delta (m/s^2); 0 below V_KINEMATIC."""
    if state.vx < V_KINEMATIC:
        return 0.0
    return 2.0 * p.cf / p.mass * (steer - (state.vy + p.lf * state.yaw_rate) / state.vx) * steer


Matrix2 = tuple[tuple[float, float], tuple[float, float]]


def lateral_matrices(vx: float, p: VehicleParams) -> tuple[Matrix2, tuple[float, float]]:
    """(A, B) of eq. 8 for the states (vy, r) at speed vx (m/s > 0), as nested tuples."""
    m, iz, lf, lr = p.mass, p.yaw_inertia, p.lf, p.lr
    c_sum = 2.0 * (p.cf + p.cr)
    c_mom = 2.0 * (p.cf * lf - p.cr * lr)
    c_sq = 2.0 * (p.cf * lf * lf + p.cr * lr * lr)
    A = ((-c_sum / (m * vx), -vx - c_mom / (m * vx)),
         (-c_mom / (iz * vx), -c_sq / (iz * vx)))
    B = (2.0 * p.cf / m, 2.0 * p.cf * lf / iz)
    return A, B


def understeer_gradient(p: VehicleParams) -> float:
    """Rajamani §3.5: K_v = m lr/(2Cf L) - m lf/(2Cr L), rad/(m/s^2). > 0 understeer."""
    L = p.lf + p.lr
    return p.mass * p.lr / (2.0 * p.cf * L) - p.mass * p.lf / (2.0 * p.cr * L)


def steady_state_yaw_rate_gain(vx: float, p: VehicleParams) -> float:
    """Rajamani §3.5: r/delta = vx/(L + K_v vx^2) at steady state (1/s)."""
    L = p.lf + p.lr
    return vx / (L + understeer_gradient(p) * vx * vx)
