name: brake-approach-oncoming
description: >
  As brake_approach.yaml (leader 17 -> 8 m/s at 4 m/s^2 while the ego closes in at 20 m/s),
  with an oncoming car about a kilometre ahead: the case where an earlier planner collided with
  the leader.
road: {layout: two_way, length: 4000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
traffic:
  - id: lead
    lane: ego
    x: 160
    speed: 17.0
    driver: constant
    speed_changes:
      - {at: 4, speed: 8, accel: 4}
  - {id: oncoming_car, lane: left, x: 1100, speed: 20.0, driver: constant}
