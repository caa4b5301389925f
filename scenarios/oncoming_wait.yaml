name: oncoming-wait
description: >
  The seed case with one oncoming car 350 m ahead: too close for a pass before it (planner.md
  §4.1), so the ego waits behind the leader in ACC, lets the car pass, then overtakes.
road: {layout: two_way, length: 4000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 50, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0}
planner: {replan_period: 2}
traffic:
  - {id: lead, lane: ego, x: 160, speed: 15.0, driver: constant}
  - {id: oncoming_car, lane: left, x: 450, speed: 20.0, driver: constant}
