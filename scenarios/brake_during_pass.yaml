name: brake-during-pass
description: >
  The seed case, but the leader brakes hard (5 m/s^2) from 15 to 6 m/s at t = 9 s, while the
  ego is beside it in the left lane: the plan's constant-speed prediction is wrong, the replans
  triggered by the deviation absorb it.
road: {layout: two_way, length: 4000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0}
traffic:
  - id: lead
    lane: ego
    x: 160
    speed: 15.0
    driver: constant
    speed_changes:
      - {at: 9, speed: 6, accel: 5}
