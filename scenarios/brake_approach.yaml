name: brake-approach
description: >
  The ego (20 m/s, set speed 22) closes in on a leader at 17 m/s that brakes hard (5 m/s^2)
  down to 8 m/s at t = 3 s, while the ego prepares to overtake. The safety layer must brake at
  once; the overtake comes later, from the following gap.
road: {layout: two_way, length: 4000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
traffic:
  - id: lead
    lane: ego
    x: 150
    speed: 17.0
    driver: constant
    speed_changes:
      - {at: 3, speed: 8, accel: 5}
