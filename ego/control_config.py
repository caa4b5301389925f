"""Gains and limits of the driving stack: one typed tree of groups, every setting with its unit,
default, bounds and meaning declared once (ego/settings.py). They are listed in
docs/architecture.md "Control configuration"; tests/docs/test_config_docs.py keeps that table in step.

Defaults tuned in closed loop with the ``volvo_s60`` preset at dt = 0.05 s over 10-30 m/s (see
tests/ego/test_controllers.py). Code reads ``cfg.cruise.cc_kp``; a scenario's flat ``control:``
block maps onto the tree by name (``ControlConfig.from_flat``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .settings import Group, Tree, setting, settings_of

__all__ = ["AccConfig", "ControlConfig", "CruiseConfig", "LateralConfig", "OvertakeConfig",
           "SafetyConfig"]


@dataclass(frozen=True, slots=True)
class CruiseConfig(Group):
    """Cruise control, report §3.1.1: Acc = kp e + ki ∫e − kd dvx/dt, e = v_des − vx
    (docs/architecture.md "Driving stack")."""

    cc_kp: float = setting(1.0, "1/s", "cruise control proportional gain, (m/s²)/(m/s)", ge=0)
    cc_ki: float = setting(0.1, "1/s²", "cruise control integral gain", ge=0)
    cc_kd: float = setting(0.0, "s", "cruise control derivative gain (on the measurement; the "
                           "plant is an integrator)", ge=0)
    cc_i_band: float = setting(0.5, "m/s", "the integrator runs only while the speed error is "
                               "below this", gt=0)
    a_min: float = setting(-6.0, "m/s²", "hardest braking the controller asks for", lt=0)
    a_max: float = setting(2.0, "m/s²", "strongest acceleration the controller asks for", gt=0)
    jerk_max: float = setting(5.0, "m/s³", "rate limit of the acceleration command (comfort; a "
                              "large value disables it)", gt=0)
    abort_jerk_max: float = setting(10.0, "m/s³", "rate limit of the acceleration command while the "
                                    "ego follows an abort or emergency plan (a manoeuvre away from "
                                    "a collision, not comfort driving)", gt=0)


@dataclass(frozen=True, slots=True)
class AccConfig(Group):
    """Spacing control (ACC) of the follow mode, report §3.1.2 with Rajamani §6.3's constant
    time-gap policy: gap_des = standstill_gap + time_gap vx."""

    time_gap: float = setting(1.5, "s", "ACC time gap", gt=0)
    standstill_gap: float = setting(5.0, "m", "ACC bumper gap at standstill", ge=0)
    k_gap: float = setting(0.4, "1/s", "ACC gap feedback: v_des = v_lead + k_gap (gap − gap_des)",
                           gt=0)
    detect_range: float = setting(150.0, "m", "leader detection range of the follow mode, bumper "
                                  "to bumper (radar-like)", gt=0)


@dataclass(frozen=True, slots=True)
class OvertakeConfig(Group):
    """Speed loop of the overtake mode: v_des = \\|v_ref\\| + k_x (x_ref − x), the correction
    clipped to ±x_corr_max."""

    k_x: float = setting(0.3, "1/s", "position feedback on the planned trajectory", ge=0)
    x_corr_max: float = setting(3.0, "m/s", "clip of that feedback", ge=0)


@dataclass(frozen=True, slots=True)
class LateralConfig(Group):
    """Lateral control, report §3.2: delta = kp e + ki ∫e, e = gamma_ref − gamma."""

    lat_kp: float = setting(1.0, "rad/rad", "lateral PI proportional gain", ge=0)
    lat_ki: float = setting(0.05, "1/s", "lateral PI integral gain", ge=0)
    steer_max: float = setting(0.5, "rad", "front-wheel steering angle limit (~29 deg)", gt=0)
    steer_rate_max: float = setting(0.5, "rad/s", "front-wheel steering rate limit", gt=0)
    lat_jerk_max: float = setting(10.0, "m/s³", "lateral jerk bound on the steering rate: no "
                                  "lateral-acceleration steps at speed (LateralController)", gt=0)
    lookahead_time: float = setting(1.5, "s", "T_la: the lateral error is corrected over vx T_la",
                                    gt=0)
    ff_preview: float = setting(0.25, "s", "the course-angle reference (eq. 17) is taken this far "
                                "ahead (loop lag)", ge=0)
    heading_corr_max: float = setting(0.15, "rad", "cap of the position-correction course angle",
                                      gt=0)
    v_lat_min: float = setting(3.0, "m/s", "floor on vx in the look-ahead distance vx T_la",
                               gt=0)


@dataclass(frozen=True, slots=True)
class SafetyConfig(Group):
    """The per-step safety layer, ego/safety.py (docs/architecture.md "Safety layer"): guard,
    replan triggers, speed governor."""

    guard: bool = setting(True, "", "false: no longitudinal guard (to study the stack without "
                          "it)")
    guard_gap: float = setting(2.0, "m", "bumper gap the guard keeps to a vehicle ahead in the "
                               "path", gt=0)
    guard_engage: float = setting(3.0, "m/s²", "it brakes once keeping that gap needs more than "
                                  "this; at most `guard_brake_max`", gt=0)
    guard_release: float = setting(1.0, "m/s²", "... until it needs less than this; below "
                                   "`guard_engage`", ge=0)
    guard_brake_max: float = setting(8.0, "m/s²", "hardest braking it commands (emergency "
                                     "braking)", gt=0)
    guard_lat_margin: float = setting(0.3, "m", "lateral margin of \"in the ego's path\"", ge=0)
    guard_look: float = setting(1.0, "s", "the reference's lateral position this far ahead is in "
                                "the path", ge=0)
    replan_dev_speed: float = setting(1.0, "m/s", "replan when a vehicle's speed leaves its "
                                      "prediction by this", gt=0)
    replan_dev_pos: float = setting(1.5, "m", "... or its position", gt=0)
    replan_dev_accel: float = setting(2.0, "m/s²", "... or its acceleration (a leader starting "
                                      "to brake)", gt=0)
    replan_min_interval: float = setting(0.5, "s", "event replans at most this often", ge=0)
    speed_limit_gain: float = setting(2.0, "1/s", "governor: accel ≤ gain (speed limit − margin "
                                      "− vx)", gt=0)
    speed_limit_margin: float = setting(0.05, "m/s", "governor: margin below the speed limit",
                                        ge=0)

    def check(self) -> list[str]:
        if not self.guard_release < self.guard_engage <= self.guard_brake_max:
            return ["need guard_release < guard_engage <= guard_brake_max (got "
                    f"{self.guard_release:g}, {self.guard_engage:g}, {self.guard_brake_max:g})"]
        return []


@dataclass(frozen=True, slots=True)
class ControlConfig(Tree):
    """Every gain and limit of the driving stack, by group
    (docs/architecture.md "Control configuration")."""

    cruise: CruiseConfig = field(default_factory=CruiseConfig)
    acc: AccConfig = field(default_factory=AccConfig)
    overtake: OvertakeConfig = field(default_factory=OvertakeConfig)
    lateral: LateralConfig = field(default_factory=LateralConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)


settings_of(ControlConfig)   # setting names unique across the groups (TypeError otherwise)
