name: brake-during-pass-oncoming
description: >
  As brake_during_pass.yaml, with an oncoming car that the ego meets soon after it is back in
  its lane: the return must keep its margin while the leader brakes beside the ego.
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
  - {id: oncoming_car, lane: left, x: 1200, speed: 20.0, driver: constant}
