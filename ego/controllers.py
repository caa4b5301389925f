"""Longitudinal and lateral controllers of the ego (report §3; Rajamani ch. 5-6 for the ACC).

* ``PID``: parallel PID, derivative on measurement, anti-windup by clamping (conditional
  integration), output limits that may change per call (used for rate limits).
* ``CruiseControl``: report §3.1.1, PID on speed -> acceleration command Acc (eq. 13), limited
  to [a_min, a_max] and to a jerk limit.
* ``SpacingControl``: report §3.1.2 / Rajamani §6 constant time-gap policy; outputs the desired
  speed sent to the cruise control (report Fig. 14).
* ``LateralController``: report §3.2, PI on the course-angle error gamma_ref - gamma with
  gamma = psi + beta (eq. 16), output the steer delta, limited in value and rate.
* ``course_reference``: gamma_ref of eq. 17 plus the lateral-position correction (see there).

Everything is plain floats (``math``), cheap enough for every 0.05 s step. Each controller takes
its own group of ``ControlConfig`` (ego/control_config.py).
"""
from __future__ import annotations

import math

from .control_config import AccConfig, CruiseConfig, LateralConfig
from .vehicle import VehicleParams

__all__ = [
    "PID",
    "CruiseControl",
    "SpacingControl",
    "LateralController",
    "course_reference",
]


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


class PID:
    """u = ff + kp e + ki int(e) dt - kd d(measurement)/dt, clamped to [lo, hi].

    Derivative on the measurement (no kick on setpoint steps; 0 on the first call after reset).
    Anti-windup by clamping: the integral is not advanced on a step where the output is
    saturated and the error would drive it further into saturation; the integral term itself
    is kept within the output limits. Optionally (``i_band``) the integral is only advanced
    while |e| < i_band (integral separation: it removes small steady-state offsets but does not
    charge up during large transients, e.g. an ACC approach, which would cause a slow tail).
    """

    __slots__ = ("kp", "ki", "kd", "out_min", "out_max", "i_band", "integral", "_prev_meas")

    def __init__(self, kp: float, ki: float = 0.0, kd: float = 0.0,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 i_band: float = math.inf) -> None:
        if out_min > out_max:
            raise ValueError("out_min > out_max")
        if not i_band > 0.0:
            raise ValueError("i_band must be > 0")
        self.i_band = i_band
        self.kp = kp
        self.ki = ki
        self.kd = kd
        self.out_min = out_min
        self.out_max = out_max
        self.integral = 0.0          # the integral TERM (ki * int e), output units
        self._prev_meas: float | None = None

    def reset(self, integral: float = 0.0) -> None:
        self.integral = integral
        self._prev_meas = None

    def update(self, setpoint: float, measurement: float, dt: float, feedforward: float = 0.0,
               lo: float | None = None, hi: float | None = None) -> float:
        """One sample. ``lo``/``hi`` narrow the output limits for this call (rate limits)."""
        lo = self.out_min if lo is None or lo < self.out_min else lo
        hi = self.out_max if hi is None or hi > self.out_max else hi
        if lo > hi:  # a rate window entirely outside the limits: stick to the nearest limit
            lo = hi = (self.out_min if hi < self.out_min else self.out_max)
        e = setpoint - measurement
        if self.kd != 0.0 and self._prev_meas is not None and dt > 0.0:
            d_term = -self.kd * (measurement - self._prev_meas) / dt
        else:
            d_term = 0.0
        self._prev_meas = measurement
        base = feedforward + self.kp * e + d_term
        # _clamp written out (the same comparisons; two calls a sample for each loop)
        if -self.i_band < e < self.i_band:
            i_new = self.integral + self.ki * e * dt
            i_new = self.out_min if i_new < self.out_min else self.out_max if i_new > self.out_max \
                else i_new
        else:
            i_new = self.integral
        u = base + i_new
        if (u > hi and e > 0.0) or (u < lo and e < 0.0):
            i_new = self.integral            # clamping: do not integrate further into saturation
            u = base + i_new
        self.integral = i_new
        return lo if u < lo else hi if u > hi else u


class CruiseControl:
    """Report §3.1.1 (Fig. 13): PID on speed -> Acc in [a_min, a_max], jerk-limited."""

    __slots__ = ("cfg", "pid", "_prev")

    def __init__(self, cfg: CruiseConfig) -> None:
        self.cfg = cfg
        self.pid = PID(cfg.cc_kp, cfg.cc_ki, cfg.cc_kd, cfg.a_min, cfg.a_max, cfg.cc_i_band)
        self._prev: float | None = None

    def reset(self) -> None:
        self.pid.reset()
        self._prev = None

    def applied(self, accel: float) -> None:
        """The command actually applied differed (the safety layer overrode it): the jerk limit
        continues from it, and the integral does not keep what the override cancelled."""
        if self._prev is not None and accel < self._prev:
            self.pid.integral = min(self.pid.integral, 0.0)
        self._prev = accel

    def update(self, v_des: float, vx: float, dt: float, a_ff: float = 0.0,
               abort: bool = False) -> float:
        """Acc (m/s^2) to track v_des (m/s) from the speed vx (m/s); a_ff: feed-forward;
        `abort`: the reference is an abort or emergency plan (jerk limit `abort_jerk_max`)."""
        if self._prev is None:
            lo = hi = None
        else:
            dj = (self.cfg.abort_jerk_max if abort else self.cfg.jerk_max) * dt
            lo = self._prev - dj
            hi = self._prev + dj
        a = self.pid.update(v_des, vx, dt, a_ff, lo, hi)
        self._prev = a
        return a


class SpacingControl:
    """Report §3.1.2 (Fig. 14) with Rajamani's constant time-gap policy (§6.3).

    gap_des = standstill_gap + time_gap * vx;  v_des = v_lead + k_gap (gap - gap_des),
    clipped to [0, set_speed]; v_des goes to the cruise control. The v_lead term makes the
    desired speed drop as soon as a leader brakes, not only once the gap has shrunk.
    """

    __slots__ = ("cfg",)

    def __init__(self, cfg: AccConfig) -> None:
        self.cfg = cfg

    def desired_gap(self, vx: float) -> float:
        return self.cfg.standstill_gap + self.cfg.time_gap * (vx if vx > 0.0 else 0.0)

    def desired_speed(self, gap: float, vx: float, v_lead: float, set_speed: float) -> float:
        """gap: bumper-to-bumper (m); vx, v_lead: speeds along +x (m/s)."""
        v = v_lead + self.cfg.k_gap * (gap - self.desired_gap(vx))
        return _clamp(v, 0.0, set_speed)


def course_reference(gamma_ff: float, y_ref: float, y: float, vx: float,
                     cfg: LateralConfig) -> float:
    """gamma_ref (rad) given to the lateral PI.

    gamma_ff is report eq. 17, atan2(Ydot_ref, Xdot_ref), which alone only makes the velocity
    parallel to the reference and lets lateral errors persist/drift. We add a look-ahead
    correction: head for the reference line over a distance vx*T_la,
        gamma_ref = gamma_ff + atan((y_ref(t) - y) / (max(vx, v_lat_min) * T_la)),
    capped to +-heading_corr_max. With ydot ~ vx*gamma this gives e_dot ~ -e/T_la, a first-order
    decay of the lateral error e with time constant T_la. We use y_ref(t), not y_ref(t+T_la):
    y_ref(t+T_la) - y ~ e + Ydot_ref*T_la would count the reference slope twice on top of
    gamma_ff. The loop lag is compensated instead by evaluating gamma_ff ff_preview ahead.
    """
    v = vx if vx > cfg.v_lat_min else cfg.v_lat_min
    corr = math.atan((y_ref - y) / (v * cfg.lookahead_time))
    cap = cfg.heading_corr_max          # _clamp(corr, -cap, cap), written out (every step)
    return gamma_ff + (-cap if corr < -cap else cap if corr > cap else corr)


class LateralController:
    """Report §3.2 (Fig. 15): PI on the course-angle error, delta = PI(gamma_ref - gamma).

    gamma = psi + beta (eq. 16) with beta = atan(lr/L tan delta) (§1.3.2) of the steer being
    applied (the previous command: beta depends on delta directly, and the one-step delay breaks
    the algebraic loop). Output limited to +-steer_max and in rate to
        min(steer_rate_max, lat_jerk_max / (vx^2 / L + 2 Cf / m))
    which caps the lateral jerk a steering change causes: in steady-state cornering (Rajamani
    §3.5, delta = L/R + K_v a_y, K_v = 0) a_y = vx^2 delta / L, and at once the front tyres
    give 2 Cf delta / m (the input term of eq. 2.31); the sum bounds the transient in between.
    At 20 m/s a 0.5 rad/s steer rate alone would allow 70 m/s^3. Clamping anti-windup covers all limits.
    """

    __slots__ = ("cfg", "p", "pid", "steer", "beta", "gamma", "_k_beta", "_wheelbase",
                 "_gain_now")

    def __init__(self, cfg: LateralConfig, p: VehicleParams) -> None:
        self.cfg = cfg
        self.p = p
        self.pid = PID(cfg.lat_kp, cfg.lat_ki, 0.0, -cfg.steer_max, cfg.steer_max)
        self._k_beta = p.lr / (p.lf + p.lr)
        self._wheelbase = p.lf + p.lr      # m
        self._gain_now = 2.0 * p.cf / p.mass   # m/s^2 per rad: front tyre force of a steer step
        self.steer = 0.0   # rad, last command
        self.beta = 0.0    # rad, beta of the last command (§1.3.2)
        self.gamma = 0.0   # rad, course angle used in the last update (eq. 16)

    def reset(self, steer: float = 0.0) -> None:
        self.pid.reset()
        self.steer = steer
        self.beta = math.atan(self._k_beta * math.tan(steer))

    def update(self, gamma_ref: float, psi: float, dt: float, vx: float = 0.0) -> float:
        """Steer delta (rad) for the course-angle reference gamma_ref (rad) at yaw psi (rad)
        and longitudinal speed vx (m/s)."""
        # beta of the steer being applied, atan(lr/L tan(steer)) (§1.3.2): self.beta holds it,
        # computed from self.steer wherever that is set (here, reset, the initial 0 = atan(0))
        gamma = psi + self.beta                   # eq. 16
        # wrap the error to (-pi, pi]
        e = gamma_ref - gamma
        if e > math.pi or e < -math.pi:
            e = (e + math.pi) % (2.0 * math.pi) - math.pi
        # m/s^2 of lateral acceleration per rad of steer: steady state + at once (bound)
        gain = vx * vx / self._wheelbase + self._gain_now
        rate = min(self.cfg.steer_rate_max, self.cfg.lat_jerk_max / gain)
        dd = rate * dt
        d = self.pid.update(e, 0.0, dt, 0.0, self.steer - dd, self.steer + dd)
        self.steer = d
        self.gamma = gamma
        self.beta = math.atan(self._k_beta * math.tan(d))
        return d
