name: leader-brakes-during-pass
description: >
  The seed case, but the leader brakes from 15 to 10 m/s at t = 6 s while the ego is passing
  it; the constant-speed prediction is wrong and the replans every 2 s absorb the change.
road: {layout: two_way, length: 4000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0}
planner: {replan_period: 2}
traffic:
  - id: lead
    lane: ego
    x: 160
    speed: 15.0
    driver: constant
    speed_changes:
      - {at: 6, speed: 10, accel: 2}
