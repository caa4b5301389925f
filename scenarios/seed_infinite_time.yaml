name: seed-infinite-time
description: >
  Report §5.2.1: 70 s, two leading vehicles, the second outside the first 40 s horizon; with
  re-optimisation every 2 s both are overtaken.
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 70, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0, vehicle: volvo_s60}
planner: {horizon: 40, replan_period: 2}
traffic:
  - {id: lead1, lane: ego, x: 160, speed: 15.0, driver: constant}
  - {id: lead2, lane: ego, x: 420, speed: 15.0, driver: constant}
